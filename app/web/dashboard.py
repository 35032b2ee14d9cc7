"""The interactive dashboard: `panel serve app/web/dashboard.py` or `transzone serve`.

One `Dashboard` (a pn.viewable.Viewer) per browser session. Its `CaseControls`
(app.web.state) hold the case; every change validates it with the solver's own rules,
refreshes the derived quantities at once, and submits a solve of the cached solver
service (cache.service) to a process-wide worker pool. The newest request wins:
each one carries a generation number, a queued job that is no longer the newest
returns without solving, and a running one is stopped at its next progress report.
Results reach the Bokeh sources on the session's own thread
(app.web.session_thread: through the event loop, since a Bokeh document is not safe to
touch from a worker thread, not even to add a callback), so the server's event
loop never waits for a solve.
"""

from __future__ import annotations

import io
import logging
import math
import threading
import time
from concurrent.futures import Future
import functools
from functools import partial

import numpy as np
from bokeh.document import Document
import panel as pn
import param

from app.outputs import write_csv
from app.profiles import (
    RAIL,
    STIFFNESS,
    ProfileFileError,
    parse_rail_profile,
    parse_stiffness_profile,
    upload_text,
)
from app.figures.run import (
    FRAME_JS,
    FRAMES,
    HISTORY_FIGURES,
    figure_data,
    fit_abscissa,
    fit_ranges,
    frame_range,
    frame_times,
    frame_title,
    frame_view,
    frames_data,
    history_columns,
    make_figures,
    make_sources,
    set_abscissa,
    show_wheels,
    update_sources,
)
from app.web.session_thread import SessionThread
from app.web.streaming import STREAM_FIRST_S, ChunkBuffer, shared_pool
from app.web.sweep_view import SweepView
from app.web.state import (
    ADVANCED_PARAMETERS,
    CASE_PARAMETERS,
    DASHBOARD_DX,
    DASHBOARD_F_MAX,
    DRAFT_DX,
    DRAFT_F_MAX,
    BRIDGE_TRACK,
    PRESETS,
    PROFILE_TRACK,
    TRACKS,
    CaseControls,
    error_field,
    sync_location,
)
from cache.service import SolverService, default_directory
from solver.dispersion import c_ph_min, cutoff_frequency
from solver.params import ParameterError

log = logging.getLogger(__name__)

TITLE = "transzone: a wheel crossing a track-stiffness transition"
SOLVER_THREADS = 2  # the machine's cores (the compiled kernels release the GIL)
FRAMES_AFTER_S = 3.0  # longest wait for the result to be shown before the frames
# At most one progress update per stage per this long: each re-lays out the page
# in the browser, on the cores the solve runs on (0.1 s: a new track 2.16 s to
# the plotted result, 0.5 s: 1.90 s, benchmarks/bench_dashboard.py --idle).
PROGRESS_INTERVAL_S = 0.5
# a request still running this long says so above the figures: the notice moves
# everything below it, so a new wheel (milliseconds) must not show and hide it
NOTICE_AFTER_S = 0.5
PLAYER_INTERVAL_MS = 150  # time between the animation's frames when playing
LOAD_DELAY_MS = 100  # after the page has loaded, before results are shown
# compact tables: the plots start higher on a laptop or projector screen
TABLE_CSS = "table { font-size: 0.9em; } th, td { padding: 2px 8px !important; }"
RESOLUTION_NOTE = (
    "The paper's resolution by default (dx = 0.05 m, f_max = 8 kHz): a new track "
    "takes a few seconds, a new wheel mass a fraction of one. The draft resolution "
    "in the advanced card (0.1 m, 2 kHz) is about 5 times faster but misses brief "
    "losses of contact, like Fig. 6's 0.2 ms one, and flags stiff cases unresolved."
)
# the advanced card's two resolution buttons: key -> (dx [m], f_max [Hz])
RESOLUTIONS = {
    "paper": {"dx": DASHBOARD_DX, "f_max": DASHBOARD_F_MAX},
    "draft": {"dx": DRAFT_DX, "f_max": DRAFT_F_MAX},
}
RESOLUTION_BUTTONS = {
    "paper": "Paper resolution (0.05 m, 8 kHz)",
    "draft": "Draft (0.1 m, 2 kHz)",
}
STAGES = {
    "queued": "waiting for a worker",
    "green": "Green's function",
    "initial": "initial-condition response",
    "march": "contact-force march",
    "cache": "read from the cache",
    "frames": "snapshots of w(x, t) for the animation",
}
# share of the progress bar before each stage (the Green's function dominates)
STAGE_SPAN = {"green": (0, 70), "initial": (70, 90), "march": (90, 100)}
SLIDERS = {  # name -> (label, start, end, step, format)
    "p": ("stiffness ratio p [-]", 1.0, 20.0, 0.1, "0.0"),
    "v_ratio": ("speed v / c_ph,min (soft) [-]", 0.1, 1.2, 0.01, "0.00"),
    "lt": ("transition length l_t [m] (0: jump)", 0.0, 10.0, 0.1, "0.00"),
    "M": ("wheel mass M [kg]", 100.0, 2000.0, 10.0, "0"),
    # shown for a bridge (0 is the paper's transition)
    "structure_length": ("bridge: structure length L_s [m]", 0.0, 100.0, 0.5, "0.0"),
}
PROFILE_HINT = (
    "Upload a CSV file with a header row x,k: positions x [m] (any chainage, "
    "increasing) and the foundation stiffness k [N/m^2]; it starts at x_tc."
)
RAIL_HINT = (
    "A CSV file with a header row s,r: s [m] from the transition centre, the rail "
    "top's elevation r [m] (positive upward: a settlement is negative)."
)
PLACEHOLDERS = {"x_tc": "auto", "length": "auto", "slab_p": "sqrt(p)"}
ADVANCED_LABELS = {
    "shape": "form of each change of stiffness",
    "structure_length": "structure (bridge) length [m] (0: none)",
    "slab_length": "approach slab length [m] (0: none)",
    "slab_p": "slab stiffness / soft [-] (empty: sqrt(p))",
    "steps": "jumps of each change (shape 'steps')",
    "EI": "rail bending stiffness EI [N m^2]",
    "rho": "rail mass rho [kg/m]",
    "k_soft": "soft foundation stiffness k [N/m^2]",
    "zeta": "foundation damping ratio zeta [-]",
    "Q0": "static wheel load Q0 [N]",
    "C_H": "Hertz constant C_H [N/m^1.5]",
    "m_bogie": "bogie share m_bogie [kg] (0: one mass)",
    "k_primary": "primary stiffness k_p [N/m]",
    "c_primary": "primary damping c_p [N s/m]",
    "m_body": "car body share m_body [kg]",
    "k_secondary": "secondary stiffness k_s [N/m]",
    "c_secondary": "secondary damping c_s [N s/m]",
    "wheelbase": "bogie wheelbase [m] (0: one wheel)",
    "I_bogie": "bogie frame pitch inertia [kg m^2]",
    "bogie_distance": "car's bogie distance [m] (0: one bogie)",
    "I_body": "car body pitch inertia [kg m^2]",
    "dip_depth": "rail dip depth [m] (> 0: settlement; 0: straight)",
    "dip_length": "rail dip length [m]",
    "dip_at": "rail dip centre from x_tc [m] (< 0: before)",
    "f_max": "truncation frequency f_max [Hz]",
    "dx": "grid step dx [m]",
    "x_tc": "transition centre x_tc [m] (empty: auto)",
    "length": "computational length L [m] (empty: auto)",
}

_services_lock = threading.Lock()
_services: dict[str, SolverService] = {}


def executor():
    """The process-wide pool that runs the solves of every session."""
    return shared_pool("transzone-solve", SOLVER_THREADS)


def default_service() -> SolverService:
    """One cached solver service per cache directory (TRANSZONE_CACHE_DIR); a new
    track response is written to disk behind the result (`write_behind`)."""
    directory = str(default_directory())
    with _services_lock:
        if directory not in _services:
            _services[directory] = SolverService(directory=directory, write_behind=True)
        return _services[directory]


def _brief(case) -> str:
    tr, ve = case.transition, case.vehicle
    return (
        f"p={tr.p:g} v_ratio={ve.v_ratio:g} lt={tr.lt:g} M={ve.M:g} "
        f"{tr.direction} x_tc={tr.x_tc} L={case.numerics.length}"
    )


def _held(method):
    """A session-thread method whose document changes reach the page together:
    Panel's `hold` collects them and sends one message when the method returns,
    so the browser lays the page out and redraws once instead of per change."""

    @functools.wraps(method)
    def wrapper(self, *args, **kwargs):
        if not isinstance(self._doc, Document):  # unserved
            return method(self, *args, **kwargs)
        with pn.io.hold(self._doc):
            return method(self, *args, **kwargs)

    return wrapper


class Superseded(Exception):
    """Raised from the progress callback when a newer request has arrived."""


def _fmt(value, spec: str, unit: str = "") -> str:
    try:
        x = float(value)
    except (TypeError, ValueError):
        return "–"
    if not math.isfinite(x):
        return "–"
    return f"{format(x, spec)}{' ' + unit if unit else ''}"


def derived_quantities(controls: CaseControls, summary: dict | None = None) -> dict:
    """What follows from the inputs without a solve (None where they are invalid).

    c_ph_min [m/s] of both domains, v [m/s], q = p^(3/4) (ratio of the track
    stiffnesses 2 k / beta, beta = (k / 4 EI)^(1/4)), cut-off frequencies [Hz]
    (of a measured profile: its softer side and its stiffest sample); x_tc and
    L as set, or as the last run `summary` placed them.
    """
    out = dict.fromkeys(
        ("c_soft", "c_stiff", "v", "q", "f_soft", "f_stiff", "x_tc", "length")
    )
    c = controls
    try:
        numbers = [float(getattr(c, n)) for n in ("EI", "rho", "k_soft", "p")]
        valid = all(math.isfinite(x) and x > 0 for x in numbers)
    except (TypeError, ValueError):
        valid = False
    if valid:
        k_soft, k_stiff = c.k_soft, c.k_soft * c.p
        if c.track == PROFILE_TRACK and c.profile is not None:
            # a measured profile: its softer side is the speed's reference, its
            # stiffest sample the stiff side
            ks = c.profile[1]
            k_soft, k_stiff = min(ks[0], ks[-1]), max(ks)
        out["c_soft"] = c_ph_min(c.EI, c.rho, k_soft)
        out["c_stiff"] = c_ph_min(c.EI, c.rho, k_stiff)
        out["v"] = float(c.v_ratio) * out["c_soft"]
        out["q"] = float(k_stiff / k_soft) ** 0.75
        out["f_soft"] = cutoff_frequency(c.rho, k_soft)
        out["f_stiff"] = cutoff_frequency(c.rho, k_stiff)
    out["x_tc"] = c.x_tc if c.x_tc is not None else (summary or {}).get("x_tc")
    out["length"] = c.length if c.length is not None else (summary or {}).get("length")
    return out


def derived_markdown(d: dict, controls: CaseControls) -> str:
    """The derived quantities as a two-column Markdown table."""

    def speeds(*values):
        """'a / b m/s (a / b km/h)' for speeds [m/s]."""
        ms = " / ".join(_fmt(v, ".1f") for v in values)
        kmh = " / ".join(_fmt(None if v is None else 3.6 * v, ".0f") for v in values)
        return f"{ms} m/s ({kmh} km/h)"

    auto_x = " (auto)" if controls.x_tc is None else ""
    auto_l = " (auto)" if controls.length is None else ""
    f_c = f"{_fmt(d['f_soft'], '.1f')} / {_fmt(d['f_stiff'], '.1f', 'Hz')}"
    rows = [
        ("c_ph,min soft / stiff", speeds(d["c_soft"], d["c_stiff"])),
        ("speed v", speeds(d["v"])),
        ("stiffness dissimilarity q = p^(3/4)", _fmt(d["q"], ".3f")),
        ("cut-off frequency soft / stiff", f_c),
        ("transition centre x_tc", _fmt(d["x_tc"], ".2f", "m") + auto_x),
        ("computational length L", _fmt(d["length"], ".2f", "m") + auto_l),
    ]
    return _table(rows)


def key_figures_markdown(result, wall_s: float | None = None) -> str:
    """The run's key figures as a two-column Markdown table; wall_s [s] is the
    time this request took (the summary's elapsed_s is the original solve's)."""
    if result is None:
        return "*no result yet*"
    s = result.summary
    losses = s.get("contact_loss") or []
    duration = _fmt(1e3 * float(s.get("contact_loss_duration") or 0.0), ".2f", "ms")
    layer = s.get("cache_layer")
    how = {None: "computed", "result": "result cached", "response": "track cached"}
    hit = "yes" if s.get("cache_hit") else "no"
    rows = [
        ("Q_max / Q0", _fmt(s.get("q_max_ratio"), ".3f")),
        ("min Q / Q0", _fmt(s.get("q_min_ratio"), ".4f")),
        *(
            (
                f"wheel {w['wheel']} ({_fmt(w['offset'], '.1f', 'm')} behind): "
                "Q_max / Q0, min Q / Q0",
                f"{_fmt(w['q_max_ratio'], '.3f')}, {_fmt(w['q_min_ratio'], '.4f')}"
                f" ({w['status']})",
            )
            for w in s.get("wheels") or []
        ),
        ("loss of contact", f"{len(losses)} event(s), {duration}"),
        (
            "energy difference E_osc - E_const",
            _fmt(s.get("energy_difference"), ".1f", "J"),
        ),
        *(
            (f"{dof} acceleration max", _fmt(acc, ".3f", "m/s^2"))
            for dof, acc in (s.get("vehicle") or {}).get("acceleration_max", {}).items()
        ),
        ("status", str(s.get("status"))),
        (
            "compute time (solve / this request)",
            f"{_fmt(s.get('elapsed_s'), '.2f', 's')} / {_fmt(wall_s, '.3f', 's')}",
        ),
        ("cache hit", f"{hit} ({how.get(layer, layer)})"),
    ]
    return _table(rows)


# status -> what it means for the user, in words (the solver's message follows)
STATUS_TEXT = {
    "unsettled": "The wheel is still vibrating at the end of the computed track, "
    "so the run may miss what comes later: increase the computational length L "
    "in the advanced card, or refine dx and f_max where the message names a "
    "numerical floor (at the dashboard's coarse grid a ripple of a few tenths "
    "of a per cent of Q0 can remain behind the transition).",
    "unresolved": "The contact force has content close to the truncation "
    "frequency f_max, so its fastest parts are not resolved, or it keeps ringing "
    "at the frequency at which the wheel passes the grid's nodes: raise f_max or "
    "refine dx in the advanced card (the message says which).",
    "unstable": "The wheel's vibration grows or does not die out behind the "
    "transition, well above the grid's own floor: a result about the physics. "
    "The figures show it as computed.",
    "diverged": "The computation diverged: the results are not meaningful.",
}


def status_text(status: str, message: str) -> str:
    """The banner of a run whose status is not 'ok': plain words, then the
    solver's own message."""
    head = STATUS_TEXT.get(status, "The run ended with a warning.")
    return f"**{head}** (status '{status}': {message})"


def url_error_text(values: dict, controls: CaseControls) -> str:
    """The URL values that the controls refused, each with its valid range and
    the value kept (`values` is what `state.sync_location` could not apply)."""
    parts = []
    for name, value in values.items():
        par = CaseControls.param[name] if name in CaseControls.param else None
        kept = getattr(controls, name, None)
        if kept == value:
            continue  # applied: the refusal was another value's
        if isinstance(par, param.Selector):
            valid = ", ".join(map(str, par.objects))
            parts.append(f"`{name}` = {value!r} is not one of {valid}")
        elif isinstance(par, param.Number) and par.bounds is not None:
            lo, hi = par.bounds
            parts.append(f"`{name}` = {value!r} is outside [{lo:g}, {hi:g}]")
        else:
            parts.append(f"`{name}` = {value!r} is not valid")
        parts[-1] += f"; kept {kept!r}" if kept is not None else ""
    if not parts:
        return ""
    return "Ignored in the link: " + "; ".join(parts) + "."


def _table(rows) -> str:
    head = "| quantity | value |\n|:--|--:|\n"
    return head + "\n".join(f"| {a} | {b} |" for a, b in rows)


class Dashboard(pn.viewable.Viewer):
    """One session's dashboard: controls, derived quantities, key figures, plots."""

    controls = param.ClassSelector(class_=CaseControls, doc="The case being shown.")
    state = param.Selector(
        default="idle",
        objects=["idle", "running", "done", "invalid", "failed"],
        doc="Where the newest request stands.",
    )

    def __init__(self, service: SolverService | None = None, **params):
        params.setdefault("controls", CaseControls())
        super().__init__(**params)
        self._service = service if service is not None else default_service()
        # the session's document when served; None in a notebook or a test
        self._doc = pn.state.curdoc
        self._session = SessionThread(self._doc)
        self._generation = 0
        self._future: Future | None = None
        self.result = None
        self.case = None
        self.wall_s = None
        self.sources = make_sources()
        self.figures = make_figures(self.sources)
        show_wheels(self.figures, 1)
        # histories streamed while the march runs (a run done within
        # STREAM_FIRST_S sends only its result)
        self._stream = ChunkBuffer(first=STREAM_FIRST_S)
        self._march_pct = 0  # the newest request's march, per cent done
        self._build()
        self.controls.param.watch(
            self._on_case, [*CASE_PARAMETERS, "track", "profile", "rail_profile"]
        )
        self.controls.param.watch(self._on_csv_load, ["load"])
        self.controls.param.watch(self._to_sliders, list(SLIDERS))
        # Until the browser has loaded the page, Panel holds model changes and
        # drops them (it counts on serialising the whole document at connection),
        # but the browser may already have pulled the document: a result that
        # arrives in between would never be shown. Results wait for onload.
        self._loaded_lock = threading.Lock()
        self._pending = []
        self._loaded = not self._served()
        if self._served():
            pn.state.on_session_destroyed(self._on_destroyed)
            pn.state.onload(self._on_loaded)
        self.request()

    # ----------------------------------------------------------------- layout

    def _build(self) -> None:
        c = self.controls
        self._sliders = {}
        self._slider_errors = {}
        self._slider_watchers = {}
        for name, (label, start, end, step, fmt) in SLIDERS.items():
            # no fixed bounds: Panel would silently drop a typed value outside
            # them and leave it in the box; _check_slider refuses it visibly
            w = pn.widgets.EditableFloatSlider(
                label=label,
                start=start,
                end=end,
                step=step,
                value=float(getattr(c, name)),
                format=fmt,
                sizing_mode="stretch_width",
                css_classes=[f"tz-{name}"],
            )
            undebounced(w)
            self._sliders[name] = w
            self._slider_errors[name] = pn.pane.Alert(
                "",
                alert_type="danger",
                visible=False,
                margin=(0, 5),
                css_classes=[f"tz-{name}-error"],
            )
            self._slider_watchers[name] = [
                # solve on release (or Enter in the box), not on every drag step
                w.param.watch(partial(self._from_slider, name), "value_throttled"),
                w.param.watch(partial(self._check_slider, name), "value"),
            ]
        self._direction = pn.widgets.RadioButtonGroup.from_param(
            c.param.direction, label="direction", sizing_mode="stretch_width"
        )
        self._track_select = pn.widgets.Select.from_param(
            c.param.track,
            name="track",
            options={label: key for key, label in TRACKS.items()},
            sizing_mode="stretch_width",
            css_classes=["tz-track"],
        )
        self._profile_upload = pn.widgets.FileInput(
            accept=".csv",
            sizing_mode="stretch_width",
            visible=c.track == PROFILE_TRACK,
            css_classes=["tz-profile-upload"],
        )
        self._profile_upload.param.watch(self._on_profile_upload, "value")
        self._profile_status = pn.pane.Alert(
            PROFILE_HINT,
            alert_type="info",
            visible=c.track == PROFILE_TRACK,
            margin=(0, 5),
            css_classes=["tz-profile-status"],
        )
        c.param.watch(self._show_track, ["track"])
        self._sliders["structure_length"].visible = c.track == BRIDGE_TRACK
        self._rail_upload = pn.widgets.FileInput(
            accept=".csv", sizing_mode="stretch_width", css_classes=["tz-rail-upload"]
        )
        self._rail_upload.param.watch(self._on_rail_upload, "value")
        self._rail_clear = pn.widgets.Button(
            label="Straight rail (clear the rail profile)", disabled=True
        )
        self._rail_clear.on_click(self._clear_rail_profile)
        self._rail_status = pn.pane.Alert(
            RAIL_HINT, alert_type="info", margin=(0, 5), css_classes=["tz-rail-status"]
        )
        self._vehicle = pn.widgets.Select.from_param(
            c.param.vehicle,
            name="vehicle over the wheel",
            sizing_mode="stretch_width",
            css_classes=["tz-vehicle"],
        )
        self._load = pn.widgets.RadioButtonGroup.from_param(
            c.param.load, label="CSV histories of", sizing_mode="stretch_width"
        )
        self._presets = []
        for key, (label, _) in PRESETS.items():
            b = pn.widgets.Button(
                label=label, color="primary", variant="outline", width=150
            )
            b.on_click(partial(self._on_preset, key))
            self._presets.append(b)
        self._inputs = {}
        self._field_errors = {}
        advanced = []
        for name in ADVANCED_PARAMETERS:
            kw = {"placeholder": PLACEHOLDERS[name]} if name in PLACEHOLDERS else {}
            kind = pn.widgets.FloatInput
            if isinstance(c.param[name], param.Selector):
                kind = pn.widgets.Select
            elif isinstance(c.param[name], param.Integer):
                kind = pn.widgets.IntInput
            w = kind.from_param(
                c.param[name],
                label=ADVANCED_LABELS[name],
                sizing_mode="stretch_width",
                **kw,
            )
            alert = pn.pane.Alert("", alert_type="danger", visible=False, margin=(0, 5))
            self._inputs[name], self._field_errors[name] = w, alert
            advanced += [w, alert]
        self._reset = pn.widgets.Button(label="Reset to Table 1", color="default")
        self._reset.on_click(lambda _: self.controls.reset())
        self._resolutions = {}
        for key, label in RESOLUTION_BUTTONS.items():
            b = pn.widgets.Button(
                label=label, color="default", sizing_mode="stretch_width"
            )
            b.on_click(partial(self._on_resolution, key))
            self._resolutions[key] = b
        self._advanced = pn.Card(
            *advanced,
            pn.pane.Markdown("A measured rail profile (added to the dip):"),
            self._rail_upload,
            self._rail_status,
            self._rail_clear,
            pn.Row(*self._resolutions.values(), sizing_mode="stretch_width"),
            self._reset,
            title="Advanced: track, wheel and suspension, numerics",
            collapsed=True,
            sizing_mode="stretch_width",
        )
        self._progress = pn.indicators.Progress(
            value=0, max=100, active=False, sizing_mode="stretch_width"
        )
        self._stage = pn.pane.Markdown("", margin=(0, 10), css_classes=["tz-stage"])
        self._download = pn.widgets.FileDownload(
            callback=self._csv,
            filename="transzone.csv",
            label="Download the histories (CSV)",
            color="primary",
            disabled=True,
            sizing_mode="stretch_width",
        )
        self._error = pn.pane.Alert(
            "", alert_type="danger", visible=False, sizing_mode="stretch_width"
        )
        self._banner = pn.pane.Alert(
            "", alert_type="warning", visible=False, sizing_mode="stretch_width"
        )
        self._derived = pn.pane.Markdown(
            "", sizing_mode="stretch_width", stylesheets=[TABLE_CSS]
        )
        self._keys = pn.pane.Markdown(
            key_figures_markdown(None),
            sizing_mode="stretch_width",
            stylesheets=[TABLE_CSS],
        )
        # the animation's play/pause and time scrubber: the frame changes in the
        # browser (FRAME_JS), without a round trip to the server
        self._player = pn.widgets.Player(
            label="frame of the animation",
            start=0,
            end=FRAMES - 1,
            value=0,
            interval=PLAYER_INTERVAL_MS,
            loop_policy="loop",
            show_value=False,
            show_loop_controls=False,
            disabled=True,
            sizing_mode="stretch_width",
            css_classes=["tz-player"],
        )
        src, figs = self.sources, self.figures
        self._player.jscallback(
            args={
                "frames": src["src_frames"],
                "info": src["src_frame_times"],
                "field": src["src_frame"],
                "wheel_a": src["src_frame_wheel"],
                "wheel": src["src_wheel"],
                "fig": figs["fig_deflection"],
            },
            value=FRAME_JS,
        )
        self._frames = None  # (frames, info) of the animation on show
        self._abscissa = pn.widgets.RadioButtonGroup(
            label="history plots against",
            options={"position x [m]": "x", "time t [s]": "t"},
            value="x",
            css_classes=["tz-abscissa"],
        )
        self._abscissa.param.watch(self._on_abscissa, "value")
        # Every figure is in the document from the start (a model added to a
        # served document later can reach the browser after an event that refers
        # to it: "reference ... isn't known"); their ranges are explicit (see
        # fit_ranges), so an empty figure draws without range warnings.
        self._panes = panes = {
            name: pn.pane.Bokeh(fig, sizing_mode="stretch_width")
            for name, fig in self.figures.items()
        }
        sidebar = pn.Column(
            pn.pane.Markdown(
                "Pick a paper case, or set your own below: each change is solved "
                "at once.",
                margin=(10, 10, 0, 10),
            ),
            pn.pane.Markdown("### Paper cases"),
            pn.FlexBox(*self._presets),
            pn.pane.Markdown("### Case"),
            self._direction,
            self._track_select,
            self._profile_upload,
            self._profile_status,
            self._vehicle,
            *(
                x
                for name in SLIDERS
                for x in (self._sliders[name], self._slider_errors[name])
            ),
            self._advanced,
            pn.pane.Markdown("CSV download: histories of the", margin=(5, 10, 0, 10)),
            self._load,
            self._download,
            pn.pane.Markdown("### Computation"),
            self._progress,
            self._stage,
            width=360,
        )
        numbers = pn.Row(
            pn.Card(
                self._derived,
                title="Derived quantities",
                collapsible=False,
                sizing_mode="stretch_width",
            ),
            pn.Card(
                self._keys,
                pn.pane.Markdown(RESOLUTION_NOTE, styles={"font-size": "0.85em"}),
                title="Key figures",
                collapsible=False,
                sizing_mode="stretch_width",
            ),
            sizing_mode="stretch_width",
        )
        # the histories from the first streamed chunk on; the track, the
        # animation and the spectrum with the result
        self._plots = plots = pn.GridBox(
            *(panes[name] for name in HISTORY_FIGURES),
            ncols=2,
            sizing_mode="stretch_width",
            visible=False,
        )
        self._track = pn.GridBox(
            panes["fig_stiffness"],
            pn.Column(
                panes["fig_deflection"], self._player, sizing_mode="stretch_width"
            ),
            panes["fig_spectrum"],
            panes["fig_vehicle"],
            panes["fig_rail"],
            ncols=2,
            sizing_mode="stretch_width",
            visible=False,
        )
        # shown for a sprung vehicle, and for a rail that is not straight (the
        # pane follows its figure's `visible`)
        self.figures["fig_vehicle"].visible = False
        self.figures["fig_rail"].visible = False
        # what the figures show while a request is on its way or was refused
        self._notice = pn.pane.Markdown("", css_classes=["tz-notice"])
        main = pn.Column(
            pn.pane.Markdown(f"## {TITLE}"),
            self._error,
            self._banner,
            self._notice,
            numbers,
            pn.Row(
                pn.pane.Markdown("History plots against the", margin=(8, 5, 0, 10)),
                self._abscissa,
            ),
            plots,
            self._track,
            sizing_mode="stretch_width",
        )
        self.sweeps = SweepView(
            self.controls,
            self._service,
            schedule=self._schedule_view,
            on_load=self._on_sweep_load,
        )
        self._tabs = pn.Tabs(
            ("Time histories", main),
            ("Sweeps", self.sweeps),
            dynamic=False,
            sizing_mode="stretch_width",
        )
        self._layout = pn.Row(sidebar, self._tabs, sizing_mode="stretch_width")
        self._show_derived()

    def __panel__(self):
        return self._layout

    # -------------------------------------------------------------- handlers

    def _from_slider(self, name, event) -> None:
        lo, hi = CaseControls.param[name].bounds
        if event.new is not None and lo <= event.new <= hi:
            # 12 digits: a keyboard step of 0.1 from 5.4 gives 5.5, not 5.4999...
            setattr(self.controls, name, float(f"{float(event.new):.12g}"))

    def _check_slider(self, name, event) -> None:
        """A value outside the slider's range (typed in its box) is refused with
        a message under the slider; the slider goes back to the case's value."""
        if event.new is None:
            return
        lo, hi = CaseControls.param[name].bounds
        alert = self._slider_errors[name]
        current = float(getattr(self.controls, name))
        if lo <= event.new <= hi:
            if alert.visible and event.new != current:  # not the reset below
                alert.param.update(object="", visible=False)
            return
        alert.param.update(
            object=f"`{name}` = {event.new:g} is outside the slider's range "
            f"[{lo:g}, {hi:g}]: kept {current:g}.",
            visible=True,
        )
        self._sliders[name].value = current

    def _to_sliders(self, *events) -> None:
        for e in events:
            w = self._sliders[e.name]
            if w.value != e.new:
                w.value = float(e.new)

    def _on_preset(self, key, _event=None) -> None:
        self.controls.apply_preset(key)

    def _on_resolution(self, key, _event=None) -> None:
        """Set dx and f_max to one of RESOLUTIONS (the other fields stay)."""
        self.controls.param.update(**RESOLUTIONS[key])

    def _on_case(self, *events) -> None:
        self.request()

    def _show_track(self, *events) -> None:
        track = self.controls.track
        self._sliders["structure_length"].visible = track == BRIDGE_TRACK
        self._profile_upload.visible = track == PROFILE_TRACK
        self._profile_status.visible = track == PROFILE_TRACK

    def _on_profile_upload(self, event) -> None:
        """A stiffness profile uploaded: parsed and checked as a file is on the
        command line (the message names the row and column), then solved."""
        read = self._read_upload(
            self._profile_upload,
            self._profile_status,
            STIFFNESS,
            parse_stiffness_profile,
        )
        if read is None:
            return
        profile, name = read
        self._profile_status.param.update(
            object=f"{name}: {len(profile[0])} samples, k from "
            f"{min(profile[1]) / 1e6:.4g} to {max(profile[1]) / 1e6:.4g} MN/m^2 "
            f"over {profile[0][-1] - profile[0][0]:.4g} m"
            + (
                f", zeta from {min(profile[2]):.3g} to {max(profile[2]):.3g}"
                if len(profile) == 3
                else ""
            ),
            alert_type="success",
        )
        self.controls.param.update(profile=profile, profile_name=name)

    def _on_rail_upload(self, event) -> None:
        read = self._read_upload(
            self._rail_upload, self._rail_status, RAIL, parse_rail_profile
        )
        if read is None:
            return
        profile, name = read
        self._rail_status.param.update(
            object=f"{name}: {len(profile[0])} samples, r from "
            f"{min(profile[1]) * 1e3:.4g} to {max(profile[1]) * 1e3:.4g} mm",
            alert_type="success",
        )
        self._rail_clear.disabled = False
        self.controls.param.update(rail_profile=profile, rail_profile_name=name)

    @staticmethod
    def _read_upload(upload, status, kind, parse):
        """(samples, file name) of the file in the FileInput `upload`, parsed by
        `parse` as the command line parses a `kind` file; None, with the message
        (naming the row and column) in `status`, if it cannot be used."""
        name = upload.filename or "upload.csv"
        try:
            return parse(upload_text(upload.value, name, kind), name), name
        except ProfileFileError as exc:
            status.param.update(object=str(exc), alert_type="danger")
            return None

    def _clear_rail_profile(self, _event=None) -> None:
        self._rail_status.param.update(object=RAIL_HINT, alert_type="info")
        self._rail_clear.disabled = True
        self.controls.param.update(rail_profile=None, rail_profile_name="")

    def _on_csv_load(self, *events) -> None:
        self._name_download()

    def _on_abscissa(self, event) -> None:
        # a handler may run on Panel's thread pool (--num-threads): models are
        # changed on the session's thread only
        self._schedule(partial(self._set_abscissa, event.new))

    def _set_abscissa(self, mode: str) -> None:
        set_abscissa(self.figures, mode)
        fit_abscissa(self.figures, self.sources)

    def show_frame(self, i: int) -> None:
        """Session thread: show frame i of the animation (what FRAME_JS does in
        the browser when the player moves)."""
        if self._frames is None:
            return
        frames, info = self._frames
        i = int(min(max(i, 0), len(info["t"]) - 1))
        update_sources(self.sources, frame_view(frames, info, i))
        self.figures["fig_deflection"].title.text = frame_title(info["t"][i])

    def _served(self) -> bool:
        return self._session.served

    def _on_loaded(self) -> None:
        """The page has loaded (with --num-threads on Panel's thread pool)."""
        # Panel drops the model changes made while it processes the load (it
        # marks the session connected only afterwards), yet later changes that
        # refer to models added then reach the browser without their definitions
        # ("reference ... isn't known"): results shown a moment later.
        self._session.later(self._loaded_now, LOAD_DELAY_MS)

    def _loaded_now(self) -> None:
        """Session thread: show what arrived before the page had loaded."""
        with self._loaded_lock:
            self._loaded = True
            pending, self._pending = self._pending, []
        for fn in pending:
            fn()

    def _when_loaded(self, fn) -> None:
        """Session thread: run fn now if the page has loaded, else on load."""
        with self._loaded_lock:
            if not self._loaded:
                self._pending.append(fn)
                return
        fn()

    def _on_destroyed(self, session_context) -> None:
        """The session is gone: stop its work and let go of its results."""
        self._generation += 1  # stops a running solve at its next progress report
        self.sweeps.destroy()  # and a running sweep at its next cell
        self.result = self.case = self._frames = None
        # Panel's EditableFloatSlider is never freed (its internal sync
        # callbacks stay referenced): unhook it, else it keeps the session alive
        for name, watchers in self._slider_watchers.items():
            for watcher in watchers:
                self._sliders[name].param.unwatch(watcher)
        self._slider_watchers = {}

    def _on_sweep_load(self, values) -> None:
        """A sweep's cell was loaded into the controls: show its histories."""
        self._tabs.active = 0

    # ------------------------------------------------------------- solving

    def request(self) -> None:
        """Validate the controls and, if valid, solve them (newest request wins)."""
        case = self.controls.validate()
        self._show_error(self.controls.error)
        self._show_derived()
        self._generation += 1
        if case is None:
            self.state = "invalid"
            self._progress.active = False
            self._stage.object = "invalid input: not solved"
            self._show_notice()
            return
        gen = self._generation
        log.info("session %s: request %d %s", self._sid(), gen, _brief(case))
        self.state = "running"
        self._march_pct = 0
        self._progress.param.update(value=0, active=True)
        self._stage.object = STAGES["queued"]
        if self.result is None or self._notice.visible:  # (replacing a refusal)
            self._show_notice()
        else:  # the figures still show the previous case: said if it takes long
            self._session.later(
                partial(self._late_notice, gen), int(NOTICE_AFTER_S * 1e3)
            )
        self._future = executor().submit(self._solve, gen, case)

    def _late_notice(self, gen: int) -> None:
        """Session thread: the running notice, if request gen still runs."""
        if gen == self._generation and self.state == "running":
            self._show_notice()

    def _sid(self) -> str:
        ctx = self._doc.session_context if self._doc is not None else None
        return ctx.id[:8] if ctx is not None else "local"

    def wait(self, timeout: float | None = 60.0):
        """Block until the newest request has finished (tests, notebooks)."""
        if self._future is not None:
            self._future.result(timeout)
        return self.result

    def _schedule(self, fn) -> None:
        """Run fn on the session's thread (the document lock), or now if unserved."""
        self._session.soon(fn)

    def _schedule_view(self, fn) -> None:
        """Worker thread: fn on the session's thread once the page has loaded."""
        self._schedule(partial(self._when_loaded, fn))

    def _solve(self, gen: int, case) -> None:
        """Worker thread: solve, prepare the plot columns, hand them to the session."""
        if gen != self._generation:
            log.info("session %s: request %d superseded in the queue", self._sid(), gen)
            return
        last = [None]
        shown_at = [-math.inf]  # when the last progress update was scheduled
        spans = dict(STAGE_SPAN)

        def progress(stage, fraction):
            if gen != self._generation:
                raise Superseded
            if last[0] is None and stage == "march":
                spans["march"] = (0, 100)  # a known track: the march is all the work
            lo, hi = spans.get(stage, (0, 100))
            part = min(max(float(fraction), 0.0), 1.0)
            pct, own = int(lo + (hi - lo) * part), int(100 * part)
            # a new stage at once, its progress at most every PROGRESS_INTERVAL_S:
            # each update re-lays out the page in the browser, and a march of
            # milliseconds would otherwise send 25 of them before its result
            new_stage = last[0] is None or last[0][0] != stage
            now = time.monotonic()
            if (stage, own) != last[0] and (
                new_stage or now - shown_at[0] >= PROGRESS_INTERVAL_S
            ):
                last[0], shown_at[0] = (stage, own), now
                self._schedule(partial(self._show_progress, gen, stage, pct, own))

        q0 = float(case.vehicle.Q0)

        def stream(n0, cols):
            if gen != self._generation:
                raise Superseded  # stops the march; nothing more is streamed
            if self._stream.put(gen, n0, history_columns(cols, q0)):
                self._schedule_view(self._flush_stream)

        start = time.perf_counter()
        try:
            result = self._service.solve(case, progress=progress, stream=stream)
            data = figure_data(result, case)
        except Superseded:
            log.info(
                "session %s: request %d superseded while solving", self._sid(), gen
            )
            return
        except ParameterError as exc:  # e.g. a length too short for the transition
            self._schedule_view(partial(self._fail, gen, str(exc), "invalid"))
            return
        except Exception as exc:  # keep the session alive; the log has the trace
            log.exception("solve failed")
            message = f"the solve failed: {exc}"
            self._schedule_view(partial(self._fail, gen, message, "failed"))
            return
        wall = time.perf_counter() - start
        shown = threading.Event()

        def apply():
            try:
                self._apply(gen, case, result, data, wall)
            finally:
                shown.set()

        self._schedule_view(apply)
        # the snapshots start once the result is on the page: computed meanwhile,
        # they would hold the interpreter while the session thread serialises it
        shown.wait(FRAMES_AFTER_S)
        self._solve_frames(gen, case, result)

    def _solve_frames(self, gen: int, case, result) -> None:
        """Worker thread: the snapshots of w(x, t) for the animation, in one
        field computation (the snapshots share its pass over the path; a newer
        request stops it within a chunk of frequencies)."""
        times = frame_times(result)
        shown = [-1]

        def progress(stage, fraction):
            # called per chunk of frequencies (a fraction of a second at the
            # paper's resolution): a newer request gets the thread at once
            if gen != self._generation:
                raise Superseded
            pct = int(100 * fraction)
            if pct != shown[0]:
                shown[0] = pct
                self._schedule(partial(self._show_frames_progress, gen, pct))

        try:
            field = result.field(times, progress=progress)
        except Superseded:
            log.info("session %s: request %d's snapshots superseded", self._sid(), gen)
            return
        except Exception:  # the histories stand; the log has the trace
            log.exception("the animation's field failed")
            self._schedule_view(partial(self._frames_failed, gen))
            return
        data = frames_data(result, case, field=field)
        self._schedule_view(partial(self._apply_frames, gen, data))

    @_held
    def _flush_stream(self) -> None:
        """Session thread: push the streamed histories buffered since the last
        push (at most one push per ChunkBuffer.interval; one callback pending)."""
        wait = self._stream.wait()
        if wait > 0 and self._served():
            self._session.later(self._flush_stream, math.ceil(wait * 1e3))
            return
        taken = self._stream.take()
        if taken is None:
            return
        gen, restart, cols = taken
        if gen != self._generation or self.state != "running":
            return  # superseded, or the final result is already shown
        src = self.sources["src_history"]
        if restart:
            src.data = cols
            self.sources["src_contact_loss"].data = {
                c: [] for c in ("t0", "t1", "x0", "x1")
            }
        else:
            src.stream(cols)
        fit_abscissa(self.figures, self.sources)
        n = len(src.data["t"])
        self._show_figures(HISTORY_FIGURES)
        self._stage.object = (
            f"{STAGES['march']} {self._march_pct} %: {n} steps streamed"
        )

    def _show_figures(self, names) -> None:
        """Session thread: these figures have data now: fit and show them."""
        fit_ranges(self.figures, self.sources)
        self._plots.visible = True
        if "fig_stiffness" in names:
            self._track.visible = True

    def _show_frames_progress(self, gen, pct) -> None:
        if gen == self._generation and self._frames is None:
            self.figures[
                "fig_deflection"
            ].title.text = f"Beam deflection w(x, t): computing the snapshots ({pct} %)"

    def _frames_failed(self, gen) -> None:
        if gen == self._generation:
            self.figures[
                "fig_deflection"
            ].title.text = "Beam deflection w(x, t): the snapshots failed (see the log)"

    @_held
    def _apply_frames(self, gen, data) -> None:
        """Session thread: the animation of the newest result, at the frame where
        the wheel is nearest the transition centre."""
        if gen != self._generation or self.result is None:
            return
        frames, info = data["src_frames"], data["src_frame_times"]
        update_sources(self.sources, data)
        self._frames = (frames, info)
        lo, hi = frame_range(frames)
        self.figures["fig_deflection"].y_range.update(start=lo, end=hi)
        x_tc = float(self.result.summary["x_tc"])
        i = int(np.argmin(np.abs(np.asarray(info["x"]) - x_tc)))
        self._player.param.update(end=len(info["t"]) - 1, disabled=False)
        self._player.value = i
        self.show_frame(i)

    def _show_progress(self, gen, stage, pct, own) -> None:
        """Session thread: the bar at pct % of the whole request, the stage's
        own progress (own %) in words."""
        # callbacks queued before the session started run in no set order: a
        # report that arrives after its result has been shown is dropped
        if gen == self._generation and self.state == "running":
            if stage == "march":
                self._march_pct = own
            self._progress.value = pct
            self._stage.object = f"{STAGES.get(stage, stage)} {own} %"

    def _fail(self, gen, message, state) -> None:
        if gen != self._generation:
            return
        self.controls.error = message
        self._show_error(message)
        self._progress.active = False
        self._stage.object = "not solved"
        self.state = state
        self._show_notice()

    @_held
    def _apply(self, gen, case, result, data, wall=None) -> None:
        """Session thread: show the newest result (an older one is dropped)."""
        if gen != self._generation:
            log.info("session %s: result %d dropped (newer request)", self._sid(), gen)
            return
        log.info("session %s: result %d shown (%.2f s)", self._sid(), gen, wall or 0.0)
        self.result, self.case = result, case
        s = result.summary
        self._stream.close(gen)  # the full result replaces the streamed histories
        update_sources(self.sources, data)
        self.figures["fig_vehicle"].visible = bool(result.sprung)
        self.figures["fig_rail"].visible = result.r is not None
        show_wheels(self.figures, 1 + len(result.wheels))
        fit_abscissa(self.figures, self.sources)
        # from where the last wheel starts (a bogie's or a car's behind x = 0)
        start = -max(w["offset"] for w in s["wheels"]) if result.wheels else 0.0
        self.figures["fig_deflection"].x_range.update(
            start=start, end=float(s["length"])
        )
        self._show_figures(self.figures)
        # the animation of the previous result is stale: hidden until the new
        # snapshots arrive (the wheel stands at the transition centre meanwhile)
        self._frames = None
        empty = {c: [] for c in ("x", "w_mm")}
        update_sources(self.sources, {"src_frame": empty})
        self.sources["src_frame_wheel"].data = {
            c: [] for c in ("x", "t", "w_mm", "u_mm")
        }
        self._player.disabled = True
        self.figures[
            "fig_deflection"
        ].title.text = "Beam deflection w(x, t): computing the snapshots ..."
        self.wall_s = wall
        self._keys.object = key_figures_markdown(result, wall)
        status = s.get("status", result.status)
        self._banner.param.update(
            object=status_text(status, s.get("message", result.message)),
            alert_type="danger" if status in ("unstable", "diverged") else "info",
            visible=status != "ok",
        )
        self._show_derived()
        self._download.disabled = False
        self._name_download()
        self._progress.param.update(value=100, active=False)
        # which layer served it: the whole result, or the track (the march ran)
        how = {"result": "from the cache", "response": "track from the cache"}
        hit = how.get(s.get("cache_layer"), "computed")
        self._stage.object = f"done in {_fmt(wall, '.2f', 's')} ({hit})"
        self.state = "done"
        self._show_notice()

    # -------------------------------------------------------------- views

    def _show_error(self, message: str) -> None:
        """The solver's message at the top, and next to its field in the
        advanced card (which opens)."""
        field = error_field(message)
        for name, alert in self._field_errors.items():
            on = bool(message) and field == name
            alert.param.update(object=message if on else "", visible=on)
        where = " (marked in the advanced card)" if field in self._field_errors else ""
        self._error.param.update(
            object=f"**Not solved**: {message}{where}" if message else "",
            visible=bool(message),
        )
        if message and field in self._field_errors:
            self._advanced.collapsed = False

    def _show_notice(self) -> None:
        """What the figures show while a request runs or after it was refused."""
        if self.state == "running":
            text = (
                "*Computing the first result: the histories appear as the march "
                "runs ...*"
                if self.result is None
                else "*Computing the new case: the histories below are replaced as "
                "they stream in; the key figures, the track and the animation still "
                "show the previous case.*"
            )
        elif self.state in ("invalid", "failed"):
            text = (
                "**Nothing to show yet**: correct the input named above."
                if self.result is None
                else "**The figures below still show the last solved case.**"
            )
        else:
            text = ""
        self._notice.param.update(object=text, visible=bool(text))

    def _show_derived(self) -> None:
        summary = self.result.summary if self.result is not None else None
        d = derived_quantities(self.controls, summary)
        self._derived.object = derived_markdown(d, self.controls)

    def _name_download(self) -> None:
        c = self.controls
        self._download.filename = (
            f"transzone_{c.direction}_p{float(c.p):g}_v{float(c.v_ratio):g}_"
            f"lt{float(c.lt):g}_M{float(c.M):g}_{c.load}.csv"
        )

    def _csv(self):
        buf = io.StringIO()
        if self.result is not None:
            write_csv(buf, self.result.columns(self.controls.load))
        buf.seek(0)
        return buf


# The parts of Panel's EditableFloatSlider that send a case's value, and the
# value changes that start a solve.
EDITABLE_PARTS = ("_slider", "_value_edit")
UNDEBOUNCED = ["value", "value_throttled"]


def undebounced(widget) -> None:
    """Process a slider's release (or Enter in its box) at once on the server.

    Panel holds every change a browser sends for `Syncable._debounce` (50 ms) to
    batch a burst of them, unless the property is in the widget's
    `_priority_changes`; a release waited those 50 ms before its solve started
    (measured: 55-57 ms between Bokeh's patch and the watcher, a quarter of a new
    wheel's time to the page). The value too, which comes with the release and
    would otherwise be the change that sets the timer. A drag's steps are then
    handled one by one (each only checks the range). Panel's own attributes: if
    a Panel release renames them, `tests/test_dashboard.py` says so.
    """
    for part in EDITABLE_PARTS:
        inner = getattr(widget, part)
        inner._priority_changes = [*inner._priority_changes, *UNDEBOUNCED]


def _serve_resources_locally(doc) -> None:
    """Point the session's stylesheets at this server before any model is built.

    Panel resolves a component's stylesheet URLs against the document's
    `dist_url` template variable, which its server sets only when it renders the
    session's page, after the app has built its models; a stylesheet resolved
    before that keeps Panel's CDN URL unless Panel patches it again later, and
    with several sessions loading at once some were not (holoviz/panel#7073).
    Setting the server's own value first leaves no such window: every resource
    then comes from the transzone server, as behind a firewall or in a class.
    """
    from panel.io.resources import LOCAL_DIST

    variables = doc._template_variables  # Bokeh's, as Panel's server sets it
    rel = pn.state.rel_path
    variables.setdefault("dist_url", f"{rel}/{LOCAL_DIST}" if rel else LOCAL_DIST)


def create_app(service: SolverService | None = None) -> Dashboard:
    """A new session's dashboard; its case is synced with the URL when served."""
    doc = pn.state.curdoc
    # in a server session (`pn.state.served` is not the test: it inspects its
    # caller's module name, True only in a script run by `panel serve`)
    if doc is not None and doc.session_context is not None:
        _serve_resources_locally(doc)
    controls = CaseControls()
    refused = {}
    if pn.state.curdoc is not None and pn.state.location is not None:
        refused = sync_location(controls, pn.state.location, defer=pn.state.onload)
    dash = Dashboard(controls=controls, service=service)
    text = url_error_text(refused, controls)
    if text:
        dash._error.param.update(object=text, visible=True)
    return dash


if pn.state.served:
    create_app().servable(title=TITLE)

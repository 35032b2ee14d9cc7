"""Bokeh figures of one run: plain functions shared by the dashboard and the export.

Data flow: `figure_data(result, case)` turns a Result into one dict of columns per
named ColumnDataSource (numpy work only, safe in a worker thread);
`make_sources()` and `make_figures(sources)` build the empty models once;
`update_sources(sources, data)` pushes new columns (on the document's thread when
served); `build_figures(result, case)` does all three for a headless export.

Every figure and source has a `name` (FIGURES, SOURCES) so that tests can find them
(`Bokeh.documents[0].get_model_by_name(NAME)` in a browser). The history source
keeps the Result's SI arrays under their own names (t, x, Q, w, u, ...) beside the
display columns (Q_ratio, w_mm, P_kW, ...). Sign convention as in the solver: w and
u positive upward, Q >= 0 pushes the beam down.

No Panel here.
"""

from __future__ import annotations

import numpy as np
from bokeh.models import ColumnDataSource, HoverTool, Range1d
from bokeh.plotting import figure

from solver.foundation import make_foundation
from solver.simulate import HISTORY

# the sprung masses above the wheel (solver.suspension), from the wheel up
SPRUNG_DOFS = ("bogie", "body")
# a car's leading frame stands for "the bogie" in the vehicle figure
FRAME_ALIASES = {"bogie_1": "bogie"}
# the further wheels of a bogie or a car (Result.wheels), drawn beside the first
MAX_WHEELS = 4
FURTHER_WHEELS = tuple(range(2, MAX_WHEELS + 1))

# source name -> its columns
SOURCES: dict[str, tuple[str, ...]] = {
    "src_history": (
        *HISTORY,  # the Result's SI arrays, then display columns
        "Q_ratio",
        "Q_const_ratio",
        "w_mm",
        "u_mm",
        "w_const_mm",
        "P_kW",
        "P_const_kW",
        # a sprung vehicle's accelerations [m/s^2] (NaN for the one-mass
        # oscillator and while the march streams)
        *(f"a_{dof}" for dof in SPRUNG_DOFS),
        # the rail top at rest under the wheel [mm] (NaN for the straight rail)
        "r_mm",
        # a bogie's or a car's further wheels: Q_i / Q0 (NaN when absent)
        *(f"Q_ratio_{i}" for i in FURTHER_WHEELS),
    ),
    "src_contact_loss": ("t0", "t1", "x0", "x1"),
    "src_spectrum": ("f", "amp"),
    "src_cutoff": ("f", "domain"),
    "src_stiffness": ("x", "t", "k", "k_MN"),
    "src_transition": ("x0", "x1", "x_tc", "t0", "t1", "t_tc"),
    "src_wheel": ("x", "t", "k_MN"),
    # the rail top's geometry at rest over [0, L] (empty for the straight rail)
    "src_rail": ("x", "t", "r_mm"),
    # the w(x, t) animation: every frame's deflection [mm] as columns w0, w1, ...
    # of src_frames, the frames' times and wheel data in src_frame_times, and the
    # frame on show in src_frame / src_frame_wheel
    "src_frames": ("x",),
    "src_frame_times": ("t", "x", "k_MN", "w_mm", "u_mm"),
    "src_frame": ("x", "w_mm"),
    "src_frame_wheel": ("x", "t", "w_mm", "u_mm"),
}
# the animation's frames: read by FRAME_JS (the player's callback), drawn by none
FRAME_STORES = ("src_frames", "src_frame_times")
FIGURES = (
    "fig_force",
    "fig_displacement",
    "fig_velocity",
    "fig_power",
    "fig_spectrum",
    "fig_stiffness",
    "fig_deflection",
    "fig_vehicle",
    "fig_rail",
)
HISTORY_FIGURES = FIGURES[:4]
# figures whose abscissa is the wheel's position x or, toggled, the time t
ABSCISSA_FIGURES = (*HISTORY_FIGURES, "fig_stiffness", "fig_vehicle", "fig_rail")
# column of a position -> column of the same instant as a time (t = x / v)
TIME_COLUMNS = {"x": "t", "x0": "t0", "x1": "t1", "x_tc": "t_tc"}
ABSCISSA_LABELS = {"x": "wheel position x = v t [m]", "t": "time t = x / v [s]"}
FRAMES = 40  # snapshots of w(x, t) in the animation (~40 ms each to compute)

TOOLS = "pan,xwheel_zoom,box_zoom,reset,save"
SPECTRUM_F_END = 1000.0  # Hz shown at first: the cut-offs lie below 400 Hz for p <= 20
X_LABEL = ABSCISSA_LABELS["x"]
STIFFNESS_SAMPLES = 2001

COLORS = {
    "oscillator": "#1f77b4",
    "wheel": "#d62728",
    "constant": "#555555",
    "loss": "#ff7f0e",
    "transition": "#2ca02c",
    "power": "#9467bd",
    "rail": "#8c564b",
    # a bogie's or a car's further wheels
    "wheel_2": "#17becf",
    "wheel_3": "#bcbd22",
    "wheel_4": "#e377c2",
}


def empty_data() -> dict[str, dict]:
    """Columns of every source, empty."""
    return {name: {c: [] for c in cols} for name, cols in SOURCES.items()}


# ------------------------------------------------------------------- data


HISTORY_SI = HISTORY  # t, x, Q, ... as the Result (and a stream block) holds them


def history_data(result) -> dict:
    """The contact-point histories: the Result's SI arrays plus display columns,
    a sprung vehicle's accelerations and the rail top under the wheel."""
    cols = {name: getattr(result, name) for name in HISTORY_SI}
    for dof, (_, acc) in result.sprung.items():
        cols[f"a_{FRAME_ALIASES.get(dof, dof)}"] = acc
    if result.r is not None:
        cols["r"] = result.r
    for i, wheel in enumerate(result.wheels[: MAX_WHEELS - 1], start=2):
        cols[f"Q_{i}"] = wheel["Q"]
    return history_columns(cols, float(result.summary["Q0"]))


def history_columns(cols: dict, q0: float) -> dict:
    """src_history's columns from the SI arrays of HISTORY_SI (a whole run or a
    streamed chunk of it) and, if given, a_bogie and a_body [m/s^2] and the
    rail top r [m] (NaN if not); q0 [N] is the dead load."""
    nan = np.full(len(cols["t"]), np.nan)
    acc = {f"a_{d}": np.asarray(cols.get(f"a_{d}", nan)) for d in SPRUNG_DOFS}
    acc["r_mm"] = np.asarray(cols.get("r", nan), dtype=float) * 1e3
    for i in FURTHER_WHEELS:
        acc[f"Q_ratio_{i}"] = np.asarray(cols.get(f"Q_{i}", nan), dtype=float) / q0
    cols = {name: np.asarray(cols[name], dtype=float) for name in HISTORY_SI}
    cols.update(acc)
    cols.update(
        Q_ratio=cols["Q"] / q0,
        Q_const_ratio=np.ones_like(cols["t"]),
        w_mm=cols["w"] * 1e3,
        u_mm=cols["u"] * 1e3,
        w_const_mm=cols["w_const"] * 1e3,
        P_kW=cols["P"] * 1e-3,
        P_const_kW=cols["P_const"] * 1e-3,
    )
    return cols


def contact_loss_data(result) -> dict:
    """Loss-of-contact intervals [t0, t1] [s] and the wheel's positions x = v t [m]."""
    v = float(result.summary["v"])
    spans = np.asarray(result.summary.get("contact_loss") or [], dtype=float)
    spans = spans.reshape(-1, 2)
    return {
        "t0": spans[:, 0],
        "t1": spans[:, 1],
        "x0": v * spans[:, 0],
        "x1": v * spans[:, 1],
    }


def spectrum_data(result) -> dict:
    """|spectrum of P - P_const| [J] against f [Hz] (Eq. 41)."""
    f, amp = result.power_spectrum()
    return {"f": np.asarray(f, dtype=float), "amp": np.asarray(amp, dtype=float)}


def cutoff_data(summary: dict) -> dict:
    """Cut-off frequencies [Hz] of the left and the right domain."""
    return {
        "f": np.array([summary["f_cutoff_left"], summary["f_cutoff_right"]]),
        "domain": ["left (x < x_tc)", "right (x > x_tc)"],
    }


def stiffness_data(case, summary: dict) -> dict:
    """k(x) [N/m^2 and MN/m^2] over the computational domain [0, L]."""
    found = make_foundation(case.track, case.transition, summary["x_tc"])
    x = np.linspace(0.0, float(summary["length"]), STIFFNESS_SAMPLES)
    bps = np.asarray(found.breakpoints, dtype=float)
    # the breakpoints (and both sides of a jump) so that the profile is drawn sharp
    eps = 1e-9 * max(float(summary["length"]), 1.0)
    x = np.unique(np.concatenate((x, bps - eps, bps + eps)))
    x = x[(x >= 0.0) & (x <= float(summary["length"]))]
    k = np.asarray(found.k(x), dtype=float)
    return {"x": x, "t": x / float(summary["v"]), "k": k, "k_MN": k * 1e-6}


def transition_data(case, summary: dict) -> dict:
    """The changes of stiffness, one row each: [centre - lt/2, centre + lt/2]
    [m] and the centre (a profile: its whole extent and x_tc), and when the
    wheel passes them [s]."""
    found = make_foundation(case.track, case.transition, summary["x_tc"])
    v, lt = float(summary["v"]), float(case.transition.lt)
    if case.transition.profile is not None:
        x0, x1 = found.extent
        rows = [(x0, x1, float(summary["x_tc"]))]
    else:
        rows = [(c - lt / 2, c + lt / 2, c) for c, _, _ in found._changes]
    x0, x1, xc = (np.array(col, dtype=float) for col in zip(*rows, strict=True))
    cols = {"x0": x0, "x1": x1, "x_tc": xc, "t0": x0 / v, "t1": x1 / v, "t_tc": xc / v}
    return {name: col.tolist() for name, col in cols.items()}


def rail_data(case, summary: dict) -> dict:
    """The rail top at rest r(x) [mm] over [0, L] (positive upward; empty for the
    straight rail): the dip and the profile's samples drawn sharp."""
    rail = getattr(case, "rail", None)
    if rail is None or rail.straight:
        return {c: [] for c in SOURCES["src_rail"]}
    x_tc, length = float(summary["x_tc"]), float(summary["length"])
    x = np.linspace(0.0, length, STIFFNESS_SAMPLES)
    if rail.rail_profile is not None:
        x = np.concatenate((x, x_tc + np.asarray(rail.rail_profile[0])))
    x = np.unique(x[(x >= 0.0) & (x <= length)])
    return {"x": x, "t": x / float(summary["v"]), "r_mm": rail.r(x - x_tc) * 1e3}


def wheel_data(case, summary: dict, x: float) -> dict:
    """The wheel at position x [m]: its time and the stiffness under it."""
    found = make_foundation(case.track, case.transition, summary["x_tc"])
    return {
        "x": [float(x)],
        "t": [float(x) / float(summary["v"])],
        "k_MN": [float(found.k(x)) * 1e-6],
    }


def frame_times(result, n_frames: int = FRAMES) -> np.ndarray:
    """Times [s] of the animation's snapshots: n_frames from 0 to the end of the
    march, on the time grid."""
    dt = float(result.summary["dt"])
    steps = np.unique(np.rint(np.linspace(0.0, result.t[-1], n_frames) / dt))
    return steps * dt


def frames_data(result, case, times=None, field=None) -> dict[str, dict]:
    """w(x, t) [mm] at `times` (default `frame_times`) for src_frames (columns x,
    w0, w1, ...) and the wheel at those times for src_frame_times (position [m],
    stiffness under it [MN/m^2], beam and wheel displacement [mm] at the contact
    point; a bogie's or a car's further wheels i = 2, 3, ... in the columns
    x_i, t_i (x_i / v), k_MN_i, w_mm_i, u_mm_i). `field` is (x, t, w) as
    `Result.field` returns it, if already computed. Runs the field solves: call
    it in a worker thread."""
    if field is None:
        times = frame_times(result) if times is None else times
        field = result.field(times)
    x_nodes, t_used, w = field
    s = result.summary
    v, length = float(s["v"]), float(s["length"])
    found = make_foundation(case.track, case.transition, s["x_tc"])
    frames = {"x": np.asarray(x_nodes, dtype=float)}
    for i, row in enumerate(w):
        frames[f"w{i}"] = row * 1e3
    t_used = np.asarray(t_used, dtype=float)
    info = {"t": t_used}
    wheels = [(0.0, result.w, result.u)]
    wheels += [(wh["offset"], wh["w"], wh["u"]) for wh in result.wheels]
    for k, (d, w_k, u_k) in enumerate(wheels, start=1):
        tag = "" if k == 1 else f"_{k}"
        x_k = np.minimum(v * t_used - d, length)
        if k > 1:
            info[f"t{tag}"] = x_k / v
        info[f"x{tag}"] = x_k
        info[f"k_MN{tag}"] = np.asarray(found.k(x_k), dtype=float) * 1e-6
        info[f"w_mm{tag}"] = np.interp(t_used, result.t, w_k) * 1e3
        info[f"u_mm{tag}"] = np.interp(t_used, result.t, u_k) * 1e3
    return {"src_frames": frames, "src_frame_times": info}


def frame_wheels(info: dict) -> int:
    """How many wheels the frames of `frames_data` carry."""
    k = 1
    while f"x_{k + 1}" in info:
        k += 1
    return k


def frame_view(frames: dict, info: dict, i: int) -> dict[str, dict]:
    """The sources that show frame i of `frames_data`: the deflection, the
    wheels on it and on the stiffness profile. FRAME_JS does the same in the
    browser (the animation's player runs there, without a round trip)."""
    i = int(min(max(i, 0), len(info["t"]) - 1))
    tags = ["", *(f"_{k}" for k in range(2, frame_wheels(info) + 1))]
    x = [float(info[f"x{tag}"][i]) for tag in tags]
    t = [float(info["t"][i])] + [float(info[f"t{tag}"][i]) for tag in tags[1:]]
    return {
        "src_frame": {"x": frames["x"], "w_mm": frames[f"w{i}"]},
        "src_frame_wheel": {
            "x": x,
            "t": t,
            "w_mm": [float(info[f"w_mm{tag}"][i]) for tag in tags],
            "u_mm": [float(info[f"u_mm{tag}"][i]) for tag in tags],
        },
        "src_wheel": {
            "x": x,
            "t": t,
            "k_MN": [float(info[f"k_MN{tag}"][i]) for tag in tags],
        },
    }


def frame_title(t: float) -> str:
    return f"Beam deflection w(x, t) at t = {1e3 * t:.2f} ms (positive upward)"


# args: frames, info (src_frames, src_frame_times), field, wheel_a, wheel (the
# sources of frame_view), fig (fig_deflection); cb_obj.value is the frame
FRAME_JS = """
const n = info.data.t.length;
if (n === 0) { return; }
const i = Math.min(Math.max(Math.round(cb_obj.value), 0), n - 1);
const I = info.data;
const w = frames.data['w' + i];
if (w === undefined) { return; }
field.data = {x: frames.data.x, w_mm: w};
const x = [I.x[i]], t = [I.t[i]], w_mm = [I.w_mm[i]], u_mm = [I.u_mm[i]];
const k_MN = [I.k_MN[i]];
for (let k = 2; I['x_' + k] !== undefined; k++) {
  x.push(I['x_' + k][i]); t.push(I['t_' + k][i]); w_mm.push(I['w_mm_' + k][i]);
  u_mm.push(I['u_mm_' + k][i]); k_MN.push(I['k_MN_' + k][i]);
}
wheel_a.data = {x: x, t: t, w_mm: w_mm, u_mm: u_mm};
wheel.data = {x: x, t: t, k_MN: k_MN};
fig.title.text = 'Beam deflection w(x, t) at t = ' + (1e3 * I.t[i]).toFixed(2)
  + ' ms (positive upward)';
"""


def frame_range(frames: dict) -> tuple[float, float]:
    """(start, end) [mm] that holds every frame's deflection, padded."""
    cols = [v for k, v in frames.items() if k != "x"]
    if not cols:
        return -1.0, 1.0
    lo = float(min(np.min(c) for c in cols))
    hi = float(max(np.max(c) for c in cols))
    pad = 0.08 * max(hi - lo, 1e-3)
    return lo - pad, hi + pad


def set_abscissa(figs: dict, mode: str) -> None:
    """Plot the ABSCISSA_FIGURES against the wheel's position ('x') or the time
    ('t'): every glyph's position column is swapped for its TIME_COLUMNS twin."""
    if mode not in ABSCISSA_LABELS:
        raise ValueError(f"abscissa must be 'x' or 't', got {mode!r}")
    swap = TIME_COLUMNS if mode == "t" else {v: k for k, v in TIME_COLUMNS.items()}
    for name in ABSCISSA_FIGURES:
        fig = figs[name]
        for r in fig.renderers:
            glyph = getattr(r, "glyph", None)
            for prop in ("x", "x0", "x1"):
                col = getattr(glyph, prop, None) if glyph is not None else None
                if isinstance(col, str) and col in swap:
                    setattr(glyph, prop, swap[col])
        fig.xaxis[0].axis_label = ABSCISSA_LABELS[mode]


def fit_abscissa(figs: dict, sources: dict) -> None:
    """The shared x range over the histories and the stiffness profile, in the
    current abscissa (position or time), padded by 2 %; also what reset shows."""
    col = abscissa(figs)
    spans = []
    for name in ("src_history", "src_stiffness"):
        v = np.asarray(sources[name].data.get(col, []), dtype=float)
        if v.size:
            spans.append((float(np.min(v)), float(np.max(v))))
    if not spans:
        return
    lo, hi = min(a for a, _ in spans), max(b for _, b in spans)
    pad = 0.02 * (hi - lo) or 1.0
    start, end = lo - pad, hi + pad
    figs["fig_force"].x_range.update(
        start=start, end=end, reset_start=start, reset_end=end
    )


# figures whose y range fit_ranges sets from the data (the deflection's is
# set from all its frames, frame_range)
Y_FIT_FIGURES = (*HISTORY_FIGURES, "fig_spectrum", "fig_stiffness", "fig_vehicle")


def fit_ranges(figs: dict, sources: dict) -> None:
    """x (fit_abscissa) and y ranges of the figures from their lines' data,
    padded by 5 % (explicit ranges: an empty figure draws without warnings)."""
    fit_abscissa(figs, sources)
    for name in Y_FIT_FIGURES:
        fig = figs[name]
        lo, hi = np.inf, -np.inf
        for r in fig.renderers:
            glyph, src = getattr(r, "glyph", None), getattr(r, "data_source", None)
            col = getattr(glyph, "y", None)
            if not isinstance(col, str) or src is None or col not in src.data:
                continue
            v = np.asarray(src.data[col], dtype=float)
            v = v[np.isfinite(v)]
            if v.size:
                lo, hi = min(lo, float(v.min())), max(hi, float(v.max()))
        if lo > hi:
            continue
        set_padded(fig.y_range, lo, hi)


def set_padded(rng, lo: float, hi: float, frac: float = 0.05) -> None:
    """Range1d `rng` to [lo, hi] padded by `frac` of the span (of |hi|, at least
    1, when the span is zero); also what the reset tool shows."""
    pad = frac * (hi - lo) or frac * max(abs(hi), 1.0)
    start, end = lo - pad, hi + pad
    rng.update(start=start, end=end, reset_start=start, reset_end=end)


def abscissa(figs: dict) -> str:
    """'x' or 't': what the history figures are plotted against."""
    for r in figs["fig_force"].renderers:  # the oscillator's contact-force line
        if getattr(r.glyph, "y", None) == "Q_ratio":
            return "t" if r.glyph.x == "t" else "x"
    raise ValueError("fig_force has no Q_ratio line")


def figure_data(result, case, wheel_x: float | None = None) -> dict[str, dict]:
    """Columns of every source for `result` of `case`; the wheel at wheel_x
    (default: the transition centre)."""
    s = result.summary
    wheel_x = float(s["x_tc"]) if wheel_x is None else wheel_x
    return {
        "src_history": history_data(result),
        "src_contact_loss": contact_loss_data(result),
        "src_spectrum": spectrum_data(result),
        "src_cutoff": cutoff_data(s),
        "src_stiffness": stiffness_data(case, s),
        "src_transition": transition_data(case, s),
        "src_wheel": wheel_data(case, s, wheel_x),
        "src_rail": rail_data(case, s),
    }


# ----------------------------------------------------------------- models


def make_sources(data: dict[str, dict] | None = None) -> dict[str, ColumnDataSource]:
    """One named ColumnDataSource per entry of SOURCES (empty unless data given)."""
    data = {**empty_data(), **(data or {})}
    return {
        name: ColumnDataSource(data=dict(data[name]), name=name) for name in SOURCES
    }


def update_sources(sources: dict[str, ColumnDataSource], data: dict[str, dict]):
    """Replace the columns of the sources (call on the document's thread); a
    source whose columns would not change is left alone, so that the page
    neither receives nor redraws it (a new wheel on the same track keeps its
    stiffness profile, transition and rail)."""
    for name, cols in data.items():
        if not same_columns(sources[name].data, cols):
            sources[name].data = dict(cols)


def same_columns(old, new) -> bool:
    """True if two sources' columns hold the same names and values (NaN equal
    to NaN)."""
    if set(old) != set(new):
        return False
    for key, value in new.items():
        a, b = np.asarray(old[key]), np.asarray(value)
        if a.shape != b.shape:
            return False
        try:
            if not np.array_equal(a, b, equal_nan=True):
                return False
        except TypeError:  # not numbers: strings, objects
            if not np.array_equal(a, b):
                return False
    return True


def _figure(name, title, y_label, x_range, x_label=X_LABEL, **kw):
    kw.setdefault("y_range", Range1d(-1.0, 1.0))  # fit_ranges sets it from the data
    fig = figure(
        name=name,
        title=title,
        x_range=x_range,
        height=kw.pop("height", 280),
        sizing_mode=kw.pop("sizing_mode", "stretch_width"),
        tools=TOOLS,
        active_drag="box_zoom",
        x_axis_label=x_label,
        y_axis_label=y_label,
        **kw,
    )
    fig.toolbar.logo = None
    return fig


def _legend(fig, ncols=2):
    """The legend above the plot area, in `ncols` columns: inside it would hide
    the curves behind the transition (a click on an entry hides its curve)."""
    legend = fig.legend[0]
    legend.update(
        orientation="horizontal",
        ncols=ncols,
        click_policy="hide",
        label_text_font_size="9pt",
        label_height=14,
        glyph_height=14,
        spacing=6,
        padding=2,
        margin=2,
        border_line_alpha=0.0,
        location="top_left",
    )
    fig.add_layout(legend, "above")


TRANSITION_LABEL = "transition zone, centre x_tc"


def _context(fig, sources, wheel=True):
    """The transition centre (and the wheel's position) as vertical lines."""
    fig.vspan(
        x="x_tc",
        source=sources["src_transition"],
        line_color=COLORS["transition"],
        line_dash="dotted",
        line_width=1.5,
        legend_label=TRANSITION_LABEL,
    )
    fig.vstrip(
        x0="x0",
        x1="x1",
        source=sources["src_transition"],
        fill_color=COLORS["transition"],
        fill_alpha=0.12,
        line_alpha=0.0,
        legend_label=TRANSITION_LABEL,
    )
    if wheel:
        fig.vspan(
            x="x",
            source=sources["src_wheel"],
            line_color="black",
            line_alpha=0.35,
            line_width=1,
        )


def _wheel_marker(fig, source, y, label, size=18):
    """The wheel as a red triangle pointing down at (x, y) of `source`."""
    return fig.scatter(
        "x",
        y,
        source=source,
        marker="inverted_triangle",
        size=size,
        fill_color=COLORS["wheel"],
        line_color="black",
        legend_label=label,
    )


def _profile_figure(labels, x_range, kw, sources, line, tips, wheel_marker=None):
    """A profile along the track (k(x), r(x)) with the transition's context:
    labels (name, title, y label), line (source name, y column, legend label,
    COLORS key), its hover tooltips; the wheel as a marker on the line
    (wheel_marker: the y column of src_wheel) or, without one, as a vertical
    line."""
    name, title, y_label = labels
    fig = _figure(name, title, y_label, x_range, **dict(kw))
    _context(fig, sources, wheel=wheel_marker is None)
    source, y, label, color = line
    r = fig.line(
        "x",
        y,
        source=sources[source],
        line_color=COLORS[color],
        line_width=2,
        legend_label=label,
    )
    if wheel_marker is not None:
        _wheel_marker(fig, sources["src_wheel"], wheel_marker, "wheel", size=16)
    fig.add_tools(_hover(r, tips))
    _legend(fig)
    return fig


def _hover(renderer, tooltips):
    return HoverTool(renderers=[renderer], tooltips=tooltips, mode="vline")


def _history_figure(name, title, ylabel, x_range, kw, sources, const, lines, tips):
    """A time-history figure: the moving constant load's curve (dashed) and the
    oscillator's curves of `src_history`, with the transition and the wheel.

    const = (column, legend label); lines = (column, legend label, colour key,
    line width) for each curve of the oscillator run; the hover tool, on the last
    of them, shows x, t and `tips` ((label, Bokeh format field) pairs)."""
    hist = sources["src_history"]
    fig = _figure(name, title, ylabel, x_range, **dict(kw))
    _context(fig, sources)
    fig.line(
        "x",
        const[0],
        source=hist,
        line_color=COLORS["constant"],
        line_dash="dashed",
        legend_label=const[1],
    )
    for column, label, color, width in lines:
        r = fig.line(
            "x",
            column,
            source=hist,
            line_color=COLORS[color],
            line_width=width,
            legend_label=label,
            name=f"line_{column}",
        )
    base = [("x", "@x{0.000} m"), ("t", "@t{0.00000} s")]
    fig.add_tools(_hover(r, [*base, *tips]))
    return fig


def make_figures(sources: dict[str, ColumnDataSource], **kw) -> dict[str, figure]:
    """The named figures of FIGURES, drawing from `sources`; the history figures
    and the stiffness profile share one x range (position along the track)."""
    # set from the data by fit_abscissa: a DataRange1d does not always follow
    # when the glyphs switch between position and time
    x_range = Range1d(0.0, 50.0, name="x_range_position")
    force = _history_figure(
        "fig_force",
        "Contact force",
        "Q / Q0 [-]",
        x_range,
        kw,
        sources,
        ("Q_const_ratio", "moving constant load Q0"),
        [
            *(
                (f"Q_ratio_{i}", f"wheel {i} of the bogie or car", f"wheel_{i}", 1.2)
                for i in FURTHER_WHEELS
            ),
            ("Q_ratio", "wheel (oscillator) Q", "oscillator", 1.5),
        ],
        [("Q/Q0", "@Q_ratio{0.0000}"), ("Q", "@Q{0} N")],
    )
    force.vstrip(  # under the curves
        x0="x0",
        x1="x1",
        source=sources["src_contact_loss"],
        fill_color=COLORS["loss"],
        fill_alpha=0.35,
        line_color=COLORS["loss"],
        legend_label="loss of contact (Q = 0)",
        level="underlay",
    )
    _legend(force)
    disp = _history_figure(
        "fig_displacement",
        "Displacement at the contact point (positive upward)",
        "displacement [mm]",
        x_range,
        kw,
        sources,
        ("w_const_mm", "beam w, constant load"),
        [
            ("u_mm", "wheel u", "wheel", 1.2),
            ("w_mm", "beam w", "oscillator", 1.5),
        ],
        [
            ("w", "@w_mm{0.0000} mm"),
            ("u", "@u_mm{0.0000} mm"),
            ("w (constant load)", "@w_const_mm{0.0000} mm"),
        ],
    )
    disp.line(  # drawn only where the rail is not straight (NaN otherwise)
        "x",
        "r_mm",
        source=sources["src_history"],
        line_color=COLORS["rail"],
        line_dash="dashed",
        line_width=1.2,
        legend_label="rail top at rest r",
    )
    _legend(disp)
    vel = _history_figure(
        "fig_velocity",
        "Velocity at the contact point (positive upward)",
        "velocity [m/s]",
        x_range,
        kw,
        sources,
        ("w_dot_const", "beam dw/dt, constant load"),
        [
            ("u_dot", "wheel du/dt", "wheel", 1.2),
            ("w_dot", "beam dw/dt", "oscillator", 1.5),
        ],
        [
            ("dw/dt", "@w_dot{0.0000} m/s"),
            ("du/dt", "@u_dot{0.0000} m/s"),
            ("dw/dt (constant load)", "@w_dot_const{0.0000} m/s"),
        ],
    )
    _legend(vel)
    power = _history_figure(
        "fig_power",
        "Power input P = -Q dw/dt",
        "power [kW]",
        x_range,
        kw,
        sources,
        ("P_const_kW", "moving constant load P_const"),
        [("P_kW", "wheel (oscillator) P", "power", 1.5)],
        [("P", "@P_kW{0.00} kW"), ("P_const", "@P_const_kW{0.00} kW")],
    )
    _legend(power)

    spec = _figure(
        "fig_spectrum",
        "Amplitude spectrum of the differential power P - P_const",
        "|spectrum of P - P_const| [J]",
        Range1d(0.0, SPECTRUM_F_END, bounds=(0.0, None)),
        x_label="frequency f [Hz]",
        **dict(kw),
    )
    spec.vspan(
        x="f",
        source=sources["src_cutoff"],
        line_color=COLORS["wheel"],
        line_dash="dashed",
        line_width=1.5,
        legend_label="cut-off frequencies sqrt(k/rho)/2 pi",
    )
    r = spec.line(
        "f",
        "amp",
        source=sources["src_spectrum"],
        line_color=COLORS["power"],
        line_width=1.5,
        legend_label="|spectrum of P - P_const|",
    )
    spec.add_tools(_hover(r, [("f", "@f{0.0} Hz"), ("amplitude", "@amp{0.000} J")]))
    _legend(spec)

    stiff = _profile_figure(
        ("fig_stiffness", "Foundation stiffness k(x) and the wheel", "k [MN/m^2]"),
        x_range,
        kw,
        sources,
        ("src_stiffness", "k_MN", "foundation stiffness k(x)", "transition"),
        [("x", "@x{0.000} m"), ("k", "@k_MN{0.00} MN/m^2")],
        wheel_marker="k_MN",
    )

    defl = _figure(
        "fig_deflection",
        frame_title(0.0),
        "deflection w [mm]",
        Range1d(0.0, 50.0, name="x_range_deflection"),  # [0, L] of the result
        x_label="position along the track x [m]",
        y_range=Range1d(-1.0, 1.0, name="y_range_deflection"),
        **dict(kw),
    )
    _context(defl, sources, wheel=False)
    r = defl.line(
        "x",
        "w_mm",
        source=sources["src_frame"],
        line_color=COLORS["oscillator"],
        line_width=2,
        legend_label="beam deflection w(x, t)",
        name="line_deflection",
    )
    _wheel_marker(
        defl, sources["src_frame_wheel"], "u_mm", "wheel (at its displacement u)"
    )
    defl.add_tools(_hover(r, [("x", "@x{0.000} m"), ("w", "@w_mm{0.0000} mm")]))
    _legend(defl)

    veh = _figure(
        "fig_vehicle",
        "Sprung masses' acceleration (the car body's: ride comfort)",
        "acceleration [m/s^2]",
        x_range,
        **dict(kw),
    )
    _context(veh, sources)
    hist = sources["src_history"]
    for dof, color, width in (("bogie", "wheel", 1.0), ("body", "oscillator", 1.8)):
        r = veh.line(
            "x",
            f"a_{dof}",
            source=hist,
            line_color=COLORS[color],
            line_width=width,
            legend_label=f"{dof} share",
        )
    veh.add_tools(
        _hover(
            r,
            [
                ("x", "@x{0.000} m"),
                ("t", "@t{0.00000} s"),
                ("body", "@a_body{0.0000} m/s^2"),
                ("bogie", "@a_bogie{0.0000} m/s^2"),
            ],
        )
    )
    _legend(veh)

    rail = _profile_figure(
        (
            "fig_rail",
            "Rail top at rest r(x) (positive upward; a settlement is negative)",
            "rail top r [mm]",
        ),
        x_range,
        kw,
        sources,
        ("src_rail", "r_mm", "rail top r(x)", "rail"),
        [("x", "@x{0.000} m"), ("r", "@r_mm{0.000} mm")],
    )
    return {
        "fig_force": force,
        "fig_displacement": disp,
        "fig_velocity": vel,
        "fig_power": power,
        "fig_spectrum": spec,
        "fig_stiffness": stiff,
        "fig_deflection": defl,
        "fig_vehicle": veh,
        "fig_rail": rail,
    }


def show_wheels(figs: dict, n_wheels: int) -> None:
    """Show the contact force's curves (and their legend entries) of the first
    n_wheels wheels of a bogie or a car, hide the others' (one wheel: none)."""
    force = figs["fig_force"]
    # (by the figure's own renderers: `select_one` walks every model the figure
    # references, ~10 ms a line, and the dashboard calls this on every result)
    lines = {r.name: r for r in force.renderers}
    for i in FURTHER_WHEELS:
        line = lines[f"line_Q_ratio_{i}"]
        line.visible = i <= n_wheels
        for legend in force.legend:
            for item in legend.items:
                if line in item.renderers:
                    item.visible = line.visible


def build_figures(result=None, case=None, **kw) -> dict[str, figure]:
    """The figures of `result` (of `case`), ready to show or export; empty if None."""
    data = None if result is None else figure_data(result, case)
    sources = make_sources(data)
    figs = make_figures(sources, **kw)
    show_wheels(figs, 1 if result is None else 1 + len(result.wheels))
    fit_ranges(figs, sources)
    return figs

"""The paper's figures 2-15 as cases and sweeps, with plain Bokeh builders.

    fig = paper_figure(6, "paper", service)   # -> PaperFigure (data + facts)
    layout = fig.layout(width=560, height=300)  # gridplot of the panels
    fig.table()                                  # long CSV columns of the curves

Each figure is computed through the cached `SolverService` (a second call is
served from the disk cache). `PaperFigure.panels` hold the curves (numpy, SI or
display units as labelled), `facts` the numbers the paper states about the
figure (maximum contact force, loss-of-contact events, errors, ...), `runs` the
statuses of the runs behind it and `warnings` what did not finish 'ok'.
Figures 10-15 are sweeps (`cache.sweep`): `PaperFigure.sweep` is the xarray
Dataset and the panels are drawn by `app.figures.sweeps.build_lines`.

Resolutions (RESOLUTIONS): 'draft' (dx 0.1 m, f_max 2 kHz, few points per
sweep curve: quick, for tests and previews), 'medium' (dx 0.05 m, f_max 4 kHz,
the full sweep grids) and 'paper' (dx 0.05 m, f_max 8 kHz as in the paper,
the full grids). Fig. 3 varies f_max itself (panel a) and Fig. 4 uses the
paper's f_max for the field.

Fig. 5 asks whether the vehicle model matters: the paper compares its one-mass
oscillator with the three-mass vehicle of Ang and Dai [19], whose parameters it
does not give. transzone's Fig. 5 answers the question with its vehicle presets
(solver.presets): Q_max/Q0 against l_t at two speeds, both directions.

Cases, as the paper states them (Table 1 track and wheel throughout):

* Fig. 2: k(x) of Eq. (35), x_tc = 5 m, p = 5, l_t = 0.1, 2, 4, 6, 8 m.
* Figs. 3, 4: limit case A/B, an abrupt jump (l_t = 0) at x_tc = 10 m, p = 5,
  v = 0.95 c_ph,min, L = 20 m, against the semi-analytical benchmark
  (`solver.benchmark`, 16 kHz); Fig. 4 at t = 0, 0.0187, 0.0246, 0.0299,
  0.0368, 0.0618 s.
* Figs. 6, 7, 9: p = 5, l_t = 0.1 m, v = 0.9 c_ph,min; x_tc = 19 m soft-to-stiff,
  11 m stiff-to-soft. Fig. 8: p = 10, x_tc = 26 m / 15 m.
* Figs. 10-15: p = 5 (10-13), l_t = 0.1 m (14, 15), the transition placed
  automatically where the initial eigenfield has decayed (x_tc = 'auto'), both
  directions; the values of SWEEPS. The paper's velocity legends are inferred
  from its text (0.13-1.10 c_ph,min).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from cache.service import Case, SolverService
from solver.params import Numerics, Track, Transition, Vehicle

FIGURES = (2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15)
# Fig. 5 is the paper's question, not its curves: it compares the one-mass
# oscillator with the three-mass vehicle of Ang and Dai [19], whose parameters it
# does not give; transzone's Fig. 5 answers it with the vehicle presets
# (solver.presets: named vehicles with published values).
NOT_REPRODUCED: dict[int, str] = {}
FIG5_VEHICLES = ("one-mass", "coach", "high-speed", "coach-bogie", "coach-car")
FIG5_SPEEDS = (0.5, 0.95)
DIRECTIONS = ("soft-to-stiff", "stiff-to-soft")


@dataclass(frozen=True)
class Resolution:
    name: str
    dx: float  # m
    f_max: float  # Hz
    full_grid: bool  # the full sweep grids (else a few points per curve)
    f_max_list: tuple  # Fig. 3a


RESOLUTIONS = {
    "draft": Resolution("draft", 0.1, 2000.0, False, (1000.0, 2000.0)),
    "medium": Resolution("medium", 0.05, 4000.0, True, (2000.0, 4000.0)),
    "paper": Resolution("paper", 0.05, 8000.0, True, (2000.0, 4000.0, 8000.0)),
}

# line styles: black and grey as in the paper
BLACK, GREY = "#000000", "#7f7f7f"
COLORS = ("#000000", "#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e")
DASHES = ("solid", "dashed", "dotdash", "dotted", "dashdot", "solid")

LIMIT_X_J = 10.0  # m, the jump of limit cases A and B
LIMIT_V = 0.95
LIMIT_LENGTH = 20.0  # m
FIELD_TIMES = (0.0, 0.0187, 0.0246, 0.0299, 0.0368, 0.0618)  # s, Fig. 4
LIMIT_MASSES = (750.0, 75.0, 7.5)  # kg, Fig. 3b
START_SKIP = 0.3  # m: the start transient excluded from the error maxima
FIG2_LT = (0.1, 2.0, 4.0, 6.0, 8.0)  # l_t < 2 x_tc (inside the domain)
# (p, x_tc soft-to-stiff, x_tc stiff-to-soft) of Figs. 6, 7, 9 and of Fig. 8
CASES_P5 = (5.0, 19.0, 11.0)
CASES_P10 = (10.0, 26.0, 15.0)
CASE_V = 0.9


@dataclass(frozen=True)
class SweepSpec:
    """A sweep behind two figures: the metric against `x`, one line per `line`
    value, both directions; `fixed` are the base case's other fields."""

    x: str
    line: str
    x_values: tuple
    line_values: tuple
    x_draft: tuple
    line_draft: tuple
    fixed: dict


SWEEPS = {
    "lt": SweepSpec(
        "lt",
        "v_ratio",
        (0.1, 1.0, 2.0, 3.0, 5.0, 7.0, 10.0),
        (0.25, 0.5, 0.75, 0.95, 1.1),
        (0.1, 2.0, 6.0),
        (0.5, 0.95),
        {"p": 5.0, "lt": 0.1},
    ),
    "v": SweepSpec(
        "v_ratio",
        "lt",
        (0.13, 0.25, 0.5, 0.7, 0.8, 0.85, 0.9, 0.95, 1.0, 1.05, 1.1),
        (0.1, 5.0, 10.0),
        (0.5, 0.75, 0.95),  # draft: most cells shared with the l_t sweep
        (0.1, 6.0),
        {"p": 5.0, "lt": 0.1},
    ),
    "p": SweepSpec(
        "p",
        "v_ratio",
        (1.0, 2.0, 3.0, 5.0, 10.0, 15.0, 20.0),
        (0.13, 0.25, 0.5, 0.75, 0.95, 1.1),
        (1.0, 5.0, 10.0),
        (0.5, 0.95),
        {"p": 5.0, "lt": 0.1},
    ),
}
# figure -> (sweep, metric, squares at the maxima)
SWEEP_FIGURES = {
    10: ("lt", "q_max_ratio", False),
    11: ("lt", "energy_difference", False),
    12: ("v", "q_max_ratio", True),
    13: ("v", "energy_difference", True),
    14: ("p", "q_max_ratio", False),
    15: ("p", "energy_difference", False),
}
SWEEP_METRICS = (
    "q_max_ratio",
    "q_min_ratio",
    "contact_loss_duration",
    "contact_loss_events",
    "energy_difference",
    "domain_length",
)

CAPTIONS = {
    2: "Spatial profile of the foundation stiffness, Eq. (35), for different "
    "transition lengths l_t; x_tc = 5 m, p = 5.",
    3: "Error under the moving load (Eq. 39): (a) limit case A for different "
    "truncation frequencies; (b) limit case B for different wheel masses; abrupt "
    "transition at x_tc = 10 m, v = 0.95 c_ph,min, p = 5.",
    4: "Displacement field under the moving constant load, limit case A (black) "
    "and the semi-analytical benchmark (grey dashed), at six times; abrupt "
    "transition at x_tc = 10 m, v = 0.95 c_ph,min, p = 5.",
    5: "Does the vehicle model matter? The paper's Fig. 5 question, answered with "
    "transzone's presets: Q_max/Q0 against the transition length l_t for the "
    "paper's one-mass oscillator (750 kg under 80 kN), two sprung wheels (a "
    "double-deck coach, Deltares ROSE; a high-speed coach, AVE S-103 after "
    "Goicolea 2014: the wheel with its bogie and car body shares on their "
    "suspensions), the double-deck coach's bogie on both of its wheels 2.5 m "
    "apart and the whole coach on its four wheels (Q_max of any wheel); p = 5, "
    "x_tc automatic; soft-to-stiff at v = 0.5 (a) and 0.95 c_ph,min (b), "
    "stiff-to-soft at 0.5 (c) and 0.95 c_ph,min (d). The paper's own three-mass "
    "vehicle is not reproduced: its parameters are not given.",
    6: "Displacement of the mass (dashed) and of the beam at the contact point "
    "(solid), (a) and (b), and the normalised contact force, (c) and (d); l_t = "
    "0.1 m, v = 0.90 c_ph,min, p = 5; x_tc = 19 m soft-to-stiff (left), 11 m "
    "stiff-to-soft (right).",
    7: "Beam displacement under the moving constant load (dashed) and under the "
    "moving oscillator (solid); cases of Fig. 6.",
    8: "Displacements (a, b), normalised contact force (c, d) and velocities (e, "
    "f) of the mass (dashed) and the beam at the contact point (solid); l_t = "
    "0.1 m, v = 0.90 c_ph,min, p = 10; x_tc = 26 m soft-to-stiff (left), 15 m "
    "stiff-to-soft (right).",
    9: "Power input (top) and amplitude spectrum of the differential power input "
    "(bottom) with the cut-off frequencies of the soft (dotted) and the stiff "
    "(dash-dotted) domain; cases of Fig. 6.",
    10: "Maximum contact force Q_max / Q0 versus transition length for different "
    "velocities; (a) soft-to-stiff, (b) stiff-to-soft; p = 5.",
    11: "Difference in energy input versus transition length for different "
    "velocities; (a) soft-to-stiff, (b) stiff-to-soft; p = 5.",
    12: "Maximum contact force Q_max / Q0 versus velocity for different transition "
    "lengths (squares: the maximum of each curve); (a) soft-to-stiff, (b) "
    "stiff-to-soft; p = 5.",
    13: "Difference in energy input versus velocity for different transition "
    "lengths (squares: the maximum of each curve); (a) soft-to-stiff, (b) "
    "stiff-to-soft; p = 5.",
    14: "Maximum contact force Q_max / Q0 versus stiffness ratio for different "
    "velocities; (a) soft-to-stiff, (b) stiff-to-soft; l_t = 0.1 m.",
    15: "Difference in energy input versus stiffness ratio for different "
    "velocities; (a) soft-to-stiff, (b) stiff-to-soft; l_t = 0.1 m.",
}


# ------------------------------------------------------------------ model


@dataclass
class Curve:
    """One drawn line: y against x (kind 'line'), or vertical lines at x
    (kind 'vline', y ignored)."""

    label: str
    x: np.ndarray
    y: np.ndarray
    color: str = BLACK
    dash: str = "solid"
    width: float = 1.5
    kind: str = "line"


@dataclass
class Panel:
    key: str  # 'a', 'b', ...
    title: str
    x_label: str
    y_label: str
    curves: list[Curve]
    x_range: tuple | None = None
    legend_location: str = "top_right"
    y_axis_type: str = "linear"  # or 'log'


@dataclass
class PaperFigure:
    """A reproduced figure: panels (or a sweep), facts, runs and warnings."""

    number: int
    caption: str
    resolution: str
    ncols: int = 2
    panels: list[Panel] = field(default_factory=list)
    sweep: object = None  # xarray.Dataset for Figs. 10-15
    sweep_panels: list[dict] = field(default_factory=list)
    facts: dict = field(default_factory=dict)
    runs: list[dict] = field(default_factory=list)  # {label, status, message}
    warnings: list[str] = field(default_factory=list)

    @property
    def name(self) -> str:
        return f"fig{self.number:02d}"

    def layout(self, width: int = 560, height: int = 320):
        """A gridplot of the panels (each width x height CSS px, no toolbar)."""
        from bokeh.layouts import gridplot

        if self.sweep is not None:
            from app.figures.sweeps import build_lines

            figs = [
                build_lines(self.sweep, width=width, height=height, **kw)
                for kw in self.sweep_panels
            ]
        else:
            figs = [panel_figure(p, width, height) for p in self.panels]
        return gridplot(figs, ncols=self.ncols, toolbar_location=None)

    def table(self) -> dict:
        """Long CSV columns: panel, curve, x, y (one row per point) -- or, for a
        sweep, one row per cell (axes, metrics, status, message)."""
        if self.sweep is not None:
            from cache.sweep import sweep_table

            df = sweep_table(self.sweep)
            return {c: df[c].to_numpy() for c in df.columns}
        cols = {
            "panel": [],
            "curve": [],
            "x_label": [],
            "y_label": [],
            "x": [],
            "y": [],
        }
        for p in self.panels:
            for c in p.curves:
                n = len(c.x)
                y = np.full(n, np.nan) if c.kind == "vline" else c.y
                cols["panel"] += [p.key] * n
                cols["curve"] += [c.label] * n
                cols["x_label"] += [p.x_label] * n
                cols["y_label"] += [p.y_label] * n
                cols["x"].append(np.asarray(c.x, dtype=float))
                cols["y"].append(np.asarray(y, dtype=float))
        cols["x"] = np.concatenate(cols["x"]) if cols["x"] else np.array([])
        cols["y"] = np.concatenate(cols["y"]) if cols["y"] else np.array([])
        return cols


def panel_figure(panel: Panel, width: int = 560, height: int = 320):
    """A plain Bokeh figure of one Panel (named fig_<key>)."""
    from bokeh.models import BasicTickFormatter, HoverTool, Range1d
    from bokeh.plotting import figure

    kw = {}
    if panel.x_range is not None:
        kw["x_range"] = Range1d(*panel.x_range)
    fig = figure(
        name=f"fig_{panel.key}",
        title=f"({panel.key}) {panel.title}",
        width=width,
        height=height,
        x_axis_label=panel.x_label,
        y_axis_label=panel.y_label,
        y_axis_type=panel.y_axis_type,
        tools="pan,wheel_zoom,box_zoom,reset,save",
        toolbar_location=None,
        **kw,
    )
    lines = []
    for c in panel.curves:
        style = dict(line_color=c.color, line_dash=c.dash, line_width=c.width)
        if c.kind == "vline":
            for xv in np.atleast_1d(c.x):
                fig.vspan(x=[float(xv)], legend_label=c.label, **style)
        else:
            lines.append(fig.line(c.x, c.y, legend_label=c.label, **style))
    if lines:
        fig.add_tools(HoverTool(renderers=lines, tooltips=[("x", "$x"), ("y", "$y")]))
    if panel.y_axis_type == "linear":  # 0.002, not 2.000e-3 (Fig. 4f)
        fig.yaxis.formatter = BasicTickFormatter(use_scientific=False)
    fig.legend.location = panel.legend_location
    fig.legend.label_text_font_size = "9pt"
    fig.legend.background_fill_alpha = 0.75
    fig.title.text_font_size = "10pt"
    return fig


# ------------------------------------------------------------------ cases


def numerics(resolution: str, **changes) -> Numerics:
    res = RESOLUTIONS[resolution]
    return Numerics(**{"dx": res.dx, "f_max": res.f_max, **changes})


def transition_case(p, direction, x_tc, resolution, v_ratio=CASE_V) -> Case:
    """A case of Figs. 6-9: l_t = 0.1 m, Table 1 wheel."""
    return Case(
        Track(),
        Transition(p=p, lt=0.1, direction=direction, x_tc=x_tc),
        Vehicle(v_ratio=v_ratio),
        numerics(resolution),
    )


def limit_case(f_max: float, dx: float, M: float = 750.0) -> Case:
    """Limit cases A and B: jump at 10 m, p = 5, v = 0.95 c_ph,min, L = 20 m."""
    return Case(
        Track(),
        Transition(p=5.0, lt=0.0, x_tc=LIMIT_X_J),
        Vehicle(v_ratio=LIMIT_V, M=M),
        Numerics(dx=dx, f_max=f_max, length=LIMIT_LENGTH),
    )


def sweep_base(spec: SweepSpec, resolution: str) -> Case:
    """The base case of a sweep (x_tc automatic; the swept fields overridden)."""
    return Case(
        Track(),
        Transition(p=spec.fixed["p"], lt=spec.fixed["lt"], x_tc=None),
        Vehicle(v_ratio=0.9),
        numerics(resolution),
    )


def sweep_axes(spec: SweepSpec, resolution: str) -> dict:
    full = RESOLUTIONS[resolution].full_grid
    return {
        "direction": list(DIRECTIONS),
        spec.line: list(spec.line_values if full else spec.line_draft),
        spec.x: list(spec.x_values if full else spec.x_draft),
    }


def _bench_params(track: Track) -> dict:
    k = track.k_soft
    return dict(
        EI=track.EI,
        rho=track.rho,
        k_left=k,
        k_right=5 * k,
        c_left=float(track.damping(k)),
        c_right=float(track.damping(5 * k)),
        Q0=Vehicle().Q0,
        x_j=LIMIT_X_J,
    )


def _run(fig: PaperFigure, label: str, res, expect_ok: bool = True) -> None:
    """Record a run; `expect_ok` False for runs whose status does not concern the
    figure (limit case A draws the constant load, not the oscillator)."""
    run = {
        "label": label,
        "status": res.status,
        "message": res.message,
        "checked": expect_ok,
    }
    if res.summary.get("refinements"):  # rerun finer: say at what resolution
        run.update(
            refinements=res.summary["refinements"],
            dx=res.summary["dx"],
            f_max=res.summary["f_max"],
            refined_because=res.summary.get("refined_because", ""),
        )
    fig.runs.append(run)
    if expect_ok and res.status != "ok":
        fig.warnings.append(f"{label}: status {res.status!r}: {res.message}")


def _loss_curve(res) -> np.ndarray:
    return np.asarray(res.summary.get("contact_loss") or [], dtype=float)


def _case_facts(res) -> dict:
    s = res.summary
    loss = _loss_curve(res).reshape(-1, 2)
    return {
        "q_max_ratio": float(s["q_max_ratio"]),
        "q_min_ratio": float(s["q_min_ratio"]),
        "x_at_q_max": float(res.x[int(np.argmax(res.Q))]),
        "contact_loss_events": int(len(loss)),
        "contact_loss_ms": [float(1e3 * (b - a)) for a, b in loss],
        "contact_loss_x": [float(s["v"] * a) for a, _ in loss],
        "energy_difference": float(s["energy_difference"]),
        "w_min_mm": float(1e3 * np.min(res.w)),
        "w_const_min_mm": float(1e3 * np.min(res.w_const)),
        "length": float(s["length"]),
        "status": res.status,
    }


# ------------------------------------------------------------------ builders


def fig02(
    resolution: str, service: SolverService, progress=None, refine=0
) -> PaperFigure:
    from solver.foundation import make_foundation

    fig = PaperFigure(2, CAPTIONS[2], resolution, ncols=1)
    x = np.linspace(0.0, 10.0, 2001)
    curves = []
    for i, lt in enumerate(FIG2_LT):
        found = make_foundation(Track(), Transition(p=5.0, lt=lt, x_tc=5.0), 5.0)
        k = np.asarray(found.k(x)) * 1e-6
        curves.append(Curve(f"l_t = {lt:g} m", x, k, COLORS[i % 6], DASHES[i % 6], 1.8))
    fig.panels.append(
        Panel(
            "a",
            "foundation stiffness, Eq. (35)",
            "x [m]",
            "k [MN/m^2]",
            curves,
            legend_location="top_left",
        )
    )
    k0 = Track().k_soft
    fig.facts = {"k_soft_MN": k0 * 1e-6, "k_stiff_MN": 5 * k0 * 1e-6}
    return fig


def _limit_runs(resolution, service, progress):
    res_ = RESOLUTIONS[resolution]
    runs = {}
    for f_max in res_.f_max_list:
        runs[f_max] = service.solve(limit_case(f_max, res_.dx), progress=progress)
    return runs


def fig03(
    resolution: str, service: SolverService, progress=None, refine=0
) -> PaperFigure:
    from solver.benchmark import benchmark_path

    fig = PaperFigure(3, CAPTIONS[3], resolution, ncols=2)
    res_ = RESOLUTIONS[resolution]
    bench = _bench_params(Track())
    runs = _limit_runs(resolution, service, progress)
    curves, err_a = [], {}
    for i, (f_max, r) in enumerate(runs.items()):
        wb, _ = benchmark_path(r.t, v=r.summary["v"], **bench)
        e = 100 * np.abs(wb - r.w_const) / np.abs(wb)
        steady = r.x > START_SKIP
        err_a[f"{f_max:g}"] = {
            "max_pct": float(e.max()),
            "max_after_start_pct": float(e[steady].max()),
            "max_soft_pct": float(e[steady & (r.x < LIMIT_X_J)].max()),
            "max_stiff_pct": float(e[r.x > LIMIT_X_J].max()),
        }
        curves.append(
            Curve(
                f"f_max = {f_max / 1e3:g} kHz",
                r.x,
                e,
                COLORS[i],
                DASHES[i],
            )
        )
        _run(fig, f"limit case A, f_max {f_max:g} Hz", r, expect_ok=False)
    fig.panels.append(
        Panel(
            "a",
            "limit case A (constant load), error e^A",
            "x = v t [m]",
            "e^A [%]",
            curves,
            legend_location="bottom_right",
            y_axis_type="log",
        )
    )
    top = max(res_.f_max_list)
    base = runs[top]
    wb, _ = benchmark_path(base.t, v=base.summary["v"], **bench)
    curves, err_b = [], {}
    for i, M in enumerate(LIMIT_MASSES):
        r = service.solve(limit_case(top, res_.dx, M=M), progress=progress)
        e = 100 * np.abs(wb - r.w) / np.abs(wb)
        steady = (r.x > 1.0) & (r.x < 6.0)  # before the eigenfield meets the jump
        err_b[f"{M:g}"] = {
            "max_pct": float(e.max()),
            "steady_soft_max_pct": float(e[steady].max()),
        }
        curves.append(Curve(f"M = {M:g} kg", r.x, e, COLORS[i], DASHES[i]))
        # M = 7.5 kg puts the contact resonance near f_max: expected, no warning
        _run(fig, f"limit case B, M {M:g} kg", r, expect_ok=False)
    fig.panels.append(
        Panel(
            "b",
            f"limit case B (oscillator, M -> 0), error e^B, f_max {top / 1e3:g} kHz",
            "x = v t [m]",
            "e^B [%]",
            curves,
            legend_location="bottom_right",
            y_axis_type="log",
        )
    )
    fig.facts = {"error_A": err_a, "error_B": err_b}
    return fig


def fig04(
    resolution: str, service: SolverService, progress=None, refine=0
) -> PaperFigure:
    from solver.benchmark import benchmark_field

    fig = PaperFigure(4, CAPTIONS[4], resolution, ncols=2)
    res_ = RESOLUTIONS[resolution]
    r = service.solve(limit_case(res_.f_max, res_.dx), progress=progress)
    _run(fig, "limit case A", r, expect_ok=False)
    x, t_used, W = r.field(list(FIELD_TIMES), load="constant")
    bench = _bench_params(Track())
    peak, errs = None, []
    for i, t in enumerate(t_used):
        wb = benchmark_field(x, t, v=r.summary["v"], **bench)
        peak = np.abs(wb).max() if peak is None else peak
        errs.append(float(100 * np.abs(W[i] - wb).max() / peak))
        fig.panels.append(
            Panel(
                "abcdef"[i],
                f"t = {t:.4f} s",
                "x [m]",
                "w [mm]",
                [
                    Curve("limit case A", x, 1e3 * W[i], BLACK, "solid", 2.0),
                    Curve("benchmark", x, 1e3 * wb, GREY, "dashed", 1.6),
                ],
                legend_location="bottom_right",
            )
        )
    fig.facts = {
        "times_s": [float(t) for t in t_used],
        "max_error_pct_of_peak": errs,
    }
    return fig


def _pair(fig, cases, resolution, service, progress, refine=0):
    """Solve the soft-to-stiff and stiff-to-soft cases of (p, x_tc s2s, x_tc t2s),
    each refined up to `refine` times while 'unresolved' (`SolverService.solve`)."""
    p, x_s2s, x_t2s = cases
    out = {}
    for direction, x_tc in zip(DIRECTIONS, (x_s2s, x_t2s), strict=True):
        r = service.solve(
            transition_case(p, direction, x_tc, resolution),
            progress=progress,
            refine=refine,
        )
        _run(fig, f"p {p:g} {direction}", r)
        out[direction] = r
    return out


def _history_panel(key, title, r, y_label, pairs, legend="bottom_right"):
    curves = [Curve(lab, r.x, y, col, dash) for lab, y, col, dash in pairs]
    return Panel(key, title, "x = v t [m]", y_label, curves, legend_location=legend)


def _displacement(key, direction, r):
    return _history_panel(
        key,
        f"{direction}: displacements",
        r,
        "displacement [mm] (positive upward)",
        [
            ("beam w at the contact point", 1e3 * r.w, BLACK, "solid"),
            ("mass u", 1e3 * r.u, GREY, "dashed"),
        ],
    )


def _force(key, direction, r):
    q0 = r.summary["Q0"]
    return _history_panel(
        key,
        f"{direction}: contact force",
        r,
        "Q / Q0 [-]",
        [("contact force Q / Q0", r.Q / q0, BLACK, "solid")],
        legend="top_right",
    )


def _velocity(key, direction, r):
    return _history_panel(
        key,
        f"{direction}: velocities",
        r,
        "velocity [m/s] (positive upward)",
        [
            ("beam dw/dt at the contact point", r.w_dot, BLACK, "solid"),
            ("mass du/dt", r.u_dot, GREY, "dashed"),
        ],
        legend="top_right",
    )


def _case_figure(number, resolution, service, progress, cases, rows, refine=0):
    fig = PaperFigure(number, CAPTIONS[number], resolution, ncols=2)
    runs = _pair(fig, cases, resolution, service, progress, refine)
    keys = iter("abcdefgh")
    for make in rows:
        for direction in DIRECTIONS:
            fig.panels.append(make(next(keys), direction, runs[direction]))
    fig.facts = {d: _case_facts(r) for d, r in runs.items()}
    return fig


def fig06(resolution, service, progress=None, refine=0):
    return _case_figure(
        6, resolution, service, progress, CASES_P5, (_displacement, _force), refine
    )


def _const_vs_osc(key, direction, r):
    return _history_panel(
        key,
        f"{direction}: beam displacement at the contact point",
        r,
        "w [mm] (positive upward)",
        [
            ("moving oscillator", 1e3 * r.w, BLACK, "solid"),
            ("moving constant load", 1e3 * r.w_const, GREY, "dashed"),
        ],
    )


def fig07(resolution, service, progress=None, refine=0):
    fig = _case_figure(
        7, resolution, service, progress, CASES_P5, (_const_vs_osc,), refine
    )
    return fig


def fig08(resolution, service, progress=None, refine=0):
    return _case_figure(
        8,
        resolution,
        service,
        progress,
        CASES_P10,
        (_displacement, _force, _velocity),
        refine,
    )


def _steady_power(r, lo, hi) -> float:
    sel = (r.x > lo) & (r.x < hi)
    return float(np.mean(r.P_const[sel])) if sel.any() else float("nan")


def fig09(resolution, service, progress=None, refine=0):
    fig = PaperFigure(9, CAPTIONS[9], resolution, ncols=2)
    runs = _pair(fig, CASES_P5, resolution, service, progress, refine)
    facts = {}
    for i, direction in enumerate(DIRECTIONS):
        r = runs[direction]
        fig.panels.append(
            _history_panel(
                "ab"[i],
                f"{direction}: power input",
                r,
                "P [kW]",
                [
                    ("moving oscillator", 1e-3 * r.P, BLACK, "solid"),
                    ("moving constant load", 1e-3 * r.P_const, GREY, "dashed"),
                ],
                legend="top_right",
            )
        )
        s = r.summary
        x_tc = s["x_tc"]
        soft, stiff = sorted((s["f_cutoff_left"], s["f_cutoff_right"]))
        facts[direction] = {
            "P_steady_left_kW": 1e-3 * _steady_power(r, 2.0, x_tc - 2.0),
            "P_steady_right_kW": 1e-3 * _steady_power(r, s["length"] - 5, s["length"]),
            "energy_difference_J": float(s["energy_difference"]),
            "f_cutoff_soft_Hz": float(soft),
            "f_cutoff_stiff_Hz": float(stiff),
        }
    for i, direction in enumerate(DIRECTIONS):
        r = runs[direction]
        f, amp = r.power_spectrum()
        f, amp = np.asarray(f), np.asarray(amp)
        fc = facts[direction]
        soft, stiff = fc["f_cutoff_soft_Hz"], fc["f_cutoff_stiff_Hz"]
        total = float(np.trapezoid(amp, f))
        fc["spectrum_share_above_both_cutoffs"] = (
            float(np.trapezoid(amp[f >= stiff], f[f >= stiff])) / total
        )
        fc["spectrum_share_below_soft_cutoff"] = (
            float(np.trapezoid(amp[f <= soft], f[f <= soft])) / total
        )
        fc["spectrum_peak_Hz"] = float(f[int(np.argmax(amp))])
        keep = f <= 1000.0
        fig.panels.append(
            Panel(
                "cd"[i],
                f"{direction}: spectrum of the differential power input",
                "frequency f [Hz]",
                "|spectrum of P - P_const| [J]",
                [
                    Curve("|spectrum of P - P_const|", f[keep], amp[keep]),
                    Curve(
                        "cut-off, soft domain",
                        [soft],
                        [0.0],
                        GREY,
                        "dotted",
                        1.5,
                        "vline",
                    ),
                    Curve(
                        "cut-off, stiff domain",
                        [stiff],
                        [0.0],
                        GREY,
                        "dashdot",
                        1.5,
                        "vline",
                    ),
                ],
                x_range=(0.0, 1000.0),
            )
        )
    fig.facts = facts
    return fig


def fig05(resolution, service, progress=None, refine=0):
    """Q_max/Q0 against l_t for the vehicle presets at two speeds, both directions
    (the tracks are shared: a vehicle on a known track only marches)."""
    from dataclasses import replace

    from solver.presets import PRESETS

    fig = PaperFigure(5, CAPTIONS[5], resolution, ncols=2)
    spec = SWEEPS["lt"]
    lts = spec.x_values if RESOLUTIONS[resolution].full_grid else spec.x_draft
    facts: dict = {}
    for k, direction in enumerate(DIRECTIONS):
        for i, v_ratio in enumerate(FIG5_SPEEDS):
            curves = []
            for j, name in enumerate(FIG5_VEHICLES):
                vehicle = replace(PRESETS[name].vehicle, v_ratio=v_ratio)
                q = []
                for lt in lts:
                    case = Case(
                        Track(),
                        Transition(p=5.0, lt=lt, direction=direction, x_tc=None),
                        vehicle,
                        numerics(resolution),
                    )
                    r = service.solve(case, progress=progress, refine=refine)
                    _run(fig, f"{name} {v_ratio:g} c_ph,min l_t {lt:g} {direction}", r)
                    q.append(float(r.summary["q_max_ratio"]))
                curves.append(
                    Curve(name, np.asarray(lts), np.asarray(q), COLORS[j], DASHES[j])
                )
                facts.setdefault(direction, {})[f"{name}, v = {v_ratio:g} c_ph,min"] = (
                    dict(zip(map(str, lts), q, strict=True))
                )
            fig.panels.append(
                Panel(
                    "abcd"[2 * k + i],
                    f"{direction}, v = {v_ratio:g} c_ph,min: maximum contact force",
                    "transition length l_t [m]",
                    "Q_max / Q0 [-]",
                    curves,
                )
            )
    fig.facts = facts
    return fig


def run_sweep(
    key: str,
    resolution: str,
    service: SolverService,
    on_result=None,
    executor="serial",
    refine=0,
):
    """The sweep `key` of SWEEPS at `resolution` (cached cells are read, not run);
    'unresolved' cells are refined up to `refine` times (`cache.sweep.sweep`)."""
    from cache.sweep import sweep

    spec = SWEEPS[key]
    return sweep(
        sweep_base(spec, resolution),
        sweep_axes(spec, resolution),
        metrics=SWEEP_METRICS,
        executor=executor,
        service=service,
        on_result=on_result,
        refine=refine,
    )


def sweep_figure(number, ds, resolution) -> PaperFigure:
    """Figure 10-15 from its sweep's Dataset."""
    from cache.sweep import status_counts

    key, metric, maxima = SWEEP_FIGURES[number]
    spec = SWEEPS[key]
    fig = PaperFigure(number, CAPTIONS[number], resolution, ncols=2, sweep=ds)
    for i, direction in enumerate(DIRECTIONS):
        fig.sweep_panels.append(
            dict(
                metric=metric,
                x=spec.x,
                line=spec.line,
                select={"direction": direction},
                maxima=maxima,
                title=f"({'ab'[i]}) {direction}",
                legend_location="right",
            )
        )
    facts = {}
    for direction in DIRECTIONS:
        sub = ds.sel(direction=direction)
        curves = {}
        for v in sub[spec.line].values:
            line = sub.sel({spec.line: v})
            y = np.asarray(line[metric].values, dtype=float)
            xs = np.asarray(line[spec.x].values, dtype=float)
            ok = np.isfinite(y)
            entry = {"x": xs.tolist(), "y": y.tolist()}
            if ok.any():
                i = int(np.nanargmax(y))
                entry.update(x_at_max=float(xs[i]), max=float(y[i]))
            curves[f"{float(v):g}"] = entry
        facts[direction] = curves
    fig.facts = {"metric": metric, "x": spec.x, "line": spec.line, "curves": facts}
    counts = status_counts(ds["status"].values.ravel().tolist())
    bad = counts["cells"] - counts["ok"]
    refined = (
        ds["refinements"].values.ravel()
        if "refinements" in ds
        else np.zeros(ds["status"].size, dtype=int)
    )
    for st, k in zip(ds["status"].values.ravel(), refined, strict=True):
        run = {"label": "sweep cell", "status": str(st), "message": "", "checked": True}
        if k > 0:
            run["refinements"] = int(k)
        fig.runs.append(run)
    if bad:
        first = next(str(s) for s in ds["status"].values.ravel() if s != "ok")
        fig.warnings.append(
            f"{bad} of {counts['cells']} sweep cells did not finish 'ok' (e.g. "
            f"{first[:80]}); their values are drawn where they exist"
        )
    return fig


BUILDERS: dict[int, Callable] = {
    2: fig02,
    3: fig03,
    4: fig04,
    5: fig05,
    6: fig06,
    7: fig07,
    8: fig08,
    9: fig09,
}


def paper_figure(
    number: int,
    resolution: str = "paper",
    service: SolverService | None = None,
    progress=None,
    on_result=None,
    sweeps: dict | None = None,
    executor="serial",
    refine: int = 0,
) -> PaperFigure:
    """Compute figure `number` (2-15) at `resolution` through `service`.

    progress(stage, fraction) is passed to each solve; on_result(index, values,
    row) to each sweep cell; `sweeps` (key -> Dataset) shares a sweep between the
    two figures drawn from it. refine: how often a transition run or a sweep
    cell that is 'unresolved' is rerun at the next finer resolution (dx halved,
    f_max doubled); the limit cases of Figs. 2-4 study the resolution itself and
    are never refined.
    """
    if number in NOT_REPRODUCED:
        raise ValueError(f"figure {number} is not reproduced: {NOT_REPRODUCED[number]}")
    if number not in FIGURES:
        raise ValueError(
            f"figure {number}: the reproduced figures are "
            + ", ".join(map(str, FIGURES))
        )
    if resolution not in RESOLUTIONS:
        raise ValueError(f"resolution {resolution!r}: one of {', '.join(RESOLUTIONS)}")
    service = SolverService() if service is None else service
    if number in BUILDERS:
        return BUILDERS[number](resolution, service, progress, refine=refine)
    key = SWEEP_FIGURES[number][0]
    sweeps = {} if sweeps is None else sweeps
    if key not in sweeps:
        sweeps[key] = run_sweep(
            key, resolution, service, on_result, executor, refine=refine
        )
    return sweep_figure(number, sweeps[key], resolution)


def sweep_size(number: int, resolution: str) -> int:
    """Cells of the sweep behind figure `number` (0 for a case figure)."""
    if number not in SWEEP_FIGURES:
        return 0
    axes = sweep_axes(SWEEPS[SWEEP_FIGURES[number][0]], resolution)
    return int(np.prod([len(v) for v in axes.values()]))


__all__ = [
    "FIGURES",
    "NOT_REPRODUCED",
    "RESOLUTIONS",
    "SWEEPS",
    "SWEEP_FIGURES",
    "Curve",
    "Panel",
    "PaperFigure",
    "panel_figure",
    "paper_figure",
    "run_sweep",
    "sweep_figure",
    "sweep_size",
]

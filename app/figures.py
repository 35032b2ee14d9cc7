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
from bokeh.models import ColumnDataSource, DataRange1d, HoverTool, Range1d
from bokeh.plotting import figure

from solver.foundation import make_foundation

# source name -> its columns
SOURCES: dict[str, tuple[str, ...]] = {
    "src_history": (
        "t",
        "x",
        "Q",
        "w",
        "u",
        "w_dot",
        "u_dot",
        "P",
        "P_const",
        "w_const",
        "w_dot_const",
        "Q_ratio",
        "Q_const_ratio",
        "w_mm",
        "u_mm",
        "w_const_mm",
        "P_kW",
        "P_const_kW",
    ),
    "src_contact_loss": ("t0", "t1", "x0", "x1"),
    "src_spectrum": ("f", "amp"),
    "src_cutoff": ("f", "domain"),
    "src_stiffness": ("x", "k", "k_MN"),
    "src_transition": ("x0", "x1", "x_tc"),
    "src_wheel": ("x", "t", "k_MN"),
}
FIGURES = (
    "fig_force",
    "fig_displacement",
    "fig_velocity",
    "fig_power",
    "fig_spectrum",
    "fig_stiffness",
)
HISTORY_FIGURES = FIGURES[:4]

TOOLS = "pan,xwheel_zoom,box_zoom,reset,save"
SPECTRUM_F_END = 1000.0  # Hz shown at first: the cut-offs lie below 400 Hz for p <= 20
X_LABEL = "wheel position x = v t [m]"
STIFFNESS_SAMPLES = 2001

COLORS = {
    "oscillator": "#1f77b4",
    "wheel": "#d62728",
    "constant": "#555555",
    "loss": "#ff7f0e",
    "transition": "#2ca02c",
    "power": "#9467bd",
}


def empty_data() -> dict[str, dict]:
    """Columns of every source, empty."""
    return {name: {c: [] for c in cols} for name, cols in SOURCES.items()}


# ------------------------------------------------------------------- data


def history_data(result) -> dict:
    """The contact-point histories: the Result's SI arrays plus display columns."""
    q0 = float(result.summary["Q0"])
    cols = {
        name: np.asarray(getattr(result, name), dtype=float)
        for name in SOURCES["src_history"][:11]
    }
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
    return {"x": x, "k": k, "k_MN": k * 1e-6}


def transition_data(case, summary: dict) -> dict:
    """The transition zone [x_tc - lt/2, x_tc + lt/2] [m]."""
    x_tc, lt = float(summary["x_tc"]), float(case.transition.lt)
    return {"x0": [x_tc - lt / 2], "x1": [x_tc + lt / 2], "x_tc": [x_tc]}


def wheel_data(case, summary: dict, x: float) -> dict:
    """The wheel at position x [m]: its time and the stiffness under it."""
    found = make_foundation(case.track, case.transition, summary["x_tc"])
    return {
        "x": [float(x)],
        "t": [float(x) / float(summary["v"])],
        "k_MN": [float(found.k(x)) * 1e-6],
    }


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
    }


# ----------------------------------------------------------------- models


def make_sources(data: dict[str, dict] | None = None) -> dict[str, ColumnDataSource]:
    """One named ColumnDataSource per entry of SOURCES (empty unless data given)."""
    data = empty_data() if data is None else data
    return {
        name: ColumnDataSource(data=dict(data[name]), name=name) for name in SOURCES
    }


def update_sources(sources: dict[str, ColumnDataSource], data: dict[str, dict]):
    """Replace the columns of the sources (call on the document's thread)."""
    for name, cols in data.items():
        sources[name].data = dict(cols)


def _figure(name, title, y_label, x_range, x_label=X_LABEL, **kw):
    fig = figure(
        name=name,
        title=title,
        x_range=x_range,
        height=kw.pop("height", 240),
        sizing_mode=kw.pop("sizing_mode", "stretch_width"),
        tools=TOOLS,
        active_drag="box_zoom",
        x_axis_label=x_label,
        y_axis_label=y_label,
        **kw,
    )
    fig.toolbar.logo = None
    return fig


def _legend(fig, location="top_right"):
    fig.legend.location = location
    fig.legend.click_policy = "hide"
    fig.legend.label_text_font_size = "9pt"
    fig.legend.background_fill_alpha = 0.7


def _context(fig, sources, wheel=True):
    """The transition centre (and the wheel's position) as vertical lines."""
    fig.vspan(
        x="x_tc",
        source=sources["src_transition"],
        line_color=COLORS["transition"],
        line_dash="dotted",
        line_width=1.5,
        legend_label="transition centre x_tc",
    )
    fig.vstrip(
        x0="x0",
        x1="x1",
        source=sources["src_transition"],
        fill_color=COLORS["transition"],
        fill_alpha=0.12,
        line_alpha=0.0,
    )
    if wheel:
        fig.vspan(
            x="x",
            source=sources["src_wheel"],
            line_color="black",
            line_alpha=0.35,
            line_width=1,
        )


def _hover(renderer, tooltips):
    return HoverTool(renderers=[renderer], tooltips=tooltips, mode="vline")


def _pair_figure(
    name, title, ylabel, x_range, kw, sources, base, cols, labels, tips, fmt
):
    """Beam under the constant load (dashed), wheel and beam under the oscillator."""
    hist = sources["src_history"]
    fig = _figure(name, title, ylabel, x_range, **dict(kw))
    _context(fig, sources)
    const, wheel, beam = cols
    fig.line(
        "x",
        const,
        source=hist,
        line_color=COLORS["constant"],
        line_dash="dashed",
        legend_label=labels[0],
    )
    fig.line(
        "x",
        wheel,
        source=hist,
        line_color=COLORS["wheel"],
        line_width=1.2,
        legend_label=labels[1],
    )
    r = fig.line(
        "x",
        beam,
        source=hist,
        line_color=COLORS["oscillator"],
        line_width=1.5,
        legend_label=labels[2],
    )
    tip = [
        (tips[2], f"@{beam}{fmt}"),
        (tips[1], f"@{wheel}{fmt}"),
        (tips[0], f"@{const}{fmt}"),
    ]
    fig.add_tools(_hover(r, [*base, *tip]))
    return fig


def make_figures(sources: dict[str, ColumnDataSource], **kw) -> dict[str, figure]:
    """The named figures of FIGURES, drawing from `sources`; the history figures
    and the stiffness profile share one x range (position along the track)."""
    x_range = DataRange1d(name="x_range_position", range_padding=0.02)
    hist = sources["src_history"]
    loss = sources["src_contact_loss"]
    base = [("x", "@x{0.000} m"), ("t", "@t{0.00000} s")]

    force = _figure("fig_force", "Contact force", "Q / Q0 [-]", x_range, **dict(kw))
    force.vstrip(
        x0="x0",
        x1="x1",
        source=loss,
        fill_color=COLORS["loss"],
        fill_alpha=0.35,
        line_color=COLORS["loss"],
        legend_label="loss of contact (Q = 0)",
    )
    _context(force, sources)
    force.line(
        "x",
        "Q_const_ratio",
        source=hist,
        line_color=COLORS["constant"],
        line_dash="dashed",
        legend_label="moving constant load Q0",
    )
    r = force.line(
        "x",
        "Q_ratio",
        source=hist,
        line_color=COLORS["oscillator"],
        line_width=1.5,
        legend_label="wheel (oscillator) Q",
    )
    force.add_tools(_hover(r, [*base, ("Q/Q0", "@Q_ratio{0.0000}"), ("Q", "@Q{0} N")]))
    _legend(force)

    disp = _pair_figure(
        "fig_displacement",
        "Displacement at the contact point (positive upward)",
        "displacement [mm]",
        x_range,
        kw,
        sources,
        base,
        ("w_const_mm", "u_mm", "w_mm"),
        ("beam w, constant load", "wheel u", "beam w"),
        ("w (constant load)", "u", "w"),
        "{0.0000} mm",
    )
    _legend(disp, "bottom_right")
    vel = _pair_figure(
        "fig_velocity",
        "Velocity at the contact point (positive upward)",
        "velocity [m/s]",
        x_range,
        kw,
        sources,
        base,
        ("w_dot_const", "u_dot", "w_dot"),
        ("beam dw/dt, constant load", "wheel du/dt", "beam dw/dt"),
        ("dw/dt (constant load)", "du/dt", "dw/dt"),
        "{0.0000} m/s",
    )
    _legend(vel)

    power = _figure(
        "fig_power",
        "Power input P = -Q dw/dt",
        "power [kW]",
        x_range,
        **dict(kw),
    )
    _context(power, sources)
    power.line(
        "x",
        "P_const_kW",
        source=hist,
        line_color=COLORS["constant"],
        line_dash="dashed",
        legend_label="moving constant load P_const",
    )
    r = power.line(
        "x",
        "P_kW",
        source=hist,
        line_color=COLORS["power"],
        line_width=1.5,
        legend_label="wheel (oscillator) P",
    )
    power.add_tools(
        _hover(r, [*base, ("P", "@P_kW{0.00} kW"), ("P_const", "@P_const_kW{0.00} kW")])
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

    stiff = _figure(
        "fig_stiffness",
        "Foundation stiffness k(x) and the wheel",
        "k [MN/m^2]",
        x_range,
        **dict(kw),
    )
    _context(stiff, sources, wheel=False)
    r = stiff.line(
        "x",
        "k_MN",
        source=sources["src_stiffness"],
        line_color=COLORS["transition"],
        line_width=2,
        legend_label="foundation stiffness k(x)",
    )
    stiff.scatter(
        "x",
        "k_MN",
        source=sources["src_wheel"],
        marker="inverted_triangle",
        size=16,
        fill_color=COLORS["wheel"],
        line_color="black",
        legend_label="wheel",
    )
    stiff.add_tools(_hover(r, [("x", "@x{0.000} m"), ("k", "@k_MN{0.00} MN/m^2")]))
    _legend(stiff, "top_left")
    return {
        "fig_force": force,
        "fig_displacement": disp,
        "fig_velocity": vel,
        "fig_power": power,
        "fig_spectrum": spec,
        "fig_stiffness": stiff,
    }


def build_figures(result=None, case=None, **kw) -> dict[str, figure]:
    """The figures of `result` (of `case`), ready to show or export; empty if None."""
    data = None if result is None else figure_data(result, case)
    return make_figures(make_sources(data), **kw)

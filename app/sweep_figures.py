"""Bokeh figures of parameter sweeps: plain functions shared by the dashboard's
Sweeps tab and the headless export (no Panel here).

Input is what `cache.sweep` produces: an xarray Dataset from `sweep()` /
`load_sweep()` (dims = the swept case fields, one variable per metric, `status`
per cell), or the rows that `iter_sweep()` streams as ``(index, values, row)``.
Values are drawn in the display units of QUANTITIES (e.g. the loss-of-contact
time in ms); the table is the one place where names, labels and units live.

Heatmap of one metric over two axes (``fig_sweep_heatmap``)::

    source = heatmap_source({"v_ratio": vs, "lt": lts}, "q_max_ratio")  # empty
    fig = heatmap_figure(source)
    for index, values, row in iter_sweep(base, {"v_ratio": vs, "lt": lts}):
        source.patch(heatmap_patch(source, index, row))   # on the document's thread

    fig = build_heatmap(ds, "q_max_ratio", x="lt", y="v_ratio")  # from a Dataset

The source (``src_sweep_heatmap``) has one row per cell, in C order of
(y, x): columns ``x``, ``y`` (axis values, display units), ``xc``, ``yc``,
``width``, ``height`` (the cell: edges half-way to the neighbours, so uneven
axes tile without gaps), ``value``
(the metric, NaN while pending or where the cell failed), ``status``
('pending' until the cell arrives, then the sweep's status) and ``message``.
Its ``tags`` hold ``{"dims", "x", "y", "metric", "shape"}`` so `heatmap_patch` can place
a streamed row. Cells are ``rect`` glyphs coloured by a LinearColorMapper whose
range follows the finite data (``nan_color`` grey for pending/failed cells); a
ColorBar, axis labels with units and a hover with units come with the figure.

Line plots in the style of the paper's Figs. 10-15 (``fig_sweep_lines``)::

    fig = build_lines(ds, "q_max_ratio", x="lt", line="v_ratio",
                      select={"direction": "soft-to-stiff"}, maxima=True)

one line per value of `line` (legend e.g. "v = 0.50 c_ph,min", colour and dash
cycling as in a black-and-white print), the metric against `x`, and optionally
a square marker at the maximum of each curve (Figs. 12 and 13); `build_lines`
also marks the computed cells with dots. Sources:
``src_sweep_lines`` (one row per curve: ``xs``, ``ys`` lists, ``label``,
``color``, ``dash``) and ``src_sweep_maxima`` (``x``, ``y``, ``label``).
`lines_data` / `maxima_data` give the columns alone (numpy only).

Every builder takes figure keyword arguments (``width``, ``height``,
``sizing_mode``, ``title``, ...).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from bokeh.models import (
    BasicTicker,
    ColorBar,
    ColumnDataSource,
    HoverTool,
    LinearColorMapper,
    Range1d,
)
from bokeh.palettes import Viridis256
from bokeh.plotting import figure

TOOLS = "pan,wheel_zoom,box_zoom,reset,save"
PENDING = "pending"
NAN_COLOR = "#d9d9d9"
# black-and-white-print friendly cycle (the paper's figures are greyscale lines)
LINE_COLORS = (
    "#000000",
    "#1f77b4",
    "#d62728",
    "#2ca02c",
    "#9467bd",
    "#ff7f0e",
    "#8c564b",
    "#17becf",
)
LINE_DASHES = ("solid", "dashed", "dotdash", "dotted", "dashdot", "solid")


@dataclass(frozen=True)
class Quantity:
    """How a sweep axis or metric is shown: label, unit, SI -> display scale,
    legend template (for a line per value) and hover format."""

    label: str
    unit: str = ""
    scale: float = 1.0
    legend: str = "{name} = {value:g}"
    fmt: str = "{0.000}"

    def axis_label(self) -> str:
        return f"{self.label} [{self.unit or '-'}]"


# name -> Quantity: every sweep axis the paper varies and every metric of
# cache.sweep.METRICS; other axes fall back to cache.sweep.AXIS_INFO.
QUANTITIES: dict[str, Quantity] = {
    "p": Quantity("stiffness ratio p", "", legend="p = {value:g}", fmt="{0.00}"),
    "v_ratio": Quantity(
        "velocity v / c_ph,min",
        "",
        legend="v = {value:.2f} c_ph,min",
        fmt="{0.000}",
    ),
    "lt": Quantity("transition length l_t", "m", legend="l_t = {value:g} m"),
    "M": Quantity("wheel mass M", "kg", legend="M = {value:g} kg", fmt="{0.0}"),
    "Q0": Quantity("dead load Q0", "kN", 1e-3, "Q0 = {value:g} kN", "{0.0}"),
    "x_tc": Quantity("transition centre x_tc", "m", legend="x_tc = {value:g} m"),
    "zeta": Quantity("damping ratio zeta", "", legend="zeta = {value:g}"),
    "k_soft": Quantity(
        "soft foundation stiffness k", "MN/m^2", 1e-6, "k = {value:g} MN/m^2", "{0.0}"
    ),
    "dx": Quantity("grid step dx", "m", legend="dx = {value:g} m", fmt="{0.000}"),
    "f_max": Quantity(
        "truncation frequency f_max", "kHz", 1e-3, "f_max = {value:g} kHz", "{0.0}"
    ),
    "q_max_ratio": Quantity("maximum contact force Q_max / Q0", "", fmt="{0.0000}"),
    "q_min_ratio": Quantity("minimum contact force Q_min / Q0", "", fmt="{0.0000}"),
    "contact_loss_duration": Quantity(
        "total loss-of-contact time", "ms", 1e3, fmt="{0.000}"
    ),
    "contact_loss_events": Quantity("loss-of-contact events", "", fmt="{0}"),
    "energy_difference": Quantity(
        "difference in energy input E_osc - E_const", "J", fmt="{0.00}"
    ),
    "speed": Quantity("speed v", "m/s", fmt="{0.0}"),
    "domain_length": Quantity("computational length L", "m", fmt="{0.00}"),
    "elapsed_s": Quantity("run time", "s", fmt="{0.00}"),
}


def quantity(name: str) -> Quantity:
    """The Quantity of an axis or metric (units from cache.sweep for others)."""
    if name in QUANTITIES:
        return QUANTITIES[name]
    from cache.sweep import AXIS_INFO, METRICS

    if name in METRICS:
        units, long_name, _ = METRICS[name]
    else:
        units, long_name = AXIS_INFO.get(name, ("", name))
    unit = "" if units in ("1", "") else units
    return Quantity(long_name, unit, legend=f"{name} = {{value:g}}")


def axis_label(name: str) -> str:
    """'transition length l_t [m]' for 'lt'."""
    return quantity(name).axis_label()


def legend_label(name: str, value) -> str:
    """'v = 0.50 c_ph,min' for ('v_ratio', 0.5)."""
    q = quantity(name)
    if isinstance(value, str):
        return str(value)
    return q.legend.format(name=name, value=float(value) * q.scale)


def _display(name: str, values) -> np.ndarray:
    return np.asarray(values, dtype=float) * quantity(name).scale


def _cells(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(centre, size) of each value's cell: edges half-way to the neighbours, so
    an uneven axis tiles without gaps (a single value gets a nominal size)."""
    if v.size == 1:
        return v.copy(), np.ones(1) * (abs(v[0]) * 0.1 or 1.0)
    order = np.argsort(v)
    s = v[order]
    mid = (s[1:] + s[:-1]) / 2
    edges = np.concatenate(([s[0] - (mid[0] - s[0])], mid, [s[-1] + (s[-1] - mid[-1])]))
    centre, size = np.empty_like(s), np.empty_like(s)
    centre[order] = (edges[1:] + edges[:-1]) / 2
    size[order] = np.diff(edges)
    return centre, size


def _xy_names(dims: Sequence[str], x, y) -> tuple[str, str]:
    dims = list(dims)
    if x is None:
        x = dims[-1]
    if y is None:
        rest = [d for d in dims if d != x]
        y = rest[-1] if rest else x
    for name in (x, y):
        if name not in dims:
            raise ValueError(f"axis {name!r} is not one of the sweep's {dims}")
    if x == y:
        raise ValueError("a heatmap needs two different axes")
    return x, y


# ------------------------------------------------------------------ heatmap


def heatmap_columns(axes: Mapping[str, Sequence], x=None, y=None) -> dict:
    """Empty-cell columns (status 'pending', value NaN) for the two axes of `axes`
    (x: the last axis by default, y: the one before), one row per cell, C order of
    (y, x)."""
    x, y = _xy_names(list(axes), x, y)
    xv, yv = _display(x, axes[x]), _display(y, axes[y])
    X, Y = np.meshgrid(xv, yv)
    (xc, w), (yc, h) = _cells(xv), _cells(yv)
    XC, YC = np.meshgrid(xc, yc)
    W, H = np.meshgrid(w, h)
    n = X.size
    return {
        "x": X.ravel(),
        "y": Y.ravel(),
        "xc": XC.ravel(),
        "yc": YC.ravel(),
        "width": W.ravel(),
        "height": H.ravel(),
        "value": np.full(n, np.nan),
        "status": [PENDING] * n,
        "message": [""] * n,
    }


def heatmap_source(
    axes: Mapping[str, Sequence], metric: str, x=None, y=None
) -> ColumnDataSource:
    """The empty `src_sweep_heatmap` for a two-axis sweep, ready for patches."""
    x, y = _xy_names(list(axes), x, y)
    cols = heatmap_columns(axes, x, y)
    tags = {
        "dims": list(axes),
        "x": x,
        "y": y,
        "metric": metric,
        "shape": [len(axes[y]), len(axes[x])],
    }
    return ColumnDataSource(cols, name="src_sweep_heatmap", tags=[tags])


def _layout(source: ColumnDataSource) -> dict:
    return source.tags[0]


def heatmap_patch(source: ColumnDataSource, index, row: Mapping, dims=None) -> dict:
    """The `source.patch` argument for one streamed cell of `iter_sweep`.

    index: positions along the sweep's axes, in the order of the axes mapping the
    source was built from (or of `dims`, the sweep's axis names, if the sweep has
    further axes fixed to one value); row: the cell's row (metric
    values in SI units, 'status', 'message').
    """
    lay = _layout(source)
    names = list(dims) if dims is not None else list(lay["dims"])
    if len(names) != len(index):
        raise ValueError(
            f"index {tuple(index)} does not match the axes {names}: pass `dims`"
        )
    pos = dict(zip(names, index, strict=True))
    k = int(pos[lay["y"]]) * int(lay["shape"][1]) + int(pos[lay["x"]])
    metric = lay["metric"]
    value = row.get(metric, math.nan)
    value = math.nan if value is None else float(value) * quantity(metric).scale
    return {
        "value": [(k, value)],
        "status": [(k, str(row.get("status", "")))],
        "message": [(k, str(row.get("message", "")))],
    }


def _slice(ds, keep: Sequence[str], select: Mapping | None):
    """ds reduced to the dims `keep`: `select` picks the other dims' values (a
    dim of size one is dropped without being named)."""
    select = dict(select or {})
    out = ds.sel(select) if select else ds
    for dim in list(out.dims):
        if dim not in keep:
            if out.sizes[dim] != 1:
                raise ValueError(
                    f"the sweep has a further axis {dim!r} "
                    f"({list(out[dim].values)}): choose one with select="
                )
            out = out.isel({dim: 0})
    return out


def heatmap_data(ds, metric: str, x=None, y=None, select=None) -> dict:
    """Columns of `src_sweep_heatmap` for a finished sweep Dataset."""
    x, y = _xy_names(list(ds.dims), x, y)
    sub = _slice(ds, (x, y), select).transpose(y, x)
    axes = {y: sub[y].values, x: sub[x].values}
    cols = heatmap_columns(axes, x, y)
    cols["value"] = _display(metric, sub[metric].values).ravel()
    cols["status"] = [str(s) for s in sub["status"].values.ravel()]
    if "message" in sub:
        cols["message"] = [str(s) for s in sub["message"].values.ravel()]
    return cols


def heatmap_figure(source: ColumnDataSource, palette=Viridis256, **kw) -> figure:
    """`fig_sweep_heatmap`: rect cells of `source`, a ColorBar, hover with units."""
    lay = _layout(source)
    x, y, metric = lay["x"], lay["y"], lay["metric"]
    qx, qy, qm = quantity(x), quantity(y), quantity(metric)
    kw.setdefault("title", f"{qm.label} over {qx.label} and {qy.label}")
    kw.setdefault("width", 640)
    kw.setdefault("height", 480)
    d = source.data
    if len(d["xc"]):  # the cells' extent (known before any value arrives)
        for axis, c, size in (("x_range", "xc", "width"), ("y_range", "yc", "height")):
            lo = np.asarray(d[c]) - np.asarray(d[size]) / 2
            hi = np.asarray(d[c]) + np.asarray(d[size]) / 2
            kw.setdefault(axis, Range1d(float(lo.min()), float(hi.max())))
    fig = figure(
        name="fig_sweep_heatmap",
        tools=TOOLS,
        x_axis_label=qx.axis_label(),
        y_axis_label=qy.axis_label(),
        **kw,
    )
    fig.toolbar.logo = None
    mapper = LinearColorMapper(palette=palette, nan_color=NAN_COLOR)
    r = fig.rect(
        "xc",
        "yc",
        "width",
        "height",
        source=source,
        fill_color={"field": "value", "transform": mapper},
        line_color=None,
        dilate=True,  # no hairline seams between cells
    )
    fig.add_layout(
        ColorBar(
            color_mapper=mapper,
            ticker=BasicTicker(),
            title=qm.axis_label(),
            width=12,
        ),
        "right",
    )
    fig.add_tools(
        HoverTool(
            renderers=[r],
            tooltips=[
                (qx.label, f"@x{qx.fmt} {qx.unit}".rstrip()),
                (qy.label, f"@y{qy.fmt} {qy.unit}".rstrip()),
                (qm.label, f"@value{qm.fmt} {qm.unit}".rstrip()),
                ("status", "@status"),
            ],
        )
    )
    fig.grid.visible = False
    return fig


def build_heatmap(ds, metric: str, x=None, y=None, select=None, **kw) -> figure:
    """`fig_sweep_heatmap` of a finished sweep Dataset."""
    x, y = _xy_names(list(ds.dims), x, y)
    source = heatmap_source({y: ds[y].values, x: ds[x].values}, metric, x=x, y=y)
    source.data = heatmap_data(ds, metric, x, y, select)
    return heatmap_figure(source, **kw)


# ------------------------------------------------------------------ lines


def lines_data(ds, metric: str, x: str, line: str, select=None) -> dict:
    """One row per value of `line`: xs, ys (display units; NaN where a cell
    failed), label, color, dash, and the line axis' value."""
    sub = _slice(ds, (x, line), select).transpose(line, x)
    xs = _display(x, sub[x].values)
    ys = _display(metric, sub[metric].values)
    values = sub[line].values
    n = len(values)
    return {
        "xs": [xs.copy() for _ in range(n)],
        "ys": [ys[i] for i in range(n)],
        "label": [legend_label(line, v) for v in values],
        "color": [LINE_COLORS[i % len(LINE_COLORS)] for i in range(n)],
        "dash": [LINE_DASHES[i % len(LINE_DASHES)] for i in range(n)],
        "value": [v if isinstance(v, str) else float(v) for v in values],
    }


def maxima_data(lines: Mapping) -> dict:
    """The maximum of each curve of `lines_data` (curves with no finite value
    are left out): x, y, label, color."""
    out = {"x": [], "y": [], "label": [], "color": []}
    for xs, ys, label, color in zip(
        lines["xs"], lines["ys"], lines["label"], lines["color"], strict=True
    ):
        ys = np.asarray(ys, dtype=float)
        if not np.isfinite(ys).any():
            continue
        i = int(np.nanargmax(ys))
        out["x"].append(float(xs[i]))
        out["y"].append(float(ys[i]))
        out["label"].append(label)
        out["color"].append(color)
    return out


def lines_figure(
    lines: ColumnDataSource,
    maxima: ColumnDataSource | None,
    metric: str,
    x: str,
    legend_location="top_right",
    **kw,
) -> figure:
    """`fig_sweep_lines`: the curves of `lines`, square markers at `maxima`;
    legend_location 'right' puts the legend beside the plot area."""
    qx, qm = quantity(x), quantity(metric)
    kw.setdefault("title", f"{qm.label} versus {qx.label}")
    kw.setdefault("width", 640)
    kw.setdefault("height", 420)
    fig = figure(
        name="fig_sweep_lines",
        tools=TOOLS,
        x_axis_label=qx.axis_label(),
        y_axis_label=qm.axis_label(),
        **kw,
    )
    fig.toolbar.logo = None
    r = fig.multi_line(
        "xs",
        "ys",
        source=lines,
        line_color="color",
        line_dash="dash",
        line_width=1.8,
        legend_field="label",
    )
    fig.add_tools(
        HoverTool(
            renderers=[r],
            tooltips=[
                ("curve", "@label"),
                (qx.label, f"$x{qx.fmt} {qx.unit}".rstrip()),
                (qm.label, f"$y{qm.fmt} {qm.unit}".rstrip()),
            ],
        )
    )
    if maxima is not None:
        m = fig.scatter(
            "x",
            "y",
            source=maxima,
            marker="square",
            size=9,
            fill_color=None,
            line_color="color",
            line_width=1.5,
        )
        fig.add_tools(
            HoverTool(
                renderers=[m],
                tooltips=[
                    ("maximum of", "@label"),
                    (qx.label, f"@x{qx.fmt} {qx.unit}".rstrip()),
                    (qm.label, f"@y{qm.fmt} {qm.unit}".rstrip()),
                ],
            )
        )
    fig.legend.label_text_font_size = "9pt"
    fig.legend.background_fill_alpha = 0.7
    if legend_location == "right":  # outside the plot area, beside it
        fig.add_layout(fig.legend[0], "right")
    else:
        fig.legend.location = legend_location
    return fig


def build_lines(
    ds,
    metric: str,
    x: str,
    line: str,
    select=None,
    maxima: bool = False,
    **kw,
) -> figure:
    """`fig_sweep_lines` of a finished sweep Dataset (metric against `x`, one
    line per value of `line`; `select` fixes any further axis)."""
    data = lines_data(ds, metric, x, line, select)
    lines = ColumnDataSource(data, name="src_sweep_lines")
    peaks = None
    if maxima:
        peaks = ColumnDataSource(maxima_data(data), name="src_sweep_maxima")
    fig = lines_figure(lines, peaks, metric, x, **kw)
    for xs, ys, color in zip(data["xs"], data["ys"], data["color"], strict=True):
        fig.scatter(xs, ys, size=4, color=color)  # the computed cells
    return fig


__all__ = [
    "QUANTITIES",
    "Quantity",
    "axis_label",
    "build_heatmap",
    "build_lines",
    "heatmap_columns",
    "heatmap_data",
    "heatmap_figure",
    "heatmap_patch",
    "heatmap_source",
    "legend_label",
    "lines_data",
    "lines_figure",
    "maxima_data",
    "quantity",
]

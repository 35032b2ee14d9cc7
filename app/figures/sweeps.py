"""Bokeh figures of parameter sweeps: plain functions shared by the dashboard's
Sweeps tab and the headless export (no Panel here).

Input is what `cache.sweep` produces: an xarray Dataset from `sweep()` /
`load_sweep()` (dims = the swept case fields, one variable per metric, `status`
per cell), or the rows that `iter_sweep()` streams as ``(index, values, row)``.
Values are drawn in the display units of `app.quantities.QUANTITIES` (e.g. the
loss-of-contact time in ms), the one place where names, labels and units live.

Heatmap of one metric over two axes (``fig_sweep_heatmap``)::

    source = heatmap_source({"v_ratio": vs, "lt": lts}, "q_max_ratio")  # empty
    fig = heatmap_figure(source)
    for index, values, row in iter_sweep(base, {"v_ratio": vs, "lt": lts}):
        source.patch(heatmap_patch(source, index, row))   # on the document's thread

    fig = build_heatmap(ds, "q_max_ratio", x="lt", y="v_ratio")  # from a Dataset

The source (``src_sweep_heatmap``) has one row per cell, in C order of
(y, x): columns ``x``, ``y`` (axis values, display units), ``xc``, ``yc``,
``width``, ``height`` (the cell: edges half-way to the neighbours, so uneven
axes tile without gaps; with ``limits``, e.g. `valid_ranges`, the outer edges
stop at the valid range of the quantity, so no cell shows l_t < 0), ``value``
(the metric, NaN while pending or where the cell failed), ``status``
('pending' until the cell arrives, then the sweep's status), ``message`` and
``hatch`` (the cell's hatch_pattern: "x" where the run is unstable or diverged,
see `marked`, else blank).
Its ``tags`` hold ``{"dims", "x", "y", "metric", "shape"}`` so `heatmap_patch` can place
a streamed row. Cells are ``rect`` glyphs coloured by a LinearColorMapper whose
range follows the finite data (``nan_color`` grey for pending/failed cells),
hatched in white or black (whichever contrasts with the cell); a ColorBar
titled with the metric's symbol and unit, a legend for the hatch below the
plot, the toolbar above it, axis labels and a hover with units come with the
figure. `build_heatmap` clips to `valid_ranges`.

Line plots in the style of the paper's Figs. 10-15 (``fig_sweep_lines``)::

    fig = build_lines(ds, "q_max_ratio", x="lt", line="v_ratio",
                      select={"direction": "soft-to-stiff"}, maxima=True)

one line per value of `line` (legend e.g. "v = 0.50 c_ph,min", colour and dash
cycling as in a black-and-white print), the metric against `x`, and optionally
an open square at the maximum of each curve (Figs. 12 and 13; legend entry
"maximum of each line"); `build_lines`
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

import numpy as np
from bokeh.models import (
    BasicTicker,
    ColorBar,
    ColumnDataSource,
    HoverTool,
    Legend,
    LegendItem,
    LinearColorMapper,
    Range1d,
)
from bokeh.palettes import Viridis256
from bokeh.plotting import figure

from app.figures.run import set_padded
from app.quantities import legend_label, quantity, valid_ranges

TOOLS = "pan,wheel_zoom,box_zoom,reset,save"
PENDING = "pending"
NAN_COLOR = "#d9d9d9"
NO_HATCH = " "  # Bokeh's blank hatch_pattern
NOT_OK_HATCH = "x"  # cells whose run is unstable or diverged
MARKED_STATUSES = ("unstable", "diverged")
HATCH = {  # the look of NOT_OK_HATCH (its colour: `contrast_palette`)
    "hatch_alpha": 0.8,
    "hatch_weight": 1.2,
    "hatch_scale": 14,
}
COLORBAR_ROOM = 100  # px right of the heatmap's frame: bar, ticks, title
NOT_OK_LEGEND = "hatched: unstable or diverged run (hover for every cell's status)"
MAXIMA_LEGEND = "maximum of each line"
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


def _display(name: str, values) -> np.ndarray:
    return np.asarray(values, dtype=float) * quantity(name).scale


def _cells(v: np.ndarray, limits=None) -> tuple[np.ndarray, np.ndarray]:
    """(centre, size) of each value's cell: edges half-way to the neighbours, so
    an uneven axis tiles without gaps (a single value gets a nominal size).

    limits: (low, high) of the valid values (display units); the outer edges
    are clipped to it (never past a sample), so no cell reaches, e.g., a
    negative transition length; the other cells stay centred on their samples.
    """
    lo, hi = limits if limits is not None else (-math.inf, math.inf)
    order = np.argsort(v)
    s = v[order]
    if s.size == 1:
        half = np.array([abs(s[0]) * 0.05 or 0.5])
        mid = np.empty(0)
    else:
        mid = (s[1:] + s[:-1]) / 2
        half = np.array([mid[0] - s[0], s[-1] - mid[-1]])
    first = max(s[0] - half[0], min(lo, s[0]))
    last = min(s[-1] + half[-1], max(hi, s[-1]))
    edges = np.concatenate(([first], mid, [last]))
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


def heatmap_columns(
    axes: Mapping[str, Sequence], x=None, y=None, limits: Mapping | None = None
) -> dict:
    """Empty-cell columns (status 'pending', value NaN) for the two axes of `axes`
    (x: the last axis by default, y: the one before), one row per cell, C order of
    (y, x); `limits` (name -> (low, high), display units, e.g. `valid_ranges`)
    clips the outer cells."""
    x, y = _xy_names(list(axes), x, y)
    limits = dict(limits or {})
    xv, yv = _display(x, axes[x]), _display(y, axes[y])
    X, Y = np.meshgrid(xv, yv)
    (xc, w), (yc, h) = _cells(xv, limits.get(x)), _cells(yv, limits.get(y))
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
        "hatch": [NO_HATCH] * n,
    }


def marked(status: str) -> bool:
    """True for a cell whose run is unstable or diverged (MARKED_STATUSES): its
    value is drawn but hatched. The accuracy notes 'unsettled' and 'unresolved'
    are not marked (at the dashboard's reduced resolution most cells carry one;
    the hover names them), nor pending, cancelled or failed cells (no value)."""
    return str(status) in MARKED_STATUSES


def hatch_of(status: str) -> str:
    """The cell's hatch_pattern: NOT_OK_HATCH if `marked`, else none."""
    return NOT_OK_HATCH if marked(status) else NO_HATCH


def heatmap_source(
    axes: Mapping[str, Sequence], metric: str, x=None, y=None, limits=None
) -> ColumnDataSource:
    """The empty `src_sweep_heatmap` for a two-axis sweep, ready for patches
    (`limits` as for `heatmap_columns`)."""
    x, y = _xy_names(list(axes), x, y)
    cols = heatmap_columns(axes, x, y, limits)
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
    status = str(row.get("status", ""))
    return {
        "value": [(k, value)],
        "status": [(k, status)],
        "message": [(k, str(row.get("message", "")))],
        "hatch": [(k, hatch_of(status))],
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


def heatmap_data(ds, metric: str, x=None, y=None, select=None, limits=None) -> dict:
    """Columns of `src_sweep_heatmap` for a finished sweep Dataset (`limits` as
    for `heatmap_columns`)."""
    x, y = _xy_names(list(ds.dims), x, y)
    sub = _slice(ds, (x, y), select).transpose(y, x)
    axes = {y: sub[y].values, x: sub[x].values}
    cols = heatmap_columns(axes, x, y, limits)
    cols["value"] = _display(metric, sub[metric].values).ravel()
    cols["status"] = [str(s) for s in sub["status"].values.ravel()]
    cols["hatch"] = [hatch_of(s) for s in cols["status"]]
    if "message" in sub:
        cols["message"] = [str(s) for s in sub["message"].values.ravel()]
    return cols


def heatmap_figure(source: ColumnDataSource, palette=Viridis256, **kw) -> figure:
    """`fig_sweep_heatmap`: rect cells of `source` (hatched where the solver's
    status is not ok, with a legend entry saying so), a ColorBar titled with the
    metric's symbol and unit (its full name is in the title), hover with units;
    the toolbar sits above, clear of the colour bar."""
    title = kw.pop("title", None)
    kw.setdefault("width", 640)
    kw.setdefault("height", 480)
    kw.setdefault("toolbar_location", "above")
    # room for the colour bar's ticks and title before the first value arrives
    # (an empty mapper has no ticks, and the layout is not redone for them)
    kw.setdefault("min_border_right", COLORBAR_ROOM)
    fig = figure(
        name="fig_sweep_heatmap",
        tools=TOOLS,
        x_range=Range1d(0.0, 1.0),
        y_range=Range1d(0.0, 1.0),
        **kw,
    )
    fig.toolbar.logo = None
    mapper = LinearColorMapper(palette=palette, nan_color=NAN_COLOR)
    # the hatch's colour: the same (auto) range over a palette of white/black
    hatch_mapper = LinearColorMapper(
        palette=contrast_palette(palette), nan_color="#000000"
    )
    r = fig.rect(
        "xc",
        "yc",
        "width",
        "height",
        source=source,
        fill_color={"field": "value", "transform": mapper},
        line_color=None,
        hatch_pattern="hatch",
        hatch_color={"field": "value", "transform": hatch_mapper},
        **HATCH,
        dilate=True,  # no hairline seams between cells
    )
    fig.add_layout(
        ColorBar(color_mapper=mapper, ticker=BasicTicker(), width=12), "right"
    )
    _not_ok_legend(fig)
    fig.add_tools(HoverTool(renderers=[r]))
    fig.grid.visible = False
    configure_heatmap(fig, source, title)
    return fig


def configure_heatmap(fig: figure, source: ColumnDataSource, title=None) -> None:
    """Set the heatmap `fig` (of `heatmap_figure`) to the sweep laid out in
    `source` (its tags): title (or `title`), axis labels, ranges over the cells'
    extent (known before any value arrives), the colour bar's title and the
    hover's units. The dashboard keeps one figure and one source per session
    and sets them for every sweep: a figure replaced in a served document can
    reach the browser after the patches meant for its source."""
    lay = _layout(source)
    qx, qy, qm = quantity(lay["x"]), quantity(lay["y"]), quantity(lay["metric"])
    fig.title.text = title or f"{qm.label} over {qx.label} and {qy.label}"
    fig.xaxis[0].axis_label = qx.axis_label()
    fig.yaxis[0].axis_label = qy.axis_label()
    d = source.data
    if len(d["xc"]):
        extents = ((fig.x_range, "xc", "width"), (fig.y_range, "yc", "height"))
        for rng, c, size in extents:
            lo = float(np.min(np.asarray(d[c]) - np.asarray(d[size]) / 2))
            hi = float(np.max(np.asarray(d[c]) + np.asarray(d[size]) / 2))
            rng.update(start=lo, end=hi, reset_start=lo, reset_end=hi)
    (bar,) = [r for r in fig.right if isinstance(r, ColorBar)]
    bar.title = qm.bar_label()
    (hover,) = [t for t in fig.tools if isinstance(t, HoverTool)]
    hover.tooltips = [
        (qx.label, f"@x{qx.fmt} {qx.unit}".rstrip()),
        (qy.label, f"@y{qy.fmt} {qy.unit}".rstrip()),
        (qm.label, f"@value{qm.fmt} {qm.unit}".rstrip()),
        ("status", "@status"),
    ]


def _luminance(color: str) -> float:
    """Relative luminance (WCAG 2) of a '#rrggbb' colour, 0 black to 1 white."""
    rgb = [int(color[i : i + 2], 16) / 255 for i in (1, 3, 5)]
    lin = [c / 12.92 if c <= 0.03928 else ((c + 0.055) / 1.055) ** 2.4 for c in rgb]
    return 0.2126 * lin[0] + 0.7152 * lin[1] + 0.0722 * lin[2]


def contrast_palette(palette: Sequence[str]) -> list[str]:
    """White or black for each colour of `palette`, whichever contrasts more
    (WCAG ratio): the hatch stays visible on dark and light cells alike."""
    out = []
    for color in palette:
        lum = _luminance(color)
        out.append(
            "#ffffff" if 1.05 / (lum + 0.05) > (lum + 0.05) / 0.05 else "#000000"
        )
    return out


def _not_ok_legend(fig: figure) -> None:
    """A legend below the plot with the hatch of the non-ok cells (its swatch:
    a rect at NaN, which draws nothing and leaves the ranges alone)."""
    swatch = fig.rect(
        x=[math.nan],
        y=[math.nan],
        width=[1.0],
        height=[1.0],
        fill_color=Viridis256[128],
        line_color=None,
        hatch_pattern=NOT_OK_HATCH,
        hatch_color="#ffffff",
        **HATCH,
    )
    legend = Legend(
        items=[LegendItem(label=NOT_OK_LEGEND, renderers=[swatch])],
        orientation="horizontal",
        location="center_left",
        label_text_font_size="9pt",
        border_line_color=None,
        padding=2,
        margin=4,
    )
    fig.add_layout(legend, "below")


def build_heatmap(ds, metric: str, x=None, y=None, select=None, **kw) -> figure:
    """`fig_sweep_heatmap` of a finished sweep Dataset (cells clipped to the
    `valid_ranges` of its axes)."""
    x, y = _xy_names(list(ds.dims), x, y)
    limits = valid_ranges((x, y))
    axes = {y: ds[y].values, x: ds[x].values}
    source = heatmap_source(axes, metric, x=x, y=y, limits=limits)
    source.data = heatmap_data(ds, metric, x, y, select, limits)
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
    """`fig_sweep_lines`: the curves of `lines`, open squares at `maxima` (with
    the legend entry MAXIMA_LEGEND); legend_location 'right' puts the legend
    beside the plot area."""
    title = kw.pop("title", None)
    kw.setdefault("width", 640)
    kw.setdefault("height", 420)
    fig = figure(name="fig_sweep_lines", tools=TOOLS, **kw)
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
    fig.add_tools(HoverTool(renderers=[r], name="hover_lines"))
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
            legend_label=MAXIMA_LEGEND,
        )
        fig.add_tools(HoverTool(renderers=[m], name="hover_maxima"))
    configure_lines(fig, metric, x, title)
    fig.legend.label_text_font_size = "9pt"
    fig.legend.background_fill_alpha = 0.7
    if legend_location == "right":  # outside the plot area, beside it
        fig.add_layout(fig.legend[0], "right")
    else:
        fig.legend.location = legend_location
    return fig


def configure_lines(fig: figure, metric: str, x: str, title=None) -> None:
    """Set the line plot `fig` (of `lines_figure`) to `metric` against `x`:
    title (or `title`), axis labels and the hovers' units."""
    qx, qm = quantity(x), quantity(metric)
    fig.title.text = title or f"{qm.label} versus {qx.label}"
    fig.xaxis[0].axis_label = qx.axis_label()
    fig.yaxis[0].axis_label = qm.axis_label()
    tips = {
        "hover_lines": [
            ("curve", "@label"),
            (qx.label, f"$x{qx.fmt} {qx.unit}".rstrip()),
            (qm.label, f"$y{qm.fmt} {qm.unit}".rstrip()),
        ],
        "hover_maxima": [
            ("maximum of", "@label"),
            (qx.label, f"@x{qx.fmt} {qx.unit}".rstrip()),
            (qm.label, f"@y{qm.fmt} {qm.unit}".rstrip()),
        ],
    }
    for tool in fig.tools:
        if isinstance(tool, HoverTool) and tool.name in tips:
            tool.tooltips = tips[tool.name]


def fit_lines_ranges(fig: figure, lines: Mapping) -> None:
    """Explicit x and y ranges of the line plot over the finite points of
    `lines` (columns xs, ys), padded by 5 % (a Range1d: an empty plot draws
    without range warnings)."""
    xs = [v for row in lines.get("xs", []) for v in row]
    ys = [v for row in lines.get("ys", []) for v in row]
    for rng, values in ((fig.x_range, xs), (fig.y_range, ys)):
        v = np.asarray(values, dtype=float)
        v = v[np.isfinite(v)]
        if not v.size:
            continue
        set_padded(rng, float(v.min()), float(v.max()))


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
    "build_heatmap",
    "build_lines",
    "contrast_palette",
    "heatmap_columns",
    "heatmap_data",
    "heatmap_figure",
    "heatmap_patch",
    "heatmap_source",
    "hatch_of",
    "lines_data",
    "lines_figure",
    "marked",
    "maxima_data",
]

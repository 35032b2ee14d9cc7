"""The dashboard's Sweeps tab: two axes among p, v / c_ph,min, l_t and M, a metric,
a heatmap that fills cell by cell, paper-style line plots, a CSV download.

`SweepControls` (param) holds the axes, their ranges and resolution and the metric,
and keeps `error` naming any invalid input and its valid range; the tab shows it
under the inputs as they are typed, and Run is off while there is one;
`SweepView` (a pn.viewable.Viewer) runs `cache.sweep.iter_sweep` in a thread of its
own on the case of the time-history controls (the other fields, the dashboard
resolution), through a process-wide pool of solver threads (the compiled kernels
release the GIL), so the server's event loop never waits. Each cell that finishes
is buffered (`app.web.streaming.Coalescer`) and patched into the heatmap source on the
session's thread (`schedule`), at most one push per 0.1 s. Cancel stops submitting
and keeps what finished. A newer run supersedes an older one (its rows are
dropped). Clicking a cell (TapTool) loads its case into the time-history
controls, whose URL sync follows. The figures come from `app.figures.sweeps`: one
heatmap and one line plot per session, set for each sweep (`configure_heatmap`,
`configure_lines`), never replaced.
"""

from __future__ import annotations

import io
import logging
import math
import os
import threading
from functools import partial

import numpy as np
import panel as pn
import param
from bokeh.models import ColumnDataSource, Range1d, TapTool

from app.figures import sweeps as sf
from app.quantities import SLIDER_RANGES, axis_label, valid_ranges
from app.web.session_thread import SessionThread
from app.web.state import CaseControls
from app.web.streaming import Coalescer, shared_pool
from cache.service import SolverService
from cache.sweep import DEFAULT_METRICS, METRICS, iter_sweep, status_kind
from cache.sweep import sweep_table
from solver.params import ParameterError

log = logging.getLogger(__name__)

SWEEP_THREADS = 2  # solver threads shared by the sweeps of every session
MAX_POINTS = 12  # per axis: a sweep in the dashboard stays modest
# axis -> (default start, default end) over the bounds of CaseControls
AXIS_DEFAULTS = {
    "p": (2.0, 10.0),
    "v_ratio": (0.5, 1.1),
    "lt": (0.1, 10.0),
    "M": (300.0, 1500.0),
    "structure_length": (5.0, 40.0),
    "dip_depth": (0.0, 0.002),
}
AXES = tuple(AXIS_DEFAULTS)
# axis -> its valid range in the tab: the sliders' (app.quantities), and for the
# fields of the advanced card a range a study of transitions needs
AXIS_BOUNDS = {
    **{name: CaseControls.param[name].bounds for name in SLIDER_RANGES},
    "structure_length": (1.0, 200.0),
    "dip_depth": (-0.01, 0.01),
}
# the inputs of each axis (SweepControls parameters)
INPUTS = {a: (f"{a}_axis", f"{a}_start", f"{a}_end", f"{a}_n") for a in ("x", "y")}
AXIS_DIGITS = 6  # grid values rounded (clean cache keys, readable CSV)


_clients: dict = {}
_clients_lock = threading.Lock()


def executor():
    """What runs the cells of every session's sweeps: a Dask cluster when
    $TRANSZONE_SCHEDULER names one (one client per server process, made on first
    use), else the process-wide thread pool (also when the scheduler cannot be
    reached: logged once)."""
    address = os.environ.get("TRANSZONE_SCHEDULER", "").strip()
    if address:
        with _clients_lock:
            if address not in _clients:
                try:
                    import distributed

                    _clients[address] = distributed.Client(address, timeout="10s")
                    log.info("sweeps run on the Dask cluster at %s", address)
                except (OSError, TimeoutError, ValueError) as exc:
                    log.warning(
                        "TRANSZONE_SCHEDULER=%s: %s; sweeps run in this process",
                        address,
                        exc,
                    )
                    _clients[address] = None
            client = _clients[address]
        if client is not None:
            return client
    return shared_pool("transzone-sweep", SWEEP_THREADS)


class SweepControls(param.Parameterized):
    """What to sweep: two case fields, their ranges and points, a metric.

    The inputs take any value (an empty box is None) so that what the user typed
    is what `axes` judges; `error` holds its message for the current inputs
    ('' when they are valid), kept up to date as they change."""

    x_axis = param.Selector(
        default="lt", objects=list(AXES), doc="Field along the heatmap's x axis."
    )
    x_start = param.Number(
        0.1, allow_None=True, doc="First value of the x axis (SI units)."
    )
    x_end = param.Number(
        10.0, allow_None=True, doc="Last value of the x axis (SI units)."
    )
    x_n = param.Integer(
        6,
        allow_None=True,
        softbounds=(1, MAX_POINTS),
        doc=f"Points along the x axis (evenly spaced), 1 to {MAX_POINTS}.",
    )
    y_axis = param.Selector(
        default="v_ratio", objects=list(AXES), doc="Field along the y axis."
    )
    y_start = param.Number(
        0.5, allow_None=True, doc="First value of the y axis (SI units)."
    )
    y_end = param.Number(
        1.1, allow_None=True, doc="Last value of the y axis (SI units)."
    )
    y_n = param.Integer(
        6,
        allow_None=True,
        softbounds=(1, MAX_POINTS),
        doc=f"Points along the y axis (evenly spaced), 1 to {MAX_POINTS}.",
    )
    metric = param.Selector(
        default="q_max_ratio",
        objects=list(DEFAULT_METRICS),
        doc="What the heatmap and the lines show (cache.sweep.METRICS).",
    )
    error = param.String(
        default="", doc="Why the inputs cannot be swept ('' when they can)."
    )

    def __init__(self, **params):
        super().__init__(**params)
        for a in ("x", "y"):
            names = [f"{a}_axis", f"{a}_start", f"{a}_end"]
            self.param.watch(partial(self._defaults, a), names)
        inputs = [n for a in ("x", "y") for n in INPUTS[a]]
        self.param.watch(lambda *_: self.check(), inputs)
        self.check()

    def _defaults(self, a, *events) -> None:
        """A newly chosen axis brings its default range (unless the same update
        set the range too)."""
        changed = {e.name for e in events}
        if changed == {f"{a}_axis"}:
            start, end = AXIS_DEFAULTS[getattr(self, f"{a}_axis")]
            self.param.update({f"{a}_start": start, f"{a}_end": end})

    def check(self) -> bool:
        """Validate the inputs into `error`; True if they can be swept."""
        try:
            self.axes()
        except ValueError as exc:
            self.error = str(exc)
            return False
        self.error = ""
        return True

    def axes(self) -> dict[str, np.ndarray]:
        """{y axis: values, x axis: values} (the sweep's C order: y outer).

        Raises ValueError naming the input and its valid range: the same field
        twice, points outside [1, MAX_POINTS], a range outside the slider bounds
        of CaseControls or not increasing, an empty or non-finite value."""
        if self.x_axis == self.y_axis:
            raise ValueError(f"choose two different axes (both are {self.x_axis!r})")
        out = {}
        for a in ("y", "x"):
            name = getattr(self, f"{a}_axis")
            out[name] = self._values(a, name)
        return out

    def _values(self, a: str, name: str) -> np.ndarray:
        """The values of axis `a` ('x' or 'y') sweeping field `name`."""
        n = getattr(self, f"{a}_n")
        if n is None:
            raise ValueError(
                f"{a} axis 'points' is empty: enter a whole number in [1, {MAX_POINTS}]"
            )
        if not 1 <= n <= MAX_POINTS:
            raise ValueError(f"{a} axis 'points' = {n} is outside [1, {MAX_POINTS}]")
        lo, hi = AXIS_BOUNDS[name]
        valid = f"[{lo:g}, {hi:g}] ({axis_label(name)})"
        start, end = getattr(self, f"{a}_start"), getattr(self, f"{a}_end")
        for label, value in (("from", start), ("to", end)):
            if value is None:
                raise ValueError(
                    f"{a} axis '{label}' is empty: enter a value in {valid}"
                )
            if not math.isfinite(value) or not lo <= value <= hi:
                raise ValueError(f"{a} axis '{label}' = {value:g} is outside {valid}")
        if n > 1 and not start < end:
            raise ValueError(
                f"{a} axis: 'from' ({start:g}) must be below 'to' ({end:g}) "
                f"for {n} points"
            )
        values = np.round(np.linspace(start, end, n), AXIS_DIGITS)
        if len(set(values.tolist())) != n:
            raise ValueError(f"{a} axis {name!r}: the {n} values are not distinct")
        return values


def sweep_dataset(axes: dict, rows: dict):
    """xarray Dataset of a (partial) sweep: dims = the axes (in order), the four
    DEFAULT_METRICS (NaN where pending or failed), status ('pending' where no
    row has arrived) and message; rows maps cell index -> row of iter_sweep."""
    import xarray as xr

    from cache.sweep import AXIS_INFO

    names = list(axes)
    shape = tuple(len(axes[n]) for n in names)
    data = {m: np.full(shape, np.nan) for m in DEFAULT_METRICS}
    status = np.full(shape, sf.PENDING, dtype=object)
    message = np.full(shape, "", dtype=object)
    for index, row in rows.items():
        for m in DEFAULT_METRICS:
            value = row.get(m)
            data[m][index] = math.nan if value is None else float(value)
        status[index] = str(row.get("status", ""))
        message[index] = str(row.get("message", ""))
    coords = {}
    for n in names:
        units, long_name = AXIS_INFO[n]
        coords[n] = xr.Variable(
            (n,), np.asarray(axes[n]), {"units": units, "long_name": long_name}
        )
    variables = {
        m: xr.Variable(
            names, data[m], {"units": METRICS[m][0], "long_name": METRICS[m][1]}
        )
        for m in DEFAULT_METRICS
    }
    variables["status"] = xr.Variable(names, status.astype(str))
    variables["message"] = xr.Variable(names, message.astype(str))
    return xr.Dataset(variables, coords=coords)


class SweepView(pn.viewable.Viewer):
    """The Sweeps tab of one session."""

    controls = param.ClassSelector(class_=SweepControls, doc="What to sweep.")
    state = param.Selector(
        default="idle",
        objects=["idle", "running", "done", "cancelled", "invalid", "failed"],
        doc="Where the newest sweep stands.",
    )

    def __init__(
        self,
        case_controls: CaseControls,
        service: SolverService,
        schedule=None,
        on_load=None,
        **params,
    ):
        params.setdefault("controls", SweepControls())
        super().__init__(**params)
        self.case_controls = case_controls
        self._service = service
        # schedule(fn): run fn on the session's thread (the dashboard's); now if None
        self._schedule = schedule if schedule is not None else (lambda fn: fn())
        self._on_load = on_load  # called with the cell's values after loading it
        self._run_id = 0
        self._cancel: threading.Event | None = None
        self._thread: threading.Thread | None = None
        self._rows_buffer = Coalescer()
        self.axes: dict | None = None  # of the sweep on show
        self.base_values: dict | None = None  # CaseControls values it ran on
        self.rows: dict = {}  # cell index -> row, as they arrived
        # one heatmap and one line plot for the session, in the document from
        # the start and set for every sweep on the session's thread (a figure
        # replaced in a served document can reach the browser after the patches
        # meant for it; `run` may be called on Panel's thread pool)
        self.heatmap_source = sf.heatmap_source(
            {"v_ratio": [0.9], "lt": [0.1]}, "q_max_ratio"
        )
        self.heatmap_source.selected.on_change("indices", self._on_select)
        self._heatmap_fig = sf.heatmap_figure(
            self.heatmap_source, sizing_mode="stretch_width"
        )
        self._heatmap_fig.add_tools(TapTool(renderers=[self._heatmap_fig.renderers[0]]))
        self.lines_source = ColumnDataSource(
            {c: [] for c in ("xs", "ys", "label", "color", "dash", "value")},
            name="src_sweep_lines",
        )
        self.maxima_source = ColumnDataSource(
            {c: [] for c in ("x", "y", "label", "color")}, name="src_sweep_maxima"
        )
        self._lines_fig = sf.lines_figure(
            self.lines_source,
            self.maxima_source,
            "q_max_ratio",
            "lt",
            x_range=Range1d(0.0, 1.0),
            y_range=Range1d(0.0, 1.0),
            sizing_mode="stretch_width",
        )
        self._to_install = None  # (run id, heatmap columns, tags) until installed
        self._session = SessionThread(pn.state.curdoc)  # when served
        self._build()

    # ---------------------------------------------------------------- layout

    def _build(self) -> None:
        c = self.controls
        widgets = {}
        for a in ("x", "y"):
            widgets[a] = [
                pn.widgets.Select.from_param(
                    c.param[f"{a}_axis"],
                    label=f"{a} axis",
                    options={axis_label(n): n for n in AXES},
                    css_classes=[f"tz-sweep-{a}-axis"],
                ),
                pn.widgets.FloatInput.from_param(
                    c.param[f"{a}_start"],
                    label="from",
                    width=110,
                    css_classes=[f"tz-sweep-{a}-start"],
                ),
                pn.widgets.FloatInput.from_param(
                    c.param[f"{a}_end"],
                    label="to",
                    width=110,
                    css_classes=[f"tz-sweep-{a}-end"],
                ),
                # no start/end: the browser would clamp or drop a value out of
                # range without a word; the inline message names the range
                pn.widgets.IntInput.from_param(
                    c.param[f"{a}_n"],
                    label="points",
                    width=80,
                    start=None,
                    end=None,
                    css_classes=[f"tz-sweep-{a}-n"],
                ),
            ]
        self._metric = pn.widgets.Select.from_param(
            c.param.metric,
            label="metric",
            options={axis_label(m): m for m in DEFAULT_METRICS},
            css_classes=["tz-sweep-metric"],
        )
        self._run = pn.widgets.Button(
            label="Run the sweep", color="primary", css_classes=["tz-sweep-run"]
        )
        self._run.on_click(lambda _: self.run())
        self._cancel_button = pn.widgets.Button(
            label="Cancel",
            color="warning",
            disabled=True,
            css_classes=["tz-sweep-cancel"],
        )
        self._cancel_button.on_click(lambda _: self.cancel())
        self._progress = pn.indicators.Progress(
            value=0, max=1, active=False, sizing_mode="stretch_width"
        )
        self._status = pn.pane.Markdown(
            "*No sweep yet: pick the axes and run it.*", css_classes=["tz-sweep-status"]
        )
        self._error = pn.pane.Alert("", alert_type="danger", visible=False)
        # what is wrong with the inputs, under them, as they are typed
        self._input_error = pn.pane.Alert(
            "",
            alert_type="danger",
            visible=False,
            css_classes=["tz-sweep-input-error"],
            margin=(0, 10),
        )
        c.param.watch(self._on_input_error, "error")
        self._view = pn.widgets.RadioButtonGroup(
            options={"heatmap": "heatmap", "line plots (Figs. 10-15)": "lines"},
            value="heatmap",
            css_classes=["tz-sweep-view"],
        )
        self._view.param.watch(self._on_view, "value")
        self._download = pn.widgets.FileDownload(
            callback=self.csv,
            filename="transzone_sweep.csv",
            label="Download the sweep (CSV)",
            disabled=True,
        )
        # hidden until the first sweep (and the lines until they have data)
        self._heatmap_pane = pn.pane.Bokeh(
            self._heatmap_fig, sizing_mode="stretch_width", visible=False
        )
        self._lines_pane = pn.pane.Bokeh(
            self._lines_fig, sizing_mode="stretch_width", visible=False
        )
        note = pn.pane.Markdown(
            "The other fields are those of the case on the left (its resolution "
            "too: the dashboard's is reduced). Click a cell to load its case into "
            "the time histories.",
            styles={"font-size": "0.85em"},
        )
        self._layout = pn.Column(
            pn.Row(*widgets["x"]),
            pn.Row(*widgets["y"]),
            self._input_error,
            pn.Row(self._metric, self._run, self._cancel_button, self._download),
            self._progress,
            self._status,
            self._error,
            note,
            self._view,
            self._heatmap_pane,
            self._lines_pane,
            sizing_mode="stretch_width",
        )

        self._show_input_error(c.error)

    def __panel__(self):
        return self._layout

    def _on_input_error(self, event) -> None:
        self._show_input_error(event.new)

    def _show_input_error(self, message: str) -> None:
        """The inputs' message under them; Run is off while there is one (it
        would run nothing, or the previous sweep's inputs)."""
        if message:
            text = f"**Cannot run the sweep**: {message}."
            self._input_error.param.update(object=text, visible=True)
        else:
            self._input_error.visible = False
        self._run.disabled = bool(message)

    def _on_view(self, event) -> None:
        # a Bokeh pane passes visibility on to its models: on
        # the session's thread (this handler may run on Panel's thread pool)
        self._schedule(self._show_view)

    def _show_view(self) -> None:
        """Session thread: the heatmap or the line plot, once a sweep has run
        (the line plot once it has data)."""
        view = self._view.value
        self._heatmap_pane.visible = view == "heatmap" and self.axes is not None
        self._lines_pane.visible = view == "lines" and bool(self.rows)

    # ---------------------------------------------------------------- running

    def run(self) -> bool:
        """Start a sweep of the current controls on the current case (a running
        one is cancelled first); False if the inputs are invalid."""
        if not self.controls.check():
            self.state = "invalid"
            return False
        try:
            axes = self.controls.axes()
            base = self.case_controls.to_case()
        except (ValueError, ParameterError) as exc:
            self._error.param.update(object=f"**Not run**: {exc}", visible=True)
            self.state = "invalid"
            return False
        self.cancel()
        self._error.visible = False
        self._run_id += 1
        run_id = self._run_id
        metric = self.controls.metric
        y, x = list(axes)
        self.base_values = self.case_controls.values()
        # the new sweep's empty cells, made here (off the document) and set on
        # the session's thread before the first patch (a callback scheduled from
        # within a Panel handler may run after the sweep thread's)
        cells = sf.heatmap_source(axes, metric, x=x, y=y, limits=valid_ranges((x, y)))
        self._to_install = (run_id, axes, dict(cells.data), list(cells.tags))
        self._schedule(self._install)
        total = int(np.prod([len(v) for v in axes.values()]))
        self._progress.param.update(value=0, max=total, active=True)
        self._status.object = f"running: 0 / {total} cells"
        self._cancel_button.disabled = False
        self._download.disabled = False
        self._download.filename = (
            f"transzone_sweep_{metric}_{y}_{x}_{self.case_controls.direction}.csv"
        )
        self.state = "running"
        self._cancel = threading.Event()
        log.info(
            "sweep %d: %s over %s", run_id, metric, {k: len(v) for k, v in axes.items()}
        )
        self._thread = threading.Thread(
            target=self._sweep,
            args=(run_id, base, axes, self._cancel),
            name=f"transzone-sweep-{run_id}",
            daemon=True,
        )
        self._thread.start()
        return True

    def _install(self) -> None:
        """Session thread: the figures set to the newest sweep (once)."""
        todo, self._to_install = self._to_install, None
        if todo is None or todo[0] != self._run_id:
            return
        _, axes, cells, tags = todo
        self.axes, self.rows = axes, {}
        src = self.heatmap_source
        src.selected.indices = []
        src.tags = tags
        src.data = cells
        sf.configure_heatmap(self._heatmap_fig, src)
        y, x = list(axes)
        self.lines_source.data = {k: [] for k in self.lines_source.data}
        self.maxima_source.data = {k: [] for k in self.maxima_source.data}
        sf.configure_lines(self._lines_fig, tags[0]["metric"], x)
        self._show_view()

    def cancel(self) -> None:
        """Stop submitting cells; what has finished stays."""
        if self._cancel is not None:
            self._cancel.set()

    def wait(self, timeout: float | None = 120.0) -> str:
        """Block until the newest sweep's thread has ended (tests); its state."""
        if self._thread is not None:
            self._thread.join(timeout)
        return self.state

    def destroy(self) -> None:
        """The session is gone: stop the sweep and drop its rows."""
        self._run_id += 1
        self.cancel()
        self.rows = {}
        self.axes = None

    def _sweep(self, run_id, base, axes, cancel) -> None:
        """Sweep thread: iterate the cells, hand each row to the session."""
        try:
            for index, _values, row in iter_sweep(
                base, axes, executor=executor(), service=self._service, cancel=cancel
            ):
                if run_id != self._run_id:
                    cancel.set()  # superseded, or the session has gone
                    break
                if self._rows_buffer.put(run_id, (index, row)):
                    self._schedule(self._flush)
        except Exception as exc:  # keep the session alive; the log has the trace
            log.exception("sweep %d failed", run_id)
            self._schedule(partial(self._finish, run_id, f"failed: {exc}"))
            return
        end = "cancelled" if cancel.is_set() else "done"
        self._schedule(partial(self._finish, run_id, end))

    def _flush(self) -> None:
        """Session thread: patch the cells buffered since the last push."""
        self._install()
        taken = self._rows_buffer.take()
        if taken is None:
            return
        run_id, _, items = taken
        if run_id != self._run_id or self.axes is None:
            return
        patch: dict[str, list] = {
            k: [] for k in ("value", "status", "message", "hatch")
        }
        for index, row in items:
            self.rows[tuple(index)] = row
            for k, v in sf.heatmap_patch(self.heatmap_source, index, row).items():
                patch[k] += v
        self.heatmap_source.patch(patch)
        self._update_lines()
        self._show_view()
        self._show_counts()

    def _update_lines(self) -> None:
        y, x = list(self.axes)
        ds = sweep_dataset(self.axes, self.rows)
        metric = self.heatmap_source.tags[0]["metric"]
        data = sf.lines_data(ds, metric, x, y)
        self.lines_source.data = data
        self.maxima_source.data = sf.maxima_data(data)
        sf.fit_lines_ranges(self._lines_fig, data)

    def _show_counts(self, end: str | None = None) -> None:
        total = self._progress.max
        done = len(self.rows)
        kinds = [status_kind(r["status"]) for r in self.rows.values()]
        cached = sum(r.get("cache_layer") == "result" for r in self.rows.values())
        failed = sum(k in ("invalid", "error") for k in kinds)
        skipped = sum(k == "cancelled" for k in kinds)
        not_ok = sum(k == "not_ok" for k in kinds)
        self._progress.value = done - skipped
        text = f"{done - skipped} / {total} cells ({cached} from the cache"
        text += f", {not_ok} with a non-ok status" if not_ok else ""
        text += f", {failed} failed" if failed else ""
        text += f", {skipped} cancelled" if skipped else ""
        text += ")"
        head = {None: "running", "done": "done", "cancelled": "cancelled"}
        self._status.object = f"{head.get(end, end)}: {text}"

    def _finish(self, run_id, end: str) -> None:
        """Session thread: the sweep's thread has ended (done, cancelled, failed)."""
        if run_id != self._run_id:
            return
        self._install()
        self._flush()
        self._progress.active = False
        self._cancel_button.disabled = True
        self.state = "failed" if end.startswith("failed") else end
        if self.state == "failed":
            self._error.param.update(object=f"**The sweep {end}**", visible=True)
        self._show_counts(end)

    # ------------------------------------------------------------ cell click

    def cell_values(self, k: int) -> dict:
        """{y axis: value, x axis: value} of heatmap row k (C order of (y, x))."""
        y, x = list(self.axes)
        nx = len(self.axes[x])
        return {y: float(self.axes[y][k // nx]), x: float(self.axes[x][k % nx])}

    def load_cell(self, k: int) -> dict:
        """Load cell k's case (the sweep's base case with its values) into the
        time-history controls; returns the cell's values."""
        values = self.cell_values(k)
        self.case_controls.param.update(**{**self.base_values, **values})
        if self._on_load is not None:
            self._on_load(values)
        return values

    def _on_select(self, attr, old, new) -> None:
        if new and self.axes is not None:
            self.load_cell(int(new[0]))

    # ---------------------------------------------------------------- CSV

    def csv(self):
        """The sweep on show as CSV (cache.sweep.sweep_table: one row per cell,
        axes, the four metrics in SI units, status, message)."""
        buf = io.StringIO()
        if self.axes is not None:
            sweep_table(sweep_dataset(self.axes, self.rows)).to_csv(buf, index=False)
        buf.seek(0)
        return buf

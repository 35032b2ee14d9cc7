"""The Sweeps tab without a browser: its controls, a small sweep at the dashboard
resolution filling the heatmap with the service's numbers, cancel, cell loading,
lines and CSV."""

import io
import math

import numpy as np
import pandas as pd
import pytest

from app.web import state
from app import quantities
from app.figures import sweeps as sf
from app.web.dashboard import Dashboard
from app.web.state import CaseControls
from app.web.sweep_view import AXIS_DEFAULTS, SweepControls, SweepView, sweep_dataset
from cache.service import SolverService
from cache.sweep import DEFAULT_METRICS

SMALL = {"x_tc": 8.0, "length": 20.0}  # ~0.1-0.3 s per cell


def controls(**changes) -> CaseControls:
    return CaseControls(**{**state.defaults(), **SMALL, **changes})


def test_sweep_controls():
    c = SweepControls()
    assert (c.x_axis, c.y_axis, c.metric, c.x_n, c.y_n) == (
        "lt",
        "v_ratio",
        "q_max_ratio",
        6,
        6,
    )
    axes = c.axes()
    assert list(axes) == ["v_ratio", "lt"]  # y outer, x inner (C order)
    np.testing.assert_allclose(axes["lt"], [0.1, 2.08, 4.06, 6.04, 8.02, 10.0])
    c.x_axis = "M"  # a new axis brings its own range
    assert (c.x_start, c.x_end) == AXIS_DEFAULTS["M"]
    c.y_axis = "M"
    with pytest.raises(ValueError, match="two different axes"):
        c.axes()
    c.y_axis = "p"
    c.y_start = 25.0  # beyond the slider's bounds
    with pytest.raises(ValueError, match=r"'from' = 25 is outside \[1, 20\]"):
        c.axes()
    c.param.update(y_start=3.0, y_end=3.0 + 1e-8, y_n=2)
    with pytest.raises(ValueError, match="not distinct"):
        c.axes()


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"x_n": 0}, "x axis 'points' = 0 is outside [1, 12]"),
        ({"y_n": 13}, "y axis 'points' = 13 is outside [1, 12]"),  # kept modest
        ({"x_n": None}, "x axis 'points' is empty: enter a whole number in [1, 12]"),
        ({"x_start": -1.0}, "x axis 'from' = -1 is outside [0, 10]"),
        ({"y_end": 1.5}, "y axis 'to' = 1.5 is outside [0.1, 1.2]"),
        ({"x_end": None}, "x axis 'to' is empty: enter a value in [0, 10]"),
        ({"x_start": 5.0, "x_end": 5.0}, "x axis: 'from' (5) must be below 'to' (5)"),
        ({"y_start": 1.0, "y_end": 0.6}, "y axis: 'from' (1) must be below 'to' (0.6)"),
    ],
)
def test_invalid_inputs_are_taken_and_named_with_their_range(changes, message):
    """What the user typed reaches the controls (no silent rejection) and
    `error` names the input and its valid range, at once."""
    c = SweepControls()
    assert c.error == ""
    c.param.update(**changes)
    for name, value in changes.items():
        assert getattr(c, name) == value
    assert c.error.startswith(message)
    with pytest.raises(ValueError, match="outside|empty|below"):
        c.axes()
    c.param.update(x_n=3, y_n=3, x_start=0.1, x_end=10.0, y_start=0.5, y_end=1.1)
    assert c.error == ""  # fixed: the message goes


def test_one_point_needs_no_range():
    c = SweepControls(x_n=1, x_start=2.0, x_end=2.0)
    assert c.error == ""
    np.testing.assert_allclose(c.axes()["lt"], [2.0])


def small_sweep(view: SweepView, metric="q_max_ratio"):
    view.controls.param.update(
        x_axis="M",
        x_start=500.0,
        x_end=1000.0,
        x_n=2,
        y_axis="p",
        y_start=3.0,
        y_end=5.0,
        y_n=2,
        metric=metric,
    )


def test_small_sweep_fills_the_heatmap_with_the_services_numbers():
    service = SolverService()
    loaded = []
    case_controls = controls()
    view = SweepView(case_controls, service, on_load=loaded.append)
    small_sweep(view)
    assert view.run()
    assert view.wait() == "done"
    src = view.heatmap_source
    assert src.name == "src_sweep_heatmap"
    base = case_controls.to_case()
    expected = {}
    for k, (p, M) in enumerate(
        [(3.0, 500.0), (3.0, 1000.0), (5.0, 500.0), (5.0, 1000.0)]
    ):
        res = service.solve(base.replace(p=p, M=M))
        expected[k] = res.summary
        assert (src.data["y"][k], src.data["x"][k]) == (p, M)
        # the same solver through the same cache: equal to round-off
        assert src.data["value"][k] == pytest.approx(
            res.summary["q_max_ratio"], rel=1e-12
        )
        assert src.data["status"][k] == res.status
    assert view._progress.value == 4 == view._progress.max
    assert view._status.object.startswith("done: 4 / 4 cells")
    # lines: one per p, Q_max/Q0 against M
    lines = view.lines_source.data
    assert lines["label"] == ["p = 3", "p = 5"]
    np.testing.assert_allclose(lines["xs"][0], [500.0, 1000.0])
    np.testing.assert_allclose(
        lines["ys"][1],
        [expected[2]["q_max_ratio"], expected[3]["q_max_ratio"]],
        rtol=1e-12,
    )
    assert len(view.maxima_source.data["x"]) == 2
    # one toggle away
    assert view._heatmap_pane.visible and not view._lines_pane.visible
    view._view.value = "lines"
    assert view._lines_pane.visible and not view._heatmap_pane.visible
    fig = view._lines_pane.object
    assert fig.name == "fig_sweep_lines"
    assert fig.xaxis[0].axis_label == "wheel mass M [kg]"
    # explicit ranges over the points (padded by 5 %)
    ys = [*lines["ys"][0], *lines["ys"][1]]
    pad = 0.05 * (max(ys) - min(ys))
    assert (fig.x_range.start, fig.x_range.end) == (475.0, 1025.0)
    assert fig.y_range.start == pytest.approx(min(ys) - pad, rel=1e-12)
    # CSV: one row per cell, SI units, as `transzone sweep` writes it
    table = pd.read_csv(io.StringIO(view.csv().getvalue()))
    assert list(table.columns[:3]) == ["p", "M", "q_max_ratio"]
    assert len(table) == 4
    row = table[(table.p == 5.0) & (table.M == 1000.0)].iloc[0]
    assert row.energy_difference == pytest.approx(
        expected[3]["energy_difference"], rel=1e-9
    )
    assert row.contact_loss_duration == pytest.approx(
        expected[3]["contact_loss_duration"], abs=1e-12
    )
    # clicking a cell (the TapTool selects it) loads its case
    case_controls.param.update(lt=2.0, zeta=0.3)  # changed since the sweep ran
    src.selected.indices = [1]
    assert loaded == [{"p": 3.0, "M": 1000.0}]
    assert case_controls.to_case() == base.replace(p=3.0, M=1000.0)


def test_metric_units_and_a_rerun_from_the_cache():
    service = SolverService()
    view = SweepView(controls(), service)
    small_sweep(view, metric="contact_loss_duration")
    view.run()
    assert view.wait() == "done"
    fig = view._heatmap_pane.object
    assert fig.xaxis[0].axis_label == "wheel mass M [kg]"
    assert fig.yaxis[0].axis_label.startswith("stiffness ratio p")
    bar = [r for r in fig.right if type(r).__name__ == "ColorBar"]
    assert bar and bar[0].title == "loss of contact [ms]"  # full name in the title
    assert fig.title.text.startswith("total loss-of-contact time over")
    # a rerun is served by the 'results' layer of the cache
    view.run()
    assert view.wait() == "done"
    assert "4 from the cache" in view._status.object
    base = view.case_controls.to_case()
    ms = (
        1e3
        * service.solve(base.replace(p=5.0, M=1000.0)).summary["contact_loss_duration"]
    )
    assert view.heatmap_source.data["value"][3] == pytest.approx(ms, rel=1e-12)


def test_a_new_sweep_resets_the_same_figures():
    """One heatmap and one line plot per session, set for every sweep: the
    models stay (none is replaced in the served document), their content not."""
    view = SweepView(controls(), SolverService())
    assert not view._heatmap_pane.visible  # nothing to show before a sweep
    view.controls.param.update(x_n=2, y_n=2)
    assert view.run() and view.wait() == "done"
    fig, src = view._heatmap_pane.object, view.heatmap_source
    lines = view._lines_pane.object
    assert view._heatmap_pane.visible and fig.xaxis[0].axis_label.startswith("trans")
    small_sweep(view, metric="contact_loss_duration")  # other axes and metric
    assert view.run() and view.wait() == "done"
    assert view._heatmap_pane.object is fig and view.heatmap_source is src
    assert view._lines_pane.object is lines
    assert fig.xaxis[0].axis_label == "wheel mass M [kg]"
    assert lines.yaxis[0].axis_label.startswith("total loss-of-contact time")
    assert sorted(set(src.data["x"])) == [500.0, 1000.0] and len(view.rows) == 4
    assert "pending" not in src.data["status"] and src.selected.indices == []


def test_cancel_keeps_what_finished():
    service = SolverService()
    case_controls = controls(lt=0.5)  # cold cells: not in the cache yet
    view = SweepView(case_controls, service)

    def schedule(fn):  # the first cell that arrives cancels the sweep
        fn()
        if view.rows:
            view.cancel()

    view._schedule = schedule
    view.controls.param.update(
        x_axis="p", x_start=2.0, x_end=7.0, x_n=6, y_axis="v_ratio", y_n=2
    )
    view.run()
    assert view.wait() == "cancelled"
    src = view.heatmap_source.data
    done = [k for k, s in enumerate(src["status"]) if s not in ("cancelled",)]
    cancelled = [k for k, s in enumerate(src["status"]) if s == "cancelled"]
    assert done and cancelled and len(done) + len(cancelled) == 12
    base = case_controls.to_case()
    for k in done:  # the finished cells keep their values
        values = view.cell_values(k)
        res = service.solve(base.replace(**values))
        assert src["value"][k] == pytest.approx(res.summary["q_max_ratio"], rel=1e-12)
    assert all(math.isnan(src["value"][k]) for k in cancelled)
    assert view._progress.value == len(done)
    assert "cancelled" in view._status.object and view._cancel_button.disabled


def test_invalid_sweep_is_not_run():
    view = SweepView(controls(), SolverService())
    view.controls.param.update(x_axis="p", y_axis="p")
    assert view.run() is False
    assert view.state == "invalid" and view._input_error.visible
    assert "two different axes" in view._input_error.object


def test_invalid_points_show_inline_and_run_runs_no_stale_sweep():
    view = SweepView(controls(), SolverService())
    small_sweep(view)
    assert view.run() and view.wait() == "done"
    shown = view.heatmap_source
    assert not view._input_error.visible and not view._run.disabled
    view.controls.x_n = 0  # typed into 'points'
    assert view._input_error.visible and view._run.disabled
    assert "x axis 'points' = 0 is outside [1, 12]" in view._input_error.object
    assert view.run() is False and view.state == "invalid"
    assert view.heatmap_source is shown  # the previous sweep did not rerun
    view.controls.x_n = 2
    assert not view._input_error.visible and not view._run.disabled


def test_dashboard_has_a_sweeps_tab_that_loads_a_cell():
    dash = Dashboard(controls=controls())
    dash.wait()
    assert [t for t in dash._tabs._names] == ["Time histories", "Sweeps"]
    view = dash.sweeps
    small_sweep(view)
    view.run()
    assert view.wait() == "done"
    dash._tabs.active = 1
    view.heatmap_source.selected.indices = [2]  # p = 5, M = 500
    assert dash._tabs.active == 0
    assert (dash.controls.p, dash.controls.M) == (5.0, 500.0)
    res = dash.wait()
    expected = SolverService().solve(controls(p=5.0, M=500.0).to_case())
    np.testing.assert_array_equal(res.Q, expected.Q)


def _executed(dask_worker):
    return dask_worker.state.executed_count


def test_sweeps_run_on_the_dask_cluster_named_by_the_environment(tmp_path, monkeypatch):
    """TRANSZONE_SCHEDULER (compose.yaml) sends the tab's cells to a real
    LocalCluster; the heatmap holds the numbers the service gives locally."""
    distributed = pytest.importorskip("distributed")
    import app.web.sweep_view as sv

    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, dashboard_address=None
    ) as cluster:
        monkeypatch.setenv("TRANSZONE_SCHEDULER", cluster.scheduler_address)
        monkeypatch.setattr(sv, "_clients", {})
        service = SolverService(tmp_path / "shared")
        case_controls = controls()
        view = SweepView(case_controls, service, on_load=lambda cell: None)
        small_sweep(view)
        try:
            assert isinstance(sv.executor(), distributed.Client)
            assert view.run()
            assert view.wait() == "done"
            ran = sum(sv.executor().run(_executed).values())
        finally:
            for client in sv._clients.values():
                if client is not None:
                    client.close()
    assert ran >= 1  # the cells ran on the cluster's worker
    src = view.heatmap_source
    local = SolverService(enabled=False)
    base = case_controls.to_case()
    for k, (p, M) in enumerate([(3.0, 500.0), (3.0, 1000.0), (5.0, 500.0)]):
        res = local.solve(base.replace(p=p, M=M))
        assert src.data["value"][k] == pytest.approx(
            res.summary["q_max_ratio"], rel=1e-9
        )
    # the workers filled the shared cache: the cells' results are stored there
    assert service.info()["results"]["entries"] == 4


def test_an_unreachable_scheduler_falls_back_to_this_process(monkeypatch):
    import app.web.sweep_view as sv

    monkeypatch.setenv("TRANSZONE_SCHEDULER", "tcp://127.0.0.1:9")
    monkeypatch.setattr(sv, "_clients", {})
    import concurrent.futures as cf

    assert isinstance(sv.executor(), cf.ThreadPoolExecutor)


# ------------------------------------------------------------ sweep figures


def _edges(data, c="xc", size="width"):
    lo = np.asarray(data[c]) - np.asarray(data[size]) / 2
    return lo, lo + np.asarray(data[size])


def test_heatmap_cells_and_axes_stay_in_the_valid_range():
    """l_t over 0.1..10 m and v / c_ph,min over 0.5..1.1 in 3 points: the cells'
    edges lie half-way between the samples, except that the outer ones stop at
    l_t = 0 and v = 1.2 c_ph,min (CaseControls' bounds) instead of -2.375 m and
    1.25."""
    assert (
        quantities.valid_range("lt") == CaseControls.param["lt"].bounds == (0.0, 10.0)
    )
    c = SweepControls(x_n=3, y_n=3)
    axes = c.axes()
    np.testing.assert_allclose(axes["lt"], [0.1, 5.05, 10.0])
    src = sf.heatmap_source(axes, "q_max_ratio", limits=quantities.valid_ranges(axes))
    fig = sf.heatmap_figure(src)
    assert fig.x_range.start >= 0 and fig.x_range.start == 0.0
    assert fig.x_range.end == 10.0
    assert (fig.y_range.start, fig.y_range.end) == pytest.approx((0.35, 1.2))
    left, right = _edges(src.data)
    assert (left >= 0).all()
    assert (left <= src.data["x"]).all() and (src.data["x"] <= right).all()
    np.testing.assert_allclose(left[:3], [0.0, 2.575, 7.525])
    np.testing.assert_allclose(right[:3], [2.575, 7.525, 10.0])
    bottom, top = _edges(src.data, "yc", "height")
    np.testing.assert_allclose(bottom[::3], [0.35, 0.65, 0.95])
    np.testing.assert_allclose(top[::3], [0.65, 0.95, 1.2])
    assert (bottom <= src.data["y"]).all() and (src.data["y"] <= top).all()
    # a sample out of the bounds (a saved CLI sweep) keeps its cell around it
    wide = sf.heatmap_source(
        {"p": [0.5, 2.0], "lt": [0.1, 1.0]},
        "q_max_ratio",
        limits=quantities.valid_ranges("p"),
    )
    lo, hi = _edges(wide.data, "yc", "height")
    assert lo[0] == 0.5 and hi[-1] == pytest.approx(2.75)


def test_the_dashboards_heatmap_is_clipped_and_marks_non_ok_cells():
    """A 3 x 3 sweep of the tab: the figure's x range starts at l_t = 0, and the
    `hatch` column is set exactly where the service says the status is not ok."""
    service = SolverService()
    view = SweepView(controls(), service)
    view.controls.param.update(x_n=3, y_n=3, y_start=0.5, y_end=1.2)
    assert view.run() and view.wait() == "done"
    fig, src = view._heatmap_pane.object, view.heatmap_source.data
    assert fig.x_range.start == 0.0 and (_edges(src)[0] >= 0).all()
    base = view.case_controls.to_case()
    statuses = []
    for k in range(9):
        status = service.solve(base.replace(**view.cell_values(k))).status
        statuses.append(status)
        assert src["hatch"][k] == ("x" if status in ("unstable", "diverged") else " ")
    assert src["status"] == statuses


def test_hatch_marks_exactly_the_unstable_and_diverged_runs():
    axes = {"v_ratio": [0.5, 0.9], "lt": [0.1, 1.0, 5.0]}
    src = sf.heatmap_source(axes, "q_max_ratio")
    assert src.data["hatch"] == [" "] * 6  # pending: not marked
    statuses = ["ok", "unresolved", "unstable", "invalid: `p` ...", "diverged"]
    for k, status in enumerate(statuses):
        row = {"q_max_ratio": 1.5, "status": status, "message": ""}
        src.patch(sf.heatmap_patch(src, (k // 3, k % 3), row))
    assert src.data["hatch"] == [" ", " ", "x", " ", "x", " "]
    fig = sf.heatmap_figure(src)
    cells = fig.renderers[0]
    assert cells.data_source is src and cells.glyph.hatch_pattern == "hatch"
    # hatch in white on dark cells, black on light ones (WCAG contrast: #777777
    # has 4.48 against white, 4.69 against black)
    assert sf.contrast_palette(["#000000", "#777777", "#ffffff", "#440154"]) == [
        "#ffffff",
        "#000000",
        "#000000",
        "#ffffff",
    ]
    assert cells.glyph.hatch_color.field == "value"
    (legend,) = [r for r in fig.below if type(r).__name__ == "Legend"]
    (item,) = legend.items
    assert item.label.value == sf.NOT_OK_LEGEND
    assert item.renderers[0].glyph.hatch_pattern == "x"
    hover = [t for t in fig.tools if type(t).__name__ == "HoverTool"][0]
    assert ("status", "@status") in hover.tooltips
    # the same marking from a finished Dataset
    rows = {(k // 3, k % 3): {"status": s} for k, s in enumerate(statuses)}
    ds = sweep_dataset(axes, rows)
    assert sf.heatmap_data(ds, "q_max_ratio")["hatch"] == src.data["hatch"]


def test_colour_bar_title_is_short_and_the_toolbar_above():
    """The colour bar carries the symbol and unit (the title the full name), and
    the toolbar is above the plot, where it cannot cover the bar's ticks."""
    src = sf.heatmap_source({"v_ratio": [0.5, 0.9], "lt": [0.1, 1.0]}, "q_max_ratio")
    fig = sf.heatmap_figure(src, sizing_mode="stretch_width")
    (bar,) = [r for r in fig.right if type(r).__name__ == "ColorBar"]
    assert bar.title == "Q_max / Q0 [-]"
    assert fig.title.text.startswith("maximum contact force Q_max / Q0 over")
    assert fig.toolbar_location == "above"
    assert fig.min_border_right >= sf.COLORBAR_ROOM
    for m in DEFAULT_METRICS:  # every metric of the tab: at most ~20 characters
        assert len(quantities.quantity(m).bar_label()) <= 20, m


def test_the_maxima_have_a_legend_entry():
    axes = {"v_ratio": [0.5, 0.9], "lt": [0.1, 1.0, 5.0]}
    rows = {
        (i, j): {"q_max_ratio": q, "status": "ok"}
        for (i, j), q in np.ndenumerate(np.array([[1.2, 1.5, 1.1], [2.0, 1.4, 1.3]]))
    }
    fig = sf.build_lines(
        sweep_dataset(axes, rows), "q_max_ratio", "lt", "v_ratio", maxima=True
    )
    items = {getattr(i.label, "value", None): i for i in fig.legend[0].items}
    (square,) = items[sf.MAXIMA_LEGEND].renderers  # the open squares
    assert square.glyph.marker == "square" and square.glyph.fill_color is None
    peaks = square.data_source.data
    assert peaks["x"] == [1.0, 0.1] and peaks["y"] == [1.5, 2.0]

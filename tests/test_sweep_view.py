"""The Sweeps tab without a browser: its controls, a small sweep at the dashboard
resolution filling the heatmap with the service's numbers, cancel, cell loading,
lines and CSV."""

import io
import math

import numpy as np
import pandas as pd
import pytest

from app import state
from app.dashboard import Dashboard
from app.state import CaseControls
from app.sweep_view import AXIS_DEFAULTS, SweepControls, SweepView
from cache.service import SolverService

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
    with pytest.raises(ValueError, match=r"'p': 25.0 is outside \[1, 20\]"):
        c.axes()
    c.param.update(y_start=3.0, y_end=3.0, y_n=2)
    with pytest.raises(ValueError, match="not distinct"):
        c.axes()
    with pytest.raises(ValueError):
        c.x_n = 13  # the dashboard keeps sweeps modest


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
    assert view._lines_pane.object is None and not view._lines_pane.visible
    view._view.value = "lines"
    assert view._lines_pane.visible and not view._heatmap_pane.visible
    fig = view._lines_pane.object
    assert fig.name == "fig_sweep_lines"
    assert fig.xaxis[0].axis_label == "wheel mass M [kg]"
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
    assert bar and bar[0].title == "total loss-of-contact time [ms]"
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
    assert view.state == "invalid" and view._error.visible
    assert "two different axes" in view._error.object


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
    import app.sweep_view as sv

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
    import app.sweep_view as sv

    monkeypatch.setenv("TRANSZONE_SCHEDULER", "tcp://127.0.0.1:9")
    monkeypatch.setattr(sv, "_clients", {})
    import concurrent.futures as cf

    assert isinstance(sv.executor(), cf.ThreadPoolExecutor)

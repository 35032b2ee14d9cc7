"""Parameter sweeps (cache.sweep), the prewarm grid (cache.prewarm) and their CLI.

A tiny resolution keeps each case at a few hundredths of a second; the runs are
mostly 'unsettled' (a short domain), which does not matter for the sweep logic.
"""

from __future__ import annotations

import concurrent.futures as cf
import io
import json
import os
import signal
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from app import cli
from app.cli.execution import Interrupt
from app.cli.progress import CellProgress
from cache import prewarm as prewarm_mod
from cache import service as service_mod
from cache import sweep as sweep_mod
from cache.prewarm import dashboard_case, dashboard_grid, prewarm
from cache.service import Case, SolverService
from cache.sweep import (
    DEFAULT_METRICS,
    METRICS,
    SweepError,
    case_from_json,
    check_axes,
    iter_sweep,
    load_sweep,
    sweep,
    sweep_to_file,
)
from solver import simulate as simulate_mod
from solver.params import Numerics, Transition
from solver.simulate import SOLVER_VERSION, simulate

TINY = Numerics(dx=0.2, f_max=800.0, length=14.0)
BASE = Case(transition=Transition(x_tc=6.0), numerics=TINY)
TINY_FLAGS = ["--x-tc", "6", "--length", "14", "--dx", "0.2", "--f-max", "800"]
AXES = {"lt": [0.1, 2.0, 4.0], "v-ratio": [0.5, 0.9]}


def direct(case: Case) -> dict:
    """The summary of a cell computed directly (no cache, no sweep)."""
    return simulate(case.track, case.transition, case.vehicle, case.numerics).summary


def assert_cell(ds, index: dict, summary: dict, rel=1e-12):
    cell = ds.isel(index)
    assert str(cell["status"].item()) == summary["status"]
    for m in DEFAULT_METRICS:
        if m in ds:
            assert float(cell[m]) == pytest.approx(summary[m], rel=rel, abs=1e-300), m


@pytest.fixture
def service(tmp_path):
    return SolverService(tmp_path / "cache")


@pytest.fixture
def nocache():
    return SolverService(enabled=False)


# ---------------------------------------------------------------- Dataset


def test_dataset_labelled_and_equal_to_direct(service):
    ds = sweep(BASE, AXES, executor="serial", service=service)
    assert ds["q_max_ratio"].dims == ("lt", "v_ratio")
    assert ds.sizes == {"lt": 3, "v_ratio": 2}
    assert list(ds["lt"].values) == [0.1, 2.0, 4.0]
    assert list(ds["v_ratio"].values) == [0.5, 0.9]
    assert ds["lt"].attrs["units"] == "m" and ds["lt"].attrs["long_name"]
    assert ds["v_ratio"].attrs["units"] == "1"
    assert set(DEFAULT_METRICS) <= set(ds.data_vars)
    assert {"status", "message"} <= set(ds.data_vars)
    assert ds["contact_loss_duration"].attrs["units"] == "s"
    assert ds["energy_difference"].attrs["units"] == "J"
    assert ds.attrs["solver_version"] == SOLVER_VERSION
    assert case_from_json(ds.attrs["base_case"]) == BASE
    assert ds.attrs["cells"] == 6 and ds.attrs["cancelled"] == 0
    for i, lt in enumerate(AXES["lt"]):
        for j, v in enumerate(AXES["v-ratio"]):
            s = direct(BASE.replace(lt=lt, v_ratio=v))
            assert_cell(ds, {"lt": i, "v_ratio": j}, s)
    # the service answers the same from its cache afterwards
    res = service.solve(BASE.replace(lt=2.0, v_ratio=0.9))
    assert res.summary["cache_layer"] == "result"
    assert float(ds["q_max_ratio"].sel(lt=2.0, v_ratio=0.9)) == pytest.approx(
        res.summary["q_max_ratio"], rel=1e-12
    )


def test_metric_selection_and_bad_axes():
    ds = sweep(
        BASE,
        {"mass": [500.0, 750.0]},
        metrics=["q_max_ratio", "contact_loss_events"],
        executor="serial",
        service=SolverService(enabled=False),
    )
    assert ds["q_max_ratio"].dims == ("M",)
    assert {"q_max_ratio", "contact_loss_events", "status"} <= set(ds.data_vars)
    assert "q_min_ratio" not in ds
    with pytest.raises(SweepError, match="valid names: .*v_ratio"):
        sweep(BASE, {"speed": [1.0]})
    with pytest.raises(SweepError, match="valid metrics"):
        sweep(BASE, {"p": [2.0]}, metrics=["nope"])
    with pytest.raises(SweepError, match="given twice"):
        sweep(BASE, {"M": [1.0], "mass": [2.0]})
    with pytest.raises(SweepError, match="direction"):
        sweep(BASE, {"direction": ["sideways"]})
    with pytest.raises(ValueError, match="scheduler address"):
        sweep(BASE, {"p": [2.0]}, executor="threads")


def test_check_axes_rejects_only_values_invalid_in_every_cell():
    # lt = 13 m is invalid with x_tc = 6 m but valid with x_tc = 19 m
    axes = check_axes(BASE, {"lt": [0.1, 13.0], "x-tc": [6.0, 19.0]})
    assert list(axes) == ["lt", "x_tc"]
    with pytest.raises(SweepError, match="axis 'lt': value 13.0"):
        check_axes(BASE, {"lt": [0.1, 13.0], "x_tc": [6.0, 6.4]})
    ds = sweep(
        BASE,
        {"lt": [13.0], "x_tc": [6.0]},
        executor=_NoSubmit(),
        service=SolverService(enabled=False),
    )
    assert str(ds["status"].item()).startswith("invalid: `x_tc` = 6.0 m")


def test_cache_package_imports_no_gui_library():
    code = (
        "import sys, cache.sweep, cache.prewarm; "
        "bad = [m for m in ('panel', 'bokeh') if m in sys.modules]; "
        "assert not bad, bad"
    )
    root = Path(__file__).resolve().parents[1]
    proc = subprocess.run(
        [sys.executable, "-c", code], cwd=root, capture_output=True, text=True
    )
    assert proc.returncode == 0, proc.stderr


def test_default_executor_is_a_process_pool(nocache):
    """executor=None: a local 'spawn' process pool; same numbers as in-process."""
    axes = {"lt": [0.1, 2.0], "v_ratio": [0.9]}
    ds = sweep(BASE, axes, service=nocache)
    for i, lt in enumerate(axes["lt"]):
        assert_cell(ds, {"lt": i, "v_ratio": 0}, direct(BASE.replace(lt=lt)), 1e-9)


# ---------------------------------------------------------------- streaming


def test_streaming_callback_once_per_cell(service):
    calls = []
    ds = sweep(
        BASE,
        AXES,
        executor=cf.ThreadPoolExecutor(2),
        service=service,
        on_result=lambda index, values, row: calls.append((index, values, row)),
    )
    assert len(calls) == 6
    assert sorted(c[0] for c in calls) == [(i, j) for i in range(3) for j in range(2)]
    for index, values, row in calls:
        assert values == {
            "lt": AXES["lt"][index[0]],
            "v_ratio": AXES["v-ratio"][index[1]],
        }
        assert set(METRICS) <= set(row) and {"status", "message"} <= set(row)
        assert row["status"] in ("ok", "unsettled"), row
        assert row["q_max_ratio"] == float(ds["q_max_ratio"][index])
    # the generator yields the same cells (from the cache now), each once
    items = list(iter_sweep(BASE, AXES, executor="serial", service=service))
    assert sorted(i for i, _, _ in items) == sorted(c[0] for c in calls)
    assert all(row["cache_layer"] == "result" for _, _, row in items)


class _NoSubmit(cf.Executor):
    def submit(self, fn, /, *args, **kwargs):
        raise AssertionError("a warm sweep must not submit anything")


def test_warm_sweep_needs_no_worker(service):
    cold = sweep(BASE, AXES, executor="serial", service=service)
    warm = sweep(BASE, AXES, executor=_NoSubmit(), service=service)
    for m in DEFAULT_METRICS:
        np.testing.assert_array_equal(warm[m].values, cold[m].values)
    assert (warm["status"].values == cold["status"].values).all()


# ---------------------------------------------------------------- failures


def test_failed_cells_are_recorded(service, monkeypatch):
    """An invalid value on an axis, a case the solver rejects, and an exception."""
    real_solve = SolverService.solve

    def solve(self, case, progress=None, refine=0):
        if case.vehicle.M == 123.0:
            raise RuntimeError("boom")
        return real_solve(self, case, progress)

    monkeypatch.setattr(SolverService, "solve", solve)
    axes = {"p": [0.5, 5.0], "length": [14.0, 3.0], "mass": [750.0, 123.0]}
    calls = []
    ds = sweep(
        BASE,
        axes,
        executor="serial",
        service=service,
        on_result=lambda *a: calls.append(a),
    )
    assert len(calls) == 8
    status = ds["status"]
    for length in (14.0, 3.0):
        for m in (750.0, 123.0):
            st = str(status.sel(p=0.5, length=length, M=m).item())
            assert st.startswith("invalid: `p` = 0.5")
    # the solver rejects a domain that ends inside the transition
    assert str(status.sel(p=5.0, length=3.0, M=750.0).item()).startswith(
        "invalid: `length`"
    )
    assert str(status.sel(p=5.0, length=14.0, M=123.0).item()) == (
        "error: RuntimeError: boom"
    )
    good = BASE.replace(p=5.0, length=14.0, M=750.0)
    assert_cell(ds, {"p": 1, "length": 0, "M": 0}, direct(good))
    bad = ds["q_max_ratio"].values.copy()
    bad[1, 0, 0] = np.nan
    assert np.all(np.isnan(bad))
    # p = 0.5 (4 cells) and the short domain with M = 750; M = 123 raises elsewhere
    assert ds.attrs["invalid"] == 5 and ds.attrs["error"] == 2


def test_a_task_that_dies_is_recorded(nocache, monkeypatch):
    """A task ending in a BaseException (e.g. a worker's Ctrl-C) fails its cells."""
    real = sweep_mod.run_cases

    def run_cases(config, cases):
        if any(c.transition.lt == 2.0 for c in cases):
            raise KeyboardInterrupt
        return real(config, cases)

    monkeypatch.setattr(sweep_mod, "run_cases", run_cases)
    ds = sweep(BASE, AXES, executor="serial", service=nocache)
    status = ds["status"].values
    assert (status[1] == "error: KeyboardInterrupt: ").all()
    assert not any(s.startswith("error") for s in status[[0, 2]].ravel())


def test_cancel_keeps_finished_cells_and_marks_the_rest(service):
    stop = threading.Event()
    calls = []

    def on_result(index, values, row):
        calls.append((index, row["status"]))
        stop.set()  # cancel after the first finished cell

    with cf.ThreadPoolExecutor(1) as ex:
        ds = sweep(
            BASE, AXES, executor=ex, service=service, on_result=on_result, cancel=stop
        )
    assert len(calls) == 6  # every cell reported once, cancelled ones too
    status = ds["status"].values
    done = status != "cancelled"
    assert 1 <= done.sum() < 6
    first = calls[0][0]
    assert done[first]
    lt, v = AXES["lt"][first[0]], AXES["v-ratio"][first[1]]
    assert_cell(
        ds,
        {"lt": first[0], "v_ratio": first[1]},
        direct(BASE.replace(lt=lt, v_ratio=v)),
    )
    assert np.all(np.isnan(ds["q_max_ratio"].values[~done]))
    assert ds.attrs["cancelled"] == int((~done).sum())
    # a callable works as well; nothing at all is run when it is set from the start
    ds = sweep(
        BASE,
        AXES,
        executor="serial",
        service=SolverService(enabled=False),
        cancel=lambda: True,
    )
    assert (ds["status"].values == "cancelled").all()


def test_closing_the_stream_early(nocache):
    gen = iter_sweep(BASE, AXES, executor="serial", service=nocache)
    index, values, row = next(gen)
    gen.close()
    assert row["status"] != "cancelled"


# ---------------------------------------------------------------- reuse


def test_mass_axis_reuses_the_track_response(service, monkeypatch):
    calls = []
    real = service_mod.track_response

    def counting(*args, **kwargs):
        calls.append(args[2])  # v_ratio
        return real(*args, **kwargs)

    monkeypatch.setattr(service_mod, "track_response", counting)
    masses = [300.0, 750.0, 1200.0, 2000.0]
    axes = {"v_ratio": [0.5, 0.9], "mass": masses}
    rows = []
    ds = sweep(
        BASE,
        axes,
        executor="serial",
        service=service,
        on_result=lambda *a: rows.append(a),
    )
    assert sorted(calls) == [0.5, 0.9]  # one Green's function per track
    info = service.info()
    assert info["responses"]["entries"] == 2
    assert info["results"]["entries"] == 8
    layers = [row["cache_layer"] for _, _, row in rows]
    assert layers.count(None) == 2 and layers.count("response") == 6
    for j, m in enumerate(masses):
        assert_cell(ds, {"v_ratio": 1, "M": j}, direct(BASE.replace(M=m)))
    assert len(set(ds["q_max_ratio"].values[1].tolist())) == len(masses)


def test_mass_axis_without_cache_keeps_the_response_in_memory(nocache, monkeypatch):
    calls = []
    real = simulate_mod.track_response

    def counting(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(simulate_mod, "track_response", counting)
    ds = sweep(
        BASE, {"mass": [300.0, 750.0, 1200.0]}, executor="serial", service=nocache
    )
    assert len(calls) == 1
    assert_cell(ds, {"M": 2}, direct(BASE.replace(M=1200.0)))


# ---------------------------------------------------------------- Dask


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        env={"NUMBA_NUM_THREADS": "1"},
    ) as c:
        yield c


def _worker_malloc_state():
    import cache.sweep as mod

    return "MALLOC_TRIM_THRESHOLD_" in os.environ, mod._MALLOC_TUNED


def test_distributed_local_cluster_equals_local(cluster, tmp_path):
    import distributed

    axes = {"lt": [0.1, 2.0], "mass": [500.0, 750.0, 1000.0]}
    local = sweep(BASE, axes, executor="serial", service=SolverService(enabled=False))
    # an address: a client is made (and closed) inside; the cache is shared
    shared = SolverService(tmp_path / "shared")
    remote = sweep(BASE, axes, executor=cluster.scheduler_address, service=shared)
    with distributed.Client(cluster) as client:
        again = sweep(BASE, axes, executor=client, service=SolverService(enabled=False))
        assert client.status == "running"  # a given client is left open
        # the nanny's MALLOC_TRIM_THRESHOLD_ was countered on every worker that ran
        # a task (cache.sweep._tune_malloc; its benefit: benchmarks/bench_sweep.py)
        tuned = client.run(_worker_malloc_state)
        assert any(env and done for env, done in tuned.values()), tuned
    for ds in (remote, again):
        assert ds.sizes == local.sizes
        assert (ds["status"].values == local["status"].values).all()
        for m in DEFAULT_METRICS:
            np.testing.assert_allclose(ds[m].values, local[m].values, rtol=1e-9)
    assert shared.info()["responses"]["entries"] == 2  # one per track
    assert shared.info()["results"]["entries"] == 6


def test_cli_sweep_takes_the_scheduler_from_the_environment(
    cluster, tmp_path, capsys, monkeypatch
):
    """TRANSZONE_SCHEDULER (compose.yaml sets it) sends `transzone sweep` to the
    cluster: the workers fill the shared cache with the same numbers."""
    import distributed

    monkeypatch.setenv("TRANSZONE_SCHEDULER", cluster.scheduler_address)
    out, cdir = tmp_path / "s.csv", tmp_path / "c"
    args = ["sweep", "--p", "5", *TINY_FLAGS, "--x", "lt=0.1:4:2", "--quiet"]
    with distributed.Client(cluster) as client:
        before = sum(client.run(_tasks_run).values())
        rc = cli.main([*args, "--out", str(out), "--cache-dir", str(cdir)])
        after = sum(client.run(_tasks_run).values())
    assert rc == 3, capsys.readouterr().err  # tiny domain: 'unsettled'
    assert after - before >= 1  # the cells ran on the cluster's workers
    s = direct(Case(transition=Transition(p=5.0, lt=4.0, x_tc=6.0), numerics=TINY))
    rows = out.read_text().splitlines()
    assert len(rows) == 3
    header = rows[0].split(",")
    last = dict(zip(header, rows[2].split(","), strict=True))
    assert float(last["q_max_ratio"]) == pytest.approx(s["q_max_ratio"], rel=1e-9)


def _tasks_run(dask_worker):
    return dask_worker.state.executed_count


# ---------------------------------------------------------------- files


@pytest.fixture(scope="module")
def mixed():
    """A sweep with a string axis, an invalid cell and all the metrics."""
    return sweep(
        BASE,
        {"direction": ["soft-to-stiff", "stiff-to-soft"], "p": [0.5, 3.0]},
        metrics=list(METRICS),
        executor="serial",
        service=SolverService(enabled=False),
    )


def test_netcdf_round_trip(mixed, tmp_path):
    path = tmp_path / "s.nc"
    sweep_to_file(mixed, path)
    with xr.open_dataset(path, engine="scipy") as back:
        back = back.load()
    assert list(back["direction"].values) == ["soft-to-stiff", "stiff-to-soft"]
    assert back["q_max_ratio"].dims == ("direction", "p")
    for name in mixed.data_vars:
        if mixed[name].dtype.kind == "f":
            np.testing.assert_array_equal(back[name].values, mixed[name].values)
        else:
            assert back[name].values.tolist() == mixed[name].values.tolist(), name
        assert back[name].attrs == mixed[name].attrs
    assert back["p"].attrs == mixed["p"].attrs
    assert str(back["status"].values[0, 0]).startswith("invalid: `p` = 0.5")
    assert back.attrs["base_case"] == mixed.attrs["base_case"]
    assert back.attrs["solver_version"] == SOLVER_VERSION
    assert load_sweep(path)["status"].values.tolist() == mixed["status"].values.tolist()


def test_csv_round_trip(mixed, tmp_path):
    path = tmp_path / "s.csv"
    sweep_to_file(mixed, path)
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    assert header[:2] == ["direction", "p"]
    assert header[-2:] == ["status", "message"] and "q_max_ratio" in header
    assert len(lines) == 1 + 4  # one row per cell
    back = load_sweep(path)
    assert back["q_max_ratio"].dims == ("direction", "p")
    for name in mixed.data_vars:
        if mixed[name].dtype.kind == "f":
            np.testing.assert_array_equal(back[name].values, mixed[name].values)
        else:
            assert back[name].values.tolist() == mixed[name].values.tolist(), name
    with pytest.raises(ValueError, match="suffix"):
        sweep_to_file(mixed, tmp_path / "s.txt")


# ---------------------------------------------------------------- prewarm


def test_prewarm_grid_constants():
    grid = dashboard_grid()
    assert grid.size == 8 * 9 * 5 * 2 == 720
    assert grid.axes["p"] == [1, 2, 3, 5, 7, 10, 15, 20]
    assert grid.axes["v_ratio"] == [0.1, 0.25, 0.5, 0.75, 0.9, 0.95, 1.0, 1.1, 1.2]
    assert grid.axes["lt"] == [0.1, 1, 2, 5, 10]
    assert grid.axes["direction"] == ["soft-to-stiff", "stiff-to-soft"]
    assert grid.base.vehicle.M == 750.0
    # the dashboard's default resolution (the paper's): the prewarm fills the keys
    # that the dashboard's own default case asks for
    from app.web.state import CaseControls

    assert grid.base.numerics == CaseControls().to_case().numerics
    assert (grid.base.numerics.dx, grid.base.numerics.f_max) == (0.05, 8000.0)
    paper = dashboard_grid("paper").base.numerics
    assert (paper.dx, paper.f_max) == (0.05, 8000.0)
    draft = dashboard_grid("draft").base.numerics
    assert (draft.dx, draft.f_max) == (0.1, 2000.0)
    custom = dashboard_grid({"dx": 0.2, "f_max": 1000.0}).base.numerics
    assert (custom.dx, custom.f_max) == (0.2, 1000.0)
    # a slider position is a cell of the grid (same cache key)
    cell = grid.base.replace(p=10.0, lt=5.0, v_ratio=1.1, direction="stiff-to-soft")
    assert dashboard_case(10, 1.1, 5, "stiff-to-soft") == cell


@pytest.fixture
def tiny_dashboard(monkeypatch):
    """The dashboard grid at the tiny resolution (x_tc 6 m, L 14 m)."""
    monkeypatch.setattr(prewarm_mod, "X_TC", 6.0)
    monkeypatch.setitem(prewarm_mod.RESOLUTIONS, "dashboard", TINY)


def test_prewarm_fills_the_cache(service, tiny_dashboard):
    seen = []
    counts = prewarm(
        service, executor="serial", limit=3, progress=lambda *a: seen.append(a[:2])
    )
    assert seen == [(1, 3), (2, 3), (3, 3)]
    assert counts["cases"] == 3 and counts["total"] == 720
    assert counts["computed"] == 3 and counts["cached"] == 0
    assert service.info()["results"]["entries"] == 3
    again = prewarm(service, executor="serial", limit=3)
    assert again["cached"] == 3 and again["computed"] == 0
    first = dashboard_case(p=1.0, v_ratio=0.1, lt=0.1)
    assert service.solve(first).summary["cache_layer"] == "result"
    with pytest.raises(ValueError, match="cache"):
        prewarm(SolverService(enabled=False), limit=1)


# ---------------------------------------------------------------- CLI


def test_cli_sweep_writes_netcdf(tmp_path, capsys):
    out = tmp_path / "sweep.nc"
    args = ["sweep", "--p", "5", *TINY_FLAGS, "--x", "lt=0.1:4:3", "--y"]
    args += ["v-ratio=0.5:0.9:2", "--metric", "q_max_ratio", "--out", str(out)]
    rc = cli.main([*args, "--cache-dir", str(tmp_path / "c")])
    captured = capsys.readouterr()
    assert rc == 3  # the tiny domain leaves the runs 'unsettled'
    assert "6 of 6 cells did not finish 'ok'" in captured.err
    assert "sweep [" not in captured.err  # no progress bar: not a TTY
    line = captured.out.strip()
    assert "\n" not in line
    assert "cells=6" in line and "not_ok=6" in line and str(out) in line
    with xr.open_dataset(out, engine="scipy") as ds:
        ds = ds.load()
    assert ds["q_max_ratio"].dims == ("v_ratio", "lt")  # (y, x)
    np.testing.assert_allclose(ds["lt"].values, [0.1, 2.05, 4.0])
    assert list(ds["v_ratio"].values) == [0.5, 0.9]
    assert "q_min_ratio" not in ds
    s = direct(Case(transition=Transition(p=5.0, lt=4.0, x_tc=6.0), numerics=TINY))
    assert float(ds["q_max_ratio"].sel(lt=4.0, v_ratio=0.9)) == pytest.approx(
        s["q_max_ratio"], rel=1e-9
    )
    base = json.loads(ds.attrs["base_case"])
    assert base["transition"]["x_tc"] == 6.0 and base["numerics"]["dx"] == 0.2


def test_cli_sweep_csv_progress_and_ok(tmp_path, capsys, monkeypatch):
    """A settled case ('ok', exit 0) with a progress bar on a (fake) terminal."""
    import app.cli.execution

    monkeypatch.setattr(app.cli.execution, "stderr_is_tty", lambda: True)
    out = tmp_path / "s.csv"
    flags = ["--dx", "0.1", "--f-max", "2000", "--x-tc", "6", "--length", "40"]
    rc = cli.main(
        ["sweep", *flags, "--axis", "mass=700,750", "--out", str(out), "--workers", "1"]
    )
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    assert "transzone: sweep" in captured.err and "/2 [" in captured.err
    assert "cells=2 ok=2" in captured.out
    assert len(out.read_text().splitlines()) == 3


@pytest.mark.parametrize(
    "args, words",
    [
        (["--x", "speed=1:2:3"], ["'speed'", "valid names", "v_ratio", "lt"]),
        (["--x", "lt=1:2"], ["'lt'", "START:STOP:N"]),
        (["--x", "lt=1:2:x"], ["'lt'", "whole number"]),
        (["--y", "v-ratio=0.5:1:1"], ["'v_ratio'", "N must be"]),
        (["--x", "p=0.5:2:3"], ["--x p=0.5:2:3", "`p` = 0.5", "valid range"]),
        (["--x", "mass=0:10:2"], ["--x mass=0:10:2", "`mass` = 0.0 kg", "(0, 100000]"]),
        (["--axis", "mass=1,two"], ["'M'", "'two'"]),
        (["--axis", "direction=sideways"], ["direction", "sideways"]),
        (["--x", "lt=1:2:3", "--axis", "lt=1,2"], ["'lt'", "more than once"]),
        (["--x", "lt=1:2:3", "--metric", "nope"], ["'nope'", "valid metrics"]),
        ([], ["no axis"]),
        (["--x", "lt=1:2:3", "--workers", "0"], ["--workers"]),
        (
            ["--x", "lt=1:2:3", "--workers", "2", "--scheduler", "tcp://x:1"],
            ["--workers"],
        ),
        (["--x", "lt=1:2:3", "--scheduler", "nowhere"], ["--scheduler"]),
        (["--x", "lt=1:2:3", "--out", "s.txt"], [".nc or .csv"]),
    ],
)
def test_cli_sweep_invalid_input_exits_2(tmp_path, capsys, monkeypatch, args, words):
    monkeypatch.chdir(tmp_path)
    rc = cli.main(["sweep", *args])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert err.startswith("transzone: error: ") and "Traceback" not in err
    for word in words:
        assert word in err
    assert not (tmp_path / "sweep.nc").exists()


def test_cli_cache_prewarm_limit(tmp_path, capsys, tiny_dashboard):
    cache_dir = str(tmp_path / "c")
    rc = cli.main(["cache", "prewarm", "--limit", "2", "--cache-dir", cache_dir])
    out = capsys.readouterr().out
    assert rc == 0
    assert "prewarmed 2/720 cases" in out and "computed=2" in out
    assert cli.main(["cache", "info", "--cache-dir", cache_dir]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["results"]["entries"] == 2
    rc = cli.main(
        ["cache", "prewarm", "--limit", "2", "--workers", "1", "--cache-dir", cache_dir]
    )
    assert rc == 0 and "cached=2" in capsys.readouterr().out
    assert cli.main(["cache", "prewarm", "--no-cache"]) == 2


def test_sweep_progress_bar():
    """The cell counter (tqdm): done/total, the cells not ok, and cleared at the end."""
    stream = io.StringIO()
    bar = CellProgress(stream, 4)
    bar.update({"status": "ok"})
    bar.update({"status": "unsettled"})
    bar.render()
    text = stream.getvalue()
    assert "2/4" in text and "1 not ok" in text, text
    bar.update({"status": "ok"})
    bar.update({"status": "ok"})
    bar.render()
    assert "4/4" in stream.getvalue()
    bar.close()
    assert stream.getvalue().endswith("\r"), repr(stream.getvalue()[-40:])


def test_first_ctrl_c_cancels_the_sweep(capsys):
    stop = threading.Event()
    before = signal.getsignal(signal.SIGINT)
    with Interrupt(stop):
        signal.raise_signal(signal.SIGINT)
        assert stop.is_set()
        with pytest.raises(KeyboardInterrupt):
            signal.raise_signal(signal.SIGINT)
    assert signal.getsignal(signal.SIGINT) is before
    assert "interrupted" in capsys.readouterr().err


def test_sweep_over_sprung_vehicle_fields_shares_one_track(service):
    """Sweeping the coach's body mass and secondary stiffness: one track
    response for all cells (they differ in the vehicle only), each cell the
    direct run, units on the axes, and the base case (with its sprung fields)
    round-trips through the Dataset's attributes."""
    from solver.presets import PRESETS

    base = Case(
        transition=Transition(p=3.0, lt=0.1, x_tc=6.0),
        vehicle=PRESETS["coach"].vehicle,
        numerics=Numerics(dx=0.1, f_max=2000.0, length=60.0),
    )
    axes = {"m_body": [4000.0, 8000.0], "k_secondary": [1e6, 2e6]}
    ds = sweep(base, axes, executor="serial", service=service)
    assert ds["m_body"].attrs["units"] == "kg"
    assert ds["k_secondary"].attrs["units"] == "N/m"
    assert case_from_json(ds.attrs["base_case"]) == base
    keys = {
        sweep_mod.track_group_key(base.replace(m_body=m, k_secondary=k))
        for m in axes["m_body"]
        for k in axes["k_secondary"]
    }
    assert len(keys) == 1
    for i, m in enumerate(axes["m_body"]):
        for j, k in enumerate(axes["k_secondary"]):
            s = direct(base.replace(m_body=m, k_secondary=k))
            assert_cell(ds, {"m_body": i, "k_secondary": j}, s)

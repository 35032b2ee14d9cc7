"""Refinement of 'unresolved' runs (`--refine`, `SolverService.solve(refine=)`).

The case: p = 5, 0.5 c_ph,min, 750 kg at dx 0.2 m and f_max 1 kHz, whose force
rings at 0.036 Q0 in the band next to f_max ('unresolved'); at dx 0.1 m and 2 kHz
it is 'ok'. A refined result must be exactly the run at the finer resolution,
and 'ok' must keep its claim there: Q_max/Q0 within 0.02 of a run twice finer
again (docs/status.md).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from app import cli
from cache.service import Case, SolverService
from cache.sweep import load_sweep, sweep
from solver.params import Numerics, ParameterError, Track, Transition, Vehicle

COARSE = Case(
    Track(),
    Transition(p=5.0, lt=0.1, x_tc=8.0),
    Vehicle(v_ratio=0.5, M=750.0),
    Numerics(dx=0.2, f_max=1000.0),
)
CLI_CASE = ["--p", "5", "--v-ratio", "0.5", "--x-tc", "8", "--dx", "0.2"]
CLI_CASE += ["--f-max", "1000"]


@pytest.fixture(scope="module")
def service(tmp_path_factory):
    return SolverService(directory=tmp_path_factory.mktemp("refine-cache"))


def test_numerics_refined_halves_dx_and_doubles_f_max():
    n = Numerics(dx=0.1, f_max=2000.0, length=40.0).refined()
    assert (n.dx, n.f_max, n.length, n.dt) == (0.05, 4000.0, 40.0, 1.25e-4)
    with pytest.raises(ParameterError, match="f_max"):
        Numerics(f_max=6e4).refined()


def test_an_unresolved_run_is_replaced_by_the_finer_one(service):
    base = service.solve(COARSE)
    assert base.status == "unresolved"
    assert base.summary["refinements"] == 0
    res = service.solve(COARSE, refine=2)  # one refinement is enough here
    assert res.status == "ok", res.message
    assert res.summary["refinements"] == 1
    assert (res.summary["dx"], res.summary["f_max"]) == (0.1, 2000.0)
    assert res.summary["requested"] == {"dx": 0.2, "f_max": 1000.0}
    assert "f_max" in res.summary["refined_because"]
    finer = service.solve(COARSE.replace(dx=0.1, f_max=2000.0))
    assert finer.summary["cache_hit"]  # the refinement went through the cache
    np.testing.assert_array_equal(res.Q, finer.Q)
    # 'ok' claims Q_max/Q0 within 0.02: check against a run twice finer again
    converged = service.solve(COARSE.replace(dx=0.05, f_max=4000.0))
    assert abs(res.summary["q_max_ratio"] - converged.summary["q_max_ratio"]) < 0.02
    # the coarse run was off by more than that claim allows: refining mattered
    assert abs(base.summary["q_max_ratio"] - converged.summary["q_max_ratio"]) > 0.02


def test_an_ok_run_is_not_refined(service):
    case = COARSE.replace(dx=0.1, f_max=2000.0)
    res = service.solve(case, refine=1)
    assert res.status == "ok"
    assert res.summary["refinements"] == 0 and "requested" not in res.summary


def test_refine_out_of_range_is_an_error(service):
    with pytest.raises(ValueError, match=r"refine = 4"):
        service.solve(COARSE, refine=4)


def test_sweep_refines_its_unresolved_cells(service):
    axes = {"M": [750.0, 1500.0]}
    plain = sweep(COARSE, axes, executor="serial", service=service)
    assert list(plain["status"].values) == ["unresolved", "unresolved"]
    assert "refinements" not in plain
    ds = sweep(COARSE, axes, executor="serial", service=service, refine=1)
    assert list(ds["status"].values) == ["ok", "ok"]
    assert list(ds["refinements"].values) == [1, 1]
    assert ds.attrs["refine"] == 1
    for i, m in enumerate(axes["M"]):
        direct = service.solve(COARSE.replace(M=m, dx=0.1, f_max=2000.0))
        assert ds["q_max_ratio"].values[i] == direct.summary["q_max_ratio"]


def test_cli_refine(tmp_path, capsys):
    js = tmp_path / "r.json"
    args = ["solve", *CLI_CASE, "--out", str(tmp_path / "r.csv"), "--quiet"]
    assert cli.main([*args, "--json", str(js)]) == 3
    assert cli.main([*args, "--json", str(js), "--refine", "1"]) == 0
    summary = json.loads(js.read_text())
    assert summary["refinements"] == 1 and summary["f_max"] == 2000.0
    out = tmp_path / "s.csv"
    rc = cli.main(
        ["sweep", *CLI_CASE, "--axis", "mass=750,1500", "--out", str(out)]
        + ["--refine", "1", "--workers", "1", "--quiet"]
    )
    assert rc == 0
    table = load_sweep(out)
    assert list(table["refinements"].values) == [1, 1]
    capsys.readouterr()
    assert cli.main([*args, "--refine", "4"]) == 2
    err = capsys.readouterr().err
    assert "--refine" in err and "[0, 3]" in err

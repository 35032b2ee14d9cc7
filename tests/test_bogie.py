"""A bogie through the product: `Vehicle(wheelbase=...)`, the `coach-bogie`
preset, `simulate`, the cached service, the command line's CSV and JSON.

References: the bogie model of the Python API (`suspension.bogie_model`,
`wheels.wheels_run`, itself checked against the FE peer in test_wheels.py),
closed-form natural frequencies, the static share on a homogeneous track, and
exact identities (the same numbers through every layer). Draft resolution so
that the file runs in seconds. Sign convention: w, u positive upward, Q >= 0
pushes the beam down.
"""

import csv
import functools
import json
from dataclasses import replace

import numpy as np
import pytest

from app import cli
from cache.service import Case, SolverService
from solver.params import Numerics, ParameterError, Track, Transition, Vehicle
from solver.presets import COACH_BOGIE, G, PRESETS, ROSE_COACH
from solver.simulate import resolution_level, simulate, with_mass
from solver.suspension import bogie_model, car_model, natural_frequencies, suspension
from solver.wheels import wheels_response, wheels_run

BOGIE = PRESETS["coach-bogie"].vehicle
LOW = Numerics(dx=0.1, f_max=2000.0, length=45.0)
FIG6 = Transition(p=5.0, lt=0.1, x_tc=19.0)


def test_the_preset_is_the_api_bogie_and_carries_the_coach_share():
    """coach-bogie's model is `bogie_model` with ROSE's bogie (exactly), each
    wheel's static load is the coach's one-wheel share g (m_w + m_b/2 + m_c/4),
    and the one-wheel coach is the same vehicle without its wheelbase."""
    a, b = suspension(BOGIE), bogie_model(**COACH_BOGIE)
    for name in ("mass", "stiff", "damp"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert a.offsets == (0.0, 2.5) == BOGIE.offsets
    share = ROSE_COACH["m_w"] + ROSE_COACH["m_b"] / 2 + ROSE_COACH["m_c"] / 4
    assert BOGIE.Q0 == pytest.approx(G * share, rel=1e-15)
    assert replace(BOGIE, wheelbase=0.0, I_bogie=0.0) == PRESETS["coach"].vehicle


def test_natural_frequencies_with_the_wheels_held():
    """Pitch decouples (a symmetric frame): omega^2 = 2 k_p a^2 / I_b; bounce
    and body are the 2-DOF chain of the frame 2 m_bogie on 2 k_p and the body
    2 m_body on 2 k_s, the same as the one-wheel coach's chain (1e-12)."""
    f = natural_frequencies(BOGIE)
    a = BOGIE.wheelbase / 2
    pitch = np.sqrt(2 * BOGIE.k_primary * a**2 / BOGIE.I_bogie) / (2 * np.pi)
    chain = natural_frequencies(PRESETS["coach"].vehicle)
    assert np.allclose(np.sort(f), np.sort([*chain, pitch]), rtol=1e-12)


@pytest.mark.parametrize(
    "fields, name",
    [
        ({"wheelbase": 0.2}, "wheelbase"),
        ({"wheelbase": -1.0}, "wheelbase"),
        ({"wheelbase": 11.0}, "wheelbase"),
        ({"wheelbase": 2.5, "I_bogie": 0.0}, "I_bogie"),
    ],
)
def test_bad_bogie_fields_name_the_field_and_range(fields, name):
    base = dict(
        m_bogie=1500.0, k_primary=4.8e6, c_primary=250.0, wheelbase=2.5, I_bogie=155.0
    )
    with pytest.raises(ParameterError, match=f"`{name}`") as e:
        Vehicle(**{**base, **fields})
    assert e.value.field == name


def test_a_frame_is_needed_for_two_wheels():
    with pytest.raises(ParameterError, match="`m_bogie` must be > 0 kg") as e:
        Vehicle(wheelbase=2.5, I_bogie=155.0)
    assert e.value.field == "m_bogie"


def test_simulate_runs_the_api_bogie_and_reports_every_wheel():
    """`simulate` with a bogie = `wheels_response` + `wheels_run` bit for bit;
    the leading wheel's histories are the Result's, the trailing wheel's the
    CSV's Q_2, w_2, u_2, P_2; the summary's extremes are over both wheels, its
    energy difference their sum, and each wheel's figures are its own."""
    res = simulate(Track(), FIG6, BOGIE, LOW)
    susp = suspension(BOGIE)
    resp = wheels_response(Track(), FIG6, LOW, 19.0, 45.0, res.summary["v"], (0, 2.5))
    api = wheels_run(resp, susp, BOGIE.Q0, BOGIE.C_H)
    assert np.array_equal(res.Q, api.Q[0])
    assert np.array_equal(res.wheels[0]["Q"], api.Q[1])
    cols = res.columns()
    assert list(cols)[-4:] == ["Q_2", "w_2", "u_2", "P_2"]
    assert np.array_equal(cols["u_2"], api.u[1])
    assert np.array_equal(cols["u_bogie_pitch"], api.y[:, 3])
    s = res.summary
    wheels = s["wheels"]
    assert [w["offset"] for w in wheels] == [0.0, 2.5]
    assert s["q_max_ratio"] == max(w["q_max_ratio"] for w in wheels)
    assert wheels[1]["q_max_ratio"] == api.Q[1].max() / BOGIE.Q0
    assert s["energy_difference"] == pytest.approx(
        sum(w["energy_difference"] for w in wheels), rel=1e-12
    )
    # both wheels lose contact on Fig. 6's track (test_wheels.py): the union
    assert all(w["contact_loss"] for w in wheels)
    assert s["contact_loss"][0][0] == min(w["contact_loss"][0][0] for w in wheels)


def test_homogeneous_track_every_wheel_at_its_static_share():
    """p = 1: both wheels keep Q0 after the start (0.6 % after 3 m, as the API's
    bogie in test_wheels.py); the beam's rate under each wheel (at fixed x) is
    the superposed eigenfields' -v dw/dx of both loads (Appendix A), within
    4 % of its size at the draft resolution (measured 3.0 % and 1.8 %, and 1.3 %
    for one wheel: the grid's error, 0.3 % and 0.16 % at the paper's
    resolution), so the power input
    -Q0 dw/dt is the steady state's under each wheel; and the energy difference
    is near zero (2 % of what Fig. 6's transition pours in)."""
    from solver.dispersion import eigenfield

    track = Track()
    res = simulate(track, Transition(p=1.0, x_tc=19.0), BOGIE, LOW)
    EI, k = track.EI, track.k_soft
    v = res.summary["v"]
    ef = eigenfield(v, track.rho / EI, float(track.damping(k)) / EI, k / EI, 1 / EI)
    rates = (res.w_dot_const, res.wheels[0]["w_dot_const"])
    for i, (q, d, rate) in enumerate(
        ((res.Q, 0.0, rates[0]), (res.wheels[0]["Q"], 2.5, rates[1]))
    ):
        dev = np.abs(q / BOGIE.Q0 - 1)
        after = res.x - d >= 3
        assert dev[after].max() <= 6e-3
        exact = BOGIE.Q0 * sum(
            float(ef.w_dot(dj - BOGIE.offsets[i])) for dj in BOGIE.offsets
        )
        assert np.abs(rate[after] - exact).max() <= 0.04 * abs(exact), i
    fig6 = simulate(Track(), FIG6, BOGIE, LOW)
    assert abs(res.summary["energy_difference"]) <= 0.02 * abs(
        fig6.summary["energy_difference"]
    )


def test_a_new_wheel_mass_on_a_cached_bogie_track_only_marches(tmp_path):
    """The bogie's track response is cached with its wheels' offsets: another
    wheel mass is served from the response layer (only the march) and equals
    `with_mass` of the first run; a stored result marches a new mass too."""
    svc = SolverService(directory=tmp_path)
    case = Case(transition=FIG6, vehicle=BOGIE, numerics=LOW)
    first = svc.solve(case)
    assert first.summary["cache_layer"] is None
    heavy = svc.solve(case.replace(M=1200.0))
    assert heavy.summary["cache_layer"] == "response"
    assert np.array_equal(heavy.wheels[0]["Q"], with_mass(first, 1200.0).wheels[0]["Q"])
    again = SolverService(directory=tmp_path).solve(case)
    assert again.summary["cache_layer"] == "result"
    assert np.array_equal(with_mass(again, 1200.0).Q, heavy.Q)
    # the one-wheel coach on the same track is another response
    one = svc.solve(replace(case, vehicle=PRESETS["coach"].vehicle))
    assert one.summary["cache_layer"] is None and not one.wheels
    # a stored result's field loads its wheels' response: the first run's
    times = [0.0, 0.05]
    assert np.array_equal(again.field(times)[2], first.field(times)[2])


def test_resolution_level_ignores_a_history_that_ends_swinging():
    """The band next to f_max of a slow swing that ends elsewhere than it starts
    (a vehicle still bouncing) is ~0: the mirrored transform has no jump at its
    wrap (1e-4 Q0); a real line at 0.9 f_max of 0.01 Q0 reads as 0.01 Q0 (5 %)."""
    dt, f_max, Q0 = 1 / 4000, 2000.0, 1e5
    t = np.arange(4001) * dt
    slow = Q0 * (1 + 0.07 * np.sin(2 * np.pi * 2.3 * t))
    assert resolution_level(slow, Q0, f_max, dt) <= 1e-4
    line = slow + 0.01 * Q0 * np.sin(2 * np.pi * 0.9 * f_max * t)
    assert resolution_level(line, Q0, f_max, dt) == pytest.approx(0.01, rel=0.05)


def test_cli_writes_the_trailing_wheel_and_each_wheels_summary(tmp_path, capsys):
    out, js = tmp_path / "b.csv", tmp_path / "b.json"
    args = ["solve", "--vehicle", "coach-bogie", "--dx", "0.1", "--f-max", "2000"]
    args += ["--x-tc", "19", "--length", "45", "--quiet"]
    args += ["--cache-dir", str(tmp_path / "c"), "--out", str(out), "--json", str(js)]
    rc = cli.main(args)
    text = capsys.readouterr().out
    doc = json.loads(js.read_text())
    header = out.read_text().splitlines()[0].split(",")
    assert header[:9] == ["t", "x", "Q", "w", "u", "w_dot", "u_dot", "P", "P_const"]
    assert header[-4:] == ["Q_2", "w_2", "u_2", "P_2"]
    assert "u_bogie_pitch" in header
    data = np.loadtxt(out, delimiter=",", skiprows=1)
    q2 = data[:, header.index("Q_2")]
    assert q2.max() / doc["Q0"] == pytest.approx(
        doc["wheels"][1]["q_max_ratio"], rel=1e-8
    )
    assert doc["inputs"]["vehicle"]["wheelbase"] == 2.5
    assert [w["status"] for w in doc["wheels"]][0] in ("ok", "unresolved")
    ratios = ",".join(format(w["q_max_ratio"], ".6g") for w in doc["wheels"])
    assert f"q_max_ratio_wheels={ratios}" in text
    assert rc == {"ok": 0}.get(doc["status"], 3)


CAR = PRESETS["coach-car"].vehicle


def test_the_car_preset_is_the_api_car():
    """coach-car's model is `car_model` with ROSE's coach (exactly): four
    wheels at 0, 2.5, 19.9 and 22.4 m, each carrying the coach's share."""
    a, b = suspension(CAR), car_model(**ROSE_COACH)
    for name in ("mass", "stiff", "damp"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert CAR.offsets == a.offsets == (0.0, 2.5, 19.9, 22.4)
    assert CAR.Q0 == BOGIE.Q0 and CAR.n_wheels == 4


@pytest.mark.parametrize(
    "fields, name",
    [
        ({"bogie_distance": 2.0}, "bogie_distance"),
        ({"bogie_distance": 50.0}, "bogie_distance"),
        ({"I_body": 0.0}, "I_body"),
        ({"m_body": 0.0}, "m_body"),
    ],
)
def test_bad_car_fields_name_the_field(fields, name):
    with pytest.raises(ParameterError, match=f"`{name}`") as e:
        replace(CAR, **fields)
    assert e.value.field == name


def test_simulate_runs_the_api_car_and_reports_every_wheel():
    """`simulate` with the car = `wheels_response` + `wheels_run` bit for bit
    (every pair of wheels coupled); the CSV gains Q_2 .. P_4, the summary four
    wheels, and the body's pitch its own columns."""
    low = replace(LOW, length=45.0 + 22.4)
    res = simulate(Track(), FIG6, CAR, low)
    resp = wheels_response(
        Track(), FIG6, low, 19.0, 67.4, res.summary["v"], CAR.offsets
    )
    assert len(resp.meta["pairs"]) == 16
    api = wheels_run(resp, suspension(CAR), CAR.Q0, CAR.C_H)
    assert np.array_equal(res.Q, api.Q[0])
    for i in range(1, 4):
        assert np.array_equal(res.wheels[i - 1]["Q"], api.Q[i])
    cols = list(res.columns())
    assert cols[-12:] == [f"{k}_{i}" for i in (2, 3, 4) for k in "QwuP"]
    assert {"u_body_pitch", "a_body_pitch", "u_bogie_2_pitch"} <= set(cols)
    assert [w["offset"] for w in res.summary["wheels"]] == list(CAR.offsets)


def test_bogies_far_apart_are_two_lone_bogies():
    """The limit of a long car: with I_body = (4 m_body) b^2 the body's ends move
    as two independent masses of 2 m_body (each bogie carries half the body,
    as the lone coach-bogie does), so the only coupling left is the track's.
    The leading bogie's forces then approach the lone bogie's as the bogies
    move apart: within 1e-3 Q0 at 30 m, four times closer than at 19.9 m
    (measured 3.4e-3 and 6.4e-4 Q0; 6.6e-4 at 39 m: the draft grid's floor,
    where the wheels sit differently between the nodes in the two runs; with
    ROSE's body pitch inertia instead, 2.9 % and 2.5 %: the body couples the
    bogies)."""
    gaps = []
    lone = simulate(Track(), FIG6, BOGIE, replace(LOW, length=45.0 + 30.0))
    for dist in (19.9, 30.0):
        car = replace(CAR, bogie_distance=dist, I_body=4 * CAR.m_body * (dist / 2) ** 2)
        res = simulate(Track(), FIG6, car, replace(LOW, length=45.0 + dist + 2.5))
        n = min(len(res.Q), len(lone.Q))
        gap = max(
            np.abs(res.Q[:n] - lone.Q[:n]).max(),
            np.abs(res.wheels[0]["Q"][:n] - lone.wheels[0]["Q"][:n]).max(),
        )
        gaps.append(gap / CAR.Q0)
    assert gaps[1] <= 1e-3 and gaps[1] < gaps[0] / 4


def test_a_sweep_over_the_wheelbase_gives_the_direct_runs(tmp_path, capsys):
    """`transzone sweep --axis wheelbase=...` on the bogie: each cell's
    q_max_ratio is the direct `simulate` run's with that wheelbase (1e-12)."""
    import csv

    out = tmp_path / "sw.csv"
    args = ["sweep", "--vehicle", "coach-bogie", "--dx", "0.1", "--f-max", "2000"]
    args += ["--x-tc", "19", "--length", "45", "--axis", "wheelbase=2.0,2.5"]
    args += ["--workers", "1", "--quiet", "--cache-dir", str(tmp_path / "c")]
    cli.main([*args, "--out", str(out)])
    with out.open() as fh:
        rows = list(csv.DictReader(fh))
    assert [float(r["wheelbase"]) for r in rows] == [2.0, 2.5]
    for row in rows:
        veh = replace(BOGIE, wheelbase=float(row["wheelbase"]))
        direct = simulate(Track(), FIG6, veh, LOW)
        assert float(row["q_max_ratio"]) == pytest.approx(
            direct.summary["q_max_ratio"], rel=1e-12
        )


def test_case_export_of_a_bogie_writes_both_wheels_field(tmp_path, capsys):
    """`transzone export --case --vehicle coach-bogie`: the histories (with Q_2
    .. P_2) and the summary as `solve` writes them, and case_field.csv with the
    field under both wheels: at each snapshot it is `Result.field`'s (1e-9),
    and under each wheel the march's w (1e-3 of the peak, as below); no
    warning of a missing file, no traceback."""
    out = tmp_path / "case"
    args = ["export", "--case", "--vehicle", "coach-bogie", "--dx", "0.1"]
    args += ["--f-max", "2000", "--x-tc", "19", "--length", "45", "--no-png"]
    args += ["--out", str(out), "--cache-dir", str(tmp_path / "c")]
    code = cli.main(args)
    printed = capsys.readouterr()
    assert code in (0, 3), printed.err
    assert "Traceback" not in printed.err and "case_field" not in printed.err
    with (out / "case_field.csv").open() as fh:
        rows = list(csv.reader(fh))
    table = np.array(rows[1:], dtype=float)
    times = [float(c.split("=")[1]) for c in rows[0][1:]]
    direct = simulate(Track(), FIG6, BOGIE, LOW)
    x, t_used, W = direct.field(times)
    assert np.allclose(table[:, 0], x, rtol=0, atol=1e-9)
    assert np.allclose(table[:, 1:].T, W, rtol=1e-9, atol=1e-12 * np.abs(W).max())
    # under each wheel, the beam's displacement that its march computed
    peak = np.abs(direct.w).max()
    for k, t in enumerate(t_used):
        n = int(np.rint(t / direct.summary["dt"]))
        for d, w in zip(BOGIE.offsets, (direct.w, direct.wheels[0]["w"]), strict=True):
            got = _on_path(table[:, 0], table[:, k + 1], direct.x[n] - d)
            assert abs(got - w[n]) <= 1e-3 * peak
    header = (out / "case.csv").read_text().splitlines()[0].split(",")
    assert header[-4:] == ["Q_2", "w_2", "u_2", "P_2"]
    doc = json.loads((out / "case.json").read_text())
    direct = simulate(Track(), FIG6, BOGIE, LOW)
    assert doc["wheels"][1]["q_max_ratio"] == pytest.approx(
        direct.summary["wheels"][1]["q_max_ratio"], rel=1e-12
    )


def _on_path(x, w, xi):
    """w at xi from the grid values w(x) as the march reads it under a wheel:
    linear between the nodes, less the curvature correction a (1 - a) / 2
    w'' h^2 (`kernels.gather_path`'s rule)."""
    h = x[1] - x[0]
    j = int(np.floor((xi - x[0]) / h + 1e-9))
    a = (xi - x[j]) / h
    c = j if a < 0.5 else j + 1
    return (
        (1 - a) * w[j]
        + a * w[j + 1]
        - 0.5 * a * (1 - a) * (w[c + 1] - 2 * w[c] + w[c - 1])
    )


@pytest.mark.parametrize("name", ["coach-bogie", "coach-car"])
def test_the_field_under_every_wheel_is_its_march(name):
    """`Result.field` of a bogie and a car (all wheels' sources in one set of
    banded solves, the superposed eigenfields of the dead loads) read under each
    wheel at six snapshots equals the beam's displacement the march computed
    there through the Green's-function tables (an independent route), within
    1e-3 of the peak |w| at the draft resolution (measured 3.2e-4 and 5.2e-4;
    one wheel 2.7e-4)."""
    veh = PRESETS[name].vehicle
    num = replace(LOW, length=45.0 + max(veh.offsets))
    res = simulate(Track(), FIG6, veh, num)
    idx = np.linspace(0, res.t.size - 1, 6).astype(int)
    x, t_used, W = res.field(res.t[idx])
    assert np.allclose(t_used, res.t[idx], atol=1e-12)
    peak = np.abs(res.w).max()
    marched = [res.w] + [w["w"] for w in res.wheels]
    for k, n in enumerate(idx):
        for i, d in enumerate(veh.offsets):
            got = _on_path(x, W[k], res.x[n] - d)
            assert abs(got - marched[i][n]) <= 1e-3 * peak, (k, i)


FINE = replace(LOW, dx=0.05, f_max=4000.0)


@functools.cache
def _homogeneous_bogie(num):
    return simulate(Track(), Transition(p=1.0, x_tc=19.0), BOGIE, num)


def test_a_bogie_on_a_homogeneous_track_deflects_as_two_eigenfields():
    """p = 1, the constant loads: the bogie's field is the superposition of the
    two dead loads' eigenfields (Appendix A, the continuum beam), within 1.5 %
    of its peak at the draft resolution, and the gap falls at the grid's second
    order (dx 0.1 -> 0.05 m: measured 1.03e-2 -> 2.35e-3, ratio 4.4; one wheel
    7.9e-3 -> 1.8e-3)."""
    from solver.dispersion import eigenfield

    track = Track()
    EI, k = track.EI, track.k_soft
    gaps = []
    for num in (LOW, FINE):
        res = _homogeneous_bogie(num)
        v = res.summary["v"]
        ef = eigenfield(
            v, track.rho / EI, float(track.damping(k)) / EI, k / EI, BOGIE.Q0 / EI
        )
        x, t_used, W = res.field(res.t[[res.t.size // 3, -1]], load="constant")
        gap = 0.0
        for row, t in zip(W, t_used, strict=True):
            exact = sum(ef.w(x - (v * t - d)) for d in BOGIE.offsets)
            gap = max(gap, np.abs(row - exact).max() / np.abs(exact).max())
        gaps.append(gap)
    assert gaps[0] <= 0.015
    assert gaps[0] / gaps[1] >= 3.5


def test_a_bogie_pours_in_what_the_beam_dissipates():
    """Steady state on a homogeneous track: the power both wheels put in,
    sum_i Q_i (-dw/dt)_i, equals the foundation dashpots' dissipation
    int c (dw/dt)^2 dx with dw/dt = -v dw/dx from a field snapshot (1 %, as for
    one wheel in test_validation.py; measured 7.5e-4 at dx 0.05 m, one wheel
    5.9e-3)."""
    res = _homogeneous_bogie(FINE)
    n = res.t.size // 2
    x, _, W = res.field([res.t[n]])
    w_dot = -res.summary["v"] * np.gradient(W[0], x)
    c = res.stage().c_nodes
    dissipated = np.trapezoid(c * w_dot**2, x)
    p_in = res.P[n] + res.wheels[0]["P"][n]
    assert p_in == pytest.approx(dissipated, rel=0.01)

"""The rail top's geometry (issue 15, part 2): an unevenness r(s) at rest enters
only the Hertz law, the compression under the wheel being w + r - u.

Checked against: the straight rail (bit for bit), a constant r (a rigid shift),
the quasi-static limit of a long dip at low speed (the wheel follows the rail:
Q - Q0 = M v^2 r''), the linearity of small dips, and the FE peer
(benchmarks/fe_peer.py, its own Hertz contact with the same r). Low resolution
(dx 0.1 m, f_max 2 kHz) unless marked slow. Sign convention: w, u and r positive
upward; a settlement dip has r < 0 (dip_depth > 0); Q >= 0 pushes the beam down.
"""

import json

import numpy as np
import pytest

from app import cli
from cache.service import Case, SolverService, result_key
from cache.sweep import sweep
from solver.params import (
    Numerics,
    ParameterError,
    RailGeometry,
    Track,
    Transition,
    Vehicle,
)
from solver.simulate import simulate, vehicle_run
from conftest import load_benchmark
from test_fe_peer import fe

TRACK, VEHICLE = Track(), Vehicle()
LOW = Numerics(dx=0.1, f_max=2000.0, length=40.0)
PAPER = Numerics(length=40.0)
SEPARATION = Transition(p=10.0, lt=0.1, x_tc=19.0)  # loses contact on a straight rail
HOMOGENEOUS = Transition(p=1.0, lt=0.0, x_tc=20.0)
HISTORIES = ("Q", "w", "u", "u_dot", "w_dot", "P")


def dip_curvature(rail: RailGeometry, s):
    """r''(s) [1/m] of the (1 - cos) dip, written out from its definition."""
    phase = (np.asarray(s) - rail.dip_at) / rail.dip_length
    k = 2.0 * np.pi / rail.dip_length
    return np.where(
        np.abs(phase) < 0.5, 0.5 * rail.dip_depth * k**2 * np.cos(2 * np.pi * phase), 0
    )


# ------------------------------------------------------------------ the object


def test_dip_shape_and_validation():
    rail = RailGeometry(dip_depth=0.004, dip_length=6.0, dip_at=-2.0)
    assert rail.r(-2.0) == pytest.approx(-0.004, rel=1e-15)  # the bottom: r < 0
    assert rail.r([-5.0, 1.0]) == pytest.approx([0.0, 0.0], abs=1e-19)  # its ends
    assert rail.r(-3.5) == pytest.approx(-0.002, rel=1e-12)  # half way down
    assert rail.extent() == (-5.0, 1.0)
    hump = RailGeometry(dip_depth=-0.001, dip_length=2.0)
    assert hump.r(0.0) == pytest.approx(0.001, rel=1e-15)
    assert RailGeometry().straight and RailGeometry().extent() is None
    with pytest.raises(ParameterError, match=r"`dip_depth` = 0.5 m .*\[-0.1, 0.1\]"):
        RailGeometry(dip_depth=0.5)
    with pytest.raises(ParameterError, match="`dip_length`") as err:
        RailGeometry(dip_length=0.0)
    assert err.value.field == "dip_length"
    for bad in (
        ((0, 1), (0,)),
        ((0, 0), (0, 0)),
        ((0, 1), (0, 0.2)),
        ((0, 1), (0, np.nan)),
    ):
        with pytest.raises(ParameterError) as err:
            RailGeometry(rail_profile=bad)
        assert err.value.field == "rail_profile"


def test_keys_of_the_straight_rail_are_unchanged():
    """The straight rail (any dip of depth 0) keeps the keys cases had before the
    rail geometry existed; a dip's depth, length and place each change it."""
    base = Case()
    assert "rail" not in base.canonical()
    assert result_key(Case(rail=RailGeometry(dip_length=3.0, dip_at=7.0))) == (
        result_key(base)
    )
    keys = {
        result_key(Case(rail=RailGeometry(dip_depth=d, dip_length=L, dip_at=a)))
        for d, L, a in ((1e-3, 5, 0), (2e-3, 5, 0), (1e-3, 6, 0), (1e-3, 5, 1))
    }
    assert len(keys) == 4 and result_key(base) not in keys


# ------------------------------------------------------------------ the physics


def test_zero_geometry_is_the_straight_rail_bit_for_bit():
    """A profile of zeros takes the geometry's code path (r added in the Hertz
    law) and still gives the straight rail's histories exactly, on a case that
    loses contact."""
    straight = simulate(TRACK, SEPARATION, VEHICLE, LOW)
    assert straight.summary["contact_loss"] and straight.r is None
    assert "rail" not in straight.summary and "r" not in straight.columns()
    flat = RailGeometry(rail_profile=((-5.0, 5.0), (0.0, 0.0)))
    for rail in (None, RailGeometry(), flat):
        res = vehicle_run(straight.track_response(), VEHICLE, rail=rail)
        for name in HISTORIES:
            assert np.array_equal(getattr(res, name), getattr(straight, name)), name
    assert np.array_equal(res.r, np.zeros_like(res.t))
    assert res.summary["rail"]["profile_points"] == 2


def test_a_constant_rail_height_shifts_the_wheel_only():
    """r = -2 mm everywhere: the wheel rides 2 mm lower, nothing else changes
    (measured |dQ| 3e-13 Q0, |du + 2 mm| 2e-17 m, on a case that loses contact)."""
    straight = simulate(TRACK, SEPARATION, VEHICLE, LOW)
    low = RailGeometry(rail_profile=((-5.0, 5.0), (-0.002, -0.002)))
    res = vehicle_run(straight.track_response(), VEHICLE, rail=low)
    assert np.abs(res.Q - straight.Q).max() <= 1e-9 * VEHICLE.Q0
    assert np.abs(res.u - (straight.u - 0.002)).max() <= 1e-14
    assert np.abs(res.w - straight.w).max() <= 1e-14
    assert np.allclose(
        res.summary["contact_loss"],
        straight.summary["contact_loss"],
        rtol=0,
        atol=1e-12,
    )


def test_wheel_follows_a_long_dip_quasi_statically():
    """A 20 m, 80 mm dip at 0.1 c_ph,min on a homogeneous track: the wheel
    follows the rail, Q - Q0 = M v^2 r'' / (1 - (omega/omega_n)^2), omega = 2 pi
    v/lambda and omega_n the wheel on the static track and Hertz compliances
    (62 Hz; the correction is 1.1e-3). Compared where the ringing started by
    the jump of r'' at the dip's entry has died (from 6 m into it), with the
    straight rail's run subtracted (its node-passing ripple, 3e-4 Q0): the
    residual is 2.7e-3 of the peak (bound 1 %), and its slope against M v^2 r''
    is (omega/omega_n)^2 to 0.3 % (bound 10 %)."""
    rail = RailGeometry(dip_depth=0.08, dip_length=20.0, dip_at=0.0)
    veh = Vehicle(v_ratio=0.1)
    num = Numerics(dx=0.1, f_max=2000.0, length=60.0)
    straight = simulate(TRACK, HOMOGENEOUS, veh, num)
    res = vehicle_run(straight.track_response(), veh, rail=rail)
    assert res.status == "ok"
    s = res.x - HOMOGENEOUS.x_tc
    v = res.summary["v"]
    ref = veh.M * v**2 * dip_curvature(rail, s)
    assert np.abs(ref).max() > 0.06 * veh.Q0  # the effect is well above the floor
    effect = res.Q - straight.Q
    window = (s >= -rail.dip_length / 2 + 6.0) & (s <= rail.dip_length / 2)
    resid = (effect - ref)[window]
    assert np.abs(resid).max() <= 0.01 * np.abs(ref).max()
    EI, k = TRACK.EI, TRACK.k_soft
    beta = (k / (4 * EI)) ** 0.25
    k_hertz = 1.5 * veh.C_H ** (2 / 3) * veh.Q0 ** (1 / 3)
    omega_n2 = 1.0 / (veh.M * (1 / (8 * EI * beta**3) + 1 / k_hertz))
    ratio = (2 * np.pi * v / rail.dip_length) ** 2 / omega_n2
    slope = np.polyfit(ref[window], resid, 1)[0]
    assert slope == pytest.approx(ratio, rel=0.1)


def test_small_dips_act_linearly_and_deeper_dips_push_harder():
    """The literature's trend (deeper dip, larger force), and its small-amplitude
    law: on a homogeneous track at the paper's two speeds a 3 m dip of 0.1, 0.2,
    0.4 mm changes Q by amounts proportional to the depth (the linearised Hertz
    law; measured: the 0.2 mm effect is 2 x the 0.1 mm one to 1.6 % at 0.5
    c_ph,min, 1.3 % at 0.9), and Q_max grows and min Q falls with the depth up to
    the loss of contact."""
    for v_ratio, deepest in ((0.5, 0.004), (0.9, 0.002)):
        veh = Vehicle(v_ratio=v_ratio)
        straight = simulate(TRACK, HOMOGENEOUS, veh, LOW)
        resp = straight.track_response()

        def run(depth, resp=resp, veh=veh):
            rail = RailGeometry(dip_depth=depth, dip_length=3.0, dip_at=-3.0)
            return vehicle_run(resp, veh, rail=rail)

        e1, e2 = (run(d).Q - straight.Q for d in (1e-4, 2e-4))
        assert np.abs(e1).max() > 0.01 * veh.Q0
        assert np.abs(e2 - 2 * e1).max() <= 0.05 * np.abs(e2).max()
        depths = np.linspace(0.0, deepest, 5)
        q_max = [run(d).summary["q_max_ratio"] for d in depths]
        q_min = [run(d).summary["q_min_ratio"] for d in depths]
        assert np.all(np.diff(q_max) > 0) and np.all(np.diff(q_min) <= 0)
        assert q_min[-1] == 0.0  # the deepest dip lifts the wheel off


receptance = load_benchmark("receptance")  # the linear moving-load answer


def linear_against_transzone(v_ratio, dip_length, numerics):
    """(transzone's Q_dip - Q_straight, the linearised continuum answer) [N] for
    a small dip (depth 1e-5 L^2: effects of 1-16 % Q0) 5 m before the centre of
    a homogeneous track."""
    veh = Vehicle(v_ratio=v_ratio)
    straight = simulate(TRACK, HOMOGENEOUS, veh, numerics)
    rail = RailGeometry(
        dip_depth=1e-5 * dip_length**2, dip_length=dip_length, dip_at=-5
    )
    res = vehicle_run(straight.track_response(), veh, rail=rail)
    c = TRACK.damping(TRACK.k_soft)
    lin = receptance.linear_contact_force(
        res.r,
        numerics.dt,
        res.summary["v"],
        TRACK.EI,
        TRACK.rho,
        TRACK.k_soft,
        c,
        veh.M,
        veh.Q0,
        veh.C_H,
    )
    return res.Q - straight.Q, lin


@pytest.mark.parametrize(("v_ratio", "bound"), [(0.2, 0.015), (0.5, 0.02), (0.9, 0.03)])
def test_small_dip_on_a_homogeneous_track_matches_the_exact_receptance(v_ratio, bound):
    """The whole history of a small 3 m dip's effect against the linearised
    continuum solution (benchmarks/receptance.py: the moving load's exact
    receptance by residues, the wheel and the linearised Hertz spring, in the
    frequency domain): measured 0.65 %, 0.96 %, 1.7 % of its peak at 0.2, 0.5,
    0.9 c_ph,min at the low resolution (0.05 %, 0.15 %, 0.55 % at the paper's,
    the slow test below): the finite-difference beam's error."""
    effect, lin = linear_against_transzone(v_ratio, 3.0, LOW)
    assert np.abs(lin).max() > 0.02 * VEHICLE.Q0
    assert np.abs(effect - lin).max() <= bound * np.abs(lin).max()


@pytest.mark.slow
@pytest.mark.parametrize("v_ratio", [0.2, 0.5, 0.9])
def test_small_dips_match_the_exact_receptance_at_paper_resolution(v_ratio):
    """As above at dx 0.05 m, f_max 8 kHz, for dips of 3 m and 1 m (the shorter
    excites up to ~1 kHz): within 1 % and 2 % of the peak (measured <= 0.55 %
    and <= 1.5 %, at 0.9 c_ph,min)."""
    for dip_length, bound in ((3.0, 0.01), (1.0, 0.02)):
        effect, lin = linear_against_transzone(v_ratio, dip_length, PAPER)
        assert np.abs(effect - lin).max() <= bound * np.abs(lin).max()


def vehicle_matrices(veh: Vehicle):
    """(mass, damp, stiff, contacts) of a bogie or a car as `params.Vehicle`
    describes its shares on one rail, written out here from the model's
    definition (docs/vehicles.md), not taken from `solver.suspension`: wheels
    M; frames 2 m_bogie pitching with I_bogie, a primary (k_p, c_p) over each
    wheel at +-wheelbase/2; the body 2 m_body on one secondary of 2 k_s at the
    frame's centre (a bogie), or 4 m_body pitching with I_body on two, one
    over each frame at +-bogie_distance/2 (a car). DOFs: the wheels first;
    pitch nose up (the leading end rises)."""
    a = veh.wheelbase / 2
    car = veh.bogie_distance > 0
    frames = (
        [(0.0, (0, 1))]
        if not car
        else [
            (veh.bogie_distance / 2, (0, 1)),
            (-veh.bogie_distance / 2, (2, 3)),
        ]
    )
    J = 2 * len(frames)
    n = J + 2 * len(frames) + (2 if car else 1)
    masses = [veh.M] * J
    for _ in frames:
        masses += [2 * veh.m_bogie, veh.I_bogie]
    masses += [4 * veh.m_body, veh.I_body] if car else [2 * veh.m_body]
    body = n - (2 if car else 1)
    links = []
    for f, (arm, (front, rear)) in enumerate(frames):
        z, phi = J + 2 * f, J + 2 * f + 1
        for wheel, lever in ((front, a), (rear, -a)):
            stretch = np.zeros(n)
            stretch[z], stretch[phi], stretch[wheel] = 1.0, lever, -1.0
            links.append((veh.k_primary, veh.c_primary, stretch))
        stretch = np.zeros(n)
        stretch[body], stretch[z] = 1.0, -1.0
        if car:
            stretch[body + 1] = arm
        links.append((2 * veh.k_secondary, 2 * veh.c_secondary, stretch))
    stiff = sum(k * np.outer(stretch, stretch) for k, _, stretch in links)
    damp = sum(c * np.outer(stretch, stretch) for _, c, stretch in links)
    return np.diag(masses), damp, stiff, list(range(J))


def several_wheels_against_the_receptance(name, numerics):
    """(each wheel's gap between transzone's effect of a small 3 m dip, Q_dip -
    Q_straight, and the linear continuum answer, over the largest effect;
    that largest effect / Q0) for the vehicle preset `name` at 0.9 c_ph,min
    on a homogeneous track."""
    from dataclasses import replace

    from solver.bogie import wheels_result
    from solver.presets import PRESETS

    veh = replace(PRESETS[name].vehicle, v_ratio=0.9)
    num = replace(numerics, length=numerics.length + max(veh.offsets))
    straight = simulate(TRACK, HOMOGENEOUS, veh, num)
    rail = RailGeometry(dip_depth=9e-5, dip_length=3.0, dip_at=-5.0)
    res = wheels_result(straight.stage(), veh, rail=rail)
    effects = [res.Q - straight.Q] + [
        w["Q"] - s["Q"] for w, s in zip(res.wheels, straight.wheels, strict=True)
    ]
    r = np.stack([res.r] + [w["r"] for w in res.wheels])
    mass, damp, stiff, contacts = vehicle_matrices(veh)
    lin = receptance.linear_contact_forces(
        r,
        num.dt,
        veh.offsets,
        res.summary["v"],
        TRACK.EI,
        TRACK.rho,
        TRACK.k_soft,
        TRACK.damping(TRACK.k_soft),
        mass,
        damp,
        stiff,
        contacts,
        veh.Q0,
        veh.C_H,
    )
    peak = np.abs(lin).max()
    gaps = [
        float(np.abs(e - q).max() / peak) for e, q in zip(effects, lin, strict=True)
    ]
    return gaps, peak / veh.Q0


@pytest.mark.parametrize("name", ["coach-bogie", "coach-car"])
def test_a_bogie_and_a_car_over_a_small_dip_match_the_exact_receptance(name):
    """Several wheels on a homogeneous track, linearised: a small 3 m dip under
    a bogie and a car at 0.9 c_ph,min against the linear continuum answer
    (benchmarks/receptance.py, `linear_contact_forces`: the moving frame's cross
    receptances between the wheels by residues, the vehicle's matrices written
    out independently here, the linearised Hertz springs). Each wheel meets
    the dip at its own time and its neighbours' dips through the rail (the
    trailing wheel's effect is the largest, ~9 % Q0). Every wheel's whole
    history within 5 % of the largest effect at the low resolution (measured
    1.8 % for each bogie's leading wheel, 3.7 % for its trailing one, the car's
    bogies alike; one wheel 1.7 %), the finite-difference beam's error: it
    falls with the resolution (the slow test below)."""
    gaps, peak = several_wheels_against_the_receptance(name, LOW)
    assert peak > 0.05
    assert max(gaps) <= 0.05, gaps


@pytest.mark.slow
def test_a_bogie_over_a_small_dip_converges_to_the_exact_receptance():
    """As above at the paper's resolution (dx 0.05 m, f_max 8 kHz): within 2 %
    (measured 0.55 % and 1.14 %; 0.57 % and 1.96 % at f_max 4 kHz), the gap
    three times smaller than at the low resolution."""
    gaps, _ = several_wheels_against_the_receptance("coach-bogie", PAPER)
    assert max(gaps) <= 0.02, gaps
    low, _ = several_wheels_against_the_receptance("coach-bogie", LOW)
    assert max(gaps) <= max(low) / 3


def dip_effect_on_both(direction, rail, v_ratio=0.5):
    """(transzone, FE) of the dip's effect Q_dip - Q_straight [N] over [0, 30] m
    on transzone's grid at the low resolution, and the two dip runs."""
    tr = Transition(p=5.0, lt=0.1, direction=direction, x_tc=19.0)
    veh = Vehicle(v_ratio=v_ratio)
    straight = simulate(TRACK, tr, veh, LOW)
    tz = vehicle_run(straight.track_response(), veh, rail=rail)
    h, dt = LOW.dx, LOW.dt
    on_fe = fe.fe_run(
        TRACK, tr, veh, h, dt, x_end=30.0, rail=lambda x: rail.r(x - 19.0)
    )
    off_fe = fe.fe_run(TRACK, tr, veh, h, dt, x_end=30.0)
    sel = tz.x <= 30.0
    effect_fe = np.interp(tz.x[sel], on_fe["x"], on_fe["Q"] - off_fe["Q"])
    return (tz.Q - straight.Q)[sel], effect_fe, tz, on_fe


@pytest.mark.parametrize("direction", ["soft-to-stiff", "stiff-to-soft"])
def test_dip_before_the_transition_agrees_with_the_fe_peer(direction):
    """A 1 mm, 10 m settlement ending at the transition centre, 0.5 c_ph,min: the
    effect of the dip (0.14 / 0.12 Q0 at its largest) agrees to 6 % of its size
    (measured 3.8 % and 1.9 %), Q_max/Q0 to 0.5 % (measured 0.04 %, 0.10 %) and
    the histories to 3 % of Q0 (measured 2.2 %, 0.9 %) at the low resolution;
    the paper-resolution check is the slow test below."""
    rail = RailGeometry(dip_depth=0.001, dip_length=10.0, dip_at=-5.0)
    e_tz, e_fe, tz, on_fe = dip_effect_on_both(direction, rail)
    Q0 = VEHICLE.Q0
    assert np.abs(e_tz).max() > 0.1 * Q0
    assert np.abs(e_tz - e_fe).max() <= 0.06 * np.abs(e_tz).max()
    assert tz.Q.max() == pytest.approx(on_fe["Q"].max(), rel=5e-3)
    sel = tz.x <= 30.0
    peer = np.interp(tz.x[sel], on_fe["x"], on_fe["Q"])
    assert np.abs(peer - tz.Q[sel]).max() <= 0.03 * Q0
    assert np.abs(on_fe["r"] - rail.r(on_fe["x"] - 19.0)).max() <= 1e-15


@pytest.mark.slow
@pytest.mark.parametrize("direction", ["soft-to-stiff", "stiff-to-soft"])
def test_dip_at_paper_resolution_matches_the_converged_peer(direction):
    """The tracks issue's criteria for a settlement dip, transzone at the paper's
    resolution against the FE peer at h 12.5 mm, dt 31.25 us: Q_max/Q0 within
    1 % (measured 0.006 % soft-to-stiff, 0.014 % stiff-to-soft) and the history
    within 2 % of Q0 (measured 0.13 %, 0.07 %)."""
    rail = RailGeometry(dip_depth=0.001, dip_length=10.0, dip_at=-5.0)
    tr = Transition(p=5.0, lt=0.1, direction=direction, x_tc=19.0)
    veh = Vehicle(v_ratio=0.5)
    tz = simulate(TRACK, tr, veh, PAPER, rail=rail)
    peer = fe.fe_run(
        TRACK, tr, veh, 0.0125, 3.125e-5, x_end=30.0, rail=lambda x: rail.r(x - 19.0)
    )
    assert tz.Q.max() == pytest.approx(peer["Q"].max(), rel=0.01)
    sel = tz.x <= 30.0
    q_fe = np.interp(tz.x[sel], peer["x"], peer["Q"])
    assert np.abs(q_fe - tz.Q[sel]).max() <= 0.02 * VEHICLE.Q0


# ------------------------------------------------------------------ the domain


def test_an_automatic_transition_makes_room_for_a_dip_before_it():
    """A dip 40 m before the transition centre: an automatic x_tc moves so that
    the dip starts at x = 0 (the run starts on a straight rail in its steady
    state); a given x_tc is refused, naming the dip's place and how far."""
    rail = RailGeometry(dip_depth=0.001, dip_length=4.0, dip_at=-40.0)
    auto_length = Numerics(dx=0.1, f_max=2000.0)
    res = simulate(TRACK, Transition(x_tc=None), VEHICLE, auto_length, rail=rail)
    assert res.summary["x_tc"] == pytest.approx(42.0, abs=1e-9)
    assert res.r[0] == 0.0 and res.r[res.x < 4.0].min() < -0.9e-3
    with pytest.raises(ParameterError, match=r"move `dip_at` by at least 23 m") as err:
        simulate(TRACK, Transition(x_tc=19.0), VEHICLE, LOW, rail=rail)
    assert err.value.field == "dip_at"
    profile = RailGeometry(rail_profile=((-30.0, -20.0), (0.0, -0.001)))
    with pytest.raises(ParameterError) as err:
        simulate(TRACK, Transition(x_tc=19.0), VEHICLE, LOW, rail=profile)
    assert err.value.field == "rail_profile"


def test_the_run_continues_behind_a_dip_past_the_transition():
    """A dip behind the transition: the automatic length covers it and its
    settling (the tail is measured from the dip's end), a given length that
    ends before it is refused."""
    rail = RailGeometry(dip_depth=0.001, dip_length=4.0, dip_at=30.0)
    num = Numerics(dx=0.1, f_max=2000.0)
    tr = Transition(x_tc=19.0)
    plain = simulate(TRACK, tr, Vehicle(v_ratio=0.5), num)
    res = simulate(TRACK, tr, Vehicle(v_ratio=0.5), num, rail=rail)
    end = 19.0 + 32.0  # the dip's end
    assert plain.summary["length"] < res.summary["length"]
    assert res.summary["length"] - end >= 10.0  # simulate.TAIL_MIN at least
    assert res.status == "ok"
    with pytest.raises(ParameterError, match="rail geometry") as err:
        simulate(TRACK, tr, VEHICLE, LOW, rail=rail)
    assert err.value.field == "length"


# ------------------------------------------------------------------ the product


def test_a_new_dip_on_a_known_track_costs_only_the_march(tmp_path):
    service = SolverService(tmp_path / "cache")
    base = Case(transition=Transition(x_tc=19.0), numerics=LOW)
    first = service.solve(base)
    assert first.summary["cache_layer"] is None
    dipped = Case(**{**base.__dict__, "rail": RailGeometry(dip_depth=1e-3)})
    res = service.solve(dipped)
    assert res.summary["cache_layer"] == "response"
    direct = simulate(
        dipped.track, dipped.transition, dipped.vehicle, LOW, rail=dipped.rail
    )
    assert np.array_equal(res.Q, direct.Q) and np.array_equal(res.r, direct.r)
    again = service.solve(dipped)
    assert again.summary["cache_layer"] == "result"
    assert np.array_equal(again.Q, direct.Q)


def test_sweep_over_the_dip_depth_equals_direct_runs(tmp_path):
    service = SolverService(tmp_path / "cache")
    base = Case(transition=Transition(x_tc=19.0), numerics=LOW)
    ds = sweep(base, {"dip-depth": [0.0, 0.5e-3]}, executor="serial", service=service)
    assert ds["dip_depth"].attrs["units"] == "m"
    for depth in (0.0, 0.5e-3):
        direct = simulate(
            base.track,
            base.transition,
            base.vehicle,
            LOW,
            rail=RailGeometry(dip_depth=depth),
        )
        got = float(ds["q_max_ratio"].sel(dip_depth=depth))
        assert got == pytest.approx(direct.summary["q_max_ratio"], rel=1e-12)


QUICK = ["--dx", "0.1", "--f-max", "2000", "--length", "40", "--no-cache", "--quiet"]


def test_cli_writes_the_rail_column_and_summary(tmp_path):
    out, js = tmp_path / "r.csv", tmp_path / "r.json"
    profile = tmp_path / "rail.csv"
    profile.write_text("# a measured trough\ns,r\n-6,0\n-4,-0.0005\n-2,0\n")
    args = ["solve", *QUICK, "--dip-depth", "0.001", "--dip-length", "4"]
    rc = cli.main([*args, "--rail", str(profile), "--out", str(out), "--json", str(js)])
    assert rc in (0, 3)
    header = out.read_text().splitlines()[0].split(",")
    assert header[:9] == ["t", "x", "Q", "w", "u", "w_dot", "u_dot", "P", "P_const"]
    assert header[-1] == "r"
    data = np.loadtxt(out, delimiter=",", skiprows=1)
    doc = json.loads(js.read_text())
    x, r = data[:, 1], data[:, -1]
    expected = RailGeometry(
        dip_depth=0.001, dip_length=4.0, rail_profile=((-6, -4, -2), (0, -5e-4, 0))
    ).r(x - doc["x_tc"])
    assert np.abs(r - expected).max() <= 1e-10  # x is written to 10 digits
    assert doc["rail"]["profile_points"] == 3 and doc["rail"]["extent"] == [-6, 2]
    assert doc["rail"]["r_min"] == pytest.approx(r.min(), abs=1e-12)
    assert doc["inputs"]["rail"]["rail_profile"] == str(profile)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("s,r\n0,0\n1,x\n", r"row 3, column 'r': expected a number, got 'x'"),
        ("s,r\n0,0\n1,0\n1,0\n", r"row 4, column 's': 1 m does not increase"),
        ("s,z\n0,0\n", r"row 1: no column 'r'"),
        ("s,r\n0,0\n1,5\n", r"row 3, column 'r': 5 m is outside \[-0.1, 0.1\] m"),
        ("s,r\n0,nan\n1,0\n", r"row 2, column 'r': 'nan' is not finite"),
        ("s,r\n0,0\n", r"1 data rows; it needs at least 2"),
        ("", r"is empty"),
    ],
)
def test_cli_names_the_file_row_and_column_of_a_bad_profile(
    tmp_path, capsys, text, message
):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    rc = cli.main(["solve", *QUICK, "--rail", str(path), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert rc == 2
    assert "rail profile file" in err and str(path) in err
    assert __import__("re").search(message, err), err
    assert not (tmp_path / "o").exists()


def test_cli_names_the_flag_of_a_bad_dip(tmp_path, capsys):
    out = str(tmp_path / "o.csv")
    assert cli.main(["solve", *QUICK, "--dip-depth", "0.2", "--out", out]) == 2
    assert "`--dip-depth` = 0.2 m is outside its valid range" in capsys.readouterr().err
    rc = cli.main(
        ["solve", *QUICK, "--dip-depth", "1e-3", "--dip-at", "-30", "--out", out]
    )
    assert rc == 2
    err = capsys.readouterr().err
    assert "move `--dip-at` by at least" in err and "`--x-tc`" in err

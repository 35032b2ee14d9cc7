"""Several wheels of one vehicle on the track (solver.wheels, contact.march_wheels).

References: the superposed eigenfield of all the dead loads on a homogeneous
track (analytic, Appendix A), the one-wheel run for wheels too far apart to
interact, and the vehicle's energy balance. Draft resolution (dx 0.1 m, f_max 2
kHz) so that the file runs in seconds. Sign convention: w, u positive upward,
Q >= 0 pushes the beam down.
"""

import numpy as np
import pytest
from conftest import load_benchmark

from solver.dispersion import eigenfield
from solver.params import Numerics, Track, Transition, Vehicle
from solver.presets import COACH_BOGIE, PRESETS, ROSE_COACH
from solver.simulate import speed
from solver.suspension import bogie_model, car_model
from solver.wheels import wheels_response, wheels_run

TRACK = Track()
DRAFT = Numerics(dx=0.1, f_max=2000.0)
V = speed(TRACK, Transition(), Vehicle())
C_H = Vehicle().C_H
# one rail's share of ROSE's double-deck coach (docs/vehicles.md): wheel, frame
# and its pitch inertia, half the body per bogie, primary and secondary, a
BOGIE = COACH_BOGIE  # the ROSE coach's bogie with half the car body
Q0_BOGIE = PRESETS["coach"].vehicle.Q0  # per wheel: the masses' weight


def unit_field():
    EI, k = TRACK.EI, TRACK.k_soft
    return eigenfield(V, TRACK.rho / EI, float(TRACK.damping(k)) / EI, k / EI, 1 / EI)


@pytest.mark.parametrize("offsets", [(0.0, 2.5), (0.0, 1.8, 3.6)])
def test_homogeneous_track_carries_the_superposed_eigenfield(offsets):
    """p = 1 under constant loads: every wheel's beam displacement is the sum of
    all the loads' eigenfields at its place (the cross Green's functions and the
    interior starts of the trailing wheels' initial conditions take part), within
    the one-wheel run's numerical floor at this resolution: 8e-3 of a load's own
    eigenfield (measured 6.0e-3)."""
    r = wheels_response(
        TRACK, Transition(p=1.0, x_tc=20.0), DRAFT, 20.0, 40.0, V, offsets
    )
    ef = unit_field()
    we = abs(ef.w(0.0))
    J = len(offsets)
    assert len(r.meta["pairs"]) == J * J  # all within the reach
    for i in range(J):
        w = sum(r.w_ic1[i, j] - r.C[(i, j)].sum(axis=1) for j in range(J))
        exact = sum(ef.w(offsets[j] - offsets[i]) for j in range(J))
        assert np.abs(w - exact)[r.n0 :].max() <= 8e-3 * we, i


def test_bogie_on_a_homogeneous_track_stays_at_its_static_loads():
    """p = 1: both wheels of the coach's bogie keep Q0 within the start's
    transient at this resolution (2 % over the first metre, as for one wheel,
    measured 1.35 %) and 0.6 % after 3 m (measured 0.46 %)."""
    bog = bogie_model(**BOGIE)
    r = wheels_response(
        TRACK, Transition(p=1.0, x_tc=19.0), DRAFT, 19.0, 45.0, V, bog.offsets
    )
    res = wheels_run(r, bog, Q0_BOGIE, C_H)
    for i, d in enumerate(bog.offsets):
        dev = np.abs(res.Q[i] / Q0_BOGIE - 1)
        x = res.x - d
        assert dev[(x >= 0) & (x < 1)].max() <= 0.02
        assert dev[x >= 3].max() <= 6e-3
    assert res.summary["sweeps_max"] <= 5


@pytest.mark.parametrize("kind", ["bogie", "car"])
def test_vehicle_energy_balance_with_two_contacts(kind):
    """Fig. 6's track under the coach's bogie or the whole coach (every wheel
    loses contact): the work of the contacts on the vehicle, sum_j (Q_j - Q0_j)
    u_j', equals the change of its kinetic and spring energy plus its dashpots'
    loss, by the trapezoid rule: 5e-5 of the work's absolute integral (the
    bogie: measured 1.4e-5, and 3.7e-6 at half the time step: second order)."""
    bog = bogie_model(**BOGIE) if kind == "bogie" else car_model(**ROSE_COACH)
    tr = Transition(p=5.0, lt=0.1, x_tc=19.0)
    length = 45.0 + max(bog.offsets) - 2.5 * (kind == "bogie")
    r = wheels_response(TRACK, tr, DRAFT, 19.0, length, V, bog.offsets)
    res = wheels_run(r, bog, Q0_BOGIE, C_H)
    assert all(len(loss) > 0 for loss in res.summary["contact_loss"])
    dt = res.summary["dt"]
    power = sum(
        (res.Q[j] - Q0_BOGIE) * res.y_dot[:, dof] for j, dof in enumerate(bog.contacts)
    )
    work = np.trapezoid(power, dx=dt)
    lost = np.trapezoid(bog.dissipation(res.y_dot), dx=dt)
    energy = bog.energy(res.y, res.y_dot)  # the springs' deviations from rest
    gap = work - lost - (energy[-1] - energy[0])
    assert abs(gap) <= 5e-5 * np.trapezoid(np.abs(power), dx=dt)


# --- against the FE peer with the same bogie (benchmarks/fe_peer.py) ------------


def load_peer():
    return load_benchmark("fe_peer")


CROSSINGS = {
    "soft-to-stiff": (Transition(p=5.0, lt=0.1, x_tc=19.0), 19.0),
    "stiff-to-soft": (
        Transition(p=5.0, lt=0.1, x_tc=11.0, direction="stiff-to-soft"),
        11.0,
    ),
}


def bogie_against_peer(direction, numerics, h, dt, kind="bogie"):
    """[(Q_max/Q0 peer, transzone, max |dQ|/Q0, RMS dQ/Q0) per wheel] over each
    wheel's own 0..30 m, on the leading wheel's positions of the peer; kind
    'bogie' (the coach's bogie with half its body) or 'car' (the whole coach)."""
    fe = load_peer()
    tr, x_tc = CROSSINGS[direction]
    bog = bogie_model(**BOGIE) if kind == "bogie" else car_model(**ROSE_COACH)
    # the bogie on 45 m; the car's last wheel as far into the track
    length = 45.0 if kind == "bogie" else 45.0 + max(bog.offsets)
    r = wheels_response(TRACK, tr, numerics, x_tc, length, V, bog.offsets)
    res = wheels_run(r, bog, Q0_BOGIE, C_H)
    f = fe.fe_run_vehicle(TRACK, tr, fe.rose_double_deck(kind), h, dt, x_end=30.0)
    out = []
    for j, d in enumerate(bog.offsets):
        rows = fe.wheel_rows(f, j, 0.0, 30.0)
        x, q_fe = f["x"][rows], f["Q"][rows, j]
        q_tz = np.interp(x, res.x, res.Q[j])
        own = (res.x - d >= 0.0) & (res.x - d <= 30.0)
        diff = (q_tz - q_fe) / Q0_BOGIE
        out.append(
            (
                q_fe.max() / Q0_BOGIE,
                res.Q[j][own].max() / Q0_BOGIE,
                np.abs(diff).max(),
                np.sqrt(np.mean(diff**2)),
            )
        )
    return out


# direction -> per wheel (Q_max relative, RMS in Q0) allowed at the draft
# resolution, where both methods carry their own discretisation error (the
# trailing wheel, which loses contact first, the most: measured Q_max 0.6 % and
# 3.1 %, RMS 1.9 % and 3.2 % of Q0 soft-to-stiff; 0.1 %, 0.01 % and 0.5 %,
# 0.6 % stiff-to-soft)
DRAFT_LIMITS = {
    "soft-to-stiff": ((0.02, 0.03), (0.05, 0.045)),
    "stiff-to-soft": ((0.005, 0.01), (0.005, 0.01)),
}


@pytest.mark.parametrize("direction", list(CROSSINGS))
def test_bogie_agrees_with_the_peer_at_the_draft_resolution(direction):
    """The coach's bogie over Fig. 6's track: both wheels' contact forces from
    transzone and from the FE peer (Newmark, h 0.1 m, dt 0.25 ms), at the
    resolution where each has its own ~1-5 % error (DRAFT_LIMITS)."""
    rows = bogie_against_peer(direction, DRAFT, 0.1, 2.5e-4)
    for (q_fe, q_tz, _, rms), (q_tol, rms_tol) in zip(
        rows, DRAFT_LIMITS[direction], strict=True
    ):
        assert q_tz == pytest.approx(q_fe, rel=q_tol)
        assert rms <= rms_tol


# the whole coach (4 wheels, 2 bogies 19.9 m apart, the body's bounce and
# pitch), draft resolution: per wheel (Q_max relative, RMS in Q0) allowed, as
# for the bogie (measured soft-to-stiff Q_max 0.65 / 3.10 / 0.56 / 3.12 %, RMS
# 1.9 / 3.2 / 2.4 / 3.4 % of Q0: each bogie as the lone bogie's; stiff-to-soft
# 0.15 / 0.02 / 0.14 / 0.01 %, RMS 0.51 / 0.55 / 0.46 / 0.53 %)
CAR_DRAFT_LIMITS = {
    "soft-to-stiff": ((0.02, 0.03), (0.05, 0.045), (0.02, 0.035), (0.05, 0.045)),
    "stiff-to-soft": ((0.005, 0.01),) * 4,
}


@pytest.mark.parametrize("direction", list(CAR_DRAFT_LIMITS))
def test_car_agrees_with_the_peer_at_the_draft_resolution(direction):
    """Every pair of the car's wheels is coupled, the two bogies 17.4-22.4 m
    apart too (they meet each other's waves and wake: leaving those pairs out
    moved the trailing bogie's forces by 12-17 % of Q0 against the peer): each
    of the four wheels agrees with the FE peer's car (h 0.1 m, dt 0.25 ms) as
    the lone bogie's wheels do (CAR_DRAFT_LIMITS)."""
    rows = bogie_against_peer(direction, DRAFT, 0.1, 2.5e-4, kind="car")
    for (q_fe, q_tz, _, rms), (q_tol, rms_tol) in zip(
        rows, CAR_DRAFT_LIMITS[direction], strict=True
    ):
        assert q_tz == pytest.approx(q_fe, rel=q_tol)
        assert rms <= rms_tol


@pytest.mark.slow
@pytest.mark.parametrize("direction", list(CROSSINGS))
def test_bogie_at_paper_resolution_matches_the_converged_peer(direction):
    """The vehicles issue's criteria, transzone at the paper's resolution
    against the FE peer at h 12.5 mm, dt 31.25 us: each wheel's Q_max/Q0 within
    1 % (measured 0.04 % and 0.49 % soft-to-stiff, 0.00 % and 0.04 %
    stiff-to-soft) and its history within 2 % of Q0 pointwise (measured 0.79 %
    and 1.34 %, 0.15 % and 0.12 %)."""
    rows = bogie_against_peer(direction, Numerics(), 0.0125, 3.125e-5)
    for q_fe, q_tz, worst, _ in rows:
        assert q_tz == pytest.approx(q_fe, rel=0.01)
        assert worst <= 0.02


def test_bogie_over_a_settlement_agrees_with_the_peer():
    """Both wheels of the coach's bogie meet a 1 mm, 10 m settlement before the
    stiff-to-soft transition, each at its own position (transzone's
    `wheels_run(rail=...)`, the FE peer's `fe_run_vehicle(rail=...)`): the dip's
    effect on each wheel, Q_dip - Q_straight, agrees between the two methods to
    6 % of its size at the draft resolution (measured 2.8 % leading, 3.0 %
    trailing), where their own discretisation errors cancel in the effect."""
    from solver.params import RailGeometry

    fe = load_peer()
    tr, x_tc = CROSSINGS["stiff-to-soft"]
    rail = RailGeometry(dip_depth=0.001, dip_length=10.0, dip_at=-5.0)
    bog = bogie_model(**BOGIE)
    num = Numerics(dx=0.1, f_max=2000.0)
    r = wheels_response(TRACK, tr, num, x_tc, 45.0, V, bog.offsets)
    on, off = (wheels_run(r, bog, Q0_BOGIE, C_H, rail=g) for g in (rail, None))
    peer = fe.rose_double_deck("bogie")
    runs = [
        fe.fe_run_vehicle(TRACK, tr, peer, 0.1, num.dt, x_end=30.0, rail=g)
        for g in (lambda x: rail.r(x - x_tc), None)
    ]
    worst = []
    for j in range(len(bog.offsets)):
        rows = fe.wheel_rows(runs[0], j, 0.0, 30.0)
        x = runs[0]["x"][rows]
        effect_fe = runs[0]["Q"][rows, j] - runs[1]["Q"][rows, j]
        effect_tz = np.interp(x, on.x, on.Q[j] - off.Q[j])
        scale = np.abs(effect_tz).max()
        assert scale > 0.05 * Q0_BOGIE  # the dip matters to each wheel
        worst.append(np.abs(effect_tz - effect_fe).max() / scale)
    assert max(worst) <= 0.06

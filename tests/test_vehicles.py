"""A sprung vehicle over one wheel (solver.suspension, contact.march_sprung).

References: the closed-form step of the one-mass oscillator (Eq. 21), an
independent ODE integration (scipy's DOP853) of the vehicle under a prescribed
force, the limits (vanishing sprung mass, rigid suspension, homogeneous track)
and the vehicle's energy balance. Low resolution (dx 0.1 m, f_max 2 kHz, L 40 m)
so that the file runs in seconds. Sign convention: w, u positive upward; Q >= 0
pushes the beam down and the wheel up.
"""

from dataclasses import replace

import numpy as np
import pytest
from conftest import SPRUNG
from scipy.integrate import solve_ivp

from solver.contact import march, march_sprung
from solver.params import Numerics, ParameterError, Track, Transition, Vehicle
from solver.simulate import simulate, vehicle_run
from solver.suspension import chain, natural_frequencies, suspension

TRACK = Track()
Q0 = Vehicle().Q0
LOW = Numerics(dx=0.1, f_max=2000.0, length=40.0)
FIG6 = Transition(p=5.0, lt=0.1, direction="soft-to-stiff", x_tc=19.0)


@pytest.fixture(scope="module")
def fig6():
    """The one-mass run on Fig. 6's track (its response is shared below)."""
    return simulate(TRACK, FIG6, Vehicle(), LOW)


def test_step_of_one_mass_is_eq_21():
    """The first-order-hold step of a lone wheel is the paper's Eq. (21) with Q
    linear in the step: u_n = u + dt u' + dt^2/M (Q_{n-1}/3 + Q_n/6) (less Q0)."""
    M, dt = 750.0, 6.25e-5
    Phi, g0, g1 = chain([M], [], [], ["wheel"]).step(dt)
    assert np.allclose(Phi, [[1.0, dt], [0.0, 1.0]], rtol=1e-15, atol=0)
    assert np.allclose(g0, [dt**2 / (3 * M), dt / (2 * M)], rtol=1e-14, atol=0)
    assert np.allclose(g1, [dt**2 / (6 * M), dt / (2 * M)], rtol=1e-14, atol=0)


def test_step_matches_an_independent_ode_solution():
    """The exact step against DOP853 (rtol 1e-12) for the coach's chain under a
    piecewise-linear force through 400 steps: agreement to 1e-9 of the motion."""
    s = suspension(Vehicle(**SPRUNG))
    A, b = s.first_order()
    dt, n = 2e-4, 400
    rng = np.random.default_rng(3)
    f = np.cumsum(rng.normal(0.0, 2e3, n + 1))  # a rough force history [N]
    Phi, g0, g1 = s.step(dt)
    x = np.zeros(2 * s.n)
    for i in range(n):
        x = Phi @ x + g0 * f[i] + g1 * f[i + 1]
    ref = solve_ivp(
        lambda t, z: A @ z + b * np.interp(t, dt * np.arange(n + 1), f),
        (0.0, n * dt),
        np.zeros(2 * s.n),
        method="DOP853",
        rtol=1e-12,
        atol=1e-15,
        max_step=dt / 4,
    )
    assert np.abs(x - ref.y[:, -1]).max() <= 1e-9 * np.abs(ref.y[:, -1]).max()


def test_general_march_reproduces_the_one_mass_kernel(fig6):
    """contact.march_sprung with a chain of one mass is contact.march."""
    resp = fig6.track_response()
    veh = Vehicle()
    u0 = -((veh.Q0 / veh.C_H) ** (2 / 3)) + veh.Q0 * resp.we1
    w_ic = veh.Q0 * resp.w_ic1
    a = march(resp.C, w_ic, resp.dt, veh.M, veh.Q0, veh.C_H, u0)
    b = march_sprung(resp.C, w_ic, resp.dt, suspension(veh), veh.Q0, veh.C_H, u0)
    assert np.abs(a.Q - b.Q).max() <= 1e-10 * veh.Q0
    assert np.abs(a.u - b.u).max() <= 1e-12 * np.abs(a.u).max()


def test_vanishing_sprung_mass_is_the_one_mass_oscillator(fig6):
    """A bogie of 1e-6 kg on a 1 MN/m spring carries nothing: Q within 1e-7 Q0
    (measured 2.7e-9)."""
    light = vehicle_run(fig6.track_response(), Vehicle(m_bogie=1e-6, k_primary=1e6))
    assert np.abs(light.Q - fig6.Q).max() <= 1e-7 * Q0


def test_rigid_suspension_is_the_rigid_vehicle(fig6):
    """Stiff springs: the wheel, bogie and body move as one mass M + m_bogie +
    m_body. The difference falls as the suspension's compliance 1/k (measured
    1.8e-3 Q0 at 1e12 N/m, 1.8e-4 Q0 at 1e13 N/m: the contact's own stiffness is
    ~1.5e9 N/m)."""
    resp = fig6.track_response()
    rigid = vehicle_run(resp, Vehicle(M=750.0 + 1500.0 + 6250.0))
    errs = []
    for k in (1e12, 1e13):
        veh = Vehicle(m_bogie=1500.0, k_primary=k, m_body=6250.0, k_secondary=k)
        errs.append(np.abs(vehicle_run(resp, veh).Q - rigid.Q).max() / Q0)
    assert errs[1] <= 5e-4
    assert errs[0] / errs[1] == pytest.approx(10.0, rel=0.15)  # first order in 1/k


def test_homogeneous_track_keeps_the_sprung_vehicle_steady():
    """p = 1: nothing excites the vehicle. Q stays within the numerical floor of
    a steady run (1e-3 Q0 past the first 3 m, as the one-mass test in
    tests/test_validation.py asks), within 1e-3 Q0 of the one-mass run all along
    (the same start from the analytic eigenfield), and the body's acceleration
    stays below 1e-2 m/s^2 (measured 1.05e-3, from the start's 3e-3 Q0; Fig. 6's
    transition gives it 0.18 m/s^2)."""
    r = simulate(TRACK, Transition(p=1.0, x_tc=10.0), Vehicle(**SPRUNG), LOW)
    one = vehicle_run(r.track_response(), Vehicle())
    assert np.abs(r.Q / Q0 - 1)[r.x > 3.0].max() < 1e-3
    assert np.abs(r.Q - one.Q).max() < 1e-3 * Q0
    assert r.summary["vehicle"]["acceleration_max"]["body"] < 1e-2
    assert r.status == "ok", r.message


def _energy_gap(resp, veh):
    """(work of the contact on the vehicle - its dashpots' dissipation - the
    change of its kinetic and spring energy, the work's absolute integral) [J]."""
    s = suspension(veh)
    u0 = -((Q0 / veh.C_H) ** (2 / 3)) + Q0 * resp.we1
    mr = march_sprung(resp.C, Q0 * resp.w_ic1, resp.dt, s, Q0, veh.C_H, u0)
    y, yd = mr.states[:, : s.n], mr.states[:, s.n :]
    power = (mr.Q - Q0) * yd[:, 0]
    work = np.trapezoid(power, dx=resp.dt)
    lost = np.trapezoid(s.dissipation(yd), dx=resp.dt)
    energy = s.energy(y - y[:1], yd)  # the springs' static state at the start
    return work - lost - (energy[-1] - energy[0]), np.trapezoid(
        np.abs(power), dx=resp.dt
    )


def test_vehicle_energy_balance(fig6):
    """Work of the contact on the vehicle = change of its kinetic and spring
    energy + what its dashpots dissipate. The march's step is exact for Q linear
    in a step; the balance is evaluated by the trapezoid rule, so its gap falls
    at second order in dt: measured 1.7e-4 of the work's absolute integral at
    dt = 0.25 ms, 4.0 times less at half the step."""
    veh = Vehicle(**SPRUNG)
    gap, scale = _energy_gap(fig6.track_response(), veh)
    assert abs(gap) <= 3e-4 * scale
    half = simulate(TRACK, FIG6, Vehicle(), replace(LOW, substeps=2))
    gap2, _ = _energy_gap(half.track_response(), veh)
    assert gap / gap2 == pytest.approx(4.0, rel=0.1)
    r = vehicle_run(fig6.track_response(), veh)
    assert r.summary["vehicle"]["dissipated"] > 0.0


def test_sprung_vehicle_settles_and_estimates_its_energy_tail():
    """Fig. 6 at the draft resolution with its automatic length: the coach's body
    (2.05 Hz) and bogie (10.3 Hz) still ring at L, which the settling check looks
    past (status 'ok'); the energy difference then moves as the run gets longer,
    and `energy_tail` bounds how much: every longer run stays within it."""
    veh = Vehicle(**SPRUNG)
    assert natural_frequencies(veh) == pytest.approx([2.0541, 10.2521], rel=1e-4)
    base = simulate(TRACK, FIG6, veh, Numerics(dx=0.1, f_max=2000.0))
    assert base.status == "ok", base.message
    tail = base.summary["vehicle"]["energy_tail"]
    e0 = base.summary["energy_difference"]
    for length in (150.0, 250.0):
        longer = simulate(
            TRACK, FIG6, veh, Numerics(dx=0.1, f_max=2000.0, length=length)
        )
        assert longer.summary["q_max_ratio"] == pytest.approx(
            base.summary["q_max_ratio"], abs=1e-9
        )
        assert abs(longer.summary["energy_difference"] - e0) <= tail
    assert "sprung masses still vibrate" in base.message


def test_invalid_sprung_vehicles_name_the_field():
    with pytest.raises(ParameterError, match="`k_primary` must be > 0") as e:
        Vehicle(m_bogie=1500.0)
    assert e.value.field == "k_primary"
    with pytest.raises(ParameterError, match="`m_body` = 6000.0 kg needs `m_bogie`"):
        Vehicle(m_body=6000.0, k_secondary=1e6)
    with pytest.raises(ParameterError, match=r"`c_primary` = -1.0 N s/m is outside"):
        Vehicle(m_bogie=1500.0, k_primary=1e6, c_primary=-1.0)


def test_one_mass_cache_key_is_unchanged():
    """The sprung fields join the key only when a stage has mass (results cached
    before them stay valid), and a massless stage's spring is the same physics."""
    assert set(Vehicle().canonical()) == {"C_H", "M", "Q0", "v_ratio"}
    assert Vehicle(k_primary=5e6).canonical() == Vehicle().canonical()
    assert "m_bogie" in Vehicle(m_bogie=1.0, k_primary=1.0).canonical()


def test_a_new_vehicle_on_a_cached_track_only_marches(tmp_path):
    """The track response does not depend on the vehicle: after the one-mass run,
    each preset on the same track is served from the response layer (only the
    march runs) and equals its direct run."""
    from cache.service import Case, SolverService
    from solver.presets import PRESETS

    svc = SolverService(directory=tmp_path)
    base = Case(transition=FIG6, numerics=LOW)
    first = svc.solve(base)
    assert first.summary["cache_layer"] is None
    for name in ("coach", "high-speed"):
        veh = PRESETS[name].vehicle
        res = svc.solve(Case(transition=FIG6, vehicle=veh, numerics=LOW))
        assert res.summary["cache_layer"] == "response", name
        direct = vehicle_run(first.track_response(), veh)
        assert np.array_equal(res.Q, direct.Q)
        assert np.array_equal(res.sprung["body"][1], direct.sprung["body"][1])
        again = svc.solve(Case(transition=FIG6, vehicle=veh, numerics=LOW))
        assert again.summary["cache_layer"] == "result"
        assert np.array_equal(again.sprung["body"][0], direct.sprung["body"][0])

"""The finite-element peer (benchmarks/fe_peer.py) against independent references.

Low resolution throughout (h = 0.1 m, dt = 0.25 ms unless stated), so that the file
runs in seconds. Sign convention: w and u positive upward, Q >= 0 pushes down.
The sprung vehicle (wheel, bogie, body) is checked against its steady state, its
rigid and light-mass limits (one-mass runs) and its energy balance; the rail
geometry against the straight rail and the quasi-static limit of a long dip; the
track shapes (linear changes, approach slabs, structures) and user profiles against
hand-computed foundations, the paper's transition (bit for bit), a densely sampled
sine-squared change, two single transitions (a long bridge) and the jump (lt -> 0);
the staircase ('steps') against hand-computed foundations, the linear ramp (many
steps) and the jump (one step); a damping ratio per profile sample against the
pair (bit for bit), Track.zeta (not used) and a hand-computed c(x).
"""

from types import SimpleNamespace

import numpy as np
import pytest
from conftest import SPRUNG, load_benchmark

from solver.params import Numerics, Track, Transition, Vehicle
from solver.simulate import simulate

TRACK, VEHICLE = Track(), Vehicle()
FIG6 = Transition(p=5.0, lt=0.1, direction="soft-to-stiff", x_tc=19.0)
SEPARATION = Transition(p=10.0, lt=0.1, direction="soft-to-stiff", x_tc=19.0)
LOW = Numerics(dx=0.1, f_max=2000.0, length=40.0)  # transzone at low resolution
H, DT = LOW.dx, LOW.dt  # the FE peer at the matching resolution
X_END = 30.0


fe = load_benchmark("fe_peer")


def fourier_steady_state(xi, EI, rho, k, c, v, Q0):
    """W(xi) [m] of a load Q0 moving at v on a homogeneous beam, by Fourier integral.

    W = -(Q0/2 pi) int e^{i kappa xi} / (EI kappa^4 - rho v^2 kappa^2 + k - i c v
    kappa) dkappa; the integrand's real part is even in kappa, so twice the
    trapezoid on [0, 300] 1/m (tail < 1e-7 of W) converges spectrally.
    """
    kappa = np.linspace(0.0, 300.0, 600_001)
    D = EI * kappa**4 - rho * v**2 * kappa**2 + k - 1j * c * v * kappa
    out = []
    for x in np.atleast_1d(xi):
        f = (np.exp(1j * kappa * x) / D).real
        out.append(-Q0 / np.pi * np.trapezoid(f, kappa))
    return np.array(out)


def soft_side():
    k = TRACK.k_soft
    c = 2.0 * TRACK.zeta * np.sqrt(TRACK.rho * k)
    v = VEHICLE.v_ratio * (4.0 * TRACK.EI * k / TRACK.rho**2) ** 0.25
    return TRACK.EI, TRACK.rho, k, c, v


@pytest.fixture(scope="module")
def homogeneous():
    """p = 1: the oscillator must stay in its steady state."""
    return fe.fe_run(
        TRACK, Transition(p=1.0, lt=0.1, x_tc=10.0), VEHICLE, H, DT, x_end=15.0
    )


@pytest.fixture(scope="module")
def fig6_fe():
    return fe.fe_run(TRACK, FIG6, VEHICLE, H, DT, x_end=X_END)


@pytest.fixture(scope="module")
def fig6_transzone():
    return simulate(TRACK, FIG6, VEHICLE, LOW)


@pytest.fixture(scope="module")
def separation_fe():
    return fe.fe_run(TRACK, SEPARATION, VEHICLE, H, DT, x_end=X_END)


@pytest.fixture(scope="module")
def separation_transzone():
    return simulate(TRACK, SEPARATION, VEHICLE, LOW)


def test_initial_eigenfield_matches_fourier_integral():
    """The peer's analytical steady state (its initial condition) vs a quadrature."""
    EI, rho, k, c, v = soft_side()
    xi = np.array([-3.0, -1.0, -0.2, 0.0, 0.5, 2.0])
    W = fe.steady_state(xi, EI, rho, k, c, v, VEHICLE.Q0)[0]
    ref = fourier_steady_state(xi, EI, rho, k, c, v, VEHICLE.Q0)
    # measured 6e-8 of |W(0)| (the trapezoid); the mirrored field, i.e. a wrong sign
    # of the c v term, is off by 1.1
    np.testing.assert_allclose(W, ref, rtol=0, atol=1e-6 * abs(ref[3]))


def test_homogeneous_track_keeps_steady_contact_force(homogeneous):
    q = homogeneous["Q"] / VEHICLE.Q0
    assert homogeneous["x"][0] == pytest.approx(0.0, abs=DT * homogeneous["v"])
    assert homogeneous["x"][-1] == pytest.approx(15.0, abs=DT * homogeneous["v"])
    # measured 5.2e-4 (the node-crossing ripple of the Hermite mesh, 1.4e-4 at
    # h/2, dt/2); without the run-in the start transient alone is 3.9e-3
    assert np.max(np.abs(q - 1.0)) < 1e-3


def test_homogeneous_deflection_matches_fourier_integral(homogeneous):
    """The beam under the wheel is the steady-state W(0) of the continuous model."""
    EI, rho, k, c, v = soft_side()
    w_ref = fourier_steady_state(0.0, EI, rho, k, c, v, VEHICLE.Q0)[0]
    assert homogeneous["v"] == pytest.approx(v, rel=1e-12)
    # measured 1.2e-3 at h = 0.1 m (the discrete steady state), 3.0e-4 at h/2
    assert np.max(np.abs(homogeneous["w"] / w_ref - 1.0)) < 2.5e-3
    assert w_ref < 0  # the load pushes the beam down


def test_contact_law_holds_with_contact_loss(separation_fe):
    """Q = C_H (w - u)^(3/2) when w > u; Q = 0 exactly when w <= u (Eq. 3)."""
    Q, w, u = separation_fe["Q"], separation_fe["w"], separation_fe["u"]
    on = Q > 0
    assert 0 < np.count_nonzero(~on) < on.size  # the wheel does lose contact
    np.testing.assert_allclose(
        (Q[on] / VEHICLE.C_H) ** (2.0 / 3.0), w[on] - u[on], rtol=1e-9, atol=1e-15
    )
    assert np.all(w[~on] - u[~on] <= 1e-15)
    # back in contact for good (measured: last loss at 25.4 m)
    assert np.all(on[separation_fe["x"] > 27.0])


def test_contact_loss_agrees_with_transzone(separation_fe, separation_transzone):
    """p = 10 (Section 3.3.1 of the paper): where and how long the wheel flies."""
    tz = separation_transzone
    fe_off, tz_off = separation_fe["Q"] == 0, tz.Q == 0
    step_fe = separation_fe["x"][1] - separation_fe["x"][0]
    step_tz = tz.x[1] - tz.x[0]
    # measured: first loss at 20.04 m (FE) and 19.99 m (transzone), 19.97 m for the
    # FE at h/4, dt/4; lost over 2.99 m, 3.08 m and 3.20 m of travel in total
    assert separation_fe["x"][fe_off][0] == pytest.approx(tz.x[tz_off][0], abs=0.15)
    assert fe_off.sum() * step_fe == pytest.approx(tz_off.sum() * step_tz, abs=0.3)


def test_peer_agrees_with_transzone_on_fig6(fig6_fe, fig6_transzone):
    tz, Q0 = fig6_transzone, VEHICLE.Q0
    assert fig6_fe["v"] == pytest.approx(tz.summary["v"], rel=1e-12)
    fe_max, tz_max = fig6_fe["Q"].max() / Q0, tz.Q.max() / Q0
    # measured 2.702 (FE) vs 2.673 (transzone): 1.1 %. Against the converged FE
    # value 2.658 (h = 0.0125 m, dt = 31 us) the FE run is 1.7 % high and
    # transzone 0.6 %, so their difference is bounded by about 2.3 %.
    assert fe_max == pytest.approx(tz_max, rel=0.025)
    # both put the peak just behind the transition centre (measured 19.10 m, 19.11 m)
    x_fe, x_tz = fig6_fe["x"][fig6_fe["Q"].argmax()], tz.x[tz.Q.argmax()]
    assert x_fe == pytest.approx(x_tz, abs=0.2)
    assert 19.0 < x_fe < 19.5
    # nearly lost contact in both (measured min Q/Q0 1.3e-3 and 3.2e-4)
    assert fig6_fe["Q"].min() / Q0 < 0.02
    assert tz.Q.min() / Q0 < 0.02
    # histories: measured RMS 1.09e-2 Q0 over [0, 30] m; vs the converged FE, the FE
    # run differs by 0.9e-2 and transzone by 0.85e-2 at this resolution
    rms = fe.rms_difference(fig6_fe["x"], fig6_fe["Q"], tz.x, tz.Q, Q0, 0.0, X_END)
    assert rms < 0.02


def test_peer_converges_at_second_order():
    """Halving h and dt together: Q_max/Q0 differences fall by about 2^2."""
    track, transition, vehicle = fe.fig6_case()
    levels = [(0.2 / 2**i, 5e-4 / 2**i) for i in range(4)]
    qmax = [
        fe.fe_run(track, transition, vehicle, h, dt, x_end=22.0)["Q"].max() / vehicle.Q0
        for h, dt in levels
    ]
    change = np.abs(np.diff(qmax))
    orders = np.log2(change[:-1] / change[1:])
    # measured changes 0.211, 0.035, 0.0062 and orders 2.58, 2.52: Newmark's
    # trapezoidal rule and the Hermite mesh are second order; the sampled peak of a
    # sharp event converges a bit faster before the asymptotic range
    assert np.all(np.abs(orders - 2.0) < 0.75)
    assert change[-1] < 1e-2


# --- the sprung vehicle (wheel, bogie share, body share; one contact) -------------

M_TOTAL = VEHICLE.M + SPRUNG["m_bogie"] + SPRUNG["m_body"]


def rigid(k):
    """The masses of SPRUNG joined by springs of stiffness k [N/m], no dashpots."""
    return Vehicle(
        m_bogie=SPRUNG["m_bogie"], k_primary=k, m_body=SPRUNG["m_body"], k_secondary=k
    )


def vehicle_energy(res, v):
    """Kinetic + spring energy [J] and dashpot power [W] from the returned states."""
    y, y_dot = res["vehicle_y"], res["vehicle_y_dot"]
    m = np.array([v.M, v.m_bogie, v.m_body])[: y.shape[1]]
    k = np.array([v.k_primary, v.k_secondary])[: y.shape[1] - 1]
    c = np.array([v.c_primary, v.c_secondary])[: y.shape[1] - 1]
    E = 0.5 * (y_dot**2) @ m + 0.5 * np.diff(y, axis=1) ** 2 @ k
    return E, np.diff(y_dot, axis=1) ** 2 @ c


@pytest.fixture(scope="module")
def homogeneous_sprung():
    return fe.fe_run(
        TRACK,
        Transition(p=1.0, lt=0.1, x_tc=10.0),
        Vehicle(**SPRUNG),
        H,
        DT,
        x_end=15.0,
    )


@pytest.fixture(scope="module")
def separation_sprung():
    return fe.fe_run(TRACK, SEPARATION, Vehicle(**SPRUNG), H, DT, x_end=X_END)


def test_sprung_vehicle_fields_and_invalid_body():
    v = SimpleNamespace(v_ratio=0.9, M=750.0, Q0=80e3, C_H=1.1864e11)
    assert fe.vehicle_chain(v) == ([750.0], [], [])  # no sprung fields: one mass
    v.m_bogie, v.k_primary, v.c_primary = 1500.0, 4.8e6, 2.5e4
    v.k_secondary = 1.35e6  # ignored without m_body
    assert fe.vehicle_chain(v) == ([750.0, 1500.0], [4.8e6], [2.5e4])
    v.m_bogie, v.m_body = 0.0, 6250.0
    with pytest.raises(ValueError, match="m_body.*m_bogie"):
        fe.fe_run(TRACK, FIG6, v, H, DT, x_end=X_END)


def test_sprung_vehicle_stays_in_steady_state_on_homogeneous_track(
    homogeneous_sprung,
):
    """p = 1: Q = Q0 and the vehicle at rest at the wheel's static u."""
    res = homogeneous_sprung
    assert res["n_vehicle_dof"] == 3
    q = res["Q"] / VEHICLE.Q0
    # measured 4.9e-4 (5.2e-4 for the one-mass oscillator: the same node-crossing
    # ripple at v/h = 3.7 kHz, far above the suspension's 1-15 Hz)
    assert np.max(np.abs(q - 1.0)) < 1e-3
    # the body feels a force imbalance of at most that 1e-3 Q0, so its acceleration
    # stays below 1e-3 Q0/M_total = 9.4e-3 m/s^2 (measured 2.6e-4 m/s^2)
    assert np.max(np.abs(res["a_body"])) < 1e-3 * VEHICLE.Q0 / M_TOTAL
    # wheel, bogie and body within 0.44, 0.66 and 1.0 um of the wheel's initial u
    # (-0.94 mm, the static deflection less the Hertz approach): bound 1 % of it
    u0 = res["u"][0]
    for name in ("u", "u_b", "u_c"):
        assert np.max(np.abs(res[name] - u0)) < 1e-2 * abs(u0)


def test_rigid_suspension_is_the_one_mass_oscillator_of_the_total_mass(fig6_fe):
    """k_p = k_s -> infinity, no dashpots: one mass M + m_bogie + m_body on Fig. 6.

    Newmark's average acceleration is unconditionally stable: the suspension modes
    (omega dt = 9 at 1e12 N/m) are not resolved, but, starting at rest and forced
    slowly compared with them, they only follow quasi-statically, so the difference
    is the springs' compliance 1/k against the Hertz contact's (about 4e-10 m/N
    near the peak): it falls like 1/k. Measured max |dQ|/Q0 0.22 at 1e10 N/m, 1.9e-2
    at 1e11, 1.75e-3 at 1e12, 1.7e-4 at 1e13 (RMS 2.7e-4 Q0 at 1e12).
    """
    one = fe.fe_run(TRACK, FIG6, Vehicle(M=M_TOTAL), H, DT, x_end=X_END)
    runs = {
        k: fe.fe_run(TRACK, FIG6, rigid(k), H, DT, x_end=X_END) for k in (1e11, 1e12)
    }
    err = {k: np.max(np.abs(r["Q"] - one["Q"])) / VEHICLE.Q0 for k, r in runs.items()}
    assert err[1e12] < 3e-3
    assert 7.0 < err[1e11] / err[1e12] < 14.0  # first order in 1/k (measured 10.7)
    # the heavy rigid vehicle really differs from the 750 kg wheel (Q_max 3.12 Q0
    # against 2.70 Q0, and it loses contact: min Q = 0)
    assert np.max(np.abs(one["Q"] - fig6_fe["Q"])) > 0.3 * VEHICLE.Q0
    assert one["Q"].min() == 0.0
    # the body moves with the wheel: its acceleration is the rigid (Q - Q0)/M_total
    # (max 20 m/s^2) to 0.49 % of the peak (the unresolved modes' Newmark
    # accelerations), its displacement to 0.28 um of the wheel's 1.3 mm range
    stiff = runs[1e12]
    a_rigid = (one["Q"] - VEHICLE.Q0) / M_TOTAL
    assert np.max(np.abs(stiff["a_body"] - a_rigid)) < 1e-2 * np.max(np.abs(a_rigid))
    assert np.max(np.abs(stiff["u_c"] - stiff["u"])) < 1e-6


def test_sprung_vehicle_energy_balance(separation_sprung):
    """E_kin + E_spring changes by the contact's work minus the dashpots'.

    p = 10, so the wheel also loses contact. With Newmark's own quadrature of the
    works (du (f_n + f_n+1)/2, dt c v_mid^2) the balance is an identity of the
    method for a linear system: round-off (measured 2.8e-14 of max E = 65 J; the
    work of the contact is 20 J). The trapezoidal rule on the powers differs from
    it by dt/4 sum df du' - dt/4 sum c (dv)^2, O(dt^2): measured 1.0e-5 of the
    energy exchanged (int |P_in| dt = 236 J) at dt, 2.2e-6 at dt/2 and 5.6e-7 at
    dt/4 (1.4e-6 at dt on Fig. 6, where the contact holds).
    """
    res, v = separation_sprung, Vehicle(**SPRUNG)
    assert np.any(res["Q"] == 0.0)  # the contact is lost on the way
    E, p_damp = vehicle_energy(res, v)
    scale = np.max(E)
    np.testing.assert_allclose(
        res["E_kin"] + res["E_spring"], E, rtol=0, atol=1e-12 * scale
    )
    np.testing.assert_allclose(res["P_damp"], p_damp, rtol=1e-12, atol=0)
    f, u = res["Q"] - v.Q0, res["u"]
    p_in = f * res["u_dot"]
    np.testing.assert_allclose(res["P_in"], p_in, rtol=1e-12, atol=0)

    # Newmark's quadrature, from the returned histories
    w_in = np.concatenate(([0.0], np.cumsum(np.diff(u) * 0.5 * (f[:-1] + f[1:]))))
    y_dot = res["vehicle_y_dot"]
    v_mid = np.diff(0.5 * (y_dot[:-1] + y_dot[1:]), axis=1)
    c = np.array([v.c_primary, v.c_secondary])
    w_damp = np.concatenate(([0.0], np.cumsum(DT * v_mid**2 @ c)))
    np.testing.assert_allclose(
        res["W_in"] - res["W_in"][0], w_in, rtol=0, atol=1e-12 * scale
    )
    np.testing.assert_allclose(
        res["W_damp"] - res["W_damp"][0], w_damp, rtol=0, atol=1e-12 * scale
    )
    balance = E - E[0] - (w_in - w_damp)
    assert np.max(np.abs(balance)) < 1e-10 * scale
    assert abs(w_in[-1]) > 0.1 * scale  # the balance is not trivially 0 = 0

    # trapezoidal rule on the instantaneous powers: O(dt^2), so also at dt/2
    def trapezoid_residual(r):
        E_r, p_damp_r = vehicle_energy(r, v)
        p_in_r = (r["Q"] - v.Q0) * r["u_dot"]
        residual = E_r[-1] - E_r[0] - np.trapezoid(p_in_r - p_damp_r, r["t"])
        return residual / np.trapezoid(np.abs(p_in_r), r["t"])

    half = fe.fe_run(TRACK, SEPARATION, v, H, DT / 2, x_end=X_END)
    coarse, fine = trapezoid_residual(res), trapezoid_residual(half)
    assert abs(coarse) < 3e-5
    assert abs(fine) < abs(coarse) / 3.0


def test_sprung_contact_law_holds_with_contact_loss(separation_sprung):
    """Eq. 3 with the sprung vehicle, through loss and re-contact (p = 10)."""
    Q, w, u = separation_sprung["Q"], separation_sprung["w"], separation_sprung["u"]
    on = Q > 0
    # measured: 23 steps without contact between 20.04 and 22.09 m
    assert 0 < np.count_nonzero(~on) < on.size
    np.testing.assert_allclose(
        (Q[on] / VEHICLE.C_H) ** (2.0 / 3.0), w[on] - u[on], rtol=1e-9, atol=1e-15
    )
    assert np.all(w[~on] - u[~on] <= 1e-15)
    assert np.all(on[separation_sprung["x"] > 23.0])


def test_light_bogie_is_the_one_mass_oscillator(fig6_fe):
    """m_bogie -> 0 (no body) on a moderate primary spring: the wheel alone.

    The difference is the bogie's share of the moving mass, so it falls like
    m_bogie/M: measured max |dQ|/Q0 2.64e-5 at 1e-2 kg and 2.64e-6 at 1e-3 kg
    (2.6e-4 at 0.1 kg; the same with c_primary = 2.5e4 N s/m or k_primary 1e8 N/m).
    """
    err = {}
    for m in (1e-2, 1e-3):
        light = Vehicle(m_bogie=m, k_primary=SPRUNG["k_primary"])
        res = fe.fe_run(TRACK, FIG6, light, H, DT, x_end=X_END)
        assert res["n_vehicle_dof"] == 2 and "u_c" not in res
        err[m] = np.max(np.abs(res["Q"] - fig6_fe["Q"])) / VEHICLE.Q0
    assert err[1e-3] < 1e-5
    assert 7.0 < err[1e-2] / err[1e-3] < 14.0  # first order in the mass (measured 10.0)


# --- transzone's sprung vehicle against the peer's ----------------------------------

DIRECTIONS = {
    "soft-to-stiff": Transition(p=5.0, lt=0.1, direction="soft-to-stiff", x_tc=19.0),
    "stiff-to-soft": Transition(p=5.0, lt=0.1, direction="stiff-to-soft", x_tc=11.0),
}


def sprung_effect_on_both(transition, numerics, h, dt):
    """(transzone, FE) of the sprung vehicle's effect Q_sprung - Q_one-mass [N] on
    transzone's grid over [0, X_END] m, and transzone's sprung run."""
    tz = simulate(TRACK, transition, Vehicle(**SPRUNG), numerics)
    one = simulate(TRACK, transition, Vehicle(), numerics)
    f_s = fe.fe_run(TRACK, transition, Vehicle(**SPRUNG), h, dt, x_end=X_END)
    f_1 = fe.fe_run(TRACK, transition, Vehicle(), h, dt, x_end=X_END)
    sel = tz.x <= X_END
    d_fe = np.interp(tz.x[sel], f_s["x"], f_s["Q"] - f_1["Q"])
    return (tz.Q - one.Q)[sel], d_fe, tz, f_s


@pytest.mark.parametrize("direction", list(DIRECTIONS))
def test_sprung_vehicle_effect_agrees_with_the_peer(direction):
    """At the low resolution both methods' own discretisation errors (~1 % of
    Q_max, the same for both vehicles) cancel in the difference the suspension
    makes, Q_sprung - Q_one-mass (0.19 Q0 and 0.054 Q0 at its largest): it
    agrees to 6 % of that size (measured 3.7 % soft-to-stiff, 1.2 %
    stiff-to-soft), and the body's acceleration to 2 % of its peak (measured
    0.58 % and 0.83 %)."""
    d_tz, d_fe, tz, f_s = sprung_effect_on_both(DIRECTIONS[direction], LOW, H, DT)
    scale = np.abs(d_tz).max()
    assert scale > 0.03 * VEHICLE.Q0  # the suspension matters here
    assert np.abs(d_tz - d_fe).max() <= 0.06 * scale
    sel = tz.x <= X_END
    a_tz = tz.sprung["body"][1][sel]
    a_fe = np.interp(tz.x[sel], f_s["x"], f_s["a_body"])
    assert np.abs(a_tz - a_fe).max() <= 0.02 * np.abs(a_tz).max()


@pytest.mark.slow
@pytest.mark.parametrize("direction", list(DIRECTIONS))
def test_sprung_vehicle_at_paper_resolution_matches_the_converged_peer(direction):
    """transzone at the paper's resolution against the FE peer at h = 12.5 mm,
    dt = 31.25 us (Q_max/Q0 converged there to ~1e-3, README): the speed issue's
    1 % of Q_max/Q0 and 2 % of Q0 pointwise, asserted at half of each (measured
    0.094 % and 0.36 % Q0 soft-to-stiff, 0.018 % and 0.12 % Q0 stiff-to-soft)."""
    tr = DIRECTIONS[direction]
    tz = simulate(TRACK, tr, Vehicle(**SPRUNG), Numerics(length=40.0))
    f_s = fe.fe_run(TRACK, tr, Vehicle(**SPRUNG), 0.0125, 3.125e-5, x_end=X_END)
    Q0 = VEHICLE.Q0
    assert tz.Q.max() / Q0 == pytest.approx(f_s["Q"].max() / Q0, rel=5e-3)
    sel = tz.x <= X_END
    peer = np.interp(tz.x[sel], f_s["x"], f_s["Q"])
    assert np.abs(peer - tz.Q[sel]).max() <= 1e-2 * Q0


# --- several contact points: a bogie, a car (the ROSE double-deck coach) ------------

ROSE = fe.ROSE_DOUBLE_DECK
Q0_ROSE = 9.81 * (25000.0 / 4 + 3000.0 / 2 + 1500.0)  # 90742.5 N per wheel
HOMOGENEOUS = Transition(p=1.0, lt=0.1, x_tc=10.0)


def car_energy(y, y_dot, p=ROSE):
    """(kinetic + spring energy [J], dashpot power [W]) of the 10-DOF car, written
    out from its picture, not from the builder's matrices: y = (u0..u3, z_b1, th_b1,
    z_b2, th_b2, z_c, th_c), pitch nose-up, wheels 0, 1 on the leading bogie (ahead
    of and behind its centre), 2, 3 on the trailing one."""
    a, b = p["a"], p["b"]

    def pieces(q):
        u, zb, thb, zc, thc = q[:, :4], q[:, [4, 6]], q[:, [5, 7]], q[:, 8], q[:, 9]
        ends = np.stack(
            [zb[:, 0] + a * thb[:, 0], zb[:, 0] - a * thb[:, 0]]
            + [zb[:, 1] + a * thb[:, 1], zb[:, 1] - a * thb[:, 1]],
            axis=1,
        )
        secondary = np.stack([zc + b * thc - zb[:, 0], zc - b * thc - zb[:, 1]], 1)
        return u, zb, thb, zc, thc, ends - u, secondary

    u, zb, thb, zc, thc, prim, sec = pieces(y)
    ud, zbd, thbd, zcd, thcd, primd, secd = pieces(y_dot)
    kinetic = 0.5 * (
        p["m_w"] * (ud**2).sum(1)
        + p["m_b"] * (zbd**2).sum(1)
        + p["I_b"] * (thbd**2).sum(1)
        + p["m_c"] * zcd**2
        + p["I_c"] * thcd**2
    )
    spring = 0.5 * (p["k_p"] * (prim**2).sum(1) + p["k_s"] * (sec**2).sum(1))
    damp = p["c_p"] * (primd**2).sum(1) + p["c_s"] * (secd**2).sum(1)
    return kinetic + spring, damp


@pytest.fixture(scope="module")
def car_separation():
    """The ROSE car on p = 10: every wheel loses contact on the way."""
    car = fe.rose_double_deck("car")
    return fe.fe_run_vehicle(TRACK, SEPARATION, car, H, DT, x_end=X_END)


@pytest.fixture(scope="module")
def car_homogeneous():
    car = fe.rose_double_deck("car")
    return fe.fe_run_vehicle(TRACK, HOMOGENEOUS, car, H, DT, x_end=15.0)


def test_vehicle_builders():
    """The ROSE coach as a bogie (5 DOFs) and a car (10 DOFs): the given parameters,
    the static loads, the offsets, symmetric matrices whose null spaces are the
    unstrained states (bogie: its rigid bounce and pitch; car: the body's bounce and
    pitch and each bogie's pitch), and K against the written-out spring energy."""
    car, bogie = fe.rose_double_deck("car"), fe.rose_double_deck("bogie")
    assert car.n_dof == 10 and car.n_wheels == 4 and car.contact_dofs == (0, 1, 2, 3)
    assert bogie.n_dof == 5 and bogie.n_wheels == 2 and bogie.contact_dofs == (0, 1)
    np.testing.assert_allclose(car.offsets, [0.0, 2.5, 19.9, 22.4], rtol=1e-15)
    np.testing.assert_allclose(bogie.offsets, [0.0, 2.5], rtol=1e-15)
    np.testing.assert_allclose(car.Q0, Q0_ROSE, rtol=1e-14)
    np.testing.assert_allclose(bogie.Q0, Q0_ROSE, rtol=1e-14)
    assert Q0_ROSE == pytest.approx(90742.5, rel=1e-14)
    np.testing.assert_array_equal(
        np.diag(car.mass), [1500.0] * 4 + [3000.0, 155.0] * 2 + [25000.0, 64.4e3]
    )
    np.testing.assert_array_equal(
        np.diag(bogie.mass), [1500.0, 1500.0, 3000.0, 155.0, 12500.0]
    )
    for model, n_free in ((car, 4), (bogie, 2)):
        for mat in (model.stiffness, model.damping):
            np.testing.assert_array_equal(mat, mat.T)
            assert np.all(np.linalg.eigvalsh(mat) > -1e-9 * np.abs(mat).max())
        null = fe.sla.null_space(model.stiffness / np.abs(model.stiffness).max())
        assert null.shape[1] == n_free
    # the car's K and C against the spring energy and dashpot power written out
    rng = np.random.default_rng(0)
    y, y_dot = rng.normal(size=(5, 10)), rng.normal(size=(5, 10))
    E, p_damp = car_energy(y, y_dot)
    E_mat = 0.5 * np.einsum("ti,ij,tj->t", y_dot, car.mass, y_dot)
    E_mat += 0.5 * np.einsum("ti,ij,tj->t", y, car.stiffness, y)
    np.testing.assert_allclose(E_mat, E, rtol=1e-13)
    p_mat = np.einsum("ti,ij,tj->t", y_dot, car.damping, y_dot)
    np.testing.assert_allclose(p_mat, p_damp, rtol=1e-13)
    # the static state: unstrained, with the wheels at the given heights
    u = np.array([-1.2e-3, -0.8e-3, -1.1e-3, -0.9e-3])
    y0 = car.static_state(u)
    np.testing.assert_allclose(y0[:4], u, rtol=1e-12)
    assert np.abs(car.stiffness @ y0).max() < 1e-9 * car.stiffness.max() * 1e-3
    # the rigid bogie: its wheels are not DOFs
    rigid = fe.rigid_bogie_model(m=18500.0, inertia=4842.5, a=1.25, Q0=Q0_ROSE)
    assert rigid.contact_dofs is None
    np.testing.assert_allclose(rigid.static_state(u[:2]), [-1e-3, -0.16e-3], rtol=1e-12)
    with pytest.raises(ValueError, match="b = .* must exceed a"):
        fe.rose_double_deck("car", b=1.0)


def test_one_wheel_model_reproduces_fe_run(fig6_fe):
    """The general path with J = 1 (the chain as a `VehicleModel`, the coupled Newton
    on the penetration) against `fe_run` (its scalar Newton on Q), both vehicles:
    measured max |dQ|/Q0 8.7e-13 (sprung) and 2.8e-13 (one mass), |du| 3e-16 m."""
    for vehicle, ref in (
        (Vehicle(**SPRUNG), fe.fe_run(TRACK, FIG6, Vehicle(**SPRUNG), H, DT, x_end=30)),
        (VEHICLE, fig6_fe),
    ):
        res = fe.fe_run_vehicle(
            TRACK, FIG6, fe.chain_model(vehicle), H, DT, x_end=X_END, run_in=fe.RUN_IN
        )
        assert res["Q"].shape == (ref["Q"].size, 1)
        np.testing.assert_allclose(res["x"], ref["x"], rtol=0, atol=1e-9)
        assert np.max(np.abs(res["Q"][:, 0] - ref["Q"])) < 1e-10 * vehicle.Q0
        assert np.max(np.abs(res["u"][:, 0] - ref["u"])) < 1e-15
        np.testing.assert_allclose(res["a_body"], ref["a_body"], rtol=0, atol=1e-8)


def test_far_apart_decoupled_wheels_are_each_the_single_wheel_run():
    """Superposition: a car with its wheels 50 m apart (2a = 50 m, 2b = 100 m), its
    suspension decoupled (each bogie a dumbbell, I_b = m_b a^2, so that each end
    carries m_b/2 alone; a car body of 1 g, I_c = m_c b^2), is four independent
    chains (wheel m_w, primary, m_b/2). Each wheel's Q history is compared with the
    sprung-chain run (`fe_run`) of that wheel started where it starts (shifted by
    d_j, on the same mesh nodes), over its own stretch [0, 30] m of Fig. 6's track
    (where the chain loses contact; its peak is 2.90 Q0). Measured max |dQ|/Q0:
    7.4e-6 for the leading wheel, 1.26e-4, 2.13e-4 and 1.60e-4 for the others, the
    same to 1e-9 Q0 with a body of 0.1 g: the peer's numerical coupling through the
    beam's weakly damped high-frequency waves (12 times less at h/2, see the slow
    test), below its node-crossing floor of 5e-4 Q0. Before x = 0, while the
    leading wheel's transition event's waves pass, it reaches 1.3e-3 Q0."""
    a, b = 25.0, 50.0
    p = dict(ROSE, I_b=ROSE["m_b"] * a**2, m_c=1e-3, I_c=1e-3 * b**2, a=a, b=b)
    car = fe.car_model(**p, Q0=Q0_ROSE)
    res = fe.fe_run_vehicle(TRACK, FIG6, car, H, DT, x_end=X_END, run_in=fe.RUN_IN)
    chain = Vehicle(
        M=ROSE["m_w"],
        m_bogie=ROSE["m_b"] / 2,
        k_primary=ROSE["k_p"],
        c_primary=ROSE["c_p"],
        Q0=Q0_ROSE,
    )
    err = []
    for j, d in enumerate(car.offsets):
        single = fe.fe_run(TRACK, FIG6, chain, H, DT, x_end=X_END, x_report=(-d, None))
        n = single["Q"].size
        np.testing.assert_allclose(res["x_wheels"][:n, j], single["x"], atol=1e-9)
        own = single["x"] >= 0.0
        assert np.array_equal(own, fe.wheel_rows(res, j, 0.0, X_END)[:n])
        err.append(np.max(np.abs(res["Q"][:n, j] - single["Q"])[own]) / Q0_ROSE)
        if j == 0:
            assert np.any(single["Q"][own] == 0.0)  # the chain loses contact
            assert single["Q"].max() > 2.5 * Q0_ROSE
    assert err[0] < 2e-5
    assert max(err) < 4e-4


def test_rigid_suspension_is_the_rigid_bogie():
    """k_p = k_s -> infinity, no dashpots: the ROSE bogie moves as one rigid body
    (bounce and pitch). Reference: `rigid_bogie_model`, assembled on its own (mass
    2 m_w + m_b + m_c = 18 500 kg, pitch inertia I_b + 2 m_w a^2 = 4842.5 kg m^2,
    wheels at z +- a th), on the same FE track. The difference is the springs'
    compliance: measured max |dQ|/Q0 0.58, 5.4e-2, 5.4e-3, 5.4e-4 at 1e10 ... 1e13
    N/m; at 1e12 N/m the wheels follow the rigid body to 0.72 um (of a 2.1 mm
    range) and its pitch to 4.9e-4 of the pitch's range. Without the wheels' share of
    the pitch inertia (I = I_b) the rigid bogie is off by 2.3 Q0."""
    m_c = ROSE["m_c"] / 2
    rigid = fe.rigid_bogie_model(
        m=2 * ROSE["m_w"] + ROSE["m_b"] + m_c,
        inertia=ROSE["I_b"] + 2 * ROSE["m_w"] * ROSE["a"] ** 2,
        a=ROSE["a"],
        Q0=Q0_ROSE,
    )
    ref = fe.fe_run_vehicle(TRACK, FIG6, rigid, H, DT, x_end=X_END)
    assert np.all(ref["Q"].max(axis=0) > 3.0 * Q0_ROSE)  # both wheels hit hard
    assert np.all(np.any(ref["Q"] == 0.0, axis=0))  # and both lose contact
    err, runs = {}, {}
    for k in (1e11, 1e12):
        bogie = fe.rose_double_deck("bogie", k_p=k, c_p=0.0, k_s=k, c_s=0.0)
        runs[k] = fe.fe_run_vehicle(TRACK, FIG6, bogie, H, DT, x_end=X_END)
        err[k] = np.max(np.abs(runs[k]["Q"] - ref["Q"])) / Q0_ROSE
    assert err[1e12] < 1e-2
    assert 7.0 < err[1e11] / err[1e12] < 14.0  # first order in 1/k (measured 10.0)
    stiff, th = runs[1e12], ref["vehicle_y"][:, 1]
    # the wheels at the rigid body's z +- a th, the bogie's pitch the rigid pitch
    np.testing.assert_allclose(stiff["u"], ref["u"], rtol=0, atol=2e-6)
    assert np.max(np.abs(stiff["vehicle_y"][:, 3] - th)) < 2e-3 * np.ptp(th)
    assert np.max(np.abs(stiff["vehicle_y"][:, 4] - stiff["vehicle_y"][:, 2])) < 1e-6
    # the wheels' share of the pitch inertia matters (the test can fail on it)
    no_wheels = fe.rigid_bogie_model(
        m=rigid.mass[0, 0], inertia=ROSE["I_b"], a=ROSE["a"], Q0=Q0_ROSE
    )
    other = fe.fe_run_vehicle(TRACK, FIG6, no_wheels, H, DT, x_end=X_END)
    assert np.max(np.abs(other["Q"] - ref["Q"])) > 0.5 * Q0_ROSE


def test_car_energy_balance_with_contact_loss(car_separation):
    """The car's E_kin + E_spring changes by sum_j of the contacts' work minus the
    dashpots', on p = 10 where every wheel loses contact (81, 38, 73 and 38 steps).
    With Newmark's own quadrature it is an identity: measured 2.1e-13 of max E =
    161 J (the contacts' net work 68 J, the dashpots' 9.7 J). The energy pieces are
    recomputed from the returned states with the car written out (`car_energy`).
    The trapezoidal rule on the powers is O(dt^2): 3.3e-5 of int |P_in| dt = 1507 J
    at dt, 7.9e-6 at dt/2."""
    res, car = car_separation, fe.rose_double_deck("car")
    assert np.all(np.any(res["Q"] == 0.0, axis=0))
    E, p_damp = car_energy(res["vehicle_y"], res["vehicle_y_dot"])
    scale = np.max(E)
    np.testing.assert_allclose(
        res["E_kin"] + res["E_spring"], E, rtol=0, atol=1e-12 * scale
    )
    np.testing.assert_allclose(res["P_damp"], p_damp, rtol=1e-12, atol=0)
    f = res["Q"] - car.Q0
    np.testing.assert_allclose(
        res["P_in"], np.sum(f * res["u_dot"], axis=1), rtol=1e-12, atol=0
    )
    u = res["u"]
    w_in = np.concatenate(
        ([0.0], np.cumsum(np.sum(np.diff(u, axis=0) * 0.5 * (f[:-1] + f[1:]), 1)))
    )
    y_dot = res["vehicle_y_dot"]
    v_mid = 0.5 * (y_dot[:-1] + y_dot[1:])
    w_damp = np.concatenate(([0.0], np.cumsum(DT * car_energy(0 * v_mid, v_mid)[1])))
    np.testing.assert_allclose(res["W_in"] - res["W_in"][0], w_in, atol=1e-12 * scale)
    np.testing.assert_allclose(
        res["W_damp"] - res["W_damp"][0], w_damp, rtol=0, atol=1e-12 * scale
    )
    balance = E - E[0] - (w_in - w_damp)
    assert np.max(np.abs(balance)) < 1e-10 * scale
    assert abs(w_in[-1]) > 0.1 * scale and w_damp[-1] > 0.01 * scale

    def trapezoid_residual(r):
        E_r, p_damp_r = car_energy(r["vehicle_y"], r["vehicle_y_dot"])
        p_in = np.sum((r["Q"] - car.Q0) * r["u_dot"], axis=1)
        residual = E_r[-1] - E_r[0] - np.trapezoid(p_in - p_damp_r, r["t"])
        return residual / np.trapezoid(np.abs(p_in), r["t"])

    half = fe.fe_run_vehicle(TRACK, SEPARATION, car, H, DT / 2, x_end=X_END)
    coarse, fine = trapezoid_residual(res), trapezoid_residual(half)
    assert abs(coarse) < 1e-4
    assert 3.0 < abs(coarse / fine) < 5.5  # second order (measured 4.1)


def test_car_stays_in_steady_state_on_homogeneous_track(car_homogeneous):
    """p = 1: every wheel at its static load, the beam in the superposed steady state
    of the four moving dead loads, the car at rest.

    Measured: |Q_j/Q0 - 1| at most 5.6e-4 (the node-crossing ripple; below the
    one-wheel bound 1e-3; with fe_run's 5 m run-in instead of RUN_IN_VEHICLE the
    start transient of the closely spaced wheels reaches 1.9e-3). w under each
    wheel within 0.19 % (each bogie's leading wheel) and 0.36 % (its trailing
    wheel: 2.7 um, 4.1 times less at h/2; the discrete steady state) of the Fourier
    integral of the superposed continuous steady state, which differs between the
    wheels of a bogie by 33 % (-1.125 mm under the leading, -0.757 mm under the
    trailing), and constant to 2.3e-7 m. The whole beam at the end within 0.89 % of
    the peak of the superposed eigenfield moved with the loads (O(h^2): 0.22 % at
    h/2; the leading wheel's alone is off by 100 %). The body 1.9e-4 m/s^2, every
    DOF within 3e-6 m or rad of its start."""
    res, car = car_homogeneous, fe.rose_double_deck("car")
    q = res["Q"] / car.Q0
    assert np.max(np.abs(q - 1.0)) < 1e-3
    for j in range(4):
        own = fe.wheel_rows(res, j, 0.0, 15.0)
        assert own.sum() > 150 and np.max(np.abs(q[own, j] - 1.0)) < 1e-3
    # w under wheel j: sum_k W(x_j - x_k) = sum_k W(d_k - d_j), W the Fourier integral
    EI, rho, k, c, v = soft_side()
    assert res["v"] == pytest.approx(v, rel=1e-12)
    xi = np.unique(np.round(car.offsets[None, :] - car.offsets[:, None], 12))
    W = dict(zip(xi, fourier_steady_state(xi, EI, rho, k, c, v, 1.0), strict=True))
    d = car.offsets
    w_ref = np.array(
        [
            sum(W[round(dk - dj, 12)] * q0 for dk, q0 in zip(d, car.Q0, strict=True))
            for dj in d
        ]
    )
    w_err = np.max(np.abs(res["w"] / w_ref - 1.0), axis=0)
    assert np.all(w_err < 5e-3)
    assert w_ref[1] / w_ref[0] < 0.8  # the superposition matters
    assert np.max(np.ptp(res["w"], axis=0)) < 1e-3 * np.abs(w_ref).min()
    # the whole beam at the end: the superposed eigenfield, moved with the loads
    x_lead = res["t_end"] * res["v"]
    field = sum(
        fe.steady_state(res["beam_x"] - (x_lead - dj), EI, rho, k, c, v, q0)[0]
        for dj, q0 in zip(d, car.Q0, strict=True)
    )
    peak = np.abs(field).max()
    assert np.max(np.abs(res["beam_w_end"] - field)) < 1.5e-2 * peak
    leading_only = fe.steady_state(res["beam_x"] - x_lead, EI, rho, k, c, v, Q0_ROSE)
    assert np.max(np.abs(res["beam_w_end"] - leading_only[0])) > 0.5 * peak
    # the car at rest
    M_total = 4 * ROSE["m_w"] + 2 * ROSE["m_b"] + ROSE["m_c"]
    assert np.max(np.abs(res["a_body"])) < 1e-3 * 4 * Q0_ROSE / M_total
    y = res["vehicle_y"]
    assert np.max(np.abs(y - y[0])) < 1e-2 * np.abs(res["u"][0]).min()


def test_coupled_hertz_law_holds_at_every_step(car_separation):
    """Eq. 3 at each of the four wheels, every step, through loss and re-contact:
    Q_j = C_H z_j^(3/2) with the solved penetration z_j = w_j - u_j (measured
    3.5e-14 relative), Q_j = 0 exactly when off (w_j - u_j at most -4.3e-7 m
    there). The trailing wheel of each bogie lifts first, at 17.35 m, before the
    transition: the leading wheel's force on the stiff side lifts the rail behind."""
    res, car = car_separation, fe.rose_double_deck("car")
    Q, w, u, z = res["Q"], res["w"], res["u"], res["z"]
    np.testing.assert_allclose(z, w - u, rtol=0, atol=1e-15)
    on = Q > 0
    for j in range(4):
        off = ~on[:, j]
        assert 0 < off.sum() < off.size
        np.testing.assert_allclose(
            (Q[on[:, j], j] / car.C_H) ** (2.0 / 3.0),
            (w - u)[on[:, j], j],
            rtol=1e-9,
            atol=1e-15,
        )
        assert np.all((w - u)[off, j] <= 1e-15)
        assert np.all(Q[off, j] == 0.0)
    first_off = [res["x_wheels"][~on[:, j], j].min() for j in range(4)]
    assert first_off[1] < 19.0 < first_off[0]
    assert res["newton_max"] <= 8


def gauss_seidel_contacts(R0, S, C_H):
    """Reference for `contact_forces`: the coupled contacts by Gauss-Seidel sweeps of
    the scalar monotone Newton `contact_force` (Q_i given the others' forces, each
    sweep an exact coordinate minimisation of the convex potential)."""
    Q = np.zeros(R0.size)
    for _ in range(10_000):
        Q_old = Q.copy()
        for i in range(R0.size):
            Q[i] = fe.contact_force(R0[i] - S[i] @ Q + S[i, i] * Q[i], S[i, i], C_H)[0]
        if np.abs(Q - Q_old).max() <= 1e-15 * max(Q.max(), 1.0):
            return Q
    raise RuntimeError("Gauss-Seidel did not converge")


def test_coupled_contact_solve_against_gauss_seidel():
    """200 random systems (J = 1 to 5, coupling up to 0.95 of the diagonal, some
    wheels off, random starts): the damped Newton agrees with the Gauss-Seidel
    reference to 4.9e-16 of max Q (measured), satisfies the Hertz law and the
    active set (z_i <= 0 exactly where Q_i = 0), and the strong couplings do need
    the damping (5 damped steps measured; none in the FE runs: coupling 3e-6)."""
    C_H, rng, damped = VEHICLE.C_H, np.random.default_rng(1), 0
    for case in range(200):
        J = int(rng.integers(1, 6))
        A = rng.normal(size=(J, J))
        S = A @ A.T
        S /= np.sqrt(np.outer(np.diag(S), np.diag(S)))
        corr = rng.uniform(0.0, 0.95)
        S = (corr * S + (1 - corr) * np.eye(J)) * 1.5e-10 * rng.uniform(0.1, 10.0)
        R0 = rng.uniform(-0.5, 1.5, J) * 1e-4
        guess = rng.uniform(-1.0, 2.0, J) * 1e-4 if case % 2 else None
        z, Q, it, n_damped = fe.contact_forces(R0, S, C_H, guess)
        damped += n_damped
        ref = gauss_seidel_contacts(R0, S, C_H)
        assert np.abs(Q - ref).max() <= 1e-12 * max(ref.max(), 1.0)
        np.testing.assert_allclose(z, R0 - S @ Q, rtol=0, atol=1e-18)
        on = Q > 0
        np.testing.assert_allclose((Q[on] / C_H) ** (2 / 3), z[on], rtol=1e-12)
        assert np.all(z[~on] <= 0.0) and np.all(Q[~on] == 0.0)
    assert damped > 0


@pytest.mark.slow
def test_numerical_coupling_of_far_wheels_falls_with_resolution():
    """The 1e-4 Q0 between far-apart decoupled wheels (the superposition test) is the
    peer's numerical coupling: two dumbbell-bogie wheels 100 m apart on Fig. 6, the
    trailing wheel against its single-wheel run. Measured 1.23e-4 Q0 at h = 0.1 m,
    dt = 0.25 ms and 1.02e-5 Q0 at h/2, dt/2 (the leading wheel 9e-8 at both)."""
    a = 50.0
    p = dict(ROSE, I_b=ROSE["m_b"] * a**2, m_c=1e-3, a=a)
    for name in ("I_c", "b"):
        p.pop(name)
    bogie = fe.bogie_model(**p, Q0=Q0_ROSE)
    chain = Vehicle(
        M=ROSE["m_w"],
        m_bogie=ROSE["m_b"] / 2,
        k_primary=ROSE["k_p"],
        c_primary=ROSE["c_p"],
        Q0=Q0_ROSE,
    )
    err = []
    for h, dt in ((H, DT), (H / 2, DT / 2)):
        res = fe.fe_run_vehicle(
            TRACK, FIG6, bogie, h, dt, x_end=X_END, run_in=fe.RUN_IN
        )
        single = fe.fe_run(
            TRACK, FIG6, chain, h, dt, x_end=X_END, x_report=(-2 * a, None)
        )
        n = single["Q"].size
        err.append(np.max(np.abs(res["Q"][:n, 1] - single["Q"])) / Q0_ROSE)
    assert err[0] < 3e-4
    assert err[1] < err[0] / 5.0


# --- rail-top geometry (unevenness) -----------------------------------------------

LOW_SPEED = 0.1  # v_ratio of the quasi-static checks: v = 41.5 m/s


def cosine_dip(x_a, lam, a):
    """(r, r'') of a (1 - cos) dip of depth a [m] on [x_a, x_a + lam] [m]: r =
    -(a/2)(1 - cos(2 pi s)), s = (x - x_a)/lam; r'' [1/m] jumps at both ends."""
    k = 2.0 * np.pi / lam

    def r(x):
        s = (x - x_a) / lam
        return np.where((s >= 0) & (s <= 1), -0.5 * a * (1 - np.cos(2 * np.pi * s)), 0)

    def r2(x):
        s = (x - x_a) / lam
        return np.where((s >= 0) & (s <= 1), -0.5 * a * k**2 * np.cos(2 * np.pi * s), 0)

    return r, r2


def smooth_dip(x_a, lam, a):
    """(r, r'') of a sin^4 dip of depth a [m] on [x_a, x_a + lam] [m]: r = -a
    sin^4(pi s) = -a (3/8 - cos(2 pi s)/2 + cos(4 pi s)/8), so r'' = -(a k^2/2)
    (cos(2 pi s) - cos(4 pi s)), k = 2 pi/lam; r to r''' continuous everywhere."""
    k = 2.0 * np.pi / lam

    def r(x):
        s = (x - x_a) / lam
        return np.where((s >= 0) & (s <= 1), -a * np.sin(np.pi * s) ** 4, 0.0)

    def r2(x):
        s = (x - x_a) / lam
        c = np.cos(2 * np.pi * s) - np.cos(4 * np.pi * s)
        return np.where((s >= 0) & (s <= 1), -0.5 * a * k**2 * c, 0.0)

    return r, r2


def test_zero_rail_is_the_straight_rail(separation_fe, separation_sprung):
    """r = 0 gives the rail = None histories bit for bit (one mass and sprung, p =
    10 with contact loss), and returns r; rail = None returns none."""
    cases = ((VEHICLE, separation_fe), (Vehicle(**SPRUNG), separation_sprung))
    for vehicle, ref in cases:
        res = fe.fe_run(
            TRACK, SEPARATION, vehicle, H, DT, x_end=X_END, rail=lambda x: 0.0 * x
        )
        assert "r" not in ref and np.array_equal(res["r"], np.zeros(ref["x"].size))
        for name, value in ref.items():
            if isinstance(value, np.ndarray):
                assert np.array_equal(res[name], value), name
    with pytest.raises(ValueError, match="`rail`"):
        fe.fe_run(TRACK, SEPARATION, VEHICLE, H, DT, x_end=X_END, rail=-2e-3)


def test_constant_rail_shifts_the_wheel_only(separation_fe):
    """r = -2 mm everywhere: the wheel runs 2 mm lower, the contact force and the beam
    are those of the straight rail (p = 10, through contact loss). Measured max
    |dQ| 2.8e-13 Q0, |du + 2 mm| 2.2e-17 m, |dw| 1.7e-17 m (round-off)."""
    ref = separation_fe
    res = fe.fe_run(
        TRACK,
        SEPARATION,
        VEHICLE,
        H,
        DT,
        x_end=X_END,
        rail=lambda x: np.full_like(x, -2e-3),
    )
    assert np.any(ref["Q"] == 0.0)  # the wheel flies
    assert np.max(np.abs(res["Q"] - ref["Q"])) < 1e-9 * VEHICLE.Q0
    np.testing.assert_array_equal(res["Q"] == 0.0, ref["Q"] == 0.0)
    np.testing.assert_allclose(res["u"], ref["u"] - 2e-3, rtol=0, atol=1e-14)
    np.testing.assert_allclose(res["w"], ref["w"], rtol=0, atol=1e-14)
    np.testing.assert_array_equal(res["r"], -2e-3)


def test_wheel_follows_a_long_dip_quasi_statically():
    """Low speed (v = 41.5 m/s) over a 20 m, 20 mm (1 - cos) dip on a homogeneous
    track: the wheel follows the rail, u = r + (w - d), and M u'' = Q - Q0 gives

        Q - Q0 = M v^2 r'' / (1 - (omega/omega_n)^2) + ...,

    omega = 2 pi v/lam (2.1 Hz), omega_n^2 = 1/(M (alpha + kappa)) the wheel on the
    beam's static compliance alpha = 1/(8 EI beta^3) and the linearised Hertz
    compliance kappa = (2/3) (Q0/C_H)^(2/3)/Q0 (62 Hz): a relative correction
    (omega/omega_n)^2 = 1.1e-3. The jump of r'' at the dip's ends (the cosine dip
    is only C^1) starts a free oscillation at omega_n as large as the jump, which
    decays (below 5e-3 of max |M v^2 r''| 6 m on); so the comparison runs over
    [x_a + 6 m, x_a + lam]. The node-crossing ripple (7e-4 Q0, 4 % of max |M v^2
    r''| = 1.6e-2 Q0) is removed by subtracting the straight-rail run on the same
    mesh. Measured: residual 2.2e-3 of max |M v^2 r''|, proportional to M v^2 r''
    with the slope 1.116e-3 against (omega/omega_n)^2 = 1.109e-3."""
    x_a, lam, a = 5.0, 20.0, 20e-3
    r, r2 = cosine_dip(x_a, lam, a)
    vehicle = Vehicle(v_ratio=LOW_SPEED)
    ref = fe.fe_run(TRACK, HOMOGENEOUS, vehicle, H, DT, x_end=x_a + lam)
    res = fe.fe_run(TRACK, HOMOGENEOUS, vehicle, H, DT, x_end=x_a + lam, rail=r)
    np.testing.assert_allclose(res["r"], r(res["x"]), rtol=0, atol=1e-15)
    v, x = res["v"], res["x"]
    quasi_static = vehicle.M * v**2 * r2(x)
    scale = np.abs(quasi_static).max()
    assert scale > 10 * np.abs(ref["Q"] / vehicle.Q0 - 1).max() * vehicle.Q0
    sel = (x >= x_a + 6.0) & (x <= x_a + lam)
    residual = (res["Q"] - ref["Q"] - quasi_static)[sel]
    assert np.abs(residual).max() < 1e-2 * scale
    # the residual is the derived correction (omega/omega_n)^2 M v^2 r''
    beta = (TRACK.k_soft / (4.0 * TRACK.EI)) ** 0.25
    alpha = 1.0 / (8.0 * TRACK.EI * beta**3)
    kappa = (2.0 / 3.0) * (vehicle.Q0 / vehicle.C_H) ** (2.0 / 3.0) / vehicle.Q0
    ratio = (2.0 * np.pi * v / lam) ** 2 * vehicle.M * (alpha + kappa)
    slope = np.polyfit(quasi_static[sel], residual, 1)[0]
    assert slope == pytest.approx(ratio, rel=0.1)


def test_rigid_bogie_follows_a_long_dip_quasi_statically():
    """The several-wheel path: the rigid bogie (ROSE's, 18 500 kg, pitch inertia
    4842.5 kg m^2, wheels 2.5 m apart) at v = 41.5 m/s over a 30 m, 30 mm sin^4 dip
    (C^3, so no free oscillation is started). Its wheels follow the rail at their
    own positions x_j: z = (r_0 + r_1)/2, th = (r_0 - r_1)/(2a), and M y'' = B (Q -
    Q0) gives the bounce and pitch balances

        dQ_0 + dQ_1 = m v^2 (r_0'' + r_1'')/2,
        dQ_0 - dQ_1 = (I/a) v^2 (r_0'' - r_1'')/(2a),

    up to relative corrections (omega/omega_mode)^2 (bounce about 18 Hz, pitch 44
    Hz, the dip's harmonics 1.4 and 2.8 Hz: up to 2.3 % and 0.4 %). The straight-
    rail run is subtracted (node-crossing ripple 8.8e-4 Q0, start transient).
    Measured: the sum within 1.7 % of its max (0.42 Q0), the difference within 0.5 %
    of its max (0.027 Q0; zero for two independent wheels). With the sign of r
    flipped both are off by 200 %, with every wheel on the leading wheel's r by 39 %
    and 100 %, with the offsets' sign flipped by 68 % and 179 %."""
    x_a, lam, a = 2.0, 30.0, 30e-3
    r, r2 = smooth_dip(x_a, lam, a)
    m = 2 * ROSE["m_w"] + ROSE["m_b"] + ROSE["m_c"] / 2
    inertia, half = ROSE["I_b"] + 2 * ROSE["m_w"] * ROSE["a"] ** 2, ROSE["a"]
    bogie = fe.rigid_bogie_model(
        m=m, inertia=inertia, a=half, Q0=Q0_ROSE, v_ratio=LOW_SPEED
    )
    kw = dict(x_end=x_a + lam, run_in=fe.RUN_IN)
    ref = fe.fe_run_vehicle(TRACK, HOMOGENEOUS, bogie, H, DT, **kw)
    res = fe.fe_run_vehicle(TRACK, HOMOGENEOUS, bogie, H, DT, rail=r, **kw)
    assert res["r"].shape == res["Q"].shape == (res["x"].size, 2)
    np.testing.assert_allclose(res["r"], r(res["x_wheels"]), rtol=0, atol=1e-15)
    v, dQ = res["v"], res["Q"] - ref["Q"]
    r2_0, r2_1 = r2(res["x_wheels"][:, 0]), r2(res["x_wheels"][:, 1])
    bounce = m * v**2 * (r2_0 + r2_1) / 2
    pitch = inertia / half * v**2 * (r2_0 - r2_1) / (2 * half)
    assert np.abs(pitch).max() > 0.02 * Q0_ROSE  # the pitch matters
    bounce_err = np.abs(dQ.sum(axis=1) - bounce).max() / np.abs(bounce).max()
    pitch_err = np.abs(dQ[:, 0] - dQ[:, 1] - pitch).max() / np.abs(pitch).max()
    assert bounce_err < 4e-2
    assert pitch_err < 2e-2


# --- track shapes and user profiles -----------------------------------------------

K_S = 1e8  # the soft level of the hand-computed foundations [N/m^2]
S2, C2 = (2 - np.sqrt(2)) / 4, (2 + np.sqrt(2)) / 4  # sin^2(pi/8), sin^2(3 pi/8)


def shaped(**fields):
    """A transition with the track-shape fields (the peer reads them with getattr,
    so this works whether or not solver.params.Transition has them yet)."""
    base = dict(
        p=5.0,
        lt=0.1,
        direction="soft-to-stiff",
        x_tc=19.0,
        profile=None,
        shape="sine-squared",
        structure_length=0.0,
        slab_length=0.0,
        slab_p=None,
    )
    return SimpleNamespace(**{**base, **fields})


# (fields, x [m], k(x) / K_S) written out from the specification with k_s = 1e8,
# p = 4 (k_t = 4e8, k_b = sqrt(p) k_s = 2e8), lt = 2 m, x_tc = 10 m: a change at c
# from k0 to k1 is k0 + (k1 - k0) sin^2(pi/2 s) or k0 + (k1 - k0) s, s = (x - c)/lt
# + 1/2, so x = c -+ lt/4 gives sin^2(pi/8), sin^2(3 pi/8) or 1/4, 3/4
HAND = {
    "paper, sine-squared": (
        dict(),
        [8.9, 9.5, 10.0, 10.5, 11.0, 30.0],
        [1.0, 1 + 3 * S2, 2.5, 1 + 3 * C2, 4.0, 4.0],
    ),
    "paper, linear, stiff-to-soft": (
        dict(shape="linear", direction="stiff-to-soft"),
        [9.0, 9.5, 10.0, 10.5, 11.0],
        [4.0, 3.25, 2.5, 1.75, 1.0],
    ),
    "paper, jump": (dict(lt=0.0), [9.99, 10.01], [1.0, 4.0]),
    "slab": (
        dict(slab_length=4.0),  # [1] @10 [2] @14 [4]
        [9.0, 10.0, 12.0, 13.5, 14.0, 16.0],
        [1.0, 1.5, 2.0, 2 + 2 * S2, 3.0, 4.0],
    ),
    "slab, linear, slab_p = 3": (
        dict(slab_length=4.0, slab_p=3.0, shape="linear"),  # [1] @10 [3] @14 [4]
        [10.5, 12.0, 14.5, 20.0],
        [2.5, 3.0, 3.75, 4.0],
    ),
    "structure, linear, stiff-to-soft": (
        dict(structure_length=20.0, shape="linear", direction="stiff-to-soft"),
        [9.0, 10.0, 20.0, 29.5, 31.0, 50.0],  # [4] @10 [1] @30 [4]
        [4.0, 2.5, 1.0, 1.75, 4.0, 4.0],
    ),
    "structure and slabs": (
        dict(structure_length=20.0, slab_length=4.0),  # [1] @10 [2] @14 [4] @34
        [12.0, 14.0, 24.0, 33.5, 34.0, 36.0, 38.0, 38.5, 39.0, 60.0],  # [2] @38 [1]
        [2.0, 3.0, 4.0, 4 - 2 * S2, 3.0, 2.0, 1.5, 2 - C2, 1.0, 1.0],
    ),
    "structure and slabs, jumps, stiff-to-soft": (
        dict(structure_length=20.0, slab_length=4.0, lt=0.0, direction="stiff-to-soft"),
        [9.9, 10.1, 13.9, 14.1, 33.9, 34.1, 37.9, 38.1],  # [4] @10 [2] @14 [1] @34
        [4.0, 2.0, 2.0, 1.0, 1.0, 2.0, 2.0, 4.0],  # [2] @38 [4]
    ),
    "profile": (  # the leading run ends at xs = 2: placed at 8, 9, 10, 11, 13 m
        dict(profile=((0.0, 1.0, 2.0, 3.0, 5.0), (1e8, 1e8, 1e8, 3e8, 2e8))),
        [0.0, 10.0, 10.5, 12.0, 20.0],
        [1.0, 1.0, 2.0, 2.5, 2.0],
    ),
    "profile without a leading run": (  # placed at 10, 11 m
        dict(profile=((1.0, 2.0), (3e8, 1e8))),
        [9.0, 10.25, 12.0],
        [3.0, 2.5, 1.0],
    ),
}


@pytest.mark.parametrize("case", list(HAND))
def test_track_shape_at_hand_computed_points(case):
    fields, x, k = HAND[case]
    transition = shaped(**{"p": 4.0, "lt": 2.0, "x_tc": 10.0, **fields})
    got = fe.foundation_stiffness(np.array(x), Track(k_soft=K_S), transition)
    # round-off only: the hand values are exact up to the sine's last bits
    np.testing.assert_allclose(got / K_S, k, rtol=1e-14, atol=0)


def test_track_shape_kinks_sides_and_end():
    """Breaks (every c +- lt/2, every profile sample), the far sides (the pads, the
    initial eigenfield), the end of the last change (DEFAULT_TAIL is counted from
    it) and the speed reference, against the hand-placed shapes of HAND."""
    track = Track(k_soft=K_S)
    cases = {  # case: (breaks, (k_left, k_right) / K_S, end, k_ref / K_S)
        "paper, jump": ([10.0, 10.0], (1.0, 4.0), 10.0, 1.0),
        "structure, linear, stiff-to-soft": ([9.0, 11.0, 29.0, 31.0], (4, 4), 31, 1),
        "structure and slabs": ([9, 11, 13, 15, 33, 35, 37, 39], (1, 1), 39, 1),
        "profile": ([8.0, 9.0, 10.0, 11.0, 13.0], (1.0, 2.0), 13.0, 1.0),
        "profile without a leading run": ([10.0, 11.0], (3.0, 1.0), 11.0, 1.0),
    }
    for case, (breaks, sides, end, k_ref) in cases.items():
        t = shaped(**{"p": 4.0, "lt": 2.0, "x_tc": 10.0, **HAND[case][0]})
        np.testing.assert_allclose(fe.foundation_breaks(track, t), breaks, rtol=1e-15)
        np.testing.assert_allclose(fe.side_stiffness(track, t), np.multiply(sides, K_S))
        assert fe.foundation_end(track, t) == pytest.approx(end, rel=1e-15)
        assert fe.reference_stiffness(track, t) == k_ref * K_S
    for bad, name in (
        (dict(shape="cosine"), "`shape`"),
        (dict(structure_length=1.0), "`structure_length`"),  # < lt: overlap
        (dict(slab_length=-4.0), "`slab_length`"),
        (dict(slab_p=0.0), "`slab_p`"),
    ):
        with pytest.raises(ValueError, match=name):
            fe.foundation_stiffness(0.0, track, shaped(lt=2.0, **bad))
    with pytest.raises(ValueError, match="`x_tc`"):
        fe.fe_run(TRACK, shaped(x_tc=None), VEHICLE, H, DT)


def test_absent_shape_fields_are_the_paper_transition():
    """Without the new fields, with their defaults and with the solver's Transition,
    k(x) is Eq. (35) evaluated as the peer always did (bit for bit)."""
    x = np.linspace(-10.0, 40.0, 50_001)
    cases = ((0.1, "soft-to-stiff"), (2.3, "stiff-to-soft"), (0.0, "stiff-to-soft"))
    for lt, direction in cases:
        kw = dict(p=5.0, lt=lt, direction=direction, x_tc=19.0)
        kl, kr = TRACK.k_soft, 5.0 * TRACK.k_soft
        if direction == "stiff-to-soft":
            kl, kr = kr, kl
        if lt == 0.0:
            ref = np.where(x < 19.0, kl, kr)
        else:
            s = np.clip((x - 19.0) / lt + 0.5, 0.0, 1.0)
            ref = kl + (kr - kl) * np.sin(0.5 * np.pi * s) ** 2
        for t in (SimpleNamespace(profile=None, **kw), shaped(**kw), Transition(**kw)):
            assert np.array_equal(fe.foundation_stiffness(x, TRACK, t), ref)


def test_dense_profile_of_the_sine_squared_shape_gives_its_history():
    """A profile sampling Eq. (35) (p = 5, lt = 2 m centred at 19 m; its first
    sample, at 18 m, ends the leading constant run) against the shape itself: the
    linear interpolation's error is O(spacing^2). Measured max |dQ|/Q0 5.3e-6 with
    501 samples, 3.3e-7 with 2001 (ratio 16.0); the same profile through
    fe_run_vehicle (the chain as a VehicleModel, x_end by default: the last sample
    + DEFAULT_TAIL) reproduces fe_run to 2e-13 Q0."""
    ref = fe.fe_run(TRACK, shaped(lt=2.0), VEHICLE, H, DT, x_end=X_END)
    k_s, k_t = TRACK.k_soft, 5.0 * TRACK.k_soft
    err = {}
    for n in (501, 2001):
        xs = np.linspace(0.0, 2.0, n)
        ks = k_s + (k_t - k_s) * np.sin(0.5 * np.pi * xs / 2.0) ** 2
        profile = shaped(x_tc=18.0, profile=(xs, ks))
        res = fe.fe_run(TRACK, profile, VEHICLE, H, DT, x_end=X_END)
        assert res["v"] == ref["v"]  # min(ks[0], ks[-1]) = k_soft
        np.testing.assert_array_equal(res["x"], ref["x"])
        err[n] = np.max(np.abs(res["Q"] - ref["Q"])) / VEHICLE.Q0
    assert err[2001] < 1e-6
    assert 14.0 < err[501] / err[2001] < 18.0  # second order: 16
    veh = fe.fe_run_vehicle(
        TRACK, profile, fe.chain_model(VEHICLE), H, DT, run_in=fe.RUN_IN
    )
    assert veh["x_end"] == pytest.approx(20.0 + fe.DEFAULT_TAIL, rel=1e-15)
    np.testing.assert_allclose(veh["x"], res["x"], rtol=0, atol=1e-9)
    assert np.max(np.abs(veh["Q"][:, 0] - res["Q"])) < 1e-10 * VEHICLE.Q0


def test_bridge_is_two_single_transitions():
    """A structure 60 m long (p = 5, lt = 0.1 m, x_tc = 19 m: changes at 19 and 79
    m). dt = h/v puts the wheel at the same places relative to the mesh in every
    run, so that shifted histories compare step by step.

    Before the second change (up to 69 m) the bridge's Q is the single soft-to-stiff
    transition's run to the same x_end: measured 8.4e-10 Q0. Over the second
    change (from 10 m before it) it is a single stiff-to-soft transition's, shifted
    by 30 m (x_tc = 49 m, a 54 m run-in so that its start transient has decayed):
    measured 2.1e-6 Q0 (6.6e-5 with x_tc = 19 m and a 24 m run-in: the start
    transient). The default x_end is DEFAULT_TAIL behind the second change."""
    v = VEHICLE.v_ratio * fe.c_ph_min(TRACK.EI, TRACK.rho, TRACK.k_soft)
    dt, Q0 = H / v, VEHICLE.Q0
    bridge = fe.fe_run(TRACK, shaped(structure_length=60.0), VEHICLE, H, dt)
    assert bridge["x_end"] == pytest.approx(79.05 + fe.DEFAULT_TAIL, rel=1e-15)
    first = fe.fe_run(TRACK, shaped(), VEHICLE, H, dt, x_end=bridge["x_end"])
    np.testing.assert_array_equal(first["x"], bridge["x"])
    before = bridge["x"] <= 69.0
    assert np.max(np.abs(bridge["Q"] - first["Q"])[before]) < 1e-8 * Q0
    assert np.max(bridge["Q"][before]) > 2.5 * Q0  # the first change's peak

    shift = 30.0
    second = fe.fe_run(
        TRACK,
        shaped(x_tc=49.0, direction="stiff-to-soft"),
        VEHICLE,
        H,
        dt,
        x_end=bridge["x_end"] - shift,
    )
    rows = int(round(shift / (v * dt))) + np.arange(second["x"].size)
    np.testing.assert_allclose(bridge["x"][rows] - shift, second["x"], atol=1e-9)
    after = second["x"] >= 39.0
    dQ = np.abs(bridge["Q"][rows] - second["Q"])[after]
    assert np.max(dQ) < 1e-5 * Q0
    assert np.ptp(second["Q"][after]) > 0.5 * Q0  # the second change does act


def test_linear_ramp_approaches_the_jump():
    """Q_max of a linear change (Fig. 6's p = 5) as lt -> 0 against the jump's
    (2.7087 Q0). The stiffness matrices differ from the jump's by O(lt^2) (the
    ramp is antisymmetric about the centre), the damping by O(lt): c = 2 zeta
    sqrt(rho k) is concave in k, so its integral over the ramp exceeds the jump's
    by 2 zeta sqrt(rho) lt [(2/3)(k_t^1.5 - k_s^1.5)/(k_t - k_s) - (sqrt(k_s) +
    sqrt(k_t))/2], checked on the matrices (the Hermite w-functions sum to 1, so
    e.C.e is int c dx). Hence first order: measured |dQ_max|/Q0 1.3e-3, 5.3e-4,
    2.4e-4, 1.1e-4, 5.4e-5 at lt = 25 mm / 2^j, observed order 1.07 over the last
    three (pre-asymptotic 1.6 to 1.7 at lt = 0.1 to 0.4 m)."""
    k_s, k_t, Q0 = TRACK.k_soft, 5.0 * TRACK.k_soft, VEHICLE.Q0
    mesh = fe.Mesh(10.0, 30.0, H)
    e = np.zeros(mesh.n_dof)
    e[0::2] = 1.0
    _, C0, K0 = fe.build_system(TRACK, shaped(lt=0.0), mesh, 0.0, 40.0, 5.0)
    jump = fe.fe_run(TRACK, shaped(lt=0.0), VEHICLE, H, DT, x_end=X_END)
    mean = 2 / 3 * (k_t**1.5 - k_s**1.5) / (k_t - k_s)  # of sqrt(k) on the ramp
    chord = (np.sqrt(k_s) + np.sqrt(k_t)) / 2  # of sqrt(k) across the jump
    lts = 0.025 / 2.0 ** np.arange(5)
    err = []
    for lt in lts:
        ramp = shaped(lt=lt, shape="linear")
        _, C, K = fe.build_system(TRACK, ramp, mesh, 0.0, 40.0, 5.0)
        excess = 2 * TRACK.zeta * np.sqrt(TRACK.rho) * lt * (mean - chord)
        # measured 2.1e-7 at every lt: the 5-point Gauss rule on sqrt(k) of a ramp
        # (scale-free; sqrt's branch point lies lt/4 before the ramp at p = 5)
        assert e @ ((C - C0) @ e) == pytest.approx(excess, rel=1e-6)
        # int k dx is the jump's to round-off (of int k dx = 5e9 N/m here)
        assert abs(e @ ((K - K0) @ e)) < 1e-13 * (e @ (K0 @ e))
        res = fe.fe_run(TRACK, ramp, VEHICLE, H, DT, x_end=X_END)
        err.append(abs(res["Q"].max() - jump["Q"].max()) / Q0)
    assert np.all(np.diff(err) < 0)
    order = np.polyfit(np.log(lts[-3:]), np.log(err[-3:]), 1)[0]
    assert abs(order - 1.0) < 0.15
    assert err[-1] < 1e-4


# (fields, x [m], k(x) / K_S) of 'steps' written out from the specification with
# k_s = 1e8, p = 4, lt = 2 m, x_tc = 10 m: n jumps of (k1 - k0)/n, the i-th at x_i
# = c - 1 + (i - 1/2) 2/n (x >= x_i has passed it), so n = 4 jumps at c -+ 0.25,
# c -+ 0.75 of 0.75 k_s each; n = 3 at c - 2/3, c, c + 2/3 of 1 k_s; n = 1 at c
STEPS = {
    "n = 4 (steps absent)": (
        dict(),
        [9.0, 9.2499, 9.25, 9.5, 9.75, 10.0, 10.25, 10.7499, 10.75, 11.0, 30.0],
        [1.0, 1.0, 1.75, 1.75, 2.5, 2.5, 3.25, 3.25, 4.0, 4.0, 4.0],
    ),
    "n = 4.0 (a whole float)": (dict(steps=4.0), [9.7, 9.8], [1.75, 2.5]),
    "n = 3, stiff-to-soft": (
        dict(steps=3, direction="stiff-to-soft"),
        [9.0, 9.33, 9.34, 9.999, 10.0, 10.66, 10.67, 11.0],
        [4.0, 4.0, 3.0, 3.0, 2.0, 2.0, 1.0, 1.0],
    ),
    "n = 1": (dict(steps=1), [9.0, 9.999, 10.0, 11.0], [1.0, 1.0, 4.0, 4.0]),
    "n = 4, lt = 0 (the jump)": (
        dict(lt=0.0),
        [9.99, 10.0, 10.01],
        [1.0, 4.0, 4.0],
    ),
    "n = 2, structure": (  # [1] @10 [4] @30 [1]: jumps at c -+ 0.5 of 1.5 k_s
        dict(steps=2, structure_length=20.0),
        [9.4, 9.5, 10.4, 10.5, 20.0, 29.4, 29.5, 30.4, 30.5, 50.0],
        [1.0, 2.5, 2.5, 4.0, 4.0, 4.0, 2.5, 2.5, 1.0, 1.0],
    ),
    "n = 4, structure and slabs, stiff-to-soft": (  # [4] @10 [2] @14 [1] @34 [2]
        dict(structure_length=20.0, slab_length=4.0, direction="stiff-to-soft"),
        [9.0, 9.5, 10.0, 10.6, 11.0, 13.2, 13.8, 14.3, 14.8, 24.0]  # @38 [4]
        + [33.2, 33.5, 34.5, 36.0, 37.3, 37.9, 38.6, 38.9, 60.0],
        [4.0, 3.5, 3.0, 2.5, 2.0, 2.0, 1.5, 1.25, 1.0, 1.0]
        + [1.0, 1.25, 1.75, 2.0, 2.5, 3.0, 3.5, 4.0, 4.0],
    ),
}


def stairs(**fields):
    return shaped(**{"p": 4.0, "lt": 2.0, "x_tc": 10.0, "shape": "steps", **fields})


@pytest.mark.parametrize("case", list(STEPS))
def test_steps_at_hand_computed_points(case):
    fields, x, k = STEPS[case]
    got = fe.foundation_stiffness(np.array(x), Track(k_soft=K_S), stairs(**fields))
    # exact for n = 1, 2, 4 (dyadic fractions); thirds to the last bit
    np.testing.assert_allclose(got / K_S, k, rtol=1e-15, atol=0)


def test_steps_breaks_sides_end_and_validation():
    """The breaks are the jumps x_i (k is continuous at c +- lt/2), the end is the
    last jump of the last change, the sides and speed reference are the levels'
    (as for the other shapes); `steps` outside [1, 50] or not whole is refused."""
    track = Track(k_soft=K_S)
    cases = {  # case: (breaks, (k_left, k_right) / K_S, end)
        "n = 4 (steps absent)": ([9.25, 9.75, 10.25, 10.75], (1, 4), 10.75),
        "n = 3, stiff-to-soft": ([28 / 3, 10.0, 32 / 3], (4, 1), 32 / 3),
        "n = 1": ([10.0], (1, 4), 10.0),
        "n = 4, lt = 0 (the jump)": ([10.0, 10.0], (1, 4), 10.0),
        "n = 2, structure": ([9.5, 10.5, 29.5, 30.5], (1, 1), 30.5),
    }
    for case, (breaks, sides, end) in cases.items():
        t = stairs(**STEPS[case][0])
        np.testing.assert_allclose(fe.foundation_breaks(track, t), breaks, rtol=1e-15)
        np.testing.assert_allclose(fe.side_stiffness(track, t), np.multiply(sides, K_S))
        assert fe.foundation_end(track, t) == pytest.approx(end, rel=1e-15)
        assert fe.reference_stiffness(track, t) == K_S
    for bad in (0, 51, -3, 2.5, float("nan"), True, "4", None):
        with pytest.raises(ValueError, match="`steps`"):
            fe.foundation_stiffness(0.0, track, stairs(steps=bad))
        with pytest.raises(ValueError, match="`steps`"):
            fe.foundation_breaks(track, stairs(steps=bad))
    assert fe.step_count(stairs(steps=np.int64(50))) == 50


def test_many_steps_approach_the_linear_ramp():
    """Q_max of a staircase of n steps over lt = 4 m (p = 5, v_ratio 0.5) against
    the linear ramp's (1.1332 Q0). Staircase minus ramp is a sawtooth of
    amplitude dk/(2n) and period lt/n whose integral vanishes and whose first
    moment is dk lt^2/(24 n^2) (checked exactly on the Winkler matrices: the
    Hermite w-functions with nodal (w, w') = (1, 0) and (x, 1) are 1 and x), so
    the difference is of second order in 1/n. Measured |dQ_max|/Q0 0.202,
    4.52e-2, 4.73e-3, 1.29e-3, 3.09e-4 at n = 2, 4, 8, 16, 32 (ratios 4.5, 9.6,
    3.7, 4.2; pre-asymptotic up to n = 8), observed order 1.97 over n = 8 to 32;
    max |dQ|/Q0 over the whole history 3.3e-4 at n = 32; int c dx differs by
    -6.5e3 ... -27 N s/m (factor 3.8 to 4.0 per doubling)."""
    track, vehicle = TRACK, Vehicle(v_ratio=0.5)
    Q0, lt, dk = vehicle.Q0, 4.0, 4.0 * TRACK.k_soft
    mesh = fe.Mesh(10.0, 30.0, H)
    one, x = np.zeros(mesh.n_dof), np.zeros(mesh.n_dof)
    one[0::2] = 1.0
    x[0::2], x[1::2] = mesh.x, 1.0
    ramp = shaped(lt=lt, shape="linear")
    _, C_lin, K_lin = fe.build_system(track, ramp, mesh, 0.0, 40.0, 5.0)
    lin = fe.fe_run(track, ramp, vehicle, H, DT, x_end=X_END)
    ns = np.array([2, 4, 8, 16, 32])
    err, damping = [], []
    for n in ns:
        stair = shaped(lt=lt, shape="steps", steps=int(n))
        _, C, K = fe.build_system(track, stair, mesh, 0.0, 40.0, 5.0)
        dK = K - K_lin
        assert abs(one @ (dK @ one)) < 1e-13 * (one @ (K_lin @ one))
        assert one @ (dK @ x) == pytest.approx(dk * lt**2 / (24 * n**2), rel=1e-7)
        damping.append(one @ ((C - C_lin) @ one))
        res = fe.fe_run(track, stair, vehicle, H, DT, x_end=X_END)
        np.testing.assert_array_equal(res["x"], lin["x"])
        err.append(abs(res["Q"].max() - lin["Q"].max()) / Q0)
    assert np.all(np.diff(err) < 0)
    order = np.polyfit(np.log(ns[-3:]), np.log(err[-3:]), 1)[0]
    assert abs(order + 2.0) < 0.2
    assert err[-1] < 5e-4
    assert np.max(np.abs(res["Q"] - lin["Q"])) < 5e-4 * Q0
    ratios = np.array(damping[:-1]) / np.array(damping[1:])
    assert np.all((3.6 < ratios) & (ratios < 4.2))  # int c dx: second order too


@pytest.mark.parametrize(
    "fields",
    [
        dict(x_tc=19.03),  # the jump inside an element
        dict(x_tc=19.03, structure_length=20.0, slab_length=4.0),
        dict(x_tc=19.03, structure_length=20.0, direction="stiff-to-soft"),
    ],
    ids=["single", "structure and slabs", "structure, stiff-to-soft"],
)
def test_one_step_is_the_jump(fields):
    """n = 1 is one jump at each centre, whatever lt: k(x) equals the jump's bit
    for bit (j = n gives k_after itself), the breaks are the same points (once
    instead of twice), and fe_run with the default x_end (foundation_end, the
    centre of the last change, + DEFAULT_TAIL) reproduces the jump's history to
    round-off: measured bit for bit at lt = 4 m and 0.37 m."""
    jump = shaped(lt=0.0, **fields)
    ref = fe.fe_run(TRACK, jump, VEHICLE, H, DT)
    x = np.linspace(-10.0, 80.0, 90_001)
    k_jump = fe.foundation_stiffness(x, TRACK, jump)
    for lt in (4.0, 0.37):
        one = shaped(lt=lt, shape="steps", steps=1, **fields)
        assert np.array_equal(fe.foundation_stiffness(x, TRACK, one), k_jump)
        assert sorted(set(fe.foundation_breaks(TRACK, one))) == sorted(
            set(fe.foundation_breaks(TRACK, jump))
        )
        res = fe.fe_run(TRACK, one, VEHICLE, H, DT)
        assert res["x_end"] == ref["x_end"]
        np.testing.assert_array_equal(res["x"], ref["x"])
        assert np.max(np.abs(res["Q"] - ref["Q"])) < 1e-12 * VEHICLE.Q0
    assert np.ptp(ref["Q"]) > 0.5 * VEHICLE.Q0  # the jumps do act


# --- a damping ratio per profile sample ---------------------------------------------

# the profile of HAND["profile"] (placed at 18, 19, 20, 21, 23 m with x_tc = 19 m):
# a soft lead-in, a rise to 3e8 and a stiffer far side 2e8 N/m^2
RAMP_XS, RAMP_KS = (0.0, 1.0, 2.0, 3.0, 5.0), (1e8, 1e8, 1e8, 3e8, 2e8)


def ramp_profile(*zetas):
    profile = (RAMP_XS, RAMP_KS) if not zetas else (RAMP_XS, RAMP_KS, zetas)
    return shaped(x_tc=19.0, profile=profile)


def runs(track, transition):
    """fe_run's Q and fe_run_vehicle's (the chain as a VehicleModel, the same
    run-in) over the profile: both initial steady states and both marches."""
    one = fe.fe_run(track, transition, VEHICLE, H, DT, x_end=X_END)
    veh = fe.fe_run_vehicle(
        track, transition, fe.chain_model(VEHICLE), H, DT, x_end=X_END, run_in=fe.RUN_IN
    )
    return one["Q"], veh["Q"][:, 0]


def test_equal_damping_ratios_are_the_pair():
    """zetas all equal to Track.zeta: the triple's zeta(x) is Track.zeta exactly
    (np.interp of equal values), so the damping matrix and the histories of fe_run
    and fe_run_vehicle are the pair's bit for bit (measured: identical)."""
    pair, triple = ramp_profile(), ramp_profile(*[TRACK.zeta] * 5)
    mesh = fe.Mesh(0.0, 40.0, H)
    for a, b in zip(
        fe.build_system(TRACK, pair, mesh, 5.0, 35.0, 5.0),
        fe.build_system(TRACK, triple, mesh, 5.0, 35.0, 5.0),
        strict=True,
    ):
        assert np.array_equal(a.toarray(), b.toarray())
    for q_pair, q_triple in zip(runs(TRACK, pair), runs(TRACK, triple), strict=True):
        assert np.array_equal(q_pair, q_triple)
    assert np.ptp(q_pair) > 0.3 * VEHICLE.Q0  # the profile does act


def test_damping_ratios_replace_track_zeta_everywhere():
    """zetas all 0.1 with Track(zeta=0.25) against the pair with Track(zeta=0.1):
    the same Q to round-off (measured: identical) from fe_run and fe_run_vehicle,
    so Track.zeta enters neither the matrices (pads included) nor the left side's
    steady state. Control: the pair with Track(zeta=0.25) differs from it by
    measured 0.73 Q0 at most (fe_run and fe_run_vehicle)."""
    track_01, track_025 = Track(zeta=0.1), Track(zeta=0.25)
    ref = runs(track_01, ramp_profile())
    got = runs(track_025, ramp_profile(*[0.1] * 5))
    for q_ref, q_got in zip(ref, got, strict=True):
        assert np.max(np.abs(q_got - q_ref)) <= 1e-12 * VEHICLE.Q0
    for q_ref, q_control in zip(ref, runs(track_025, ramp_profile()), strict=True):
        assert np.max(np.abs(q_control - q_ref)) > 0.3 * VEHICLE.Q0


def test_varying_damping_ratio_at_hand_computed_points():
    """zeta 0.25 on the sides and 0.05 on a structure 4e8 N/m^2: xs = (0, 1, 2, 4,
    5), ks = (1, 1, 4, 4, 1) 1e8, zetas = (0.25, 0.25, 0.05, 0.05, 0.25), the
    leading run ending at xs = 1, placed at x_tc = 10 m: samples at 9, 10, 11, 13,
    14 m. Written out: x = 10.25 (a quarter up) k = 1.75e8, zeta = 0.2; x = 10.5
    k = 2.5e8, zeta = 0.15; x = 12 k = 4e8, zeta = 0.05; x = 13.5 k = 2.5e8, zeta
    = 0.15; beyond the ends 1e8 and 0.25; c = 2 zeta sqrt(rho k), round-off only
    (Track.zeta = 0.6 is not used). The assembled damping matrix (no pads on the
    mesh [0, 40] m): with the Hermite functions 1 = sum N_w and x = sum x_i N_w +
    sum N_th, its sums are int c dx and int c x dx, against scipy's adaptive
    quadrature of the hand formula (measured relative differences 7.8e-16 and
    2.2e-16)."""
    from scipy.integrate import quad

    track = Track(k_soft=K_S, zeta=0.6)
    t = shaped(
        x_tc=10.0,
        profile=(
            (0.0, 1.0, 2.0, 4.0, 5.0),
            (1e8, 1e8, 4e8, 4e8, 1e8),
            (0.25, 0.25, 0.05, 0.05, 0.25),
        ),
    )
    x = np.array([0.0, 9.0, 10.25, 10.5, 12.0, 13.5, 14.0, 40.0])
    k = np.array([1.0, 1.0, 1.75, 2.5, 4.0, 2.5, 1.0, 1.0]) * 1e8
    zeta = np.array([0.25, 0.25, 0.2, 0.15, 0.05, 0.15, 0.25, 0.25])
    np.testing.assert_allclose(fe.damping_ratio(x, track, t), zeta, rtol=1e-14, atol=0)
    c_hand = 2.0 * zeta * np.sqrt(track.rho * k)
    got = fe.foundation_damping_field(x, track, t)
    np.testing.assert_allclose(got, c_hand, rtol=1e-14, atol=0)
    assert fe.side_damping_ratio(track, t) == (0.25, 0.25)

    def c_ref(s, power):  # the hand formula times s^power
        xs = (9.0, 10.0, 11.0, 13.0, 14.0)
        k = np.interp(s, xs, (1e8, 1e8, 4e8, 4e8, 1e8))
        zeta = np.interp(s, xs, (0.25, 0.25, 0.05, 0.05, 0.25))
        return 2.0 * zeta * np.sqrt(track.rho * k) * s**power

    mesh = fe.Mesh(0.0, 40.0, H)
    C = fe.build_system(track, t, mesh, -1.0, 41.0, 5.0)[1]
    one, lin = np.zeros(mesh.n_dof), np.ones(mesh.n_dof)  # 1 and x on the mesh
    one[0::2] = 1.0
    lin[0::2] = mesh.x
    pieces = (0.0, 9.0, 10.0, 11.0, 13.0, 14.0, 40.0)
    for power, vec in ((0, one), (1, lin)):
        ref = sum(
            quad(c_ref, a, b, args=(power,), epsabs=0, epsrel=1e-13)[0]
            for a, b in zip(pieces[:-1], pieces[1:], strict=True)
        )
        assert one @ (C @ vec) == pytest.approx(ref, rel=1e-12)


def test_damping_ratio_validation():
    """A third array that is not one finite zeta >= 0 per sample, or a profile of
    four arrays, is refused naming `profile`."""
    for bad in ((0.25, 0.25, 0.1, 0.1), (0.25, -0.1, 0.1, 0.1, 0.1), [np.nan] * 5):
        with pytest.raises(ValueError, match="`profile`"):
            fe.foundation_damping_field(0.0, TRACK, ramp_profile(*bad))
    with pytest.raises(ValueError, match="`profile`"):
        fe.foundation_stiffness(0.0, TRACK, shaped(profile=(RAMP_XS,) * 4))

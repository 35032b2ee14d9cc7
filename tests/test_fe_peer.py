"""The finite-element peer (benchmarks/fe_peer.py) against independent references.

Low resolution throughout (h = 0.1 m, dt = 0.25 ms unless stated), so that the file
runs in seconds. Sign convention: w and u positive upward, Q >= 0 pushes down.
The sprung vehicle (wheel, bogie, body) is checked against its steady state, its
rigid and light-mass limits (one-mass runs) and its energy balance.
"""

import importlib.util
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from solver.params import Numerics, Track, Transition, Vehicle
from solver.simulate import simulate

PEER_PATH = Path(__file__).resolve().parents[1] / "benchmarks" / "fe_peer.py"
TRACK, VEHICLE = Track(), Vehicle()
FIG6 = Transition(p=5.0, lt=0.1, direction="soft-to-stiff", x_tc=19.0)
SEPARATION = Transition(p=10.0, lt=0.1, direction="soft-to-stiff", x_tc=19.0)
LOW = Numerics(dx=0.1, f_max=2000.0, length=40.0)  # transzone at low resolution
H, DT = LOW.dx, LOW.dt  # the FE peer at the matching resolution
X_END = 30.0


def load_peer():
    """benchmarks/ is not a package: load the peer by path."""
    spec = importlib.util.spec_from_file_location("fe_peer", PEER_PATH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


fe = load_peer()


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

SPRUNG = dict(
    m_bogie=1500.0,
    k_primary=4.8e6,
    c_primary=2.5e4,
    m_body=6250.0,
    k_secondary=1.35e6,
    c_secondary=3.2e4,
)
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

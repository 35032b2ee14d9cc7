"""The moving-frame receptance reference (benchmarks/receptance.py) against
independent evaluations.

Table 1 throughout: EI = 6.42e6 N m^2, rho = 268.33 kg/m, k = 83.33e6 N/m^2,
zeta = 0.25 (c = 2 zeta sqrt(rho k)), M = 750 kg, Q0 = 80 kN, C_H = 1.1864e11
N/m^1.5. References: closed forms (static and moving constant load on a Winkler
beam, the fixed harmonic load on a Kelvin beam), the wavenumber integral by
quadrature, the coupled equations solved per frequency, the rigid-track wheel by an
ODE solver and the low-frequency expansion of the contact force. Sign convention:
w, u, r positive upward; Q >= 0 pushes down; time harmonics e^{i omega t}.
"""

import math

import numpy as np
import pytest
from conftest import load_benchmark
from scipy.integrate import solve_ivp

rc = load_benchmark("receptance")

EI, RHO, K, ZETA = 6.42e6, 268.33, 83.33e6, 0.25
C = 2.0 * ZETA * math.sqrt(RHO * K)
M, Q0, C_H = 750.0, 80e3, 1.1864e11
BETA = (K / (4.0 * EI)) ** 0.25
CMIN = (4.0 * EI * K / RHO**2) ** 0.25
K_H = 1.5 * C_H ** (2.0 / 3.0) * Q0 ** (1.0 / 3.0)
TRACK = (EI, RHO, K, C)
WHEEL = (M, Q0, C_H)
TWO_PI = 2.0 * math.pi


def rel(a, b):
    return float(np.max(np.abs(np.asarray(a) - b)) / np.max(np.abs(b)))


# --- the receptance ---------------------------------------------------------------


def test_static_winkler_deflection():
    """v = omega = 0: the point-load deflection F beta / (2 k) = F / (8 EI beta^3)."""
    alpha = rc.moving_receptance(0.0, 0.0, EI, RHO, K, 0.0)
    assert rel(alpha, 1.0 / (8.0 * EI * BETA**3)) < 1e-12  # measured 0
    assert rel(alpha, BETA / (2.0 * K)) < 1e-12
    # a dashpot does nothing to a load standing still
    assert rel(rc.moving_receptance(0.0, 0.0, *TRACK), BETA / (2.0 * K)) < 1e-12


@pytest.mark.parametrize("ratio", [0.05, 0.5, 0.9, 0.95])
def test_moving_constant_load_undamped(ratio):
    """omega = 0, c = 0: alpha = beta / (2 k sqrt(1 - (v/c_min)^2)).

    In s = kappa/beta the integral is int ds / (s^4 - 4 a^2 s^2 + 4), a = v/c_min,
    and int dx / (x^4 + p x^2 + q) = pi / (sqrt(q) sqrt(2 sqrt(q) + p)).
    """
    alpha = rc.moving_receptance(0.0, ratio * CMIN, EI, RHO, K, 0.0)
    ref = BETA / (2.0 * K * math.sqrt(1.0 - ratio**2))
    assert rel(alpha, ref) < 1e-12  # measured <= 2.3e-16


@pytest.mark.parametrize("ratio", [0.05, 0.5, 0.9, 0.95])
def test_moving_constant_load_damped(ratio):
    """omega = 0, c > 0: the steady deflection under the load, against quadrature."""
    v = ratio * CMIN
    alpha = rc.moving_receptance(0.0, v, *TRACK)
    assert abs(alpha.imag) < 1e-14 * abs(alpha)  # real: alpha(-0) = conj alpha(0)
    assert rel(alpha, rc.point_receptance_quadrature(0.0, v, *TRACK)) < 1e-8
    # damping lowers the undamped steady deflection (measured by 0.02 to 61 %)
    assert alpha.real < BETA / (2.0 * K * math.sqrt(1.0 - ratio**2))


@pytest.mark.parametrize(
    "f, ratio",
    [(10.0, 0.5), (60.0, 0.5), (60.0, 0.9), (300.0, 0.9), (-150.0, 0.9),
     (1000.0, 0.5), (88.7, 0.95), (60.0, 0.0)],
)  # fmt: skip
def test_receptance_against_quadrature(f, ratio):
    """The residue sum equals the real-axis wavenumber integral (measured < 1e-15)."""
    v = ratio * CMIN
    alpha = rc.moving_receptance(TWO_PI * f, v, *TRACK)
    assert rel(alpha, rc.point_receptance_quadrature(TWO_PI * f, v, *TRACK)) < 1e-8


@pytest.mark.parametrize("c", [C, 0.0])
def test_fixed_harmonic_load_closed_form(c):
    """v = 0: alpha = gamma / (2 K), gamma^4 = K/(4 EI), K = k - rho omega^2 + i c omega

    The principal fourth root, continued onto K < 0 from sign(Im K) = sign(omega)
    when c = 0 (above the cut-off sqrt(k/rho) = 557 rad/s the beam radiates).
    """
    om = TWO_PI * np.array([-800.0, -90.0, -10.0, 10.0, 60.0, 90.0, 120.0, 800.0])
    big_k = K - RHO * om**2 + 1j * c * om
    # numpy's power ignores the sign of a zero imaginary part: root the upper
    # half-plane value and conjugate where omega < 0
    upper = np.where(om < 0, np.conj(big_k), big_k)
    gamma = (upper / (4.0 * EI)) ** 0.25
    gamma = np.where(om < 0, np.conj(gamma), gamma)
    alpha = rc.moving_receptance(om, 0.0, EI, RHO, K, c)
    assert rel(alpha, gamma / (2.0 * big_k)) < 1e-12  # measured 4e-16, 3e-15
    # the load does work on the beam, -omega Im(alpha) / 2 per unit amplitude^2:
    # Im alpha < 0 for omega > 0 (= 0 without damping below the cut-off)
    radiating = (om > 0) & ((c > 0) | (RHO * om**2 > K))
    assert np.all(alpha[radiating].imag < 0)
    assert np.all(alpha[(om > 0) & ~radiating].imag == 0)


@pytest.mark.parametrize("omega", [500.0, 2000.0, -2000.0])
def test_undamped_limit_is_continuous(omega):
    """c = 0 (roots on the real axis, the radiation rule) is the limit c -> 0+."""
    v = 0.5 * CMIN
    alpha0 = rc.moving_receptance(omega, v, EI, RHO, K, 0.0)
    d = [abs(rc.moving_receptance(omega, v, EI, RHO, K, e * C) - alpha0) for e in
         (1e-5, 1e-6)]  # fmt: skip
    assert d[0] < 1e-4 * abs(alpha0)  # measured 2.4e-6 and 1.1e-6
    assert d[0] / d[1] == pytest.approx(10.0, rel=1e-3)  # O(c): linear in c


@pytest.mark.parametrize("ratio", [0.5, 0.9])
def test_conjugate_symmetry(ratio):
    om = np.linspace(0.0, TWO_PI * 2000.0, 1001)
    a_pos = rc.moving_receptance(om, ratio * CMIN, *TRACK)
    a_neg = rc.moving_receptance(-om, ratio * CMIN, *TRACK)
    assert rel(a_neg, np.conj(a_pos)) < 1e-14  # measured ~1e-16


def second_difference_order(values_h, values_h2):
    """max|second difference| on a grid of step h over that on the step h/2 one."""
    return np.abs(np.diff(values_h, 2)).max() / np.abs(np.diff(values_h2, 2)).max()


@pytest.mark.parametrize("ratio", [0.05, 0.5, 0.9, 0.95])
def test_continuous_in_omega(ratio):
    """No jumps from the root selection: second differences scale as h^2.

    A jump of size J at one point leaves a second difference ~J on any grid (ratio
    1); a smooth alpha gives h^2 |alpha''| (ratio 4).
    """
    n = 10_000
    om_h = np.linspace(-TWO_PI * 2500.0, TWO_PI * 2500.0, n + 1)
    om_h2 = np.linspace(-TWO_PI * 2500.0, TWO_PI * 2500.0, 2 * n + 1)
    a_h = rc.moving_receptance(om_h, ratio * CMIN, *TRACK)
    a_h2 = rc.moving_receptance(om_h2, ratio * CMIN, *TRACK)
    assert second_difference_order(a_h, a_h2) == pytest.approx(4.0, rel=0.02)  # 3.999
    assert np.abs(np.diff(a_h, 2)).max() < 1e-2 * np.abs(a_h).max()  # measured 6e-4


@pytest.mark.parametrize("f", [0.0, 60.0, 300.0, 2000.0])
def test_continuous_in_speed(f):
    n = 10_000
    v_h = np.linspace(0.0, 0.95 * CMIN, n + 1)
    v_h2 = np.linspace(0.0, 0.95 * CMIN, 2 * n + 1)
    a_h = rc.moving_receptance(TWO_PI * f, v_h, *TRACK)
    a_h2 = rc.moving_receptance(TWO_PI * f, v_h2, *TRACK)
    assert second_difference_order(a_h, a_h2) == pytest.approx(4.0, rel=0.02)


# --- the contact force ------------------------------------------------------------


@pytest.mark.parametrize("ratio", [0.5, 0.9])
def test_transfer_solves_the_coupled_equations(ratio):
    """H = q^/r^ from the three equations solved numerically per frequency.

    q^ = k_H (w^ + r^ - u^), w^ = -alpha q^, -M omega^2 u^ = q^, for r^ = 1.
    """
    v = ratio * CMIN
    om = TWO_PI * np.array([-400.0, 1.0, 20.0, 65.0, 200.0, 1000.0, 4000.0])
    alpha = rc.moving_receptance(om, v, *TRACK)
    q = []
    for w_, a_ in zip(om, alpha, strict=True):
        system = np.array([[1.0, -K_H, K_H], [a_, 1.0, 0.0], [1.0, 0.0, M * w_**2]])
        q.append(np.linalg.solve(system, [K_H, 0.0, 0.0])[0])
    assert rel(rc.contact_transfer(om, v, *TRACK, *WHEEL), np.array(q)) < 1e-12  # 4e-16
    assert rc.contact_transfer(0.0, v, *TRACK, *WHEEL) == 0.0  # regular at omega = 0


@pytest.mark.parametrize("ratio, f0", [(0.5, 20.0), (0.5, 60.0), (0.9, 60.0),
                                       (0.9, 250.0)])  # fmt: skip
def test_harmonic_steady_amplitude(ratio, f0):
    """r = a cos(omega0 t) from t = 0: once the start transient has died, q is
    a |H(omega0)| cos(omega0 t + arg H) (fit over whole periods; measured <= 4e-11)."""
    v, w0, amp, dt = ratio * CMIN, TWO_PI * f0, 1e-4, 1e-4
    t = np.arange(6001) * dt
    q = rc.linear_contact_force(amp * np.cos(w0 * t), dt, v, *TRACK, *WHEEL)
    fit = (t >= 0.3) & (t < 0.3 + math.floor(0.25 * f0) / f0)
    basis = np.column_stack([np.cos(w0 * t[fit]), np.sin(w0 * t[fit])])
    (ca, sa), *_ = np.linalg.lstsq(basis, q[fit], rcond=None)
    h = rc.contact_transfer(w0, v, *TRACK, *WHEEL)
    assert abs(math.hypot(ca, sa) / (amp * abs(h)) - 1.0) < 1e-6
    assert abs((ca - 1j * sa) / (amp * h) - 1.0) < 1e-6  # the phase too
    assert np.max(np.abs(q[fit] - basis @ [ca, sa])) < 1e-6 * amp * abs(h)


def gaussian_dip(tau, a=1e-3, per_tau=50, span=8.0):
    """t [s], r = -a exp(-x^2/2), d^2r/dt^2 and d^4r/dt^4, x = (t - span tau)/tau."""
    dt = tau / per_tau
    t = np.arange(int(2 * span * per_tau) + 1) * dt
    x = (t - span * tau) / tau
    g = np.exp(-0.5 * x * x)
    r2 = -a * (x * x - 1.0) * g / tau**2
    r4 = -a * (x**4 - 6.0 * x * x + 3.0) * g / tau**4
    return dt, t, -a * g, r2, r4


def test_rigid_track_is_the_wheel_on_its_hertz_spring():
    """EI, k -> 1e12 x (alpha k_H ~ 1e-11): M u'' = k_H (r - u), q = k_H (r - u),
    integrated by DOP853 (rtol 1e-12) over a Gaussian dip (tau = 10 ms)."""
    scale = 1e12
    ei, k = EI * scale, K * scale
    track = (ei, RHO, k, 2.0 * ZETA * math.sqrt(RHO * k))
    v = 0.5 * CMIN
    om = TWO_PI * np.array([10.0, 100.0, 400.0, 1000.0])
    sdof = -M * om**2 * K_H / (K_H - M * om**2)
    assert rel(rc.contact_transfer(om, v, *track, *WHEEL), sdof) < 1e-9  # 1.9e-11

    tau, a = 0.01, 1e-3
    dt, t, r, _, _ = gaussian_dip(tau, a)
    q = rc.linear_contact_force(r, dt, v, *track, *WHEEL)

    def rhs(time, y):
        dip = -a * math.exp(-0.5 * ((time - 8.0 * tau) / tau) ** 2)
        return [y[1], K_H * (dip - y[0]) / M]

    period = TWO_PI * math.sqrt(M / K_H)
    sol = solve_ivp(rhs, (0.0, t[-1]), [0.0, 0.0], method="DOP853", t_eval=t,
                    rtol=1e-12, atol=1e-16, max_step=period / 4)  # fmt: skip
    assert rel(q, K_H * (r - sol.y[0])) < 1e-6  # measured 8.7e-12


def test_low_frequency_wheel_follows_the_rail():
    """Slow dips: q -> M r'' with a relative error O(tau^-2), and the next term
    -M^2 (1/k_H + alpha(0)) r'''' leaves O(tau^-3) (H = -M om^2 [1 + M om^2
    (1/k_H + alpha(0)) + O(om^3)]). Gaussian dips, tau = 20 to 160 ms."""
    v = 0.9 * CMIN
    alpha0 = rc.moving_receptance(0.0, v, *TRACK).real
    taus = np.array([0.02, 0.04, 0.08, 0.16])
    first, second = [], []
    for tau in taus:
        dt, _, r, r2, r4 = gaussian_dip(tau)
        q = rc.linear_contact_force(r, dt, v, *TRACK, *WHEEL)
        lead = M * r2
        first.append(rel(q, lead))
        second.append(np.max(np.abs(q - lead + M**2 * (1 / K_H + alpha0) * r4))
                      / np.max(np.abs(lead)))  # fmt: skip
    slope1 = np.polyfit(np.log(taus), np.log(first), 1)[0]
    slope2 = np.polyfit(np.log(taus), np.log(second), 1)[0]
    assert slope1 == pytest.approx(-2.0, abs=0.05)  # measured -1.987
    assert slope2 == pytest.approx(-3.0, abs=0.1)  # measured -2.989
    assert first[-1] < 1.2e-3 and second[-1] < 6e-5  # measured 1.0e-3, 5.0e-5


def test_constant_elevation_carries_no_force():
    """H(0) = 0: a constant offset of r changes nothing, r constant gives q = 0."""
    dt, _, r, _, _ = gaussian_dip(0.02)
    v = 0.9 * CMIN
    q = rc.linear_contact_force(r, dt, v, *TRACK, *WHEEL)
    q_offset = rc.linear_contact_force(r + 5e-3, dt, v, *TRACK, *WHEEL)
    assert rel(q_offset, q) < 1e-12  # measured 5e-13
    assert not np.any(rc.linear_contact_force(np.full(100, 1e-3), dt, v, *TRACK,
                                              *WHEEL))  # fmt: skip


def test_arguments_are_validated():
    with pytest.raises(ValueError, match="`dt`"):
        rc.linear_contact_force(np.zeros(10), -1.0, 100.0, *TRACK, *WHEEL)
    with pytest.raises(ValueError, match="`c`"):
        rc.moving_receptance(0.0, 0.0, EI, RHO, K, -1.0)
    with pytest.raises(ValueError, match="`omega`"):
        rc.moving_receptance(1j, 0.0, *TRACK)

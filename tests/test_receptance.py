"""The moving-frame receptance reference (benchmarks/receptance.py) against
independent evaluations.

Table 1 throughout: EI = 6.42e6 N m^2, rho = 268.33 kg/m, k = 83.33e6 N/m^2,
zeta = 0.25 (c = 2 zeta sqrt(rho k)), M = 750 kg, Q0 = 80 kN, C_H = 1.1864e11
N/m^1.5. References: closed forms (static and moving constant load on a Winkler
beam, the fixed harmonic load on a Kelvin beam), the wavenumber integral by
quadrature, the coupled equations solved per frequency, the rigid-track wheel by an
ODE solver and the low-frequency expansion of the contact force; for several wheels
(the last sections) the cross receptance by oscillatory quadrature, the Winkler
line, the single-wheel reference, an independent elimination per frequency and a
rigid-track bogie by an ODE solver. Sign convention:
w, u, r positive upward; Q >= 0 pushes down; time harmonics e^{i omega t}.
"""

import math

import numpy as np
import pytest
from conftest import load_benchmark
from scipy.integrate import quad, solve_ivp
from scipy.special import erf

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


# --- several wheels: the cross receptance ----------------------------------------


def cross_quadrature(omega, dxi, v, track=TRACK, epsrel=1e-12):
    """alpha(omega, dxi) [m/N] = (1/2 pi) int e^{i kappa dxi} / D(kappa) dkappa by
    direct quadrature on the real axis (dxi != 0, c > 0), D from its physical form.

    Folded onto s = kappa / beta >= 0: int f(s) e^{i w s} ds = int_0^inf
    [f(s) + f(-s)] cos(w s) + i [f(s) - f(-s)] sin(w s) ds, w = beta dxi, with
    QUADPACK's oscillatory weights (QAWO on pieces, QAWF on the tail).
    """
    ei, rho, k, c = track
    beta = (k / (4.0 * ei)) ** 0.25
    w = beta * dxi

    def inv_d(s):
        kappa = beta * s
        big_omega = omega - v * kappa
        return 1.0 / (ei * kappa**4 - rho * big_omega**2 + 1j * c * big_omega + k)

    def even(s):
        return inv_d(s) + inv_d(-s)

    def odd(s):
        return inv_d(s) - inv_d(-s)

    span = 4.0 * (1.0 + math.sqrt(abs(omega) / math.sqrt(k / rho)))
    points = np.linspace(0.0, span, 33)
    grid = np.linspace(-span, span, 4097)
    scale = np.trapezoid(np.abs(inv_d(grid)), grid)
    opts = dict(complex_func=True, epsabs=epsrel * scale / points.size, limit=400)
    total = 0.0
    for lo, hi in zip(points[:-1], points[1:], strict=True):
        total += quad(even, lo, hi, weight="cos", wvar=w, epsrel=epsrel, **opts)[0]
        total += 1j * quad(odd, lo, hi, weight="sin", wvar=w, epsrel=epsrel, **opts)[0]
    # QAWF on [span, inf): an absolute tolerance only
    tail = dict(complex_func=True, epsabs=epsrel * scale / points.size, limlst=100)
    total += quad(even, span, np.inf, weight="cos", wvar=w, **tail)[0]
    total += 1j * quad(odd, span, np.inf, weight="sin", wvar=w, **tail)[0]
    return beta * total / (2.0 * math.pi)


@pytest.mark.parametrize(
    "f, ratio", [(0.0, 0.2), (0.0, 0.9), (30.0, 0.5), (120.0, 0.95), (300.0, 0.5),
                 (-150.0, 0.9), (600.0, 0.9)],
)  # fmt: skip
def test_cross_receptance_against_quadrature(f, ratio):
    """Both signs of dxi (ahead of and behind the load) against the real-axis
    integral, relative to |alpha(omega, 0)| (measured <= 2.8e-15; |alpha| down to
    1e-6 of it at -9 m)."""
    v, om = ratio * CMIN, TWO_PI * f
    dxi = np.array([-9.0, -2.5, -0.4, 0.3, 1.25, 2.5, 6.0])
    alpha = rc.cross_receptance(om, dxi, v, *TRACK)
    ref = np.array([cross_quadrature(om, x, v) for x in dxi])
    scale = abs(rc.moving_receptance(om, v, *TRACK))
    assert np.max(np.abs(alpha - ref)) < 1e-10 * scale
    # scalar calls are the vector's elements
    assert rc.cross_receptance(om, dxi[1], v, *TRACK) == alpha[1]


@pytest.mark.parametrize("c", [C, 0.0])
def test_cross_receptance_static_winkler_line(c):
    """v = omega = 0: beta / (2 k) e^{-beta|x|} (cos beta x + sin beta|x|), with or
    without damping (measured 2e-16 of alpha(0, 0))."""
    x = np.linspace(-12.0, 12.0, 241)
    bx = BETA * np.abs(x)
    ref = BETA / (2.0 * K) * np.exp(-bx) * (np.cos(bx) + np.sin(bx))
    alpha = rc.cross_receptance(0.0, x, 0.0, EI, RHO, K, c)
    assert np.max(np.abs(alpha - ref)) < 1e-13 * BETA / (2.0 * K)


@pytest.mark.parametrize("c", [C, 0.0])
def test_cross_receptance_at_zero_is_the_point_receptance(c):
    """dxi = 0 (and -0.0) is moving_receptance's residue sum, bit for bit; dxi -> 0-
    (the lower roots) meets it to rounding (measured <= 1.5e-13)."""
    om = np.linspace(-TWO_PI * 2000.0, TWO_PI * 2000.0, 801)
    for ratio in (0.0, 0.5, 0.9, 0.95):
        point = rc.moving_receptance(om, ratio * CMIN, EI, RHO, K, c)
        assert np.array_equal(rc.cross_receptance(om, 0.0, ratio * CMIN, EI, RHO, K,
                                                  c), point)  # fmt: skip
        assert np.array_equal(rc.cross_receptance(om, -0.0, ratio * CMIN, EI, RHO, K,
                                                  c), point)  # fmt: skip
        if c > 0:
            below = rc.cross_receptance(om, -1e-13, ratio * CMIN, EI, RHO, K, c)
            assert np.max(np.abs(below - point)) < 1e-10 * np.max(np.abs(point))


@pytest.mark.parametrize("ratio", [0.0, 0.5, 0.9])
def test_cross_receptance_symmetries(ratio):
    """alpha(-omega, dxi) = conj alpha(omega, dxi) (real time signals), and the
    mirror x -> -x: alpha(omega, dxi; v) = alpha(omega, -dxi; -v) (measured
    <= 4.4e-16 and <= 4.8e-16 of max|alpha|)."""
    v = ratio * CMIN
    om = np.linspace(0.0, TWO_PI * 2000.0, 401)[:, None]
    dxi = np.array([-20.0, -5.0, -1.0, 0.0, 0.7, 2.5, 18.0])[None, :]
    a = rc.cross_receptance(om, dxi, v, *TRACK)
    assert a.shape == (401, 7)
    peak = np.max(np.abs(a))
    assert np.max(np.abs(rc.cross_receptance(-om, dxi, v, *TRACK) - np.conj(a))) < (
        1e-14 * peak
    )
    assert np.max(np.abs(rc.cross_receptance(om, -dxi, -v, *TRACK) - a)) < 1e-14 * peak


@pytest.mark.parametrize("dxi", [-3.0, 4.0])
def test_cross_receptance_undamped_limit(dxi):
    """c = 0 away from the load (radiating roots, |e^{i kappa dxi}| = 1) is the limit
    c -> 0+, linear in c (measured |diff| 4.3e-6 and 5.2e-6 of |alpha| at
    c = 1e-5 C, ratio 10.000)."""
    v, om = 0.5 * CMIN, 2000.0
    a0 = rc.cross_receptance(om, dxi, v, EI, RHO, K, 0.0)
    d = [abs(rc.cross_receptance(om, dxi, v, EI, RHO, K, e * C) - a0) for e in
         (1e-5, 1e-6)]  # fmt: skip
    assert d[0] < 1e-4 * abs(a0)
    assert d[0] / d[1] == pytest.approx(10.0, rel=1e-3)


# --- several wheels: the contact forces -------------------------------------------


def one_mass_wheels(n_wheels, m=M):
    """mass, damp, stiff, contacts of J independent one-mass wheels."""
    zero = np.zeros((n_wheels, n_wheels))
    return np.eye(n_wheels) * m, zero, zero, list(range(n_wheels))


def bogie(m_w=1500.0, m_f=2600.0, i_f=1500.0, k_p=4.8e6, c_p=2.5e4, a=1.25, sky=0.0):
    """A two-axle bogie: DOFs (z, phi, u_0, u_1), frame bounce z and pitch phi (nose
    up), wheel i at x_i = +a (leading) and -a from the frame's centre on a primary
    spring k_p and dashpot c_p stretched by u_i - z - x_i phi; `sky` an absolute
    dashpot on z. Returns mass, damp, stiff, contacts and offsets (0, 2a)."""
    stiff, damp = np.zeros((4, 4)), np.zeros((4, 4))
    for i, x in enumerate((a, -a)):
        e = np.zeros(4)
        e[[0, 1, 2 + i]] = -1.0, -x, 1.0
        stiff += k_p * np.outer(e, e)
        damp += c_p * np.outer(e, e)
    damp[0, 0] += sky
    return np.diag([m_f, i_f, m_w, m_w]), damp, stiff, [2, 3], (0.0, 2.0 * a)


def test_one_wheel_is_the_single_wheel_reference():
    """J = 1, mass [[M]], no spring: linear_contact_force (measured 2.1e-16 of the
    peak), and contact_transfers is contact_transfer (measured 2.4e-16)."""
    v = 0.9 * CMIN
    dt, _, r, _, _ = gaussian_dip(0.01)
    q1 = rc.linear_contact_force(r, dt, v, *TRACK, *WHEEL)
    vehicle = one_mass_wheels(1)
    q = rc.linear_contact_forces(r[None], dt, [0.0], v, *TRACK, *vehicle, Q0, C_H)
    assert q.shape == (1, r.size)
    assert rel(q[0], q1) < 1e-10
    om = TWO_PI * np.array([-300.0, 0.0, 1.0, 60.0, 1000.0])
    h = rc.contact_transfers(om, [0.0], v, *TRACK, *vehicle, Q0, C_H)
    assert h.shape == (5, 1, 1)
    assert rel(h[:, 0, 0], rc.contact_transfer(om, v, *TRACK, *WHEEL)) < 1e-12


@pytest.mark.parametrize("ratio", [0.5, 0.9])
def test_far_apart_wheels_are_independent_close_ones_are_not(ratio):
    """Two one-mass wheels over dips of their own: 500 m apart the beam's coupling
    has decayed, each is the one-wheel answer for its r (measured <= 5.2e-16 of the
    peak); 2.5 m apart the cross terms change the forces by 2.2 to 15 % of the
    peak, and a wheel on a flat rail feels its neighbour's dip (4.3 and 9.0 %)."""
    v = ratio * CMIN
    dt, _, r, _, _ = gaussian_dip(0.01)
    rows = np.vstack([r, 0.6 * np.roll(r, 60)])  # a second, shallower, later dip
    single = [rc.linear_contact_force(row, dt, v, *TRACK, *WHEEL) for row in rows]
    vehicle = one_mass_wheels(2)
    far = rc.linear_contact_forces(rows, dt, [0.0, 500.0], v, *TRACK, *vehicle, Q0,
                                   C_H)  # fmt: skip
    for i in range(2):
        assert rel(far[i], single[i]) < 1e-12
    near = rc.linear_contact_forces(rows, dt, [0.0, 2.5], v, *TRACK, *vehicle, Q0,
                                    C_H)  # fmt: skip
    for i in range(2):
        assert rel(near[i], single[i]) > 0.01
    flat = np.vstack([r, np.zeros_like(r)])
    q = rc.linear_contact_forces(flat, dt, [0.0, 2.5], v, *TRACK, *vehicle, Q0, C_H)
    assert np.max(np.abs(q[1])) > 0.01 * np.max(np.abs(single[0]))


def test_transfer_solves_the_eliminated_equations():
    """H of a bogie on the flexible track against an independent elimination per
    frequency (omega != 0): the vehicle's receptance R = B^T Z^-1 B at its contacts,
    (I + k_H (A + R)) q^ = k_H r^ with A from cross_receptance (measured 8e-13)."""
    mass, damp, stiff, contacts, offsets = bogie()
    v = 0.9 * CMIN
    om = TWO_PI * np.array([-200.0, 0.5, 3.0, 12.0, 65.0, 140.0, 800.0])
    h = rc.contact_transfers(om, offsets, v, *TRACK, mass, damp, stiff, contacts, Q0,
                             C_H)  # fmt: skip
    d = np.asarray(offsets)
    sel = np.eye(4)[:, contacts]
    for w, hh in zip(om, h, strict=True):
        z = stiff - w**2 * mass + 1j * w * damp
        recept = sel.T @ np.linalg.solve(z, sel)
        a = rc.cross_receptance(w, d[None, :] - d[:, None], v, *TRACK)
        ref = np.linalg.solve(np.eye(2) + K_H * (a + recept), K_H * np.eye(2))
        assert rel(hh, ref) < 1e-10
    # the free bogie (stiff of rank 2: bounce and pitch) is regular at omega = 0,
    # where a constant elevation carries no force
    assert np.linalg.matrix_rank(stiff) == 2
    h0 = rc.contact_transfers(0.0, offsets, v, *TRACK, mass, damp, stiff, contacts,
                              Q0, C_H)  # fmt: skip
    assert np.max(np.abs(h0)) < 1e-9 * K_H  # measured 7e-18 k_H
    a0 = rc.cross_receptance(0.0, d[None, :] - d[:, None], v, *TRACK)
    # the block system with its first row / k_H and q^ = k_H p^ (dimensionless)
    block = np.block([[stiff / K_H, -sel], [sel.T, np.eye(2) + K_H * a0]])
    assert np.linalg.cond(block) < 1e5  # measured 3.2e3


def bogie_ode(t, rows_fn, mass, damp, stiff, contacts):
    """q (J, N) of the vehicle on linearised Hertz springs over a rigid rail:
    mass y'' + damp y' + stiff y = B q, q = k_H (r - B^T y), DOP853."""
    n = mass.shape[0]
    sel = np.eye(n)[:, contacts]
    m_inv = np.linalg.inv(mass)

    def rhs(time, state):
        y, yd = state[:n], state[n:]
        q = K_H * (rows_fn(time) - sel.T @ y)
        return np.concatenate([yd, m_inv @ (sel @ q - damp @ yd - stiff @ y)])

    period = TWO_PI * math.sqrt(mass[contacts[0], contacts[0]] / K_H)
    sol = solve_ivp(rhs, (0.0, t[-1]), np.zeros(2 * n), method="DOP853", t_eval=t,
                    rtol=1e-12, atol=1e-16, max_step=period / 4)  # fmt: skip
    return K_H * (rows_fn(t) - sel.T @ sol.y[:n])


@pytest.mark.parametrize("sky", [0.0, 5e4])
def test_rigid_track_bogie_against_ode(sky):
    """EI, k -> 1e12 x (alpha k_H ~ 1e-11): the bogie on its Hertz springs over a
    Gaussian dip followed by a smooth settlement step (tau = 10 ms, 2a = 2.5 m,
    0.5 c_ph,min) against DOP853 (rtol 1e-12). sky = 5e4 N s/m damps the frame's
    bounce absolutely, so H = O(omega) and G(0) != 0 matters (the step: sum s != 0;
    with G(0) = 0 the doubling check never converges). Measured 9.1e-12 and
    1.1e-11 of the peak."""
    scale = 1e12
    ei, k = EI * scale, K * scale
    track = (ei, RHO, k, 2.0 * ZETA * math.sqrt(RHO * k))
    mass, damp, stiff, contacts, offsets = bogie(sky=sky)
    v, tau, a = 0.5 * CMIN, 0.01, 1e-3
    dt = tau / 50
    t = np.arange(1001) * dt
    delays = np.asarray(offsets)[:, None] / v

    def rows_fn(time):
        x = (np.atleast_1d(time) - delays) / tau
        r = -a * np.exp(-0.5 * (x - 8.0) ** 2) - 0.25 * a * (1.0 + erf(x - 13.0))
        return r[:, 0] if np.ndim(time) == 0 else r

    q = rc.linear_contact_forces(rows_fn(t), dt, offsets, v, *track, mass, damp,
                                 stiff, contacts, Q0, C_H)  # fmt: skip
    ref = bogie_ode(t, rows_fn, mass, damp, stiff, contacts)
    assert rel(q, ref) < 1e-8


def test_harmonic_steady_state_of_a_bogie():
    """r_i = Re(a_i e^{i omega0 t}) on the flexible track at 0.9 c_ph,min, 40 Hz, two
    wheels of a well-damped bogie (c_p = 1e5 N s/m), switched on and off smoothly
    (sin^2 ramps of 0.1 s): once the start transient has died, q_i = Re(sum_j H_ij
    a_j e^{i omega0 t}) (over 0.45 to 0.75 s; measured 6.4e-11 of the amplitude)."""
    mass, damp, stiff, contacts, offsets = bogie(c_p=1e5)
    v, w0, dt = 0.9 * CMIN, TWO_PI * 40.0, 2e-4
    t = np.arange(5001) * dt
    ramp = np.sin(0.5 * np.pi * np.clip(np.minimum(t, t[-1] - t) / 0.1, 0, 1)) ** 2
    amp = 1e-4 * np.array([1.0, 0.5 * np.exp(-2j)])
    rows = np.real(amp[:, None] * np.exp(1j * w0 * t)) * ramp
    q = rc.linear_contact_forces(rows, dt, offsets, v, *TRACK, mass, damp, stiff,
                                 contacts, Q0, C_H)  # fmt: skip
    h = rc.contact_transfers(w0, offsets, v, *TRACK, mass, damp, stiff, contacts,
                             Q0, C_H)  # fmt: skip
    steady = np.real((h @ amp)[:, None] * np.exp(1j * w0 * t))
    fit = (t >= 0.45) & (t <= 0.75)
    assert np.max(np.abs(q[:, fit] - steady[:, fit])) < 1e-8 * np.max(np.abs(steady))
    # the cross terms are in it: H_ij a_j, j != i, is 13 and 50 % of each amplitude
    assert np.all(np.abs(h @ amp - np.diag(h) * amp) > 0.01 * np.abs(h @ amp))


def test_multi_wheel_arguments_are_validated():
    mass, damp, stiff, contacts, offsets = bogie()
    r = np.zeros((2, 50))
    args = dict(r=r, dt=1e-4, offsets=offsets, v=200.0, EI=EI, rho=RHO, k=K, c=C,
                mass=mass, damp=damp, stiff=stiff, contacts=contacts, Q0=Q0,
                C_H=C_H)  # fmt: skip

    def call(**change):
        return rc.linear_contact_forces(**{**args, **change})

    assert not np.any(call())  # flat rail: no force
    bad = [
        ("`r`", dict(r=np.zeros((3, 50)))),
        ("`r`", dict(r=np.zeros(50))),
        ("`r`", dict(r=np.full((2, 50), np.nan))),
        ("`offsets`", dict(offsets=(0.5, 3.0))),
        ("`offsets`", dict(offsets=(0.0, -2.5))),
        ("`offsets`", dict(offsets=[[0.0, 2.5]])),
        ("`contacts`", dict(contacts=[2, 2])),
        ("`contacts`", dict(contacts=[2, 4])),
        ("`contacts`", dict(contacts=[2])),
        ("`contacts`", dict(contacts=[2.0, 3.0])),
        ("`mass`", dict(mass=mass[:3, :3])),
        ("`mass`", dict(mass=-mass)),
        ("`stiff`", dict(stiff=stiff + np.triu(np.ones((4, 4)), 1))),
        ("`stiff`", dict(stiff=-stiff)),
        ("`damp`", dict(damp=np.zeros((3, 3)))),
        ("`Q0`", dict(Q0=0.0)),
        ("`C_H`", dict(C_H=-1.0)),
        ("`dt`", dict(dt=0.0)),
        ("`v`", dict(v=math.inf)),
        ("`c`", dict(c=-1.0)),
        ("`tol`", dict(tol=2.0)),
        ("`pad_factor`", dict(pad_factor=1.0)),
        # a wheelless frame: a rigid-body mode that moves no contact DOF
        ("`stiff`", dict(stiff=np.zeros((4, 4)))),
    ]
    for name, change in bad:
        with pytest.raises(ValueError, match=name):
            call(**change)
    # three wheels on one rigid frame: statically indeterminate
    k3 = np.zeros((5, 5))
    for i, x in enumerate((1.5, 0.0, -1.5)):
        e = np.zeros(5)
        e[[0, 1, 2 + i]] = -1.0, -x, 1.0
        k3 += 4.8e6 * np.outer(e, e)
    with pytest.raises(ValueError, match="indeterminate"):
        call(r=np.zeros((3, 50)), offsets=(0.0, 1.5, 3.0), contacts=[2, 3, 4],
             mass=np.diag([2600.0, 1500.0, 1500.0, 1500.0, 1500.0]), damp=k3 * 1e-3,
             stiff=k3)  # fmt: skip
    with pytest.raises(ValueError, match="`dxi`"):
        rc.cross_receptance(0.0, math.nan, 0.0, *TRACK)
    with pytest.raises(ValueError, match="`omega`"):
        rc.cross_receptance(1j, 0.0, 0.0, *TRACK)

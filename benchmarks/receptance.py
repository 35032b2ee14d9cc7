"""Moving-frame receptance of the paper's continuum track, and the linear contact force.

    python3 benchmarks/receptance.py

An independent frequency-domain reference (nothing here is taken from solver/). The
model is the paper's: an infinite Euler-Bernoulli beam (EI [N m^2], rho [kg/m]) on a
homogeneous Kelvin foundation (k [N/m^2], c [N s/m^2]; the paper's c = 2 zeta
sqrt(rho k)), a one-mass wheel (M [kg], dead load Q0 [N]) moving at constant speed v
[m/s] in +x, and a Hertz contact (C_H [N/m^1.5]); paper.md Eqs. (1)-(3) and (36),
here homogeneous, not scaled by EI, and with a rail unevenness r:

    EI w'''' + rho w_tt + c w_t + k w = -Q(t) delta(x - v t),
    M u_tt = Q - Q0,    Q = C_H d^(3/2),  d = w(vt, t) + r(vt) - u  (d > 0),

r(x) [m] the rail-top unevenness (elevation, positive upward: a dip has r < 0).
Sign convention: w, u and r positive upward; Q >= 0 pushes the beam down. Time
harmonics are e^{i omega t} throughout, omega [rad/s].

Moving receptance
-----------------
Let xi = x - v t and drive the beam with a unit *upward* point load F e^{i omega t}
at xi = 0 (F = 1 N). The steady state is w = W(xi) e^{i omega t}, and with
W(xi) = (1/2 pi) int W~(kappa) e^{i kappa xi} dkappa,

    D(kappa) W~ = 1,
    D(kappa) = EI kappa^4 - rho Omega^2 + i c Omega + k,  Omega = omega - v kappa,

Omega being the frequency seen by a material point of the beam (Doppler). The
receptance at the load point is

    alpha(omega) = W(0) = (1/2 pi) int_{-inf}^{inf} dkappa / D(kappa)     [m/N].

With kappa = beta s, beta = (k / (4 EI))^(1/4) [1/m], EI beta^4 = k/4 and
D(beta s) = (k/4) P(s) with the monic quartic

    P(s) = s^4 + a2 s^2 + a1 s + a0,
    a2 = -rho v^2 / (EI beta^2) = -4 (v / c_ph,min)^2,
    a1 = (2 rho v omega - i c v) / (EI beta^3),
    a0 = 4 (1 - rho omega^2 / k + i c omega / k),

c_ph,min = (4 EI k / rho^2)^(1/4). 1/P decays as s^-4, so the contour closes in
either half-plane (there is no exponential factor at xi = 0); closing it in the upper
one,

    alpha(omega) = (4 beta / k) * i * sum_{Im s_j > 0} 1 / P'(s_j),
    P'(s) = 4 s^3 + 2 a2 s + a1,

a sum over the two roots s_j of P in the upper half-plane. Root selection: for c > 0
no root lies on the real axis for any real omega and v (on it Im D = c Omega vanishes
only at Omega = 0, where Re D = EI kappa^4 + k > 0), so the number of roots above
the axis cannot change as omega and v vary; at omega = v = 0 the roots are
s = +-1 +- i, two above and two below. Hence exactly two roots lie above for all
(omega, v), and the rule "the two roots of largest imaginary part" is exact and
makes alpha continuous in omega and v. For c = 0 (the limit c -> 0+) real roots can
occur (waves radiating from the load, e.g. v = 0 above the cut-off sqrt(k/rho)); a
root s_r on the real axis belongs to the half-plane it moves into for small c > 0:
ds/dc = -i Omega_r / (EI beta^4 P'(s_r)), so it counts as "above" when
Omega_r / P'(s_r) < 0 (for v = 0, omega > 0 that is the root kappa < 0: the
receptance then has Im alpha < 0, the load doing work). The roots come from Ferrari's
closed form, Newton-polished and checked by rebuilding the coefficients (Vieta);
where the check fails (near double roots) they are companion-matrix eigenvalues.
Static check (v = omega = c = 0): P = s^4 + 4, upper roots
+-1 + i, sum 1/P' = -i/8, alpha = beta / (2 k) = 1 / (8 EI beta^3), the Winkler
deflection F beta / (2 k) under a point load. alpha(-omega) = conj(alpha(omega)).

Linear contact force
--------------------
About the static state (penetration d0 = (Q0/C_H)^(2/3), constant under a load
moving uniformly on a homogeneous track) the Hertz law is linearised,
Q = Q0 + k_H (d - d0), k_H = 3/2 C_H d0^(1/2) = 1.5 C_H^(2/3) Q0^(1/3) [N/m]. With
q = Q - Q0 and hats the e^{i omega t} amplitudes of the perturbations at the wheel:

    q^ = k_H (w^ + r^ - u^),   w^ = -alpha q^ (q pushes down),
    -M omega^2 u^ = q^  =>  u^ = -q^ / (M omega^2),

so that q^ (1 + k_H alpha - k_H / (M omega^2)) = k_H r^, i.e.

    H(omega) = q^ / r^ = -k_H M omega^2 / (k_H - M omega^2 (1 + k_H alpha)),

regular at omega = 0 (H = 0: a constant elevation carries no dynamic force). Limits:
alpha -> 0 (rigid track) gives the wheel on its Hertz spring, -M omega^2 k_H /
(k_H - M omega^2); omega -> 0 gives H ~ -M omega^2, q = M d^2r/dt^2 (the wheel
follows the rail).

Discretisation (`linear_contact_force`): r_n = r(v t_n) at t_n = n dt is extended
with its end values (r_0 before, r_{N-1} after), so the backward differences
s_n = r_n - r_{n-1} (s_0 = 0) are localised even when the two end values differ, and
q^ = G s^ with G(omega) = H(omega) / (1 - e^{-i omega dt}) (G(0) = 0, since H =
O(omega^2)). The result is the response of the continuous system to the
band-limited interpolant of the samples: r must be resolved at dt (negligible
content near the Nyquist frequency pi/dt). The circular convolution of an FFT of
length L adds to q_n the impulse response g at lags n - m +- L; with s zero-padded
to L >= N + P those lags exceed the padding P, so the wrap-around is bounded by
sup_{|j| > P} |g_j| * ||s||_1. P is chosen a priori as the larger of
(pad_factor - 1) N and the time in which the beam's free waves decay by `tol`
(every wave of the Kelvin beam decays like exp(-c t / (2 rho)) when zeta < 1), and
checked a posteriori: the result for L is compared with the one for 2 L (a longer
padding), doubling until they agree to `tol` max|q|; the longer one is returned.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.fft as sfft
from scipy.integrate import quad

NEWTON_POLISH = 2  # Newton steps on each root (to ~1e-16 relative)
REAL_ROOT_TOL = 1e-9  # |Im s| / (1 + |s|) below which a root counts as real (c = 0)
VIETA_TOL = 1e-12  # |e_j(roots) - coefficient| / max|s|^j accepted from Ferrari
MAX_DOUBLINGS = 10  # a posteriori padding checks before giving up


def c_ph_min(EI, rho, k):
    """Minimum phase velocity [m/s] of the beam on a Winkler foundation."""
    return (4.0 * EI * k / rho**2) ** 0.25


def contact_stiffness(Q0, C_H):
    """Linearised Hertz stiffness k_H = 1.5 C_H^(2/3) Q0^(1/3) [N/m] at Q = Q0."""
    return 1.5 * C_H ** (2.0 / 3.0) * Q0 ** (1.0 / 3.0)


def _check_track(EI, rho, k, c):
    for name, value in (("EI", EI), ("rho", rho), ("k", k)):
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"`{name}` must be finite and > 0, got {value!r}.")
    if not (math.isfinite(c) and c >= 0):
        raise ValueError(f"`c` must be finite and >= 0 N s/m^2, got {c!r}.")


def _quartic(omega, v, EI, rho, k, c):
    """beta [1/m] and the coefficients (a2, a1, a0) of P(s), s = kappa / beta."""
    beta = (k / (4.0 * EI)) ** 0.25
    a2 = -rho * v**2 / (EI * beta**2)
    a1 = (2.0 * rho * v * omega - 1j * c * v) / (EI * beta**3)
    a0 = 4.0 * (1.0 - rho * omega**2 / k + 1j * c * omega / k)
    return beta, a2, a1, a0


def _companion_roots(a2, a1, a0):
    """Roots of s^4 + a2 s^2 + a1 s + a0 as companion-matrix eigenvalues, (n, 4)."""
    comp = np.zeros((a0.size, 4, 4), dtype=complex)
    comp[:, 0, 1] = -a2
    comp[:, 0, 2] = -a1
    comp[:, 0, 3] = -a0
    comp[:, 1, 0] = comp[:, 2, 1] = comp[:, 3, 2] = 1.0
    return np.linalg.eigvals(comp)


def _ferrari_roots(a2, a1, a0):
    """The same roots in closed form (Ferrari), (n, 4); checked in `_roots`."""
    # (s^2 + y)^2 = (2y - a2) s^2 - a1 s + y^2 - a0 is a perfect square when y solves
    # y^3 - a2/2 y^2 - a0 y + (4 a2 a0 - a1^2)/8 = 0 (resolvent cubic)
    b, c, d = -a2 / 2.0, -a0, (4.0 * a2 * a0 - a1 * a1) / 8.0
    p = c - b * b / 3.0
    q = 2.0 * b**3 / 27.0 - b * c / 3.0 + d
    root = np.sqrt(q * q / 4.0 + p**3 / 27.0)
    u = -q / 2.0 + np.where(np.real(np.conj(q) * root) >= 0, -root, root)
    u = u ** (1.0 / 3.0)
    turns = np.exp(2j * np.pi * np.arange(3) / 3.0)
    uk = u[:, None] * turns
    with np.errstate(divide="ignore", invalid="ignore"):
        zk = np.where(uk != 0, uk - p[:, None] / (3.0 * uk), 0.0)
    yk = zk - b[:, None] / 3.0
    # the y with the largest 2y - a2 keeps the split away from m = 0
    pick = np.argmax(np.abs(2.0 * yk - a2[:, None]), axis=1)
    y = np.take_along_axis(yk, pick[:, None], axis=1)[:, 0]
    m = np.sqrt(2.0 * y - a2 + 0j)
    with np.errstate(divide="ignore", invalid="ignore"):
        half = a1 / (2.0 * m)
    out = np.empty((a0.size, 4), dtype=complex)
    for j, (lin, const) in enumerate(((-m, y + half), (m, y - half))):
        # s^2 + lin s + const = 0 without cancellation
        disc = np.sqrt(lin * lin - 4.0 * const)
        sgn = np.where(np.real(np.conj(lin) * disc) >= 0, 1.0, -1.0)
        t1 = -(lin + sgn * disc) / 2.0
        with np.errstate(divide="ignore", invalid="ignore"):
            out[:, 2 * j] = t1
            out[:, 2 * j + 1] = const / t1
    return out


def _polish(s, a2, a1, a0):
    """Newton steps on each root, kept only where they lower |P|."""
    a2, a1, a0 = a2[:, None], a1[:, None], a0[:, None]
    p = ((s * s + a2) * s + a1) * s + a0
    for _ in range(NEWTON_POLISH):
        dp = (4.0 * s * s + 2.0 * a2) * s + a1
        with np.errstate(divide="ignore", invalid="ignore"):
            s_new = s - p / dp
            p_new = ((s_new * s_new + a2) * s_new + a1) * s_new + a0
        better = np.isfinite(p_new) & (np.abs(p_new) < np.abs(p))
        s, p = np.where(better, s_new, s), np.where(better, p_new, p)
    return s


def _vieta_ok(s, a2, a1, a0):
    """True where the four values are the roots: they rebuild the coefficients."""
    s0, s1, s2, s3 = s.T
    e1 = s0 + s1 + s2 + s3
    e2 = s0 * (s1 + s2 + s3) + s1 * (s2 + s3) + s2 * s3
    e3 = s0 * s1 * (s2 + s3) + (s0 + s1) * s2 * s3
    e4 = s0 * s1 * s2 * s3
    big = np.abs(s).max(axis=1)  # e_j ~ big^j
    with np.errstate(invalid="ignore"):
        ok = (
            (np.abs(e1) <= VIETA_TOL * big)
            & (np.abs(e2 - a2) <= VIETA_TOL * big**2)
            & (np.abs(e3 + a1) <= VIETA_TOL * big**3)
            & (np.abs(e4 - a0) <= VIETA_TOL * big**4)
        )
    return ok


def _roots(a2, a1, a0):
    """Roots of s^4 + a2 s^2 + a1 s + a0, shape (n, 4).

    Ferrari's closed form, Newton-polished; where the four values do not reproduce
    the coefficients (Vieta) to VIETA_TOL, the companion-matrix eigenvalues instead.
    """
    s = _polish(_ferrari_roots(a2, a1, a0), a2, a1, a0)
    bad = ~_vieta_ok(s, a2, a1, a0)
    if np.any(bad):
        s[bad] = _polish(
            _companion_roots(a2[bad], a1[bad], a0[bad]), a2[bad], a1[bad], a0[bad]
        )
    return s


def moving_receptance(omega, v, EI, rho, k, c):
    """Receptance alpha(omega) [m/N] at a unit upward load e^{i omega t} moving at v.

    Parameters
    ----------
    omega : array_like of float, any shape
        Angular frequency [rad/s] in the frame moving with the load; negative allowed.
    v : array_like of float, broadcast with `omega`
        Load speed [m/s] (any sign; c = 0 needs v away from c_ph,min).
    EI, rho, k, c : float
        Bending stiffness [N m^2], mass per length [kg/m], foundation stiffness
        [N/m^2] and damping [N s/m^2] (c = 0: the limit c -> 0+).

    Returns
    -------
    alpha : ndarray of complex, the broadcast shape of `omega` and `v`
        Steady displacement amplitude of the beam under the load per unit upward load
        amplitude; a downward load of amplitude Q^ gives w^ = -alpha Q^. Residue sum
        over the upper-half-plane roots of the dispersion quartic (module docstring).
    """
    _check_track(EI, rho, k, c)
    om, vv = np.asarray(omega), np.asarray(v)
    if np.iscomplexobj(om) or np.iscomplexobj(vv):
        raise ValueError("`omega` (rad/s) and `v` (m/s) must be real.")
    om, vv = np.broadcast_arrays(om.astype(float), vv.astype(float))
    shape = om.shape
    om, vv = om.ravel(), vv.ravel()
    if not (np.all(np.isfinite(om)) and np.all(np.isfinite(vv))):
        raise ValueError("`omega` and `v` must be finite.")
    beta, a2, a1, a0 = _quartic(om, vv, EI, rho, k, c)
    s = _roots(a2, a1, a0)
    dp = (4.0 * s * s + 2.0 * a2[:, None]) * s + a1[:, None]
    key = s.imag
    if c == 0:
        # a real root goes where a small damping would push it (radiation condition)
        near = np.abs(s.imag) <= REAL_ROOT_TOL * (1.0 + np.abs(s))
        doppler = om[:, None] - vv[:, None] * beta * s.real
        up = doppler * dp.real < 0
        key = np.where(near, np.where(up, 0.5, -0.5) * REAL_ROOT_TOL, s.imag)
    upper = np.argsort(key, axis=1)[:, 2:]
    residues = np.take_along_axis(1.0 / dp, upper, axis=1).sum(axis=1)
    alpha = (4.0 * beta / k) * 1j * residues
    return alpha.reshape(shape)


def point_receptance_quadrature(omega, v, EI, rho, k, c, epsrel=1e-12):
    """alpha(omega) [m/N] by direct quadrature of (1/2 pi) int dkappa / D(kappa).

    Scalar omega [rad/s]; c > 0 (no pole on the real kappa axis). D is evaluated from
    its physical form EI kappa^4 - rho Omega^2 + i c Omega + k on the real axis (no
    roots, no residues): a second evaluation for the tests.
    """
    _check_track(EI, rho, k, c)
    if c <= 0:
        raise ValueError("`c` must be > 0 for the real-axis quadrature.")
    omega, v = float(omega), float(v)
    beta = (k / (4.0 * EI)) ** 0.25

    def inv_d(s):
        kappa = beta * s
        big_omega = omega - v * kappa
        d = EI * kappa**4 - rho * big_omega**2 + 1j * c * big_omega + k
        return 1.0 / d

    # the propagating wavenumbers lie within |s| <~ sqrt(2 |omega| / omega_0) + 2
    omega0 = math.sqrt(k / rho)
    span = 4.0 * (1.0 + math.sqrt(abs(omega) / omega0))
    points = np.linspace(-span, span, 65)
    # an absolute tolerance from the size of the integrand: pieces where Re or Im
    # nearly cancel would otherwise ask quad for an unreachable relative accuracy
    grid = np.linspace(-span, span, 4097)
    scale = np.trapezoid(np.abs(inv_d(grid)), grid) / points.size
    opts = dict(epsabs=epsrel * scale, epsrel=epsrel, limit=400, complex_func=True)
    pieces = [(-np.inf, -span), *zip(points[:-1], points[1:], strict=True)]
    pieces.append((span, np.inf))
    total = sum(quad(inv_d, lo, hi, **opts)[0] for lo, hi in pieces)
    return beta * total / (2.0 * math.pi)


def contact_transfer(omega, v, EI, rho, k, c, M, Q0, C_H):
    """H(omega) = q^ / r^ [N/m]: contact-force perturbation per rail elevation.

    H = -k_H M omega^2 / (k_H - M omega^2 (1 + k_H alpha)), regular at omega = 0.
    """
    om = np.asarray(omega, dtype=float)
    k_h = contact_stiffness(Q0, C_H)
    alpha = moving_receptance(om, v, EI, rho, k, c)
    m_om2 = M * om**2
    return -k_h * m_om2 / (k_h - m_om2 * (1.0 + k_h * alpha))


def _kernel(n_fft, dt, previous, *params):
    """G on the rfft grid of length n_fft; `previous` is G on the grid of n_fft / 2."""
    omega = 2.0 * math.pi * sfft.rfftfreq(n_fft, dt)
    g = np.zeros(omega.size, dtype=complex)
    todo = np.arange(1, omega.size)
    if previous is not None:  # the even bins are the coarser grid's: reuse them
        g[::2] = previous
        todo = todo[todo % 2 == 1]
    h = contact_transfer(omega[todo], *params)
    g[todo] = h / (1.0 - np.exp(-1j * omega[todo] * dt))
    return g


def linear_contact_force(
    r, dt, v, EI, rho, k, c, M, Q0, C_H, pad_factor=4.0, tol=1e-10
):
    """Q_n - Q0 [N] of the linearised wheel-track system over a rail elevation r.

    Parameters
    ----------
    r : array_like of float, shape (N,)
        Rail elevation [m] under the wheel, r_n = r(v t_n) at t_n = n dt, positive
        upward (a dip is r < 0); zero or constant at both ends (it is held at its end
        values outside the samples).
    dt : float
        Sampling step [s].
    v, EI, rho, k, c : float
        Speed [m/s] and track (see `moving_receptance`).
    M, Q0, C_H : float
        Wheel mass [kg], dead load [N] and Hertz constant [N/m^1.5].
    pad_factor : float
        The padded FFT length is at least pad_factor * N (>= 2).
    tol : float
        Accepted wrap-around error relative to max|q| (a posteriori check).

    Returns
    -------
    q : ndarray of float, shape (N,)
        Contact-force perturbation Q - Q0 [N] (Q > Q0 presses harder); the wheel
        starts in its static state. Linear in r (no loss of contact: Q may fall
        below 0 where the nonlinear model would lift off); exact H(omega).
    """
    r = np.asarray(r, dtype=float)
    if r.ndim != 1 or r.size < 2 or not np.all(np.isfinite(r)):
        raise ValueError("`r` must be a finite 1-D array with at least 2 samples.")
    if not (math.isfinite(dt) and dt > 0):
        raise ValueError(f"`dt` must be finite and > 0 s, got {dt!r}.")
    if not pad_factor >= 2:
        raise ValueError(f"`pad_factor` must be >= 2, got {pad_factor!r}.")
    if not 0 < tol < 1:
        raise ValueError(f"`tol` must lie in (0, 1), got {tol!r}.")
    for name, value in (("M", M), ("Q0", Q0), ("C_H", C_H)):
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"`{name}` must be finite and > 0, got {value!r}.")
    _check_track(EI, rho, k, c)
    n = r.size
    s = np.diff(r, prepend=r[0])
    pad = (pad_factor - 1.0) * n
    if c > 0:
        pad = max(pad, math.log(1.0 / tol) * 2.0 * rho / c / dt)
    # an even 5-smooth length, so that doubling it keeps the old grid's bins
    n_fft = 2 * sfft.next_fast_len(int(math.ceil((n + pad) / 2)), real=True)
    params = (v, EI, rho, k, c, M, Q0, C_H)
    g = _kernel(n_fft, dt, None, *params)
    q = sfft.irfft(g * sfft.rfft(s, n_fft), n_fft)[:n]
    for _ in range(MAX_DOUBLINGS):
        n_fft *= 2
        g = _kernel(n_fft, dt, g, *params)
        q_long = sfft.irfft(g * sfft.rfft(s, n_fft), n_fft)[:n]
        err = np.max(np.abs(q_long - q))
        q = q_long
        if err <= tol * np.max(np.abs(q)):
            return q
    raise RuntimeError(
        f"the wrap-around error {err:.3g} N exceeds `tol` * max|q| after "
        f"{MAX_DOUBLINGS} doublings of the FFT length ({n_fft}); the response "
        "decays too slowly (little damping, or r not resolved at dt): raise `tol`."
    )


def main():
    """Print alpha and H on a few frequencies for Table 1 at 0.5 and 0.9 c_ph,min."""
    EI, rho, k, zeta = 6.42e6, 268.33, 83.33e6, 0.25
    c = 2.0 * zeta * math.sqrt(rho * k)
    M, Q0, C_H = 750.0, 80e3, 1.1864e11
    cmin = c_ph_min(EI, rho, k)
    freqs = np.array([0.0, 10.0, 30.0, 60.0, 100.0, 300.0, 1000.0])
    print(f"c_ph,min = {cmin:.3f} m/s, k_H = {contact_stiffness(Q0, C_H):.4e} N/m")
    for ratio in (0.5, 0.9):
        v = ratio * cmin
        alpha = moving_receptance(2 * np.pi * freqs, v, EI, rho, k, c)
        h = contact_transfer(2 * np.pi * freqs, v, EI, rho, k, c, M, Q0, C_H)
        print(f"v = {ratio} c_ph,min")
        for f, a, hh in zip(freqs, alpha, h, strict=True):
            print(f"  f = {f:7.1f} Hz  alpha = {a:.6e} m/N  |H| = {abs(hh):.6e} N/m")


if __name__ == "__main__":
    main()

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
harmonics are e^{i omega t} throughout, omega [rad/s]. The last sections extend the
reference to a vehicle with several wheels on the same beam (a bogie, a car).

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

Cross receptance
----------------
The same load observed elsewhere: W(dxi), dxi = xi_obs - xi_src the position of the
observation point relative to the load (dxi > 0 ahead of it),

    alpha(omega, dxi) = (1/2 pi) int e^{i kappa dxi} / D(kappa) dkappa     [m/N].

e^{i beta s dxi} decays in the upper half-plane for dxi > 0 and in the lower one for
dxi < 0, so the contour closes there (Jordan's lemma; 1/P = O(s^-4)):

    dxi >= 0:  alpha = (4 beta / k) i sum_{Im s_j > 0} e^{i beta s_j dxi} / P'(s_j),
    dxi <  0:  alpha = -(4 beta / k) i sum_{Im s_j < 0} e^{i beta s_j dxi} / P'(s_j),

the minus sign from the clockwise contour; the "lower" roots are the two the
selection above leaves (for c = 0 a real root counted "above" radiates ahead of the
load, one counted "below" behind it, |e^{i beta s dxi}| = 1). At dxi = 0 the
upper sum is `moving_receptance`'s, term by term (the same numbers: identical),
and the two sums agree there since the four residues of 1/P add up to zero.
Each exponential is evaluated only on the side where it decays (no overflow).
Checks: v = omega = 0 gives the Winkler line P = s^4 + 4, roots +-1 +- i,
alpha(0, x) = beta / (2 k) e^{-beta |x|} (cos beta x + sin beta |x|);
alpha(-omega, dxi) = conj(alpha(omega, dxi)); mirroring x gives
alpha(omega, dxi; v) = alpha(omega, -dxi; -v) (symmetric in dxi when v = 0).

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

Several wheels (`linear_contact_forces`, `contact_transfers`)
-------------------------------------------------------------
A vehicle with J wheels at xi_i = -d_i (d_0 = 0 the leading wheel, d_i >= 0 how far
wheel i runs behind it), all on the same beam, each with the static load Q0 (the
dead loads are in equilibrium on the static deflection, constant in the moving
frame, so only perturbations enter). The vehicle is a linear n-DOF model about its
static state, y positive upward,

    mass y'' + damp y' + stiff y = B q,      B_{contacts[i], i} = 1 (n x J),

(symmetric mass > 0, damp >= 0, stiff >= 0; stiff may be singular: free bounce and
pitch). Per wheel the linearised Hertz law and the beam's displacement under wheel
i from all J loads (q pushes down; xi_i - xi_j = d_j - d_i):

    q^_i = k_H (w^_i + r^_i - u^_i),   u = B^T y,
    w^_i = -sum_j A_ij q^_j,   A_ij = alpha(omega, d_j - d_i).

With Z(omega) = stiff - omega^2 mass + i omega damp this is the block system

    [[Z, -B], [k_H B^T, I + k_H A]] [y^; q^] = [0; k_H r^],

solved here in the scaled form (both rows / k_H, q^ = k_H p^, all entries m/m)

    [[Z / k_H, -B], [B^T, I + k_H A]] [y^; p^] = [0; r^],   H = k_H p^ / r^,

for the J x J transfer q^ = H r^ (`contact_transfers`). It is regular at
omega = 0 for a free vehicle: at omega = 0, Z = stiff, and a null vector has
stiff y = B q, k_H B^T y = -(I + k_H A) q, so q^H B^T y = y^H stiff y >= 0 is real
and 0 = k_H y^H stiff y + |q|^2 + k_H Re(q^H A q). The track's part is >= 0: by
Parseval q^H A q = (1/2 pi) int |sum_j q_j e^{i kappa d_j}|^2 / D dkappa and at
omega = 0, Re D = EI kappa^4 - rho v^2 kappa^2 + k > 0 for |v| < c_ph,min. Hence
q = 0, stiff y = 0 and B^T y = 0: only a rigid-body mode moving no contact DOF
makes it singular (checked: ValueError when its condition number exceeds
SINGULAR_COND). Per frequency the track block is eliminated first, with
S = (I + k_H A)^{-1} (the beam on the Hertz springs under wheels held still:
damped, regular for c > 0 below the critical speed),

    (Z / k_H + B S B^T) Y = B S,   H = k_H S (I - B^T Y),

a Schur complement of the same matrix, whose Hermitian part at omega = 0 is
stiff / k_H + B Herm(S) B^T: regular under the same condition (Herm(S) > 0 when
Herm(I + k_H A) > 0).

The discretisation is `linear_contact_force`'s, row by row: r[i, n] the elevation
under wheel i at t_n (r(v t_n - d_i)), each row held at its end values, s the
backward differences, q^ = G s^ with G = H / (1 - e^{-i omega dt}), the same a
priori length and the doubling check on max over all wheels. G(0) is the limit:
the vehicle must be statically determinate on its contacts (as many rigid-body
modes as wheels, each contact pattern a rigid motion: bogie, car on two bogies,
one-mass wheels): then the static solution is y0 = Y0 r (rigid, the springs
unstretched) and H(0) = 0 (checked, STATIC_TOL; a statically indeterminate vehicle,
e.g. three wheels on one rigid frame, has H(0) != 0 and a step response that never
decays: ValueError). H = omega H1 + O(omega^2), the order-omega equations
being the block system at omega = 0 with the right-hand side [-i damp Y0 / k_H; 0],
so G(0) = H1 / (i dt): zero unless `damp` acts on a rigid-body motion (an absolute,
"sky-hook" damper). For J = 1, n = 1 (mass [[M]], damp = stiff = 0) H is
`contact_transfer`'s. Slowly decaying vehicle modes (a car body at 1 Hz) need long
FFTs: the doubling check finds the length, at a cost; raise `tol` for speed.
Undamped vehicle modes that move no contact DOF make Z - and the block system -
singular at their frequencies; give them a little damping.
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


def _real_inputs(units, **arrays):
    """The named array_likes as float arrays; ValueError when complex or not finite."""
    out = [np.asarray(a) for a in arrays.values()]
    names = [f"`{name}` ({unit})" for name, unit in zip(arrays, units, strict=True)]
    names = ", ".join(names[:-1]) + " and " + names[-1] if names[1:] else names[0]
    if any(np.iscomplexobj(a) for a in out):
        raise ValueError(f"{names} must be real.")
    out = [a.astype(float) for a in out]
    if not all(np.all(np.isfinite(a)) for a in out):
        raise ValueError(f"{names} must be finite.")
    return out


def _split_roots(om, vv, EI, rho, k, c):
    """beta, the roots s (n, 4) and 1/P'(s), sorted: [:, 2:] above, [:, :2] below.

    om, vv: 1-D float arrays of the same size. The selection of the module docstring
    (the two roots of largest imaginary part; the radiation rule for real roots when
    c = 0), each half in the order the residue sum of `moving_receptance` uses.
    """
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
    order = np.argsort(key, axis=1)
    return beta, np.take_along_axis(s, order, 1), np.take_along_axis(1.0 / dp, order, 1)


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
    om, vv = _real_inputs(("rad/s", "m/s"), omega=omega, v=v)
    om, vv = np.broadcast_arrays(om, vv)
    shape = om.shape
    beta, _, inv_dp = _split_roots(om.ravel(), vv.ravel(), EI, rho, k, c)
    alpha = (4.0 * beta / k) * 1j * inv_dp[:, 2:].sum(axis=1)
    return alpha.reshape(shape)


def _cross_sum(beta, k, s, inv_dp, dxi, outer=False):
    """alpha(omega_n, dxi) from the output of `_split_roots`.

    dxi: (n,) paired with the n frequencies (result (n,)), or with outer=True any
    (m,) separations for every frequency (result (n, m)). Each half of the roots
    only meets the sign of dxi for which its exponentials decay (no overflow).
    """
    ahead = dxi >= 0
    out = np.empty((s.shape[0], dxi.size) if outer else dxi.shape, dtype=complex)
    # dxi >= 0: the upper roots, + i; dxi < 0: the lower roots, - i
    for half, sign, pick in ((slice(2, None), 1, ahead), (slice(None, 2), -1, ~ahead)):
        if not np.any(pick):
            continue
        if outer:
            phase = np.exp(1j * beta * s[:, half, None] * dxi[pick])
            out[:, pick] = sign * (inv_dp[:, half, None] * phase).sum(axis=1)
        else:
            phase = np.exp(1j * beta * s[pick, half] * dxi[pick, None])
            out[pick] = sign * (inv_dp[pick, half] * phase).sum(axis=1)
    return (4.0 * beta / k) * 1j * out


def cross_receptance(omega, dxi, v, EI, rho, k, c):
    """Cross receptance alpha(omega, dxi) [m/N] between two points of the moving frame.

    Parameters
    ----------
    omega : array_like of float
        Angular frequency [rad/s] in the moving frame; negative allowed.
    dxi : array_like of float, broadcast with `omega` and `v`
        xi_obs - xi_src [m]: where the displacement is observed, relative to the
        unit upward load e^{i omega t} (> 0: ahead of the load, in the direction of
        travel when v > 0).
    v, EI, rho, k, c : as in `moving_receptance` (c = 0: the limit c -> 0+).

    Returns
    -------
    alpha : ndarray of complex, the broadcast shape
        (1/2 pi) int e^{i kappa dxi} / D(kappa) dkappa by residues: the upper roots
        for dxi >= 0, the lower ones (with the opposite sign) for dxi < 0 (module
        docstring). alpha(omega, 0) is `moving_receptance` (the same sum).
    """
    _check_track(EI, rho, k, c)
    om, dx, vv = _real_inputs(("rad/s", "m", "m/s"), omega=omega, dxi=dxi, v=v)
    om, dx, vv = np.broadcast_arrays(om, dx, vv)
    shape = om.shape
    beta, s, inv_dp = _split_roots(om.ravel(), vv.ravel(), EI, rho, k, c)
    return _cross_sum(beta, k, s, inv_dp, dx.ravel()).reshape(shape)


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


def _initial_length(n, dt, rho, c, pad_factor, tol):
    """The a priori FFT length: N + P, P from `pad_factor` and the beam's decay."""
    pad = (pad_factor - 1.0) * n
    if c > 0:
        pad = max(pad, math.log(1.0 / tol) * 2.0 * rho / c / dt)
    # an even 5-smooth length, so that doubling it keeps the old grid's bins
    return 2 * sfft.next_fast_len(int(math.ceil((n + pad) / 2)), real=True)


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
    n_fft = _initial_length(n, dt, rho, c, pad_factor, tol)
    params = (v, EI, rho, k, c, M, Q0, C_H)
    return _doubled(
        _kernel,
        params,
        lambda g, n_fft: sfft.irfft(g * sfft.rfft(s, n_fft), n_fft)[:n],
        n_fft,
        dt,
        tol,
    )


def _doubled(kernel, params, apply, n_fft, dt, tol):
    """apply(kernel on the FFT grid of n_fft, n_fft), the length doubled until
    two successive results agree to tol * max|q| (the a posteriori padding
    check); kernel(n_fft, dt, previous, *params) as `_kernel`."""
    g = kernel(n_fft, dt, None, *params)
    q = apply(g, n_fft)
    for _ in range(MAX_DOUBLINGS):
        n_fft *= 2
        g = kernel(n_fft, dt, g, *params)
        q_long = apply(g, n_fft)
        err = np.max(np.abs(q_long - q))
        q = q_long
        if err <= tol * np.max(np.abs(q)):
            return q
    raise RuntimeError(
        f"the wrap-around error {err:.3g} N exceeds `tol` * max|q| after "
        f"{MAX_DOUBLINGS} doublings of the FFT length ({n_fft}); the response "
        "decays too slowly (little damping, or r not resolved at dt): raise `tol`."
    )


# --- several wheels ----------------------------------------------------------------

SYMMETRY_TOL = 1e-12  # |A - A^T| / max|A| accepted for mass, damp and stiff
STATIC_TOL = 1e-8  # max|H(0)| / k_H above which the vehicle is indeterminate
SINGULAR_COND = 1e12  # condition number of the omega = 0 block system deemed singular
SOLVE_CHUNK = 4096  # frequencies per batched block solve (bounds the memory)


def _check_vehicle(offsets, mass, damp, stiff, contacts):
    """Validated (offsets (J,), mass, damp, stiff (n, n), contacts (J,)) or
    ValueError."""
    d = np.asarray(offsets)
    if np.iscomplexobj(d) or d.ndim != 1 or d.size < 1:
        raise ValueError("`offsets` [m] must be a real 1-D array of J >= 1 values.")
    d = d.astype(float)
    if not np.all(np.isfinite(d)) or d[0] != 0 or np.any(d < 0):
        raise ValueError(
            "`offsets` [m] must be finite and >= 0 with offsets[0] == 0 (wheel i "
            f"lies offsets[i] behind the leading wheel 0), got {d!r}."
        )
    mats = {}
    for name, value in (("mass", mass), ("damp", damp), ("stiff", stiff)):
        a = np.asarray(value)
        if np.iscomplexobj(a) or a.ndim != 2 or a.shape[0] != a.shape[1]:
            raise ValueError(f"`{name}` must be a real square (n, n) array.")
        a = a.astype(float)
        if not np.all(np.isfinite(a)):
            raise ValueError(f"`{name}` must be finite.")
        if np.max(np.abs(a - a.T), initial=0) > SYMMETRY_TOL * np.max(
            np.abs(a), initial=0
        ):
            raise ValueError(f"`{name}` must be symmetric.")
        mats[name] = 0.5 * (a + a.T)
    n = mats["mass"].shape[0]
    if n < 1 or mats["damp"].shape != (n, n) or mats["stiff"].shape != (n, n):
        raise ValueError(
            "`mass`, `damp` and `stiff` must have the same shape (n, n), n >= 1, got "
            f"{mats['mass'].shape}, {mats['damp'].shape} and {mats['stiff'].shape}."
        )
    try:
        np.linalg.cholesky(mats["mass"])
    except np.linalg.LinAlgError:
        raise ValueError("`mass` [kg, kg m^2] must be positive definite.") from None
    for name in ("damp", "stiff"):
        eig = np.linalg.eigvalsh(mats[name])
        if eig[0] < -SYMMETRY_TOL * max(abs(eig[-1]), abs(eig[0])):
            raise ValueError(f"`{name}` must be positive semi-definite.")
    idx = np.asarray(contacts)
    if (
        idx.shape != (d.size,)
        or not np.issubdtype(idx.dtype, np.integer)
        or np.any(idx < 0)
        or np.any(idx >= n)
        or np.unique(idx).size != idx.size
    ):
        raise ValueError(
            f"`contacts` must hold J = {d.size} distinct integer DOF indices in "
            f"[0, {n}) (one per wheel, as `offsets`), got {contacts!r}."
        )
    return d, mats["mass"], mats["damp"], mats["stiff"], idx.astype(np.intp)


def _track_matrix(om, v, track, offsets):
    """A (nf, J, J), A_ij = alpha(omega, d_j - d_i), from the distinct d_j - d_i."""
    EI, rho, k, c = track
    J = offsets.size
    uniq, where = np.unique(offsets[None, :] - offsets[:, None], return_inverse=True)
    beta, s, inv_dp = _split_roots(om, np.full(om.shape, float(v)), EI, rho, k, c)
    return _cross_sum(beta, k, s, inv_dp, uniq, outer=True)[:, where.reshape(J, J)]


def _block_matrix(omega, v, track, vehicle, k_h):
    """The scaled block matrix (n + J, n + J) of the module docstring at one omega."""
    d, mass, damp, stiff, contact = vehicle
    n, J = mass.shape[0], d.size
    sel = np.zeros((n, J))  # B
    sel[contact, np.arange(J)] = 1.0
    om = float(omega)
    blk = np.zeros((n + J, n + J), dtype=complex)
    blk[:n, :n] = (stiff - om * om * mass + 1j * om * damp) / k_h
    blk[:n, n:] = -sel
    blk[n:, :n] = sel.T
    blk[n:, n:] = np.eye(J) + k_h * _track_matrix(np.array([om]), v, track, d)[0]
    return blk


def _solve_blocks(omega, v, track, vehicle, k_h):
    """H (nf, J, J) [N/m] from the block system, the track block eliminated first.

    With S = (I + k_H A)^-1: (Z / k_H + B S B^T) Y = B S, P = S (I - B^T Y),
    H = k_H P (module docstring). The DOFs are reordered, the contact DOFs last.
    """
    d, mass, damp, stiff, contact = vehicle
    n, J = mass.shape[0], d.size
    order = np.concatenate([np.setdiff1d(np.arange(n), contact), contact])
    perm = np.ix_(order, order)
    m_s, c_s, k_s = mass[perm] / k_h, 1j * damp[perm] / k_h, stiff[perm] / k_h
    om = np.asarray(omega, dtype=float).ravel()
    h = np.empty((om.size, J, J), dtype=complex)
    eye = np.eye(J)
    for lo in range(0, om.size, SOLVE_CHUNK):
        w = om[lo : lo + SOLVE_CHUNK]
        inv_track = np.linalg.inv(eye + k_h * _track_matrix(w, v, track, d))
        w = w[:, None, None]
        z = k_s + w * (c_s - w * m_s)
        z[:, n - J :, n - J :] += inv_track
        rhs = np.zeros((w.shape[0], n, J), dtype=complex)
        rhs[:, n - J :] = inv_track
        y = np.linalg.solve(z, rhs)[:, n - J :]
        h[lo : lo + SOLVE_CHUNK] = k_h * (inv_track - inv_track @ y)
    return h


def _regular_block(v, track, vehicle, k_h):
    """The block matrix at omega = 0; ValueError when it is singular."""
    blk = _block_matrix(0.0, v, track, vehicle, k_h)
    if not np.linalg.cond(blk) < SINGULAR_COND:
        raise ValueError(
            "the vehicle (`mass`, `stiff`, `contacts`) has a rigid-body mode that "
            "moves no contact DOF: the block system is singular at omega = 0."
        )
    return blk


def _static_kernel(dt, v, track, vehicle, k_h):
    """G(0) [N/m] (J, J), after checking that the omega = 0 block system is regular
    and H(0) = 0; ValueError otherwise."""
    d, mass, damp, stiff, contact = vehicle
    n, J = mass.shape[0], d.size
    blk = _regular_block(v, track, vehicle, k_h)
    rhs = np.zeros((n + J, J))
    rhs[n:] = np.eye(J)
    x = np.linalg.solve(blk, rhs)  # [Y0; P0], P0 = H(0) / k_H
    if np.max(np.abs(x[n:])) > STATIC_TOL:
        raise ValueError(
            "the vehicle (`stiff`, `contacts`) is statically indeterminate on its "
            "contacts: a constant elevation under one wheel changes the static "
            "loads (H(0) != 0, e.g. fewer rigid-body modes than wheels); not "
            "supported."
        )
    # H = omega H1 + O(omega^2): [Y1; P1] solves the block system with the
    # right-hand side [-i damp Y0 / k_H; 0] (P0 = 0), H1 = k_H P1 = -i k_H X, and
    # G(0) = H1 / (i dt) = -k_H X / dt; X = 0 when `damp` spares the rigid motion
    rhs1 = np.zeros((n + J, J), dtype=complex)
    rhs1[:n] = damp @ x[:n] / k_h
    x1 = np.linalg.solve(blk, rhs1)
    return (-k_h * x1[n:] / dt).real


def contact_transfers(
    omega, offsets, v, EI, rho, k, c, mass, damp, stiff, contacts, Q0, C_H
):
    """H(omega) [N/m], shape omega.shape + (J, J): q^_i = sum_j H_ij r^_j.

    The contact-force perturbations of a J-wheel linear vehicle per rail elevation
    under each wheel (arguments as in `linear_contact_forces`), from the block system
    of the module docstring solved per frequency (regular at omega = 0 for a
    vehicle whose rigid-body modes all move a contact DOF).
    """
    _check_track(EI, rho, k, c)
    (om,) = _real_inputs(("rad/s",), omega=omega)
    if not math.isfinite(v):
        raise ValueError(f"`v` must be finite (m/s), got {v!r}.")
    for name, value in (("Q0", Q0), ("C_H", C_H)):
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"`{name}` must be finite and > 0, got {value!r}.")
    vehicle = _check_vehicle(offsets, mass, damp, stiff, contacts)
    k_h = contact_stiffness(Q0, C_H)
    _regular_block(v, (EI, rho, k, c), vehicle, k_h)
    h = _solve_blocks(om, v, (EI, rho, k, c), vehicle, k_h)
    return h.reshape(om.shape + h.shape[1:])


def _vehicle_kernel(n_fft, dt, previous, g0, v, track, vehicle, k_h):
    """G (nf, J, J) on the rfft grid of length n_fft (`previous`: on n_fft / 2)."""
    omega = 2.0 * math.pi * sfft.rfftfreq(n_fft, dt)
    J = g0.shape[0]
    g = np.zeros((omega.size, J, J), dtype=complex)
    g[0] = g0
    todo = np.arange(1, omega.size)
    if previous is not None:  # the even bins are the coarser grid's: reuse them
        g[::2] = previous
        todo = todo[todo % 2 == 1]
    h = _solve_blocks(omega[todo], v, track, vehicle, k_h)
    g[todo] = h / (1.0 - np.exp(-1j * omega[todo] * dt))[:, None, None]
    return g


def _convolve(g, s_hat, n_fft, n):
    """q (J, n) from G (nf, J, J) and the spectra of the differences (J, nf)."""
    return sfft.irfft(np.einsum("fij,jf->if", g, s_hat), n_fft, axis=1)[:, :n]


def linear_contact_forces(
    r,
    dt,
    offsets,
    v,
    EI,
    rho,
    k,
    c,
    mass,
    damp,
    stiff,
    contacts,
    Q0,
    C_H,
    pad_factor=4.0,
    tol=1e-10,
):
    """Q_i(t_n) - Q0 [N] of a linear J-wheel vehicle on the track over rail r.

    Parameters
    ----------
    r : array_like of float, shape (J, N)
        r[i, n] the rail elevation [m] under wheel i at t_n = n dt, i.e.
        r(v t_n - offsets[i]), positive upward; each row held at its end values
        outside the samples (as in `linear_contact_force`).
    dt : float
        Sampling step [s].
    offsets : array_like of float, shape (J,)
        d_i [m]: wheel i at xi = -d_i, d_0 = 0 the leading wheel, d_i >= 0.
    v, EI, rho, k, c : float
        Speed [m/s] and track (see `moving_receptance`).
    mass, damp, stiff : array_like of float, shape (n, n)
        The vehicle's symmetric mass (positive definite), damping and stiffness
        (positive semi-definite) matrices in its n DOFs y (deviations from the static
        state, positive upward; rigid-body modes allowed, see the module docstring).
    contacts : sequence of int, length J
        contacts[i] the index of the DOF that wheel i's contact force pushes up
        (distinct).
    Q0, C_H : float
        Static load of each wheel [N] (the same for all) and Hertz constant
        [N/m^1.5].
    pad_factor, tol : float
        As in `linear_contact_force` (tol relative to max|q| over all wheels).

    Returns
    -------
    q : ndarray of float, shape (J, N)
        Contact-force perturbations Q_i - Q0 [N]; the vehicle starts in its static
        state. Linear in r (no loss of contact); exact H(omega) per frequency.
    """
    for name, value in (("dt", dt), ("v", v)):
        if not math.isfinite(value):
            raise ValueError(f"`{name}` must be finite, got {value!r}.")
    if not dt > 0:
        raise ValueError(f"`dt` must be finite and > 0 s, got {dt!r}.")
    if not pad_factor >= 2:
        raise ValueError(f"`pad_factor` must be >= 2, got {pad_factor!r}.")
    if not 0 < tol < 1:
        raise ValueError(f"`tol` must lie in (0, 1), got {tol!r}.")
    for name, value in (("Q0", Q0), ("C_H", C_H)):
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"`{name}` must be finite and > 0, got {value!r}.")
    _check_track(EI, rho, k, c)
    vehicle = _check_vehicle(offsets, mass, damp, stiff, contacts)
    J = vehicle[0].size
    r = np.asarray(r)
    if (
        np.iscomplexobj(r)
        or r.ndim != 2
        or r.shape[0] != J
        or r.shape[1] < 2
        or not np.all(np.isfinite(r))
    ):
        raise ValueError(
            f"`r` [m] must be a finite real array of shape (J, N) = ({J}, N), N >= 2 "
            f"(one row per wheel, as `offsets`), got shape {r.shape}."
        )
    r = r.astype(float)
    track = (EI, rho, k, c)
    k_h = contact_stiffness(Q0, C_H)
    g0 = _static_kernel(dt, v, track, vehicle, k_h)
    n = r.shape[1]
    s = np.diff(r, axis=1, prepend=r[:, :1])
    n_fft = _initial_length(n, dt, rho, c, pad_factor, tol)
    params = (g0, v, track, vehicle, k_h)
    return _doubled(
        _vehicle_kernel,
        params,
        lambda g, n_fft: _convolve(g, sfft.rfft(s, n_fft, axis=1), n_fft, n),
        n_fft,
        dt,
        tol,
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

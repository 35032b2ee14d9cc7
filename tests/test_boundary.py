"""Tests of the non-reflective boundaries (solver.boundary, solver.operator ends).

Every check compares the code with an independent computation done here:
(1) the decaying modes of each semi-infinite domain, fitted numerically to (w, w');
(2) the four fourth roots of k^4 from numpy.roots; (3) the convolution of Eq. (33)
by Gauss-Legendre quadrature of the infinite-beam Green's function; (4) the
right-domain solution under the load moving on, built from its particular and
decaying homogeneous parts; (5) the exact infinite-beam Green's function against
the finite-difference (FD) one; (6) the Laplace transform of the exact free motion
of a homogeneous infinite beam started from the eigenfield, against the FD response
with D1 (and with the sign printed in Eq. 32). Derivations: docs/boundary.md.

Parameters: Table 1 of Faragau et al. (2021), scaled by EI (rho = rho_bar/EI, ...,
Q0 -> Q0/EI); w positive upward, the load is -Q delta(x - v t)/EI.
"""

from __future__ import annotations

import numpy as np
import pytest

from solver.boundary import (
    initial_condition_term,
    moving_load_term,
    stiffness_left,
    stiffness_right,
)
from solver.dispersion import c_ph_min, eigenfield, wavenumber
from solver.initial import left_particular
from solver.operator import BeamOperator

EI = 6.42e6  # N m^2
RHO_BAR = 268.33  # kg/m
K_BAR = 83.33e6  # N/m^2
C_BAR = 2 * 0.25 * np.sqrt(RHO_BAR * K_BAR)  # N s/m^2, zeta = 0.25
Q0_BAR = 80e3  # N

RHO, C, K, Q0 = RHO_BAR / EI, C_BAR / EI, K_BAR / EI, Q0_BAR / EI  # scaled
V = 0.9 * c_ph_min(EI, RHO_BAR, K_BAR)  # ~374 m/s

# Laplace variables s = sigma + i omega used throughout, up to 2 pi 8 kHz
S_LIST = [
    2.0 + 0.0j,
    2.0 + 2j * np.pi * 5.0,
    0.5 + 2j * np.pi * 50.0,
    2.0 - 2j * np.pi * 300.0,
    10.0 + 2j * np.pi * 2000.0,
    2.0 + 2j * np.pi * 8000.0,
]


def field():
    """Eigenfield of Table 1 at 0.9 c_ph,min (scaled load)."""
    return eigenfield(V, RHO, C, K, Q0)


def g_inf(r, kh, n=0):
    """n-th derivative in r of the infinite-beam g = -(e^{-kr} + i e^{-ikr})/(4k^3),
    for r > 0 (solves w'''' - k^4 w = delta, errata item 2)."""
    return -(
        (-kh) ** n * np.exp(-kh * r) + 1j * (-1j * kh) ** n * np.exp(-1j * kh * r)
    ) / (4 * kh**3)


def homogeneous_op(h, length):
    n = int(round(length / h)) + 1
    c, k = np.full(n, C), np.full(n, K)
    return BeamOperator(h, RHO, c, k, C, K, C, K)


def apply(Kmat, a, b):
    """(K11 a + K12 b, K21 a + K22 b) for K = (K11, K12, K21, K22)."""
    K11, K12, K21, K22 = Kmat
    return np.array([K11 * a + K12 * b, K21 * a + K22 * b])


# ---------------------------------------------------------------------------
# 1. Dynamic stiffness K_l, K_r (Eqs. 30-31) from explicitly fitted decaying modes
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("s", S_LIST)
def test_stiffness_matrices_from_decaying_modes(s):
    """Compared: (w''', w'') of alpha e^{lam1 x} + beta e^{lam2 x}, fitted to random
    (w, w') by a 2x2 solve, against K (w, w'). Left: lam = k, ik (decay as
    x -> -inf); right: lam = -k, -ik about x = L. Tolerance 1e-11 relative."""
    rng = np.random.default_rng(11)
    kh = complex(wavenumber(s, RHO, C, K))
    for lams, Kmat in (
        ((kh, 1j * kh), stiffness_left(kh)),
        ((-kh, -1j * kh), stiffness_right(kh)),
    ):
        lam = np.array(lams)
        if lams[0] == kh:  # left modes must decay towards -inf, right towards +inf
            assert np.all(lam.real > 0)
        else:
            assert np.all(lam.real < 0)
        for _ in range(3):
            w, wx = rng.normal(size=2) + 1j * rng.normal(size=2)
            coef = np.linalg.solve(np.array([np.ones(2), lam]), [w, wx])
            w2, w3 = (coef * lam**2).sum(), (coef * lam**3).sum()
            got = apply(Kmat, w, wx)
            scale = np.abs(lam[0]) ** 3 * abs(w) + np.abs(lam[0]) ** 2 * abs(wx)
            np.testing.assert_allclose(got[0], w3, rtol=0, atol=1e-11 * scale)
            np.testing.assert_allclose(
                got[1], w2, rtol=0, atol=1e-11 * scale / np.abs(lam[0])
            )
    # the antisymmetry that makes the FD operator complex symmetric
    K11, K12, K21, K22 = stiffness_left(kh)
    assert K21 == -K12


# ---------------------------------------------------------------------------
# 2. Branch of k_h (errata item 1)
# ---------------------------------------------------------------------------


def test_exactly_one_fourth_quadrant_root_and_wavenumber_returns_it():
    """Compared: the roots of z^4 = -rho s^2 - c s - k from numpy.roots (independent
    of the code's rotation of a principal root) on a grid of s with sigma >= 0 and
    |omega| <= 2 pi 8 kHz, damped (c > 0) and undamped with sigma > 0. Exactly one
    lies in the open fourth quadrant; `wavenumber` must equal it to 1e-12 relative."""
    omegas = 2 * np.pi * np.concatenate([np.linspace(-8000, 8000, 161), [0.0, 1e-3]])
    cases = [(sig, c) for sig in (0.0, 1e-3, 2.0, 50.0) for c in (C, 0.1 * C)]
    cases += [(sig, 0.0) for sig in (1e-3, 2.0)]
    for sigma, c in cases:
        s = sigma + 1j * omegas
        got = wavenumber(s, RHO, c, K)
        for sj, kj in zip(s, got, strict=True):
            k4 = -RHO * sj * sj - c * sj - K
            roots = np.roots([1.0, 0.0, 0.0, 0.0, -k4])
            quad4 = roots[(roots.real > 0) & (roots.imag < 0)]
            assert quad4.size == 1, (sigma, c, sj, roots)
            assert abs(kj - quad4[0]) <= 1e-12 * abs(kj)
            assert abs(kj**4 - k4) <= 1e-12 * abs(k4)


def test_undamped_real_frequency_limit():
    """Compared: wavenumber at s = i omega with c = 0 against its limit sigma -> 0+."""
    w = 2 * np.pi * 100.0
    k0 = wavenumber(1j * w, RHO, 0.0, K)
    k_lim = wavenumber(1e-9 + 1j * w, RHO, 0.0, K)
    assert abs(k0 - k_lim) < 1e-6 * abs(k_lim)


# ---------------------------------------------------------------------------
# 3. D1 (Eq. 32, errata item 4) against the convolution of Eq. (33)
# ---------------------------------------------------------------------------


def _conv_particular(s, fe, n_panels=2000, order=20):
    """p^(n)(0), n = 0..3, of the convolution of Eq. (33): integral over xi < 0 of
    g_inf^(n)(0 - xi) F_l^IC(xi), with F_l^IC = (rho s + c) w^e + rho w^e_dot taken
    from `Eigenfield.w` / `.w_dot` (the real field behind the load). Composite
    Gauss-Legendre on [-X, 0], X where the forcing has decayed by e^{-40}."""
    kh = complex(wavenumber(s, RHO, C, K))
    X = 40.0 / min(fe.k[1].imag, fe.k[2].imag)  # behind: |w^e| ~ e^{Im(k2,3) xi}
    xg, wg = np.polynomial.legendre.leggauss(order)
    edges = np.linspace(-X, 0.0, n_panels + 1)
    a, b = edges[:-1, None], edges[1:, None]
    xi = (0.5 * (a + b) + 0.5 * (b - a) * xg).ravel()
    wq = (0.5 * (b - a) * wg).ravel()
    F = (RHO * s + C) * fe.w(xi) + RHO * fe.w_dot(xi)
    p = np.array([np.sum(wq * g_inf(-xi, kh, n) * F) for n in range(4)])
    return kh, p


def _exp_particular(s, fe):
    """p^(n)(0) of the exponential particular solution of errata item 5."""
    p = np.zeros(4, dtype=complex)
    for j in (1, 2):
        mu = -1j * fe.k[j]
        P = fe.amp[j] * ((RHO * s + C) - RHO * V * mu)
        P /= mu**4 + RHO * s * s + C * s + K
        p += P * mu ** np.arange(4)
    return p


@pytest.mark.parametrize("s", S_LIST)
def test_d1_equals_convolution_form(s):
    """Compared: D1_conv = K_l (p, p')(0) - (p''', p'')(0) with p from the quadrature
    of Eq. (33), against `initial_condition_term`. Each component to 1e-6 relative
    (measured <= 8e-14). The two particular solutions differ (by a left-decaying
    homogeneous solution), yet give the same D1."""
    fe = field()
    kh, p = _conv_particular(s, fe)
    Kl = stiffness_left(kh)
    d_conv = apply(Kl, p[0], p[1]) - np.array([p[3], p[2]])
    d_code = np.array(initial_condition_term(s, kh, fe, RHO, C, K))
    np.testing.assert_allclose(d_code, d_conv, rtol=1e-6, atol=0)
    # p_conv - p_exp is a homogeneous solution decaying to the left: it is a
    # combination of e^{kx}, e^{ikx}, so its 4 derivatives fit 2 coefficients ...
    dp = p - _exp_particular(s, fe)
    lam = np.array([kh, 1j * kh])
    coef = np.linalg.solve(np.array([np.ones(2), lam]), dp[:2])
    np.testing.assert_allclose(
        (coef[:, None] * lam[:, None] ** np.arange(4)).sum(0),
        dp,
        rtol=0,
        atol=1e-7 * np.abs(dp).max(),
    )
    # ... and it is not zero, so the test does distinguish the two forms of p
    assert np.abs(dp[0]) > 1e-3 * np.abs(p[0])


# ---------------------------------------------------------------------------
# 4. V^L, M^L (Eq. 34) from the right-domain solution
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("s", S_LIST)
def test_moving_load_term_from_right_domain_solution(s):
    """Compared: (w''', w'')(L) of w = P e^{-s x/v} + alpha e^{-k(x-L)}
    + beta e^{-ik(x-L)}, P = -(Q0/v)/((s/v)^4 - k^4) (solves w'''' - k^4 w
    = -(Q0/v) e^{-s x/v}, decays as x -> inf), with (alpha, beta) fitted to random
    (w, w')(L), against K_r (w, w')(L) - (V^L, M^L). Also the printed Eq. (34).
    Tolerance 1e-10 relative."""
    rng = np.random.default_rng(7)
    L = 12.0
    kh = complex(wavenumber(s, RHO, C, K))
    q = s / V
    P = -(Q0 / V) / (q**4 - kh**4)
    pd = P * np.exp(-q * L) * (-q) ** np.arange(4)  # p, p', p'', p''' at L
    # residual of the ODE for the particular part (independent of the code)
    assert abs(pd[0] * q**4 - kh**4 * pd[0] + (Q0 / V) * np.exp(-q * L)) <= 1e-12 * abs(
        (Q0 / V) * np.exp(-q * L)
    )
    VL, ML = moving_load_term(s, kh, V, L, Q0)
    lam = np.array([-kh, -1j * kh])
    for _ in range(3):
        w, wx = (rng.normal(size=2) + 1j * rng.normal(size=2)) * abs(pd[0])
        coef = np.linalg.solve(np.array([np.ones(2), lam]), [w - pd[0], wx - pd[1]])
        w2 = pd[2] + (coef * lam**2).sum()
        w3 = pd[3] + (coef * lam**3).sum()
        rhs = apply(stiffness_right(kh), w, wx) - np.array([VL, ML])
        np.testing.assert_allclose(rhs, [w3, w2], rtol=1e-10, atol=0)
    # printed Eq. (34), with Q0 the scaled load (errata item 6)
    den = (kh * V + s) * (kh * V - 1j * s)
    e = np.exp(-s * L / V)
    np.testing.assert_allclose(
        [VL, ML],
        [1j * Q0 * (s + (1 + 1j) * kh * V) / den * e, -1j * Q0 * V / den * e],
        rtol=1e-12,
    )


# ---------------------------------------------------------------------------
# 5. End-to-end FD Green's function (errata items 2, 3)
# ---------------------------------------------------------------------------


def _fd_green(h, j, s, length=10.0):
    """FD g-hat for a unit source on node j: RHS entry 1/h (every node a full cell)."""
    op = homogeneous_op(h, length)
    A = op.dense(s)
    b = np.zeros(op.n, dtype=complex)
    b[j] = 1.0 / h
    x = np.arange(op.n) * h
    kh = complex(wavenumber(s, RHO, C, K))
    exact = g_inf(np.abs(x - x[j]), kh)
    return np.linalg.solve(A, b), exact, A


def _rel_err(a, b):
    return np.max(np.abs(a - b)) / np.max(np.abs(b))


def test_fd_green_function_second_order_and_non_reflective():
    """Compared: FD g-hat from BeamOperator.dense(s) against the exact infinite-beam
    g-hat at 50 Hz (sigma = 2/s), max-norm error relative to max |g|, L = 10 m.
    Observed order from h = 0.1, 0.05, 0.025 within 0.3 of 2 (measured ~2.00);
    error with the source on the end node <= 1.5x the error with the source in the
    middle (measured ~0.5x: no reflection). The matrix is complex symmetric."""
    s = 2.0 + 2j * np.pi * 50.0
    errs = {"end": [], "mid": []}
    for h in (0.1, 0.05, 0.025):
        n = int(round(10.0 / h)) + 1
        for where, j in (("end", 0), ("mid", n // 2)):
            g, exact, A = _fd_green(h, j, s)
            errs[where].append(_rel_err(g, exact))
        np.testing.assert_allclose(A, A.T, rtol=0, atol=1e-12 * np.abs(A).max())
    for where in errs:
        e = np.array(errs[where])
        order = np.log2(e[:-1] / e[1:])
        assert np.all(np.abs(order - 2.0) < 0.3), (where, e, order)
    assert np.all(np.array(errs["end"]) <= 1.5 * np.array(errs["mid"])), errs
    # source on the right end node too
    g, exact, _ = _fd_green(0.05, 200, s)
    assert _rel_err(g, exact) <= 1.5 * errs["mid"][1]


# ---------------------------------------------------------------------------
# 6. D1 end-to-end: free motion from the eigenfield (Eq. 24)
# ---------------------------------------------------------------------------


def _exact_ic_response(x, s, fe):
    """Laplace transform of the exact free motion of the homogeneous infinite beam
    started at t = 0 from the eigenfield (load at x = 0), for x >= 0:
    w_IC = L[w^e] + (Q0/v) integral_0^inf g_inf(x - xi) e^{-s xi/v} dxi,
    i.e. the steady state minus the response to the load acting from t = 0."""
    q = s / V
    kh = complex(wavenumber(s, RHO, C, K))
    out = np.zeros(x.shape, dtype=complex)
    # L[w^e](x): the ahead terms for t < x/v, the behind terms after
    for j in (0, 3):
        out += (
            fe.amp[j]
            * (np.exp(-q * x) - np.exp(-1j * fe.k[j] * x))
            / (1j * fe.k[j] * V - s)
        )
    for j in (1, 2):
        out += fe.amp[j] * np.exp(-q * x) / (s - 1j * fe.k[j] * V)

    def conv(lam):  # integral_0^inf e^{-lam |x - xi|} e^{-q xi} dxi, Re lam > 0
        return (np.exp(-q * x) - np.exp(-lam * x)) / (lam - q) + np.exp(-q * x) / (
            lam + q
        )

    out += (Q0 / V) * (-1.0 / (4 * kh**3)) * (conv(kh) + 1j * conv(1j * kh))
    return out


def _fd_ic_response(h, s, fe, variant="code", length=30.0):
    """FD response of Eq. (24): RHS = (rho s + c) w0 + rho w0_dot on the nodes plus
    the left domain's initial conditions through the exact discrete end
    (`initial.left_particular`, the discrete D1); variant 'zero' drops them,
    'flipped' reverses their sign (as the printed sign of Eq. 32 would)."""
    op = homogeneous_op(h, length)
    x = np.arange(op.n) * h
    w0, w0d = fe.w(x), fe.w_dot(x)
    sa = np.array([s])
    sign = {"code": 1.0, "zero": 0.0, "flipped": -1.0}[variant]
    p = sign * left_particular(op, sa, fe)
    rhs = (RHO * s + C) * w0 + RHO * w0d
    rhs = rhs + op.end_rhs(sa, left=tuple(p))[:, 0]
    return x, np.linalg.solve(op.dense(s), rhs)


@pytest.mark.parametrize("f", [5.0, 50.0, 200.0])
def test_d1_end_to_end_free_motion(f):
    """Compared: FD w_IC-hat (h = 0.05 m, L = 30 m, where the eigenfield ahead is
    e^{-21}) against the exact transform, max-norm relative. With the left domain's
    initial conditions (the discrete form of D1, `left_particular`): < 3e-3. With
    their sign flipped (as the printed sign of Eq. 32 does to D1) or without them
    the error is > 0.2. (The continuum D1 itself is checked against the exact
    convolution above.)"""
    s = 2.0 + 2j * np.pi * f
    fe = field()
    assert fe.imag_residual(np.linspace(-10, 10, 401)) < 1e-12
    x, w_ok = _fd_ic_response(0.05, s, fe)
    exact = _exact_ic_response(x, s, fe)
    err_ok = _rel_err(w_ok, exact)
    assert err_ok < 3e-3
    for variant in ("flipped", "zero"):
        _, w_bad = _fd_ic_response(0.05, s, fe, variant)
        assert _rel_err(w_bad, exact) > 0.2 > 50 * err_ok, variant


def test_d1_end_to_end_second_order():
    """Compared: as above at 50 Hz for h = 0.1, 0.05, 0.025: observed order within
    0.3 of 2 (measured 2.00, 2.00)."""
    s = 2.0 + 2j * np.pi * 50.0
    fe = field()
    errs = []
    for h in (0.1, 0.05, 0.025):
        x, w = _fd_ic_response(h, s, fe)
        errs.append(_rel_err(w, _exact_ic_response(x, s, fe)))
    order = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(np.abs(order - 2.0) < 0.3), (errs, order)

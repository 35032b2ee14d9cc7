"""Tests of the exact discrete ends (solver.closure and the operator's end rows).

Independent references computed here: (1) the infinite FD beam's inverse as the
Fourier integral of 1/symbol over the unit circle (a 2^20-point FFT, no roots);
(2) long domains, whose inner block of A^-1 (or whose solution with the load
written out node by node) a short domain must reproduce when its ends are exact;
(3) the continuum dynamic stiffness of Eqs. (30)-(31) (`boundary`), which the
discrete ends approach at second order in h.

Parameters: Table 1, scaled by EI, as in tests/test_boundary.py.
"""

from __future__ import annotations

import numpy as np
import pytest

from solver.boundary import stiffness_left
from solver.closure import (
    decaying_roots,
    end_sums,
    hat_transform,
    infinite_inverse,
)
from solver.dispersion import c_ph_min, eigenfield, wavenumber
from solver.initial import left_particular, moving_on_rhs
from solver.operator import BeamOperator

EI = 6.42e6
RHO_BAR, K_BAR = 268.33, 83.33e6
RHO, K = RHO_BAR / EI, K_BAR / EI
C = 2 * 0.25 * np.sqrt(RHO_BAR * K_BAR) / EI
Q0 = 80e3 / EI
V = 0.9 * c_ph_min(EI, RHO_BAR, K_BAR)
H = 0.05
FREQS = (7.7, 500.0, 8000.0)  # Hz, as in docs/speed-study.md


def lam_of(s, c=C, k=K):
    return RHO * s * s + c * s + k


def homogeneous(n, c=C, k=K, h=H):
    return BeamOperator(h, RHO, np.full(n, c), np.full(n, k), c, k, c, k)


def fourier_inverse(lam, h, offsets, n_points=2**20):
    """(1/2 pi) int e^{i d theta} / (h^-4 (2 - 2 cos theta)^2 + lam) d theta."""
    theta = 2 * np.pi * np.arange(n_points) / n_points
    g = np.fft.ifft(1.0 / ((2 - 2 * np.cos(theta)) ** 2 / h**4 + lam))
    return g[np.asarray(offsets) % n_points]


@pytest.mark.parametrize("f", FREQS)
def test_closed_form_inverse_is_the_fourier_integral(f):
    """Compared: `infinite_inverse` (roots of the FD symbol) against the Fourier
    integral over the unit circle, offsets 0-400 (20 m): relative to the peak
    within 1e-9 (the FFT's own error; the propagating root lies 1.4e-3 from the
    unit circle at 8 kHz)."""
    s = 2.0 + 2j * np.pi * f
    lam = np.array([lam_of(s)])
    d = np.arange(401)
    ref = fourier_inverse(lam[0], H, d)
    got = infinite_inverse(d, lam, H)[:, 0]
    assert np.max(np.abs(got - ref)) / np.max(np.abs(ref)) < 1e-9


@pytest.mark.parametrize("f", (0.0, *FREQS))
def test_homogeneous_domain_is_a_window_into_the_infinite_beam(f):
    """Compared: every entry of A(s)^-1 of a 10 m homogeneous domain, end rows and
    columns included, against the infinite FD beam's inverse: within 1e-10 of the
    peak (measured 7e-12 at 7.7 Hz down to 2e-14 at 8 kHz). The paper's closure
    (continuum stiffness, central-difference ghosts, halved end rows) was off by
    up to 5.5e-2 of the peak at 8 kHz (docs/speed-study.md). The matrix is complex
    symmetric: the end rows satisfy S (1 + P) = 4 P (checked to 1e-12)."""
    s = 2.0 + 2j * np.pi * f
    n = 201
    op = homogeneous(n)
    Z = np.linalg.inv(op.dense(s))
    i = np.arange(n)
    lam = np.array([lam_of(s)])
    G = infinite_inverse(i[:, None] - i[None, :], lam, H)[..., 0]
    assert np.max(np.abs(Z - G)) / np.max(np.abs(G)) < 1e-10
    S, P = end_sums(lam, H)
    assert abs(S[0] * (1 + P[0]) - 4 * P[0]) < 1e-12 * abs(4 * P[0])
    r1, r2 = decaying_roots(lam, H)
    assert abs(r1[0]) < 1 and abs(r2[0]) < 1


@pytest.mark.parametrize("f", FREQS)
def test_short_window_reproduces_a_long_inhomogeneous_domain(f):
    """A stiffness step of p = 5 at 15 m, a smooth one over 1 m, and a long domain
    [0, 40] m; a short domain [10, 25] m with the same foundation. With exact ends
    its inverse equals the long domain's inner block: within 1e-10 of the peak.
    This is what lets a homogeneous stretch be cut off anywhere."""
    s = 2.0 + 2j * np.pi * f
    x = np.arange(801) * H
    k = K * (1 + 4 * np.clip((x - 15.0) / 1.0, 0, 1))
    c = 2 * 0.25 * np.sqrt(RHO * k)
    long = BeamOperator(H, RHO, c, k, c[0], k[0], c[-1], k[-1])
    sl = slice(200, 501)
    short = BeamOperator(H, RHO, c[sl], k[sl], c[0], k[0], c[-1], k[-1])
    Zl = np.linalg.inv(long.dense(s))[sl, sl]
    Zs = np.linalg.inv(short.dense(s))
    assert np.max(np.abs(Zs - Zl)) / np.max(np.abs(Zl)) < 1e-10


@pytest.mark.parametrize("f", (5.0, 200.0, 4000.0))
def test_initial_conditions_of_the_left_domain_are_exact(f):
    """Compared: the initial-condition response on [0, 20] m (the eigenfield's
    behind part in the left domain through `left_particular`) against a domain
    starting 25 m earlier that carries that part node by node: within 1e-8 of the
    peak (measured 2e-12 at 5 Hz, 1.4e-9 at 4 kHz; the long domain's own left end
    sees e^{-25 beta} of the field)."""
    fe = eigenfield(V, RHO, C, K, Q0)
    s = np.array([2.0 + 2j * np.pi * f])

    def response(x0, n):
        op = homogeneous(n)
        x = x0 + np.arange(n) * H
        rhs = ((RHO * s + C) * fe.w(x, 0.0) + RHO * fe.w_dot(x, 0.0))[:, None]
        rhs = rhs.astype(complex)
        if x0 == 0.0:
            rhs += op.end_rhs(s, left=tuple(left_particular(op, s, fe)))
        return np.linalg.solve(op.dense(s[0]), rhs[:, 0])

    short = response(0.0, 401)
    long = response(-25.0, 901)[500:]
    assert np.max(np.abs(short - long)) / np.max(np.abs(long)) < 1e-8


@pytest.mark.parametrize("f", (5.0, 200.0, 4000.0))
def test_load_moving_on_past_the_end_is_exact(f):
    """Compared: the response on [0, 20] m to the load moving on past x = 20 m
    (`moving_on_rhs`) against a 45 m domain that carries the load node by node
    (each node's hat transform, the last nodes' partial hats) up to 45 m: within
    1e-10 of the peak (measured 4e-12 to 1e-13)."""
    s = 2.0 + 2j * np.pi * f
    q = s / V
    qh = q * H
    part = H * (1 / qh - (1 - np.exp(-qh)) / qh**2)  # int_0^h (1 - y/h) e^{-qy}

    ns, nl = 401, 901
    short_op, long_op = homogeneous(ns), homogeneous(nl)
    short = np.linalg.solve(
        short_op.dense(s), moving_on_rhs(short_op, np.array([s]), V, 20.0, Q0)[:, 0]
    )
    rhs = moving_on_rhs(long_op, np.array([s]), V, 45.0, Q0)[:, 0]
    x = np.arange(nl) * H
    inner = (x > 20.0 + 1e-9) & (x < 45.0 - 1e-9)
    full = -(Q0 / V) * hat_transform(qh) * np.exp(-q * x)
    rhs[inner] += full[inner]
    rhs[ns - 1] += -(Q0 / (V * H)) * np.exp(-q * 20.0) * part  # right part of its hat
    rhs[-1] += full[-1] + (Q0 / (V * H)) * np.exp(-q * 45.0) * part  # left part
    long = np.linalg.solve(long_op.dense(s), rhs)[:ns]
    assert np.max(np.abs(short - long)) / np.max(np.abs(long)) < 1e-10


def test_discrete_end_approaches_the_continuum_stiffness():
    """The discrete end's dynamic stiffness (w''', w'') = K_h (w, w') from the two
    decaying FD modes, differenced at node 0, against the paper's continuum K of
    Eq. (30) at 50 Hz: the error falls at second order in h (observed order within
    0.3 of 2 for h = 0.1, 0.05, 0.025)."""
    s = 2.0 + 2j * np.pi * 50.0
    K_exact = np.array(stiffness_left(wavenumber(s, RHO, C, K))).reshape(2, 2)
    errs = []
    for h in (0.1, 0.05, 0.025):
        r = np.array(decaying_roots(np.array([lam_of(s)]), h))[:, 0]
        n = np.arange(-2, 3)[:, None]
        modes = r[None, :] ** (-n)  # z_n = r^-n decays to the left (n -> -inf)
        z, zp = modes[2], (modes[3] - modes[1]) / (2 * h)
        z2 = (modes[3] - 2 * modes[2] + modes[1]) / h**2
        z3 = (modes[4] - 2 * modes[3] + 2 * modes[1] - modes[0]) / (2 * h**3)
        # K_h maps (z, z') of each mode to (z''', z'')
        K_h = np.array([z3, z2]) @ np.linalg.inv(np.array([z, zp]))
        errs.append(np.max(np.abs(K_h - K_exact)) / np.max(np.abs(K_exact)))
    order = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(np.abs(order - 2.0) < 0.3), (errs, order)

"""Discrete infinite-beam Green's functions of several spatial discretisations.

Beam EI w'''' + (rho s^2 + c s + k) w = delta, scaled by EI (as the solver):
lam = rho s^2 + c s + k (scaled), g'''' + lam g = delta.

Scalar Toeplitz schemes (one unknown per node), row n:
    sum_j a_j w_{n+j} / h^4 + lam sum_j m_j w_{n+j} = sum_j b_j f_{n+j}
with a point load at node 0 represented by f = e_0 / h.
Closed form: G0_d = (1/2 pi i) oint r^{d-1} / A(r) dr / h (no load stencil)
= sum_{|r_j|<1} r_j^{d+P-1} / Q'(r_j) / h, Q(r) = r^P A(r); then g = b * G0.

Hermite cubic FE (w, theta per node): block Toeplitz symbol
S(z) = K1^T / z + K0 + K1 z, G_d = A^{-1}[n+d, n] = sum_inside z_j^d C(z_j)/D'(z_j)
with D = z^2 det S, C = z adj S (d >= 0), G_{-d} = G_d^T.

Units: SI (x, h, r [m], s [1/s], f [Hz]); lam [1/m^4]; g = EI w per unit force
[m^3]. Model: ``solver.params.Track()`` defaults with c = Track().damping(k_soft),
sigma = Numerics().sigma, v = 0.9 c_ph_min. Also the long banded solves used by
verify.py to check the closed forms, and ``CASES``, the (scheme, h) pairs compared.

A library for the scripts in this folder (verify, freq, timeproxy, interp); it is not
run by itself. It puts the project root on sys.path so that ``solver`` imports
(read-only use of solver.params, dispersion, closure and inversion).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from scipy.linalg import solve_banded

# the project root (two levels up), so that `solver` imports when a script here is run
sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

# infinite_inverse and FrequencyGrid are re-exported for verify.py and timeproxy.py
from solver.closure import infinite_inverse as infinite_inverse
from solver.dispersion import c_ph_min, wavenumber
from solver.inversion import FrequencyGrid as FrequencyGrid
from solver.params import Numerics, Track

TR = Track()
NU = Numerics()
EI = TR.EI
RHO = TR.rho / EI
C = float(TR.damping(TR.k_soft)) / EI
K = TR.k_soft / EI
SIG = NU.sigma
V = 0.9 * c_ph_min(TR.EI, TR.rho, TR.k_soft)


def lam_of(s):
    s = np.asarray(s, dtype=complex)
    return RHO * s * s + C * s + K


def g_cont(r, s):
    """Continuum g-hat (r: (R,), s: (F,)) -> (R, F); the lag_cut convention."""
    kk = wavenumber(np.asarray(s, dtype=complex), RHO, C, K)
    rk = np.multiply.outer(np.abs(np.asarray(r, dtype=float)), kk)
    return -(np.exp(-rk) + 1j * np.exp(-1j * rk)) / (4 * kk**3)


def central_stencil(p, deriv=4):
    """Symmetric (2p+1)-point stencil for d^deriv/dx^deriv of maximal order."""
    # symbol a0 + 2 sum a_j cos(j th) = th^deriv + O(th^(2p+2))
    n = p + 1
    A = np.zeros((n, n))
    rhs = np.zeros(n)
    for row in range(n):  # coefficient of th^(2 row)
        kpow = 2 * row
        fact = float(np.prod(np.arange(1, kpow + 1))) if kpow else 1.0
        for j in range(n):
            mult = 1.0 if j == 0 else 2.0
            A[row, j] = mult * (-1) ** row * float(j) ** kpow / fact
        if kpow == deriv:
            rhs[row] = 1.0
    a = np.linalg.solve(A, rhs)
    return np.concatenate([a[:0:-1], a])


FD2 = np.array([1.0, -4, 6, -4, 1])
FD4 = np.array([-1.0, 12, -39, 56, -39, 12, -1]) / 6
FD6 = central_stencil(4)
M1 = np.array([1.0])
MC4 = np.array([1.0, 4, 1]) / 6
MC6 = np.array([-1.0, 124, 474, 124, -1]) / 720

# name -> (stiffness stencil, mass stencil (on lam), load stencil)
SCHEMES = {
    "FD2": (FD2, M1, M1),
    "FD4": (FD4, M1, M1),
    "FD6": (FD6, M1, M1),
    "C4": (FD2, MC4, MC4),  # 5-point d^4 + [1,4,1]/6 on lam and on the load
    "C6": (FD2, MC6, MC4),  # 5-point d^4 + 6th-order mass; kink-exact load
    "C6m": (FD2, MC6, MC6),  # the same with the mass stencil on the load too
}


# (scheme, h [m]) pairs compared by verify.py, freq.py and timeproxy.py
CASES = [
    ("FD2", 0.05),
    ("FD2", 0.1),
    ("FD4", 0.1),
    ("FD6", 0.1),
    ("C4", 0.1),
    ("C6", 0.1),
    ("C6m", 0.1),
    ("FE", 0.1),
    ("FE", 0.2),
]


def _pad(c, P):
    q = len(c) // 2
    out = np.zeros(2 * P + 1)
    out[P - q : P + q + 1] = c
    return out


class Scalar:
    """Closed-form discrete Green's function of a scalar scheme at step h."""

    def __init__(self, name, h, s):
        self.name, self.h = name, float(h)
        a, m, b = SCHEMES[name]
        self.a, self.m, self.b = a, m, b
        self.P = P = max(len(a), len(m)) // 2
        self.s = np.atleast_1d(np.asarray(s, dtype=complex))
        lam = lam_of(self.s)
        ap, mp = _pad(a, P), _pad(m, P)
        F = self.s.size
        self.roots = np.empty((F, P), dtype=complex)
        self.res = np.empty((F, P), dtype=complex)
        for f in range(F):
            # Q(r) = r^P A(r): coefficient of r^(P+j) is ap[P+j]/h^4 + lam mp[P+j];
            # np.roots wants highest power first (symmetric, so the order is moot)
            q = (ap / h**4 + lam[f] * mp)[::-1]
            r = np.roots(q)
            for _ in range(3):  # Newton polish
                r = r - np.polyval(q, r) / np.polyval(np.polyder(q), r)
            ins = r[np.abs(r) < 1]
            if ins.size != P:
                raise RuntimeError(f"{name}: {ins.size} roots inside, want {P}")
            dq = np.polyder(q)
            self.roots[f] = ins
            self.res[f] = ins ** (P - 1) / np.polyval(dq, ins)

    def g0(self, d):
        """A^{-1}[d, 0] / h (real offsets allowed, |d|), shape d.shape + (F,)."""
        d = np.abs(np.asarray(d, dtype=float))
        pw = np.exp(np.multiply.outer(d, np.log(self.roots)))  # (..., F, P)
        return (pw * self.res).sum(-1) / self.h

    def g(self, d):
        """Discrete g-hat at node offsets d (response to the scheme's point load)."""
        d = np.asarray(d, dtype=float)
        q = len(self.b) // 2
        out = 0
        for j, bj in enumerate(self.b):
            out = out + bj * self.g0(d - (j - q))
        return out

    def modes(self):
        """(k_prop, k_evan) discrete wavenumbers of the two physical roots."""
        kk, ip, ie = physical_roots(self.roots, self.s, self.h)
        rp = self.roots[np.arange(kk.size), ip]
        re = self.roots[np.arange(kk.size), ie]
        self.i_phys = (ip, ie)
        return _unwrap(1j * np.log(rp) / self.h, kk, self.h), -np.log(re) / self.h, kk


def physical_roots(roots, s, h):
    """(kk, ip, ie): the continuum wavenumbers at s and, per frequency, the
    indices of the roots nearest its propagating and evanescent ones."""
    kk = wavenumber(s, RHO, C, K)
    tp = np.exp(-1j * kk * h)
    te = np.exp(-kk * h)
    ip = np.argmin(np.abs(roots - tp[:, None]), axis=1)
    ie = np.argmin(np.abs(roots - te[:, None]), axis=1)
    return kk, ip, ie


def _unwrap(kd, kk, h):
    """The branch kd + 2 pi n / h nearest kk (a mode e^{-i kd x} sampled on nodes
    is the same for every n; the FE's 2 dof per node resolve kh > pi)."""
    n = np.round((kk.real - kd.real) * h / (2 * np.pi))
    return kd + 2 * np.pi * n / h


def hermite_blocks(h, lam):
    """(K0, K1) node blocks of the Hermite beam element (scaled), lam (F,)."""
    Ke = (
        np.array(
            [
                [12, 6 * h, -12, 6 * h],
                [6 * h, 4 * h * h, -6 * h, 2 * h * h],
                [-12, -6 * h, 12, -6 * h],
                [6 * h, 2 * h * h, -6 * h, 4 * h * h],
            ]
        )
        / h**3
    )
    Me = (
        np.array(
            [
                [156, 22 * h, 54, -13 * h],
                [22 * h, 4 * h * h, 13 * h, -3 * h * h],
                [54, 13 * h, 156, -22 * h],
                [-13 * h, -3 * h * h, -22 * h, 4 * h * h],
            ]
        )
        * h
        / 420
    )
    E = Ke[None] + lam[:, None, None] * Me[None]
    K0 = E[:, 2:, 2:] + E[:, :2, :2]
    K1 = E[:, :2, 2:]
    return K0, K1


class Hermite:
    """Closed-form Green's blocks G_d = A^{-1}[n+d, n] (2x2) of the Hermite FE beam."""

    def __init__(self, h, s):
        self.name, self.h = "FE", float(h)
        self.s = np.atleast_1d(np.asarray(s, dtype=complex))
        lam = lam_of(self.s)
        K0, K1 = hermite_blocks(self.h, lam)
        F = self.s.size
        self.roots = np.empty((F, 2), dtype=complex)
        self.res = np.empty((F, 2, 2, 2), dtype=complex)  # (F, root, 2, 2)
        for f in range(F):
            # z s_ij(z) = K1^T_ij + K0_ij z + K1_ij z^2 (poly, highest first)
            zs = [
                [np.array([K1[f, i, j], K0[f, i, j], K1[f, j, i]]) for j in range(2)]
                for i in range(2)
            ]
            D = np.polysub(
                np.polymul(zs[0][0], zs[1][1]), np.polymul(zs[0][1], zs[1][0])
            )
            Cm = [[zs[1][1], -zs[0][1]], [-zs[1][0], zs[0][0]]]
            r = np.roots(D)
            for _ in range(3):
                r = r - np.polyval(D, r) / np.polyval(np.polyder(D), r)
            ins = r[np.abs(r) < 1]
            if ins.size != 2:
                raise RuntimeError(f"FE: {ins.size} roots inside")
            self.roots[f] = ins
            dD = np.polyval(np.polyder(D), ins)
            for a in range(2):
                for i in range(2):
                    for j in range(2):
                        self.res[f, a, i, j] = np.polyval(Cm[i][j], ins[a]) / dD[a]

    def blocks(self, d):
        """G_d for integer offsets d (any sign): shape d.shape + (F, 2, 2)."""
        d = np.asarray(d)
        ad = np.abs(d).astype(float)
        pw = np.exp(np.multiply.outer(ad, np.log(self.roots)))  # (..., F, 2)
        G = np.einsum("...fa,faij->...fij", pw, self.res)
        neg = d < 0
        if np.any(neg):
            G = np.where(neg[..., None, None, None], np.swapaxes(G, -1, -2), G)
        return G

    def g(self, d):
        """w at node offset d for a unit point force at node 0."""
        return self.blocks(np.asarray(d))[..., 0, 0]

    def g_at(self, x):
        """w at real distance x [node units] >= 0 from a unit force at node 0,
        Hermite-interpolated inside its element."""
        x = np.asarray(x, dtype=float)
        a0 = np.floor(x).astype(int)
        al = x - a0
        h = self.h
        N = np.stack(
            [
                1 - 3 * al**2 + 2 * al**3,
                h * (al - 2 * al**2 + al**3),
                3 * al**2 - 2 * al**3,
                h * (-(al**2) + al**3),
            ]
        )
        G0 = self.blocks(a0)[..., :, 0]  # (..., F, 2): (w, theta) at node a0
        G1 = self.blocks(a0 + 1)[..., :, 0]
        return (
            N[0][..., None] * G0[..., 0]
            + N[1][..., None] * G0[..., 1]
            + N[2][..., None] * G1[..., 0]
            + N[3][..., None] * G1[..., 1]
        )

    def modes(self):
        kk, ip, ie = physical_roots(self.roots, self.s, self.h)
        ar = np.arange(kk.size)
        return (
            _unwrap(1j * np.log(self.roots[ar, ip]) / self.h, kk, self.h),
            -np.log(self.roots[ar, ie]) / self.h,
            kk,
        )


# ---------------------------------------------------------------- banded checks
def banded_scalar(name, h, s, n=16001, pad=3000, dout=400):
    """Long banded solve with a damping ramp in `pad` nodes at each end."""
    a, m, b = SCHEMES[name]
    P = max(len(a), len(m)) // 2
    lam = complex(lam_of(s))
    x = np.arange(n)
    ramp = np.clip((pad - np.minimum(x, n - 1 - x)) / pad, 0, None) ** 2
    # extra damping: add i * ramp * |lam + 1/h^4 scale| so the pad swallows waves
    extra = 1j * 3.0 * ramp * (abs(lam) + 1.0)
    ap, mp = _pad(a, P), _pad(m, P)
    ab = np.zeros((2 * P + 1, n), dtype=complex)
    for j in range(-P, P + 1):
        coef_a = ap[P + j] / h**4
        coef_m = mp[P + j]
        row = P - j  # solve_banded: ab[u + i - j, j] = A[i, j]; offset j = col - row
        # A[i, i+j] = coef_a + (lam + extra_i) coef_m
        # use symmetric mass damping: (lam + (extra_i + extra_{i+j})/2) coef_m
        i = np.arange(max(0, -j), min(n, n - j))
        ab[row, i + j] = coef_a + (lam + 0.5 * (extra[i] + extra[i + j])) * coef_m
    c = n // 2
    rhs = np.zeros(n, dtype=complex)
    q = len(b) // 2
    rhs[c - q : c + q + 1] = b / h
    w = solve_banded((P, P), ab, rhs)
    return w[c : c + dout + 1]


def banded_hermite(h, s, n=8001, pad=1500, dout=200):
    lam = np.atleast_1d(complex(lam_of(s)))
    K0, K1 = hermite_blocks(h, lam)
    K0, K1 = K0[0], K1[0]
    N = 2 * n
    x = np.arange(n)
    ramp = np.clip((pad - np.minimum(x, n - 1 - x)) / pad, 0, None) ** 2
    A = np.zeros((7, N), dtype=complex)  # half bandwidth 3
    Mb0, Mb1 = hermite_blocks(h, np.array([1.0]))
    Kb0, Kb1 = hermite_blocks(h, np.array([0.0]))
    Mb0, Mb1 = Mb0[0] - Kb0[0], Mb1[0] - Kb1[0]  # pure mass blocks
    extra = 1j * 3.0 * ramp * (abs(lam[0]) + 1.0)

    def put(i, j, val):
        A[3 + i - j, j] = val

    for nd in range(n):
        B0 = K0 + extra[nd] * Mb0
        for p in range(2):
            for q in range(2):
                put(2 * nd + p, 2 * nd + q, B0[p, q])
        if nd + 1 < n:
            B1 = K1 + 0.5 * (extra[nd] + extra[nd + 1]) * Mb1
            for p in range(2):
                for q in range(2):
                    put(2 * nd + p, 2 * (nd + 1) + q, B1[p, q])
                    put(2 * (nd + 1) + q, 2 * nd + p, B1[p, q])
    c = n // 2
    rhs = np.zeros(N, dtype=complex)
    rhs[2 * c] = 1.0
    u = solve_banded((3, 3), A, rhs)
    return u[2 * c : 2 * (c + dout + 1) : 2]


def make(name, h, s):
    return Hermite(h, s) if name == "FE" else Scalar(name, h, s)

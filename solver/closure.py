"""Exact ends of the finite-difference beam: the discrete semi-infinite domains.

The computational domain is a window into the infinite finite-difference (FD) beam,
whose rows are h^-4 (z_{n-2} - 4 z_{n-1} + 6 z_n - 4 z_{n+1} + z_{n+2}) + lam z_n
= f_n with lam = rho s^2 + c s + k (scaled by EI, as in `operator`). Outside the
window the foundation is homogeneous, so there the solution is a particular part
plus the two FD modes z_n = r^n that decay away from the window. Eliminating the two
ghost nodes with them closes the window exactly: every entry of A(s)^-1 inside it
equals that of the infinite FD beam (the paper's closure, Eqs. 30-31 with central
differences, `boundary`, is the continuum dynamic stiffness and reflects at
O((k h)^2); docs/speed-study.md). Derivation: docs/boundary.md, "Discrete ends".

Roots. With u = r + 1/r the symbol is h^-4 [(u - 2)^2 + lam h^4], so
u_1,2 = 2 +- h^2 q, q^2 = -lam, and each u gives one root with |r| < 1 (|r| = 1
would need u real in [-2, 2], impossible when Im lam != 0). Left of the window
z_{-j} = sum_a alpha_a r_a^j; with S = r_1 + r_2, P = r_1 r_2 the ghosts follow from
(z_0, z_1) by the recurrence z_{n-1} = S z_n - P z_{n+1}:

    z_{-1} = S z_0 - P z_1,   z_{-2} = (S^2 - P) z_0 - S P z_1.

The right end is the mirror image. The symbol's r^3 coefficient gives
S (1 + P) = 4 P, which makes the closed matrix complex symmetric.
"""

from __future__ import annotations

import numpy as np


def decaying_roots(lam, h: float):
    """(r_1, r_2), |r| < 1: the FD modes r^|n| of a homogeneous side (lam scaled)."""
    lam = np.asarray(lam, dtype=complex)
    q = np.sqrt(-lam)
    out = []
    for sign in (1.0, -1.0):
        u = 2.0 + sign * h * h * q
        root = 0.5 * (u - np.sqrt(u - 2.0) * np.sqrt(u + 2.0))
        out.append(np.where(np.abs(root) < 1.0, root, 1.0 / root))
    return out[0], out[1]


def end_sums(lam, h: float):
    """(S, P) = (r_1 + r_2, r_1 r_2) of the decaying modes of a side."""
    r1, r2 = decaying_roots(lam, h)
    return r1 + r2, r1 * r2


def end_rows(S, P, h: float):
    """Stencil coefficients of the two end rows after the ghosts are eliminated.

    Returns (a00, a01, a11), already divided by h^4, without lam (the caller adds
    it): row 0 reads a00 z_0 + a01 z_1 + z_2 / h^4 + lam_0 z_0, row 1
    a01 z_0 + a11 z_1 - 4 z_2 / h^4 + z_3 / h^4 + lam_1 z_1 (a10 = a01 by the
    identity S (1 + P) = 4 P).
    """
    h4 = h**4
    a00 = ((S * S - P) - 4.0 * S + 6.0) / h4
    a01 = (S - 4.0) / h4
    a11 = (6.0 - P) / h4
    return a00, a01, a11


def end_load(S, P, p, h: float):
    """Right-hand-side corrections (row 0, row 1) of a particular solution outside.

    p = (p_{-2}, p_{-1}, p_0, p_1): a particular solution of the outside rows
    (n <= -1) with their own load, at the two ghosts and the two end nodes. The
    difference z - p is a sum of the decaying modes, so the ghosts are
    z_{-j} = p_{-j} + (recurrence of z - p); the parts of the two end rows that
    do not multiply z_0, z_1 move to the right-hand side.
    """
    pm2, pm1, p0, p1 = p
    c1 = pm1 - S * p0 + P * p1
    c0 = pm2 - (S * S - P) * p0 + S * P * p1 - 4.0 * c1
    h4 = h**4
    return -c0 / h4, -c1 / h4


def fd_symbol(mu, h: float):
    """h^-4 (2 cosh(mu h) - 2)^2: the FD fourth difference acting on e^{mu x}."""
    mu = np.asarray(mu, dtype=complex)
    return (2.0 * np.cosh(mu * h) - 2.0) ** 2 / h**4


def infinite_inverse(d, lam, h: float):
    """A_inf(s)^-1[j + d, j] of the infinite homogeneous FD beam (scaled, per unit
    nodal value of the right-hand side), for integer offsets d (any shape) and lam
    of shape (F,): returns (d.shape + (F,)).

    Contour integral over |r| = 1 with a partial-fraction split in u:
    g = h^4/(u_1 - u_2) [r_1^|d|/(r_1 - 1/r_1) - r_2^|d|/(r_2 - 1/r_2)].
    """
    lam = np.asarray(lam, dtype=complex)
    r1, r2 = decaying_roots(lam, h)
    u1, u2 = r1 + 1.0 / r1, r2 + 1.0 / r2
    ad = np.abs(np.asarray(d))
    # r^|d| from the running product r^0, r^1, ... (|r| < 1: no growth; a complex
    # power per entry costs ~20 times more)
    pw = np.empty((2, int(ad.max(initial=0)) + 1, lam.size), dtype=complex)
    pw[:, 0] = 1.0
    pw[0, 1:] = r1
    pw[1, 1:] = r2
    np.cumprod(pw, axis=1, out=pw)
    p1, p2 = pw[0][ad], pw[1][ad]
    return h**4 / (u1 - u2) * (p1 / (r1 - 1.0 / r1) - p2 / (r2 - 1.0 / r2))


def exponential_particular(loads, mus, lam, x, h: float):
    """Particular solution of the FD rows with the load sum_a F_a e^{mu_a x_n}.

    loads, mus: sequences of arrays (F,) (F_a, mu_a); lam (F,); x (J,) positions
    [m] where it is wanted. Each exponential is an eigenvector of the FD operator,
    so p(x) = sum_a F_a e^{mu_a x} / (fd_symbol(mu_a) + lam). Returns (J, F).
    """
    x = np.asarray(x, dtype=float)[:, None]
    out = np.zeros((x.shape[0], np.size(lam)), dtype=complex)
    for F, mu in zip(loads, mus, strict=True):
        mu = np.broadcast_to(np.asarray(mu, dtype=complex), np.shape(lam))
        out += (F / (fd_symbol(mu, h) + lam))[None, :] * np.exp(mu[None, :] * x)
    return out


def hat_transform(z):
    """(2 cosh z - 2) / z^2: the Laplace factor of a load spread over a node's hat
    function (z = s h / v), 1 at z = 0."""
    z = np.asarray(z, dtype=complex)
    small = np.abs(z) < 1e-3
    safe = np.where(small, 1.0, z)
    exact = (2.0 * np.cosh(safe) - 2.0) / safe**2
    return np.where(small, 1.0 + z * z / 12.0, exact)

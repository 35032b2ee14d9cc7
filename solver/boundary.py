"""Semi-infinite domains as exact non-reflective boundaries (Section 2.2.3).

Everything is in the Laplace domain, scaled by EI, and vectorised over s. The
derivation (branch choice, D1, V^L and M^L) is written out in docs/boundary.md.
Notation: k_h is the fourth root of -rho s^2 - c_h s - k_h with Re > 0, Im < 0
(`dispersion.wavenumber`).
"""

from __future__ import annotations

import numpy as np

from .dispersion import Eigenfield


def stiffness_left(kh):
    """Dynamic stiffness of the left domain (Eq. 30, errata item 2).

    (w''', w'')(0) = [[(1-i)k^3, i k^2], [-i k^2, (1+i)k]] (w, w')(0) for the decaying
    modes e^{kx}, e^{ikx}. Returns (K11, K12, K21, K22), each shaped like kh.
    """
    kh = np.asarray(kh, dtype=complex)
    return ((1 - 1j) * kh**3, 1j * kh**2, -1j * kh**2, (1 + 1j) * kh)


def stiffness_right(kh):
    """Dynamic stiffness of the right domain (Eq. 31, errata item 2).

    (w''', w'')(L) = [[(i-1)k^3, i k^2], [-i k^2, -(1+i)k]] (w, w')(L) for the
    decaying modes e^{-k(x-L)}, e^{-ik(x-L)}.
    """
    kh = np.asarray(kh, dtype=complex)
    return ((1j - 1) * kh**3, 1j * kh**2, -1j * kh**2, -(1 + 1j) * kh)


def initial_condition_term(s, kl, field: Eigenfield, rho, cl, kdl):
    """D1 of Eq. (32), sign as in errata item 4: D1 = K (p, p')(0) - (p''', p'')(0).

    p is the particular solution of the left domain loaded by its initial conditions
    (the eigenfield behind the load at t = 0), written as the exponential sum of errata
    item 5: p = sum_a P_a e^{mu_a x}, mu = -i k2, -i k3, with
    P_a = a [(rho s + c) - rho v mu] / (mu^4 + rho s^2 + c s + k), a = A1, B1.
    `field` must be the eigenfield of the left domain (built with cl, kdl).
    Returns (D1_shear, D1_moment), each shaped like s.
    """
    s = np.asarray(s, dtype=complex)
    K11, K12, K21, K22 = stiffness_left(kl)
    p = np.zeros((4,) + s.shape, dtype=complex)  # p, p', p'', p''' at x = 0
    for j in (1, 2):  # k2 -> A1, k3 -> B1
        mu = -1j * field.k[j]
        P = field.amp[j] * ((rho * s + cl) - rho * field.v * mu)
        P = P / (mu**4 + rho * s * s + cl * s + kdl)
        for n in range(4):
            p[n] += P * mu**n
    d_shear = K11 * p[0] + K12 * p[1] - p[3]
    d_moment = K21 * p[0] + K22 * p[1] - p[2]
    return d_shear, d_moment


def moving_load_term(s, kr, v, L, Q0):
    """(V^L, M^L) of Eq. (34): the load Q0 (scaled, Q0/EI) moving on past x = L.

    Both carry e^{-s L/v}; V = -(Q0/v)(q + (1+i)k)/((q+k)(q+ik)) e^{-qL},
    M = (Q0/v)/((q+k)(q+ik)) e^{-qL} with q = s/v, identical to the printed Eq. (34).
    """
    s = np.asarray(s, dtype=complex)
    q = s / v
    common = (Q0 / v) * np.exp(-q * L) / ((q + kr) * (q + 1j * kr))
    return -(q + (1 + 1j) * kr) * common, common


def ghost_rows(K, h):
    """Boundary rows of the finite-difference operator after eliminating ghost nodes.

    The left-domain relation (w''', w'')(0) = K (w, w')(0) - D with central
    differences at node 0 gives w_{-1} and w_{-2} in terms of w_0, w_1, w_2. Inserting
    them in the stencils of rows 0 and 1, and halving row 0 (the boundary cell has
    length h/2, errata item 3), gives a complex-symmetric operator because
    K21 = -K12. The right end is the mirror image (x -> L - x) with the same K form
    (see BeamOperator). Returns the stencil coefficients (times h^4)

        a00, a01 (row 0 on w0, w1; the w2 entry is 1), a10, a11 (row 1 on w0, w1),

    and the load vectors r0, r1 (final right-hand-side entries, not times h^4) such
    that the boundary term D = (D_shear, D_moment) adds r0 . D to row 0 and r1 . D
    to row 1 of the right-hand side.
    """
    K11, K12, K21, K22 = K
    den = 1.0 / h**2 + K22 / (2 * h)
    al0 = (K21 + 2.0 / h**2) / den
    al1 = (K22 / (2 * h) - 1.0 / h**2) / den
    gam = 2.0 + h**2 * K12
    be0 = gam * al0 - 2 * h**3 * K11
    be1 = gam * al1 - 2.0 - h**2 * K12
    a00 = 0.5 * (be0 - 4 * al0 + 6.0)
    a01 = 0.5 * (be1 - 4 * al1 - 4.0)
    a10 = al0 - 4.0
    a11 = al1 + 6.0
    # Constant parts: al_c = -D_m/den, be_c = gam al_c + 2 h^3 D_s; they enter the
    # stencils as 0.5 (be_c - 4 al_c)/h^4 (row 0) and al_c/h^4 (row 1), moved to RHS.
    r0_shear = -0.5 * 2 * h**3 / h**4 * np.ones_like(den)
    r0_moment = 0.5 * (gam - 4.0) / den / h**4
    r1_shear = np.zeros_like(den)
    r1_moment = 1.0 / den / h**4
    return (a00, a01, a10, a11), ((r0_shear, r0_moment), (r1_shear, r1_moment))

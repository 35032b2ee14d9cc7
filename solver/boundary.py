"""The paper's continuum semi-infinite domains (Section 2.2.3, Eqs. 30-34).

The solver closes its domain with their exact finite-difference counterpart
(`closure`: the decaying modes of the discrete beam), because the continuum
dynamic stiffness with central-difference ghost nodes reflects at O((k h)^2). The
continuum forms stay as the reference: the discrete ends approach them at second
order, and the errata's corrections are checked on them (tests/test_boundary.py).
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

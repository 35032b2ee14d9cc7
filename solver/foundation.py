"""Foundation stiffness and damping profiles k(x), c(x) and their cell averages.

SI units (N/m^2 and N s/m^2). The wheel moves in +x; the left semi-infinite domain
(x <= 0) and the right one (x >= L) are homogeneous.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .params import Track, Transition

_GAUSS_POINTS = 6  # per smooth sub-interval of a cell; exact for the jump case


@dataclass(frozen=True)
class Foundation:
    """k(x) [N/m^2] everywhere, with the homogeneous side values and breakpoints."""

    k_left: float
    k_right: float
    breakpoints: tuple  # x [m] where k(x) or a derivative jumps
    _xs: tuple
    _ks: tuple
    _x_tc: float
    _lt: float
    _sine: bool

    def k(self, x):
        """Stiffness [N/m^2] at x [m] (Eq. 35, or the user profile)."""
        x = np.asarray(x, dtype=float)
        if not self._sine:
            return np.interp(x, self._xs, self._ks)
        kl, kr = self.k_left, self.k_right
        if self._lt == 0.0:
            return np.where(x < self._x_tc, kl, kr)
        arg = ((x - self._x_tc) / self._lt + 0.5) * (np.pi / 2.0)
        inside = kl + (kr - kl) * np.sin(arg) ** 2
        lo, hi = self._x_tc - self._lt / 2, self._x_tc + self._lt / 2
        return np.where(x < lo, kl, np.where(x > hi, kr, inside))

    def cell_average(self, func, x_nodes, dx):
        """Average of func(x) over each cell [x_n - dx/2, x_n + dx/2].

        Gauss-Legendre on the pieces between breakpoints, so that a jump that falls
        on a node is represented by its cell average (errata item 16).
        """
        xg, wg = np.polynomial.legendre.leggauss(_GAUSS_POINTS)
        x_nodes = np.asarray(x_nodes, dtype=float)
        out = np.empty_like(x_nodes)
        bps = np.asarray(self.breakpoints, dtype=float)
        for n, xn in enumerate(x_nodes):
            a, b = xn - dx / 2, xn + dx / 2
            cuts = np.concatenate(([a], bps[(bps > a) & (bps < b)], [b]))
            total = 0.0
            for lo, hi in zip(cuts[:-1], cuts[1:], strict=True):
                xm, hw = 0.5 * (lo + hi), 0.5 * (hi - lo)
                total += hw * np.dot(wg, func(xm + hw * xg))
            out[n] = total / dx
        return out


def make_foundation(track: Track, transition: Transition, x_tc: float) -> Foundation:
    """Foundation of the case; x_tc [m] is the (maybe automatic) transition centre."""
    if transition.profile is not None:
        xs, ks = transition.profile
        return Foundation(
            k_left=float(ks[0]),
            k_right=float(ks[-1]),
            breakpoints=tuple(xs),
            _xs=tuple(xs),
            _ks=tuple(ks),
            _x_tc=float("nan"),
            _lt=float("nan"),
            _sine=False,
        )
    soft, stiff = track.k_soft, track.k_soft * transition.p
    kl, kr = (soft, stiff) if transition.direction == "soft-to-stiff" else (stiff, soft)
    lt = float(transition.lt)
    bps = (x_tc,) if lt == 0 else (x_tc - lt / 2, x_tc + lt / 2)
    return Foundation(kl, kr, bps, (), (), float(x_tc), lt, True)


def grid_foundation(track: Track, found: Foundation, x_nodes, dx):
    """Cell-averaged k and c = 2 zeta sqrt(rho k) on the grid (SI)."""
    k = found.cell_average(found.k, x_nodes, dx)
    c = found.cell_average(lambda x: track.damping(found.k(x)), x_nodes, dx)
    return k, c

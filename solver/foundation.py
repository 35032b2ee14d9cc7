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
    """k(x) [N/m^2] and c(x) [N s/m^2] everywhere, with the homogeneous side
    values and breakpoints: a user profile (_xs, _ks[, _zs]), or the changes of
    stiffness _changes (`changes`), each (centre [m], k before, k after) over
    its length _lt in the form _shape (_steps jumps for 'steps')."""

    k_left: float
    k_right: float
    breakpoints: tuple  # x [m] where k(x) or a derivative jumps
    _xs: tuple
    _ks: tuple
    _changes: tuple
    _lt: float
    _shape: str
    _steps: int = 1
    _track: Track | None = None  # for c(x) = 2 zeta sqrt(rho k(x))
    _zs: tuple = ()  # a profile's zeta per sample (else Track.zeta)

    def c(self, x):
        """Damping [N s/m^2] at x [m]: 2 zeta sqrt(rho k(x)) (Eq. 36), zeta the
        track's or a profile's own (piecewise linear between its samples)."""
        if not self._zs:
            return self._track.damping(self.k(x))
        zeta = np.interp(np.asarray(x, dtype=float), self._xs, self._zs)
        return 2.0 * zeta * np.sqrt(self._track.rho * self.k(x))

    @property
    def c_left(self) -> float:
        """The left side's damping [N s/m^2] (its eigenfield's)."""
        return float(self.c(self.breakpoints[0] - 1.0))

    @property
    def c_right(self) -> float:
        """The right side's damping [N s/m^2]."""
        return float(self.c(self.breakpoints[-1] + 1.0))

    def k(self, x):
        """Stiffness [N/m^2] at x [m] (Eq. 35 and the other shapes, or the user
        profile)."""
        x = np.asarray(x, dtype=float)
        if self._xs:
            return np.interp(x, self._xs, self._ks)
        out = np.full_like(x, self.k_left)
        for centre, kb, ka in self._changes:  # in order along x, not overlapping
            if self._lt == 0.0:
                out = np.where(x < centre, out, ka)
                continue
            if self._shape == "linear":
                inside = kb + (ka - kb) * ((x - centre) / self._lt + 0.5)
            elif self._shape == "steps":  # jumps at (i - 1/2)/n of the change
                n = self._steps
                passed = np.floor(((x - centre) / self._lt + 0.5) * n + 0.5)
                inside = kb + (ka - kb) * (np.clip(passed, 0, n) / n)
            else:  # Eq. (35)
                arg = ((x - centre) / self._lt + 0.5) * (np.pi / 2.0)
                inside = kb + (ka - kb) * np.sin(arg) ** 2
            lo, hi = centre - self._lt / 2, centre + self._lt / 2
            out = np.where(x < lo, out, np.where(x > hi, ka, inside))
        return out

    @property
    def extent(self) -> tuple[float, float]:
        """(x0, x1) [m]: k is k_left before x0 and k_right after x1."""
        return float(self.breakpoints[0]), float(self.breakpoints[-1])

    def cell_average(self, func, x_nodes, dx):
        """Average of func(x) over each cell [x_n - dx/2, x_n + dx/2].

        Gauss-Legendre on the pieces between breakpoints, so that a jump that falls
        on a node is represented by its cell average (errata item 16).
        """
        xg, wg = np.polynomial.legendre.leggauss(_GAUSS_POINTS)
        x_nodes = np.asarray(x_nodes, dtype=float)
        bps = np.sort(np.asarray(self.breakpoints, dtype=float))
        # the cells without a breakpoint inside: one evaluation for all of them
        a, b = x_nodes - dx / 2, x_nodes + dx / 2
        cut = np.searchsorted(bps, b, "left") > np.searchsorted(bps, a, "right")
        xm, hw = 0.5 * (a + b), 0.5 * (b - a)
        vals = func((xm[:, None] + hw[:, None] * xg[None, :]).ravel())
        out = hw * (np.reshape(vals, (-1, _GAUSS_POINTS)) @ wg) / dx
        for n in np.flatnonzero(cut):
            xn = x_nodes[n]
            a, b = xn - dx / 2, xn + dx / 2
            cuts = np.concatenate(([a], bps[(bps > a) & (bps < b)], [b]))
            total = 0.0
            for lo, hi in zip(cuts[:-1], cuts[1:], strict=True):
                xm, hw = 0.5 * (lo + hi), 0.5 * (hi - lo)
                total += hw * np.dot(wg, func(xm + hw * xg))
            out[n] = total / dx
        return out


def profile_start(ks) -> int:
    """Index of the last sample of a profile's leading run of equal stiffness:
    where its first change starts (the sample placed at x_tc)."""
    ks = np.asarray(ks, dtype=float)
    differ = np.flatnonzero(ks != ks[0])
    return int(differ[0] - 1) if differ.size else 0


def changes(track: Track, transition: Transition, x_tc: float) -> tuple:
    """The changes of stiffness of a transition's shape along +x, each (centre
    [m], k before, k after) [N/m^2], the first at x_tc (`Transition`'s levels:
    soft, [slab,] stiff[, slab, soft] for soft-to-stiff; soft and stiff swapped
    for stiff-to-soft)."""
    soft, stiff = track.k_soft, track.k_soft * transition.p
    kl, kr = (soft, stiff) if transition.direction == "soft-to-stiff" else (stiff, soft)
    levels = [kl, kr]
    gaps = []
    if transition.slab_length > 0:
        levels.insert(1, track.k_soft * transition.k_slab_ratio)
        gaps.append(transition.slab_length)
    if transition.structure_length > 0:
        back = levels[-2::-1]  # the same levels in reverse, down to kl
        gaps = gaps + [transition.structure_length] + gaps[::-1]
        levels = levels + back
    centres = x_tc + np.concatenate(([0.0], np.cumsum(gaps)))
    return tuple(
        (float(c), float(kb), float(ka))
        for c, kb, ka in zip(centres, levels[:-1], levels[1:], strict=True)
    )


def make_foundation(track: Track, transition: Transition, x_tc: float) -> Foundation:
    """Foundation of the case; x_tc [m] is the (maybe automatic) centre of the
    first change of stiffness (for a profile: where its first change starts)."""
    if transition.profile is not None:
        xs, ks = (np.asarray(a, dtype=float) for a in transition.profile[:2])
        xs = float(x_tc) + (xs - xs[profile_start(ks)])
        zs = tuple(transition.profile[2]) if len(transition.profile) == 3 else ()
        return Foundation(
            k_left=float(ks[0]),
            k_right=float(ks[-1]),
            breakpoints=tuple(map(float, xs)),
            _xs=tuple(map(float, xs)),
            _ks=tuple(ks),
            _changes=(),
            _lt=float("nan"),
            _shape="profile",
            _track=track,
            _zs=zs,
        )
    lt = float(transition.lt)
    steps = changes(track, transition, x_tc)
    n = transition.steps
    bps = []
    for centre, _, _ in steps:
        if lt == 0:
            bps += [centre]
        elif transition.shape == "steps":  # the jumps (k is flat at the ends)
            bps += list(centre - lt / 2 + (np.arange(1, n + 1) - 0.5) * lt / n)
        else:
            bps += [centre - lt / 2, centre + lt / 2]
    kl, kr = steps[0][1], steps[-1][2]
    return Foundation(
        kl, kr, tuple(map(float, bps)), (), (), steps, lt, transition.shape, n, track
    )


def grid_foundation(track: Track, found: Foundation, x_nodes, dx):
    """Cell-averaged k and c = 2 zeta sqrt(rho k) on the grid (SI)."""
    k = found.cell_average(found.k, x_nodes, dx)
    c = found.cell_average(found.c, x_nodes, dx)
    return k, c

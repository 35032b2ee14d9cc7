"""The vehicle-independent part of a run: the track's response along the path.

Everything the march needs that does not depend on the wheel (mass M, dead load Q0,
Hertz constant C_H) is computed once per track, transition, speed, numerics and
domain: the quadrature weights of the Green's function along the path and of its
rate (C, Ct) and the response to the initial conditions per newton of dead load
(the eigenfield, hence w^IC, is proportional to Q0). A new wheel on a known track
then costs only the march (`simulate.vehicle_run`). The object pickles compactly;
the operator and the initial-condition spectra needed for field snapshots are
rebuilt on demand and not stored.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from .contact import march_coefficients
from .dispersion import c_ph_min, cutoff_frequency, eigenfield
from .foundation import grid_foundation, make_foundation
from .green import PathGeometry, SingularRate, green_path, lag_cut
from .initial import InitialResponse
from .inversion import FrequencyGrid
from .operator import BeamOperator
from .params import Numerics, Track, Transition

# The contact force is very sensitive to displacement errors (the Hertz spring is
# stiff): within about a metre of x = L the boundary closure's O(h^2) error shows
# in Q at the 1 % level, so the run stops this far before L (the domain is L long).
BOUNDARY_MARGIN = 1.0  # m


@dataclass
class TrackResponse:
    """Green's-function weights and unit initial-condition response along the path.

    SI units; C [m/N] and Ct [m/(N s)] per newton of contact force (w = w^IC - C*Q),
    w_ic1 [m/N], w_ic1_t [m/(N s)] per newton of dead load, we1 [m/N] the eigenfield
    under the load per newton.
    """

    track: Track
    transition: Transition
    v_ratio: float
    numerics: Numerics
    x_tc: float
    length: float  # L [m], a whole number of cells
    v: float
    dt: float
    n_steps: int
    C: np.ndarray
    Ct: np.ndarray
    w_ic1: np.ndarray
    w_ic1_t: np.ndarray
    we1: float
    k_nodes: np.ndarray
    c_nodes: np.ndarray
    meta: dict
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_cache"] = {}
        return state

    @property
    def t(self) -> np.ndarray:
        return np.arange(self.n_steps + 1) * self.dt

    @property
    def x(self) -> np.ndarray:
        return self.v * self.t

    def operator(self) -> BeamOperator:
        """The finite-difference operator of the computational domain (scaled)."""
        if "op" not in self._cache:
            self._cache["op"] = _operator(
                self.track, self.k_nodes, self.c_nodes, self.numerics.dx, self._sides()
            )
        return self._cache["op"]

    def _sides(self):
        found = make_foundation(self.track, self.transition, self.x_tc)
        return found.k_left, found.k_right

    def eigenfield(self, Q0: float):
        """Eigenfield of the left domain for the dead load Q0 [N] (scaled inside)."""
        EI = self.track.EI
        kl, _ = self._sides()
        return eigenfield(
            self.v,
            self.track.rho / EI,
            float(self.track.damping(kl)) / EI,
            kl / EI,
            Q0 / EI,
        )

    def initial(self, t_span: float) -> InitialResponse:
        """w^IC per newton of dead load on a frequency grid covering t_span [s]."""
        key = ("ic", round(t_span, 12))
        if key not in self._cache:
            num = self.numerics
            grid = FrequencyGrid.for_span(
                num.f_max, t_span, num.period_factor, num.sigma
            )
            kl, _ = self._sides()
            a_rate = 2 * np.pi * cutoff_frequency(self.track.rho, kl)
            self._cache[key] = InitialResponse(
                self.operator(), grid, self.eigenfield(1.0), a_rate
            )
        return self._cache[key]


def _operator(track, k_nodes, c_nodes, h, sides):
    EI = track.EI
    kl, kr = sides
    cl, cr = float(track.damping(kl)), float(track.damping(kr))
    return BeamOperator(
        h,
        track.rho / EI,
        c_nodes / EI,
        k_nodes / EI,
        cl / EI,
        kl / EI,
        cr / EI,
        kr / EI,
    )


def track_response(
    track: Track,
    transition: Transition,
    v_ratio: float,
    numerics: Numerics,
    x_tc: float,
    length: float,
    v: float,
    progress=None,
) -> TrackResponse:
    """Compute the vehicle-independent part of a run (the expensive stages).

    x_tc [m] and length [m] are the resolved domain (see `simulate`); v [m/s].
    progress(stage, fraction) is called during the 'green' and 'initial' stages.
    """
    EI = track.EI
    h = numerics.dx
    N = int(np.ceil(length / h - 1e-9))
    L = N * h
    x_nodes = np.arange(N + 1) * h
    found = make_foundation(track, transition, x_tc)
    k_nodes, c_nodes = grid_foundation(track, found, x_nodes, h)
    kl, kr = found.k_left, found.k_right
    op = _operator(track, k_nodes, c_nodes, h, (kl, kr))
    rho = track.rho / EI

    dt = numerics.dt
    nt = int(np.floor((L - BOUNDARY_MARGIN) / (v * dt) + 1e-9))
    t = np.arange(nt + 1) * dt
    x = v * t
    soft_k = min(kl, kr)
    M = lag_cut(
        rho,
        track.damping(soft_k) / EI,
        soft_k / EI,
        v,
        dt,
        numerics.f_max,
        numerics.sigma,
        numerics.lag_tol,
    )
    M = max(2, min(M, nt))
    geom = PathGeometry(h=h, v=v, dt=dt, n_steps=nt, n_lags=M, n_nodes=N + 1)
    if numerics.df is None:
        ggrid = FrequencyGrid.for_span(
            numerics.f_max, M * dt, numerics.period_factor, numerics.sigma
        )
    else:
        n = int(np.ceil(numerics.f_max / numerics.df))
        ggrid = FrequencyGrid(2 * np.pi * numerics.f_max / n, n, numerics.sigma)
    t0 = time.perf_counter()
    G, Gt = green_path(op, ggrid, geom, EI, progress)
    C = march_coefficients(G, dt)
    sing = SingularRate.build(EI, track.rho, ggrid, dt, M)
    Ct = sing.coefficients(march_coefficients(Gt - sing.numeric[None, :], dt))
    del G, Gt
    t_green = time.perf_counter() - t0

    t0 = time.perf_counter()
    igrid = FrequencyGrid.for_span(
        numerics.f_max, t[-1], numerics.period_factor, numerics.sigma
    )
    ef1 = eigenfield(v, rho, float(track.damping(kl)) / EI, kl / EI, 1.0 / EI)
    a_rate = 2 * np.pi * cutoff_frequency(track.rho, kl)
    ic = InitialResponse(op, igrid, ef1, a_rate, progress)
    w_ic1, w_ic1_t = ic.along_path(x, t)
    t_ic = time.perf_counter() - t0

    meta = {
        "c_ph_min": c_ph_min(EI, track.rho, soft_k),
        "c_ph_min_left": c_ph_min(EI, track.rho, kl),
        "c_ph_min_right": c_ph_min(EI, track.rho, kr),
        "f_cutoff_left": cutoff_frequency(track.rho, kl),
        "f_cutoff_right": cutoff_frequency(track.rho, kr),
        "n_lags": M,
        "lag_s": M * dt,
        "n_freq_green": ggrid.n,
        "n_freq_initial": igrid.n,
        "green_s": t_green,
        "initial_s": t_ic,
    }
    resp = TrackResponse(
        track=track,
        transition=transition,
        v_ratio=float(v_ratio),
        numerics=numerics,
        x_tc=float(x_tc),
        length=L,
        v=float(v),
        dt=dt,
        n_steps=nt,
        C=C,
        Ct=Ct,
        w_ic1=w_ic1,
        w_ic1_t=w_ic1_t,
        we1=float(ef1.w(0.0)),
        k_nodes=k_nodes,
        c_nodes=c_nodes,
        meta=meta,
    )
    resp._cache["op"] = op
    resp._cache[("ic", round(float(t[-1]), 12))] = ic
    return resp

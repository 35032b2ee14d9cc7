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
from .green import (
    PathGeometry,
    SingularRate,
    fingerprint,
    green_path,
    homogeneous_extent,
    lag_cut,
    reused,
)
from .initial import IC_PAD, IC_TAIL_TOL, InitialResponse, free_decay_time
from .inversion import FrequencyGrid
from .operator import BeamOperator
from .params import Numerics, ParameterError, Track, Transition

# The contact force is very sensitive to displacement errors (the Hertz spring is
# stiff: 1e-3 of w is ~2 % of Q). Two numerical transients are kept out of the
# reported histories, so that a homogeneous track shows its steady state from the
# first to the last step:
# * the start: the analytic eigenfield (the initial condition) is not quite the
#   steady state of the finite-difference beam (an O(h^2) difference, sharpest at
#   the load), so the beam rings for a few tenths of a metre and the wheel with it
#   (2 % of Q0 at dx 0.05 m, 8 % at 0.1 m). The run starts RUN_IN metres before
#   x = 0 on the homogeneous left side and the histories are reported from x = 0.
# * the end: the boundary closure's O(h^2) error at x = L decays into the domain
#   like the static deflection, e^{-beta d} with beta = (k / 4 EI)^(1/4) of the
#   right side; the run stops where it has fallen to BOUNDARY_TOL.
RUN_IN = 2.0  # m
BOUNDARY_TOL = 0.02
BOUNDARY_MARGIN_MIN = 1.0  # m


def boundary_margin(track: Track, k_right: float) -> float:
    """Distance [m] before L at which the run stops (see BOUNDARY_TOL)."""
    beta = (k_right / (4.0 * track.EI)) ** 0.25
    return max(BOUNDARY_MARGIN_MIN, float(np.log(1.0 / BOUNDARY_TOL) / beta))


class GridStage:
    """The grid methods of a vehicle-independent stage (`TrackResponse`, and
    `wheels.WheelsResponse` for several wheels): the operator and the initial
    conditions rebuilt on demand from its track, transition, x_tc, v, numerics,
    k_nodes and c_nodes, memoised in its `_cache`."""

    def operator(self) -> BeamOperator:
        """The finite-difference operator of the computational domain (scaled)."""
        if "op" not in self._cache:
            self._cache["op"] = _operator(
                self.track, self.k_nodes, self.c_nodes, self.numerics.dx, self._sides()
            )
        return self._cache["op"]

    def _sides(self):
        """(k_left, k_right, c_left, c_right) [N/m^2, N s/m^2] of the sides."""
        return sides(make_foundation(self.track, self.transition, self.x_tc))

    def eigenfield(self, Q0: float):
        """Eigenfield of the left domain for the dead load Q0 [N] (scaled inside)."""
        EI = self.track.EI
        kl, _, cl, _ = self._sides()
        return eigenfield(self.v, self.track.rho / EI, cl / EI, kl / EI, Q0 / EI)

    @staticmethod
    def initial_key(t_span: float, load_x: float = 0.0) -> tuple:
        """The `_cache` key of `initial(t_span, load_x=load_x)`."""
        return ("ic", round(float(t_span), 12), float(load_x))

    def initial(
        self, t_span: float, progress=None, load_x: float = 0.0
    ) -> InitialResponse:
        """w^IC per newton of dead load on a frequency grid covering t_span [s];
        the load stands at load_x [m] from node 0 at t = 0 (another wheel's).

        progress('initial', fraction), if given, is called per chunk of
        frequencies while it is computed (an exception it raises stops it, and
        nothing is kept)."""
        key = self.initial_key(t_span, load_x)
        if key not in self._cache:
            num = self.numerics
            grid = FrequencyGrid.for_span(
                num.f_max, t_span, num.period_factor, num.sigma
            )
            kl = self._sides()[0]
            a_rate = 2 * np.pi * cutoff_frequency(self.track.rho, kl)
            self._cache[key] = InitialResponse(
                self.operator(),
                grid,
                self.eigenfield(1.0),
                a_rate,
                progress,
                load_x=load_x,
            )
        return self._cache[key]


@dataclass
class TrackResponse(GridStage):
    """Green's-function weights and unit initial-condition response along the path.

    SI units; C [m/N] and Ct [m/(N s)] per newton of contact force (w = w^IC - C*Q),
    w_ic1 [m/N], w_ic1_t [m/(N s)] per newton of dead load, we1 [m/N] the eigenfield
    under the load per newton. The arrays cover the whole march, run-in included:
    step n is at x = v n dt - x0 in the case's coordinates, and the histories are
    reported from step `n0` (x = 0) on. Grid node j is at x = j dx - x0.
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
    n0: int = 0  # steps of the run-in (x = 0 is reached at step n0)
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self):
        # C * 1 and Ct * 1, the moving unit load's part of w and dw/dt along the
        # whole march [m/N, m/(N s)]: every wheel's constant-load reference is Q0
        # times w_ic1 - C*1. Made once per response and kept with it (in its
        # pickle, and in its copies), not in `_cache`: the memory layer's copies
        # of a response do not share their `_cache` (cache.memory.detached), and
        # a new wheel would sum its 28 MB of weights again (~9 ms).
        # convolve(C, 1)[n] is the sum over the lags m <= n of C[n, m], and the
        # weights of the lags beyond n are zero (causality): row sums.
        self._const = (self.C.sum(axis=1), self.Ct.sum(axis=1))

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_cache"] = {}
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        if "_const" not in state:  # stored before the sums were kept
            self.__post_init__()

    @property
    def t(self) -> np.ndarray:
        """Time of every step of the march [s], run-in included (0 at its start)."""
        return np.arange(self.n_steps + 1) * self.dt

    @property
    def x0(self) -> float:
        """Length of the run-in [m]: the march starts at x = -x0."""
        return self.n0 * self.v * self.dt

    @property
    def x_nodes(self) -> np.ndarray:
        """Grid nodes [m] in the case's coordinates (x = 0 where the report starts)."""
        return np.arange(self.k_nodes.size) * self.numerics.dx - self.x0

    def unit_constant_load(self):
        """(C * 1, Ct * 1): the moving unit load's part of w and dw/dt along the
        whole march [m/N, m/(N s)] (see `__post_init__`)."""
        return self._const


def sides(found) -> tuple:
    """(k_left, k_right, c_left, c_right) of a `foundation.Foundation`."""
    return found.k_left, found.k_right, found.c_left, found.c_right


def _operator(track, k_nodes, c_nodes, h, sides):
    EI = track.EI
    kl, kr, cl, cr = sides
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


def lags_kept(
    numerics: Numerics, track: Track, found, v: float, nt: int, lead: float = 0.0
):
    """The lags M the march keeps (`green.lag_cut` on the softer side of the
    foundation `found`), 2..nt; lead [m]: for an observer that runs that far
    ahead of the source's path (< 0: behind it)."""
    EI = track.EI
    kl, kr, cl, cr = sides(found)
    soft_k, soft_c = (kl, cl) if kl <= kr else (kr, cr)
    M = lag_cut(
        track.rho / EI,
        soft_c / EI,
        soft_k / EI,
        v,
        numerics.dt,
        numerics.f_max,
        numerics.sigma,
        numerics.lag_tol,
        lead,
    )
    return max(2, min(M, nt))


def green_grid(numerics: Numerics, M: int) -> FrequencyGrid:
    """The Green's function's frequency grid for M lags (or numerics.df): with a
    lag taper, stretched (each frequency's step made for the lags that keep it,
    `FrequencyGrid`); with a given df, uniform."""
    if numerics.df is None:
        return FrequencyGrid.for_span(
            numerics.f_max,
            M * numerics.dt,
            numerics.period_factor,
            numerics.sigma,
            numerics.lag_taper,
            stretch=True,
        )
    n = int(np.ceil(numerics.f_max / numerics.df))
    return FrequencyGrid(
        2 * np.pi * numerics.f_max / n, n, numerics.sigma, numerics.lag_taper
    )


def side_meta(track: Track, kl: float, kr: float) -> dict:
    """The summary's phase speeds [m/s] and cut-off frequencies [Hz] of the sides."""
    return {
        "c_ph_min": c_ph_min(track.EI, track.rho, min(kl, kr)),
        "c_ph_min_left": c_ph_min(track.EI, track.rho, kl),
        "c_ph_min_right": c_ph_min(track.EI, track.rho, kr),
        "f_cutoff_left": cutoff_frequency(track.rho, kl),
        "f_cutoff_right": cutoff_frequency(track.rho, kr),
    }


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
    dt = numerics.dt
    L = int(np.ceil(length / h - 1e-9)) * h  # the case's length, whole cells
    n0 = int(np.ceil(RUN_IN / (v * dt) - 1e-9))
    x0 = n0 * v * dt
    N = int(np.ceil((L + x0) / h - 1e-9))  # the grid covers [-x0, L] (and a bit)
    x_nodes = np.arange(N + 1) * h - x0
    found = make_foundation(track, transition, x_tc)
    k_nodes, c_nodes = grid_foundation(track, found, x_nodes, h)
    kl, kr, cl, _ = sides(found)
    op = _operator(track, k_nodes, c_nodes, h, sides(found))
    rho = track.rho / EI

    margin = boundary_margin(track, kr)
    nt = int(np.floor((N * h - margin) / (v * dt) + 1e-9))
    if nt <= n0:
        raise ParameterError(
            f"`length` = {length:g} m leaves no time steps before the boundary "
            f"margin ({margin:.3g} m before L).",
            "length",
        )
    t = np.arange(nt + 1) * dt
    x = v * t  # on the grid's own axis, which starts at x = -x0
    M = lags_kept(numerics, track, found, v, nt)
    geom = PathGeometry(h=h, v=v, dt=dt, n_steps=nt, n_lags=M, n_nodes=N + 1)
    ggrid = green_grid(numerics, M)
    t0 = time.perf_counter()
    # Within `reuse_tables`, an extended domain's first rows of the march's
    # weights are the shorter domain's (the same tables, the same path): only the
    # new steps are gathered and weighted, when the lag window lies behind them.
    memo = reused("weights")
    wkey = None
    if memo is not None:
        head = slice(0, homogeneous_extent(op)[1] + 1)  # before the right side
        wkey = fingerprint(
            float(h), float(v), float(dt), int(M), float(EI), float(track.rho),
            float(ggrid.d_omega), int(ggrid.n), float(ggrid.sigma),
            float(ggrid.taper), float(ggrid.stretch), float(ggrid.f_max), float(x0),
            *map(float, (*op.left, *op.right)),
            arrays=(op.k[head], op.c[head]),
        )  # fmt: skip
    shorter = memo.get(wkey) if wkey is not None else None
    first = 0
    if shorter is not None and M + 1 < shorter[0] + 1 <= nt:
        first = shorter[0] + 1
    gathered: dict = {}
    G, Gt = green_path(op, ggrid, geom, EI, progress, first_step=first, info=gathered)
    first = gathered["first_step"]
    C = march_coefficients(G[first:], dt, first)
    del G
    sing = SingularRate.build(EI, track.rho, ggrid, dt, M)
    Gt -= sing.numeric[None, :]
    Ct = sing.coefficients(march_coefficients(Gt[first:], dt, first), first)
    del Gt
    if first:
        C = np.concatenate([shorter[1][:first], C])
        Ct = np.concatenate([shorter[2][:first], Ct])
    if wkey is not None:
        memo.clear()
        memo[wkey] = (nt, C, Ct)
    t_green = time.perf_counter() - t0

    t0 = time.perf_counter()
    ef1 = eigenfield(v, rho, cl / EI, kl / EI, 1.0 / EI)
    a_rate = 2 * np.pi * cutoff_frequency(track.rho, kl)
    # the free vibration dies out: past free_decay_time only the analytic term
    # is left, so a long run does not need a frequency grid for its whole time
    # there, and the nodes the wheel has not reached by then (beyond the last
    # change of the foundation, where the eigenfield ahead of the load is nil)
    # drop out of the solve
    decay = free_decay_time(op)
    attempts = [(None, op)]
    if decay < t[-1]:
        reach = int(np.ceil((v * decay + IC_PAD) / h))
        stop = min(N, max(reach, homogeneous_extent(op)[1] + 4))
        attempts.insert(0, (decay, op.nodes(0, stop)))
    for span, op_ic in attempts:
        igrid = FrequencyGrid.for_span(
            numerics.f_max,
            t[-1] if span is None else span,
            numerics.period_factor,
            numerics.sigma,
        )
        # a sub-domain that ends before this one does (the decayed span) has the
        # same spectra in a longer domain: kept for an extension (`reused`)
        memo = reused("initial") if op_ic.n < op.n else None
        key = None
        if memo is not None:
            key = fingerprint(
                float(h),
                float(rho),
                *map(float, (*op_ic.left, *op_ic.right)),
                float(igrid.d_omega),
                int(igrid.n),
                float(igrid.sigma),
                float(a_rate),
                float(span),
                float(ef1.v),
                arrays=(op_ic.k, op_ic.c, ef1.k, ef1.amp),
            )
        ic = memo.get(key) if memo is not None else None
        if ic is None:
            ic = InitialResponse(op_ic, igrid, ef1, a_rate, progress, span=span)
            if memo is not None:
                memo.clear()
                memo[key] = ic
        w_ic1, w_ic1_t, rem = ic.along_path(x, t, remainder=True)
        if ic.tail_ratio(t, rem) <= IC_TAIL_TOL:
            break
    t_ic = time.perf_counter() - t0

    meta = {
        **side_meta(track, kl, kr),
        "n_lags": M,
        "lag_s": M * dt,
        "n_freq_green": ggrid.n,
        "n_freq_initial": igrid.n,
        "initial_span_s": float(t[-1]) if ic.span is None else ic.span,
        "green_s": t_green,
        "initial_s": t_ic,
        "run_in": x0,
        "boundary_margin": margin,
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
        n0=n0,
    )
    resp._cache["op"] = op
    if ic.span is None:  # the field snapshots can reuse it (`field.py`)
        resp._cache[resp.initial_key(t[-1])] = ic
    return resp

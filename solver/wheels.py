"""The track's response under several wheels of one vehicle (the vehicle-independent
stage for a bogie).

Wheel i runs at x_i(t) = v t - d_i, d_0 = 0 the leading wheel and d_i >= 0 how far
behind it. The beam under wheel i answers every wheel's force:

    w_i(t) = w^IC_i(t) - sum_j int g(x_i(t), x_j(tau), t - tau) Q_j(tau) d tau,

so the march needs, for every pair (i, j), the Green's function from wheel j's path
to wheel i's (`green.PathGeometry` with both paths' shifts; pairs with the same
distance between them share their lag tables, `green.green_paths`), and the
response to the initial conditions: the superposed eigenfields of all the dead
loads, each wheel's at its own start (`initial.InitialResponse(load_x=...)`). The
grid begins RUN_IN before the last wheel, so every wheel starts on it in the
steady state of the homogeneous left side. Every pair of wheels is coupled,
however far apart (a car's two bogies, ~20 m: an impact at a transition sends
bending waves 20 m in ~10 ms, and the trailing wheels cross the leading ones'
wake). Each pair keeps its lags until its Green's function has decayed below
the lag tolerance of the wheel's own path's (`green.lag_cut` with how far the
observer runs ahead of the source: one behind meets the source's wake when it
reaches the source's old place, one far ahead only its waves).
Sign convention as everywhere: w positive upward, Q >= 0 pushes the beam down.
SI units outside the scaled operator.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from .contact import march_coefficients
from .dispersion import cutoff_frequency, eigenfield
from .foundation import grid_foundation, make_foundation
from .green import PathGeometry, SingularRate, green_paths
from .initial import InitialResponse
from .inversion import FrequencyGrid
from .params import Numerics, ParameterError, Track, Transition
from .response import (
    RUN_IN,
    GridStage,
    _operator,
    boundary_margin,
    green_grid,
    lags_kept,
    sides,
    side_meta,
)


@dataclass
class WheelsResponse(GridStage):
    """Green's-function weights of every coupled pair of wheels, and every
    wheel's initial-condition response to every dead load (per newton).

    C[(i, j)], Ct[(i, j)] [m/N, m/(N s)]: wheel i's displacement and its rate
    from wheel j's force (w_i = w^IC_i - sum_j C_ij * Q_j), views of Cs[k],
    Cts[k] (pairs[k] = (i, j), all on the longest lag window; the weights of
    pair k end at widths[k]) and C1, Ct1 their row sums (the unit constant
    load's part, `convolve(C, 1)`); w_ic1[i, j],
    w_ic1_t[i, j] [m/N, m/(N s)]: wheel i's path under the eigenfield of a unit
    dead load at wheel j; we1 [m/N] the eigenfield under its own load. Step n is
    at t = n dt; the leading wheel is at x = v t - x0 (x0 = the run-in), wheel i
    d_i behind it, and the histories are reported from step n0 on (the leading
    wheel at x = 0).
    """

    offsets: tuple
    v: float
    dt: float
    n_steps: int
    n0: int
    x0: float
    length: float
    pairs: tuple
    Cs: np.ndarray
    Cts: np.ndarray
    widths: tuple
    C1: np.ndarray
    Ct1: np.ndarray
    w_ic1: np.ndarray
    w_ic1_t: np.ndarray
    we1: float
    meta: dict
    numerics: Numerics | None = None
    # the track and the grid, for the field w(x, t) (`field.displacement_field`;
    # `response.GridStage`): node n at n dx - x0 - d_max in the leading wheel's
    # coordinates, wheel i at starts[i] + v t [m] from node 0
    track: Track | None = None
    transition: Transition | None = None
    k_nodes: np.ndarray | None = field(default=None, repr=False)
    c_nodes: np.ndarray | None = field(default=None, repr=False)
    starts: tuple = ()
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_cache"] = {}
        return state

    @property
    def n_wheels(self) -> int:
        return len(self.offsets)

    @property
    def x_nodes(self) -> np.ndarray:
        """Grid nodes [m] in the leading wheel's coordinates (x = 0 where its
        report starts)."""
        return (
            np.arange(self.k_nodes.size) * self.numerics.dx
            - self.x0
            - max(self.offsets)
        )

    @property
    def x_tc(self) -> float:
        """The transition centre [m] in the leading wheel's coordinates."""
        return self.meta["x_tc"]

    @property
    def C(self) -> dict:
        return {p: self.Cs[k] for k, p in enumerate(self.pairs)}

    @property
    def Ct(self) -> dict:
        return {p: self.Cts[k] for k, p in enumerate(self.pairs)}

    @property
    def t(self) -> np.ndarray:
        return np.arange(self.n_steps + 1) * self.dt


def wheels_response(
    track: Track,
    transition: Transition,
    numerics: Numerics,
    x_tc: float,
    length: float,
    v: float,
    offsets,
    progress=None,
) -> WheelsResponse:
    """The vehicle-independent stage for wheels `offsets` [m] behind the first.

    x_tc [m], length [m]: the domain as for one wheel (x = 0 where the leading
    wheel's report starts); the march stops when the leading wheel is the
    boundary margin before L. progress(stage, fraction) as in `track_response`.
    """
    offsets = tuple(float(d) for d in offsets)
    if not offsets or offsets[0] != 0.0 or any(d < 0 for d in offsets):
        raise ParameterError(
            f"wheel offsets {offsets!r} must start with 0 (the leading wheel) and "
            "be >= 0 m behind it.",
            "offsets",
        )
    EI, h, dt = track.EI, numerics.dx, numerics.dt
    d_max = max(offsets)
    L = int(np.ceil(length / h - 1e-9)) * h
    n0 = int(np.ceil(RUN_IN / (v * dt) - 1e-9))
    x0 = n0 * v * dt
    # the grid starts where the last wheel does (as one wheel's starts where it
    # does: the same grid for offsets (0,), and the nodes' phase along the track
    # is the last wheel's)
    lead0 = x0 + d_max
    N = int(np.ceil((L + lead0) / h - 1e-9))
    x_nodes = np.arange(N + 1) * h - lead0
    found = make_foundation(track, transition, x_tc)
    k_nodes, c_nodes = grid_foundation(track, found, x_nodes, h)
    kl, kr, cl, _ = sides(found)
    op = _operator(track, k_nodes, c_nodes, h, sides(found))
    rho = track.rho / EI
    margin = boundary_margin(track, kr)
    # the march: the leading wheel from x = -x0 until the margin before L
    nt = int(np.floor((L - margin + x0) / (v * dt) + 1e-9))
    if nt <= n0:
        raise ParameterError(
            f"`length` = {length:g} m leaves no time steps before the boundary "
            f"margin ({margin:.3g} m before L).",
            "length",
        )
    t = np.arange(nt + 1) * dt
    M = lags_kept(numerics, track, found, v, nt)
    # each wheel's start on the grid [nodes]: the leading wheel at lead0 - x0
    start = [(lead0 - x0 - d) / h for d in offsets]
    # every pair is coupled: wheels far apart (a car's two bogies) still meet
    # each other's bending waves and wake (leaving those pairs out moved the
    # trailing bogie's forces by 12-17 % of Q0 against the FE peer; the pairs
    # whose observer runs 17-22 m ahead, the leading bogie's by 0.3-0.45 % at
    # the draft resolution)
    J = len(offsets)
    pairs = [(i, j) for i in range(J) for j in range(J)]
    # each pair keeps the lags until its Green's function has decayed below
    # the lag tolerance of the wheel's own path's (`green.lag_cut` with the
    # pair's lead): an observer behind its source meets the source's wake as
    # much later as it runs behind, and one far ahead meets only its waves
    cut = {}
    for i, j in pairs:
        lead = offsets[j] - offsets[i]
        if lead not in cut:
            cut[lead] = (
                M if lead == 0 else lags_kept(numerics, track, found, v, nt, lead)
            )
    lags = {(i, j): cut[offsets[j] - offsets[i]] for i, j in pairs}
    longest = max(lags.values())
    geoms = [
        PathGeometry(
            h=h,
            v=v,
            dt=dt,
            n_steps=nt,
            n_lags=lags[(i, j)],
            n_nodes=N + 1,
            x_shift=start[i],
            xi_shift=start[j],
        )
        for i, j in pairs
    ]
    ggrid = green_grid(numerics, longest)  # made for the longest lag window
    t0 = time.perf_counter()
    sing = SingularRate.build(EI, track.rho, ggrid, dt, M)
    tables = green_paths(op, ggrid, geoms, EI, progress)
    width = longest + 2  # every pair's weights on the longest lag window
    Cs = np.zeros((len(pairs), nt + 1, width))
    Cts = np.zeros_like(Cs)
    widths = []
    for k, pair in enumerate(pairs):
        G, Gt = tables[k]
        tables[k] = None  # one pair's tables at a time beside the weights
        c = march_coefficients(G, dt)
        if pair[0] == pair[1]:  # the singular short-time rate: a wheel's own path
            ct = sing.coefficients(march_coefficients(Gt - sing.numeric[None, :], dt))
        else:
            ct = march_coefficients(Gt, dt)
        Cs[k, :, : c.shape[1]], Cts[k, :, : c.shape[1]] = c, ct
        widths.append(c.shape[1])
    M = longest
    t_green = time.perf_counter() - t0

    t0 = time.perf_counter()
    ef1 = eigenfield(v, rho, cl / EI, kl / EI, 1.0 / EI)
    a_rate = 2 * np.pi * cutoff_frequency(track.rho, kl)
    igrid = FrequencyGrid.for_span(
        numerics.f_max, t[-1], numerics.period_factor, numerics.sigma
    )
    J = len(offsets)
    w_ic1 = np.zeros((J, J, nt + 1))
    w_ic1_t = np.zeros_like(w_ic1)
    paths = [start[i] * h + v * t for i in range(J)]
    for j in range(J):
        ic = InitialResponse(op, igrid, ef1, a_rate, load_x=start[j] * h)
        for i in range(J):
            w_ic1[i, j], w_ic1_t[i, j] = ic.along_path(paths[i], t)
        if progress is not None:
            progress("initial", (j + 1) / J)
    t_ic = time.perf_counter() - t0
    J = len(offsets)
    meta = {
        **side_meta(track, kl, kr),
        "x_tc": float(x_tc),
        "n_lags": M,
        "lag_s": M * dt,
        "n_freq_green": ggrid.n,
        "n_freq_initial": igrid.n,
        "pairs": [list(p) for p in pairs],
        # the unit eigenfield of wheel j's load under wheel i (at rest on the
        # homogeneous start): the wheels' static heights
        "eigenfield_at": [
            [float(ef1.w(offsets[j] - offsets[i])) for j in range(J)] for i in range(J)
        ],
        "green_s": t_green,
        "initial_s": t_ic,
        "run_in": x0,
        "boundary_margin": margin,
    }
    return WheelsResponse(
        offsets=offsets,
        v=float(v),
        dt=dt,
        n_steps=nt,
        n0=n0,
        x0=x0,
        length=L,
        pairs=tuple(pairs),
        Cs=Cs,
        Cts=Cts,
        widths=tuple(widths),
        C1=Cs.sum(axis=2),
        Ct1=Cts.sum(axis=2),
        w_ic1=w_ic1,
        w_ic1_t=w_ic1_t,
        we1=float(ef1.w(0.0)),
        meta=meta,
        numerics=numerics,
        track=track,
        transition=transition,
        k_nodes=k_nodes,
        c_nodes=c_nodes,
        starts=tuple(float(a * h) for a in start),
    )


@dataclass
class WheelsResult:
    """Histories of every wheel from the leading wheel's x = 0 on (SI): t [s],
    x [m] the leading wheel's position (wheel i is offsets[i] behind it), Q, w,
    u (wheels, steps) [N, m], w_dot [m/s] the beam's rate under each wheel (at
    fixed x); w_const, w_dot_const [m, m/s] the same under the moving constant
    loads Q0; r (wheels, steps) [m] the rail top under each wheel (None:
    straight); y (steps, DOFs) the vehicle's DOFs [m, rad], y_dot their rates
    and acc their accelerations [m/s^2, rad/s^2]; summary: per wheel
    q_max_ratio, q_min_ratio, contact_loss ([[t0, t1], ...]), and the sweeps
    the coupled contact solve took at most; q_run_in (wheels, n0) [N] the
    forces before the leading wheel's x = 0 (for the field)."""

    t: np.ndarray
    x: np.ndarray
    Q: np.ndarray
    w: np.ndarray
    u: np.ndarray
    y: np.ndarray
    y_dot: np.ndarray
    acc: np.ndarray
    names: tuple
    offsets: tuple
    summary: dict
    w_dot: np.ndarray | None = None
    w_const: np.ndarray | None = None
    w_dot_const: np.ndarray | None = None
    r: np.ndarray | None = None
    q_run_in: np.ndarray | None = None  # (wheels, n0) [N]: Q before x = 0


def wheels_run(resp: WheelsResponse, susp, Q0, C_H: float, rail=None) -> WheelsResult:
    """The march of the vehicle `susp` (`suspension.Suspension`, its wheels at
    resp.offsets) with static wheel loads Q0 (one per wheel) [N] and the Hertz
    constant C_H [N/m^1.5] on the computed track response (cheap); rail: the
    rail top's geometry (`params.RailGeometry`, s from the transition centre
    x_tc; None:
    straight), met by each wheel at its own position."""
    from .contact import convolve, march_wheels
    from .energy import contact_loss_intervals

    J = resp.n_wheels
    if tuple(susp.offsets) != tuple(resp.offsets):
        raise ValueError(
            f"the vehicle's wheels {susp.offsets!r} m are not the response's "
            f"{resp.offsets!r} m"
        )
    Q0 = np.broadcast_to(np.asarray(Q0, dtype=float), (J,)).copy()
    pairs = resp.pairs
    w_ic = np.einsum("ijn,j->in", resp.w_ic1, Q0)
    # each wheel's static height on the superposed eigenfield of all dead loads
    field = np.array(
        [sum(Q0[j] * _field_at(resp, i, j) for j in range(J)) for i in range(J)]
    )
    u0 = field - (Q0 / C_H) ** (2.0 / 3.0)
    N0 = resp.n0
    r = None
    if rail is not None and not rail.straight:
        x_lead = resp.v * (resp.t - resp.t[N0])
        r = np.stack([rail.r(x_lead - d - resp.meta["x_tc"]) for d in resp.offsets])
        u0 = u0 + r[:, 0]
    mr = march_wheels(
        resp.Cs, pairs, w_ic, resp.dt, susp, Q0, C_H, u0, r=r, widths=resp.widths
    )
    n = susp.n
    X = mr.states[N0:]
    y, yd = X[:, :n], X[:, n:]
    force = np.zeros_like(y)
    Q = mr.Q[:, N0:]
    for j, dof in enumerate(susp.contacts):
        force[:, dof] = Q[j] - Q0[j]
    acc = (force - y @ susp.stiff.T - yd @ susp.damp.T) / np.diag(susp.mass)
    t = resp.t[N0:] - resp.t[N0]
    u = y[:, list(susp.contacts)].T
    # the beam's rates under each wheel, and its response to the constant loads
    w_ic_t = np.einsum("ijn,j->in", resp.w_ic1_t, Q0)
    w_dot, w_c, w_dot_c = w_ic_t.copy(), w_ic.copy(), w_ic_t.copy()
    for k, (i, j) in enumerate(pairs):
        w_dot[i] -= convolve(resp.Cts[k, :, : resp.widths[k]], mr.Q[j])
        w_c[i] -= Q0[j] * resp.C1[k]
        w_dot_c[i] -= Q0[j] * resp.Ct1[k]
    summary = {
        "offsets": list(resp.offsets),
        "Q0": Q0.tolist(),
        "q_max_ratio": (Q.max(axis=1) / Q0).tolist(),
        "q_min_ratio": (Q.min(axis=1) / Q0).tolist(),
        "contact_loss": [contact_loss_intervals(t, Q[i]) for i in range(J)],
        "sweeps_max": mr.sweeps_max,
        "dt": resp.dt,
        "v": resp.v,
    }
    return WheelsResult(
        t=t,
        x=resp.v * t,
        Q=Q,
        w=mr.w[:, N0:],
        u=u,
        y=y,
        y_dot=yd,
        acc=acc,
        names=tuple(susp.names),
        offsets=tuple(resp.offsets),
        summary=summary,
        w_dot=w_dot[:, N0:],
        w_const=w_c[:, N0:],
        w_dot_const=w_dot_c[:, N0:],
        r=None if r is None else r[:, N0:],
        q_run_in=mr.Q[:, :N0].copy(),
    )


def _field_at(resp: WheelsResponse, i: int, j: int) -> float:
    """The unit eigenfield of wheel j's load under wheel i at the start [m/N]."""
    return float(resp.meta["eigenfield_at"][i][j])

"""The full displacement field w(x, t) on the grid at chosen times (as in Fig. 4).

w = w^ML + w^IC + w^L (Eq. 19). The moving-load part uses the same discretisation as
the march: sources at xi_j = v t_j with linear weights on the nodes, the
product-linear quadrature weights q_j of the known contact force, and the sine
inversion of Eq. (28). Since the factors q_j e^{sigma lag} sin(omega lag) are real,
the sum over sources moves inside the solve,

    sum_j Im g-hat(x, xi_j) a_j = Im A^{-1} (sum_j a_j e_j),

so each frequency and snapshot costs one banded solve instead of one per source.
"""

from __future__ import annotations

import numpy as np

from .initial import IC_CHUNK, interpolation_matrix, moving_on_response
from .inversion import chunks
from .operator import SymmetricBandLU


def quadrature_weights(Q, dt):
    """q_j with int_0^{t_n} g Q dtau ~ sum_j g_j q_j (product-linear rule) [N s]."""
    Q = np.asarray(Q, dtype=float)
    q = 4.0 * Q
    q[1:] += Q[:-1]
    q[:-1] += Q[1:]
    q[0] = 2 * Q[0] + (Q[1] if Q.size > 1 else 0.0)
    q[-1] = 2 * Q[-1] + (Q[-2] if Q.size > 1 else 0.0)
    return q * dt / 6.0


def displacement_field(result, times, load="oscillator"):
    """(x_nodes, t_used, w[len(times), N+1]) for a finished run (see Result.field).

    Times and node positions are the case's (t = 0, x = 0 where the histories
    start); inside, the computation runs on the march's own clock, which starts
    with the run-in.
    """
    resp = result.track_response()
    Q0 = result.summary["Q0"]
    op, dt, v, EI = resp.operator(), resp.dt, resp.v, resp.track.EI
    L = (op.n - 1) * op.h  # the grid's length, run-in included
    if load not in ("oscillator", "constant"):
        raise ValueError("`load` must be 'oscillator' or 'constant'")
    # The march stops a boundary margin before L; beyond it (the force has settled
    # there, status 'ok') the load goes on with Q0 up to x = L, then w^L takes over.
    nt = int(np.floor(L / (v * dt) + 1e-9))
    t_path = np.arange(nt + 1) * dt
    x_path = v * t_path
    Q = np.full(nt + 1, Q0)
    if load == "oscillator":
        run_in = result._q_run_in
        if resp.n0 and (run_in is None or run_in.size != resp.n0):
            raise RuntimeError("this result carries no run-in history")
        q = result.Q if not resp.n0 else np.concatenate((run_in, result.Q))
        Q[: q.size] = q
    times = np.asarray(times, dtype=float)
    if np.any(times < 0) or not np.all(np.isfinite(times)):
        raise ValueError("field `times` must be finite and >= 0 s")
    steps = np.rint(times / dt).astype(int) + resp.n0
    t_used = steps * dt
    t_end = float(resp.t[-1])
    t_max = max(float(t_used.max()), t_end)
    ic = resp.initial(t_end)
    if t_max > ic.grid.period / 2.2:
        ic = resp.initial(t_max)
    grid = ic.grid
    src = (interpolation_matrix(x_path, op.h, op.n).T / (EI * op.h)).tocsr()
    out = np.empty((times.size, op.n))
    ml = np.zeros((times.size, op.n))
    for sl in chunks(grid.n, IC_CHUNK):
        lu = SymmetricBandLU(*op.diagonals(grid.s[sl]))
        for k, n in enumerate(steps):
            last = min(n, nt)
            q = quadrature_weights(Q[: last + 1], dt)
            lags = t_used[k] - t_path[: last + 1]
            kern = grid.kernel(lags, sl)  # (F, J)
            rhs = src[:, : last + 1] @ (kern * q).T  # (N+1, F)
            ml[k] -= lu.solve(rhs.astype(complex)).imag.sum(axis=1)
    for k, tk in enumerate(t_used):
        w_l = moving_on_response(op, grid, v, L, Q0 / EI, tk)
        out[k] = ml[k] + Q0 * ic.on_grid(tk) + w_l
    return resp.x_nodes, t_used - resp.n0 * dt, out

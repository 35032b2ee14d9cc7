"""The full displacement field w(x, t) on the grid at chosen times (as in Fig. 4).

w = w^ML + w^IC + w^L (Eq. 19). The moving-load part uses the same discretisation as
the march: sources at xi_j = v t_j with linear weights on the nodes, the
product-linear quadrature weights q_j of the known contact force, and the sine
inversion of Eq. (28). Since the factors q_j e^{sigma lag} sin(omega lag) are real,
the sum over sources moves inside the solve,

    sum_j Im g-hat(x, xi_j) a_j = Im A^{-1} (sum_j a_j e_j),

so each frequency and snapshot costs one banded solve instead of one per source.
The source sums of all snapshots come from one pass over the path: with
lag = t_k - t_j, sin(omega lag) = sin(omega t_k) cos(omega t_j) - cos(omega t_k)
sin(omega t_j), so the snapshot k needs the running sums over j <= its step of
e^{-sigma t_j} (cos, sin)(omega t_j) q_j e_j, which grow from one snapshot to the
next (the snapshots taken in time order).
"""

from __future__ import annotations

import numpy as np

from .initial import IC_CHUNK, interpolation_matrix, moving_on_rhs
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


def displacement_field(result, times, load="oscillator", progress=None):
    """(x_nodes, t_used, w[len(times), N+1]) for a finished run (see Result.field).

    Times and node positions are the case's (t = 0, x = 0 where the histories
    start); inside, the computation runs on the march's own clock, which starts
    with the run-in. progress("field", fraction), if given, is called after each
    chunk of frequencies (an exception it raises stops the computation).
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
    t_max = max(float(t_used.max()), t_end) if times.size else t_end
    # (the initial conditions' own stage reports no fraction of the field's)
    ic_progress = None if progress is None else (lambda *_: progress("field", 0.0))
    ic = resp.initial(t_end, ic_progress)
    if t_max > ic.grid.period / 2.2:
        ic = resp.initial(t_max, ic_progress)
    grid = ic.grid
    # the sources of the path on the nodes, times the quadrature weights of Q
    # (quadrature_weights(Q[:last + 1]) is the full rule's for j < last; its end
    # weight is `ends`)
    q_full = quadrature_weights(Q, dt)
    last = np.minimum(steps, nt)
    ends = np.where(last > 0, 2 * Q[last] + Q[np.maximum(last - 1, 0)], 2 * Q[last]) * (
        dt / 6.0
    )
    src = (interpolation_matrix(x_path, op.h, op.n).T / (EI * op.h)).tocsc()
    order = np.argsort(last, kind="stable")  # the running sums grow in time
    after = t_used > L / v  # w^L ~ H(v t - L)
    ml = np.zeros((times.size, op.n))
    w_l = np.zeros((times.size, op.n))
    decay = np.exp(-grid.sigma * t_path)
    # per snapshot (in time order): the path points its running sums add, and
    # its end point's source on the nodes
    bounds = np.concatenate(([0], np.maximum.accumulate(last[order])))
    segments = [src[:, a:b] for a, b in zip(bounds[:-1], bounds[1:], strict=True)]
    weights = [
        decay[a:b] * q_full[a:b] for a, b in zip(bounds[:-1], bounds[1:], strict=True)
    ]
    end_src = src[:, last].toarray() * (decay[last] * ends)  # (N + 1, K)
    for sl in chunks(grid.n, IC_CHUNK):
        s = grid.s[sl]
        om, wts = grid.omega[sl], grid.weights[sl]
        lu = SymmetricBandLU(*op.diagonals(s))
        cos_sum = np.zeros((op.n, s.size))
        sin_sum = np.zeros((op.n, s.size))
        for i, k in enumerate(order):
            a, b = bounds[i], bounds[i + 1]
            if b > a:
                phase = np.multiply.outer(t_path[a:b], om)  # (J, F)
                wj = weights[i][:, None]
                cos_sum += segments[i] @ (wj * np.cos(phase))
                sin_sum += segments[i] @ (wj * np.sin(phase))
            tk, tn = t_used[k], t_path[last[k]]
            amp = wts * np.exp(grid.sigma * tk)
            rhs = np.multiply.outer(end_src[:, k], amp * np.sin(om * (tk - tn)))
            rhs += cos_sum * (amp * np.sin(om * tk))
            rhs -= sin_sum * (amp * np.cos(om * tk))
            ml[k] -= lu.solve(rhs.astype(complex)).imag.sum(axis=1)
        if after.any():
            rhs_l = moving_on_rhs(op, s, v, L, Q0 / EI)
            w_l[after] += (lu.solve(rhs_l).imag @ grid.kernel(t_used[after], sl)).T
        if progress is not None:
            progress("field", sl.stop / grid.n)
    out = np.empty((times.size, op.n))
    for k, tk in enumerate(t_used):
        out[k] = ml[k] + Q0 * ic.on_grid(tk) + w_l[k]
    return resp.x_nodes, t_used - resp.n0 * dt, out

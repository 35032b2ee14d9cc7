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
next (the snapshots taken in time order). A bogie's or a car's wheels are sources
of the same sums (each on its own path x_i = v t - d_i), so several wheels cost
the solves of one.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import hstack as sparse_hstack

from .initial import IC_CHUNK, interpolation_matrix, moving_on_rhs
from .inversion import chunks
from .operator import SymmetricBandLU


# Snapshots between two progress reports within a chunk of frequencies (a chunk
# of a paper-resolution field takes ~0.3 s for 40 snapshots).
PROGRESS_EVERY = 8


def quadrature_weights(Q, dt):
    """q_j with int_0^{t_n} g Q dtau ~ sum_j g_j q_j (product-linear rule) [N s]."""
    Q = np.asarray(Q, dtype=float)
    q = 4.0 * Q
    q[1:] += Q[:-1]
    q[:-1] += Q[1:]
    q[0] = 2 * Q[0] + (Q[1] if Q.size > 1 else 0.0)
    q[-1] = 2 * Q[-1] + (Q[-2] if Q.size > 1 else 0.0)
    return q * dt / 6.0


def _loads(result, resp, load: str):
    """[(start [m], Q [N] from the march's step 0 on, Q0 [N]), ...]: each wheel's
    path on the grid (x = start + v t from node 0) and its force."""
    if not result.wheels:
        starts, Q0s, q_lead = [0.0], [float(result.summary["Q0"])], [result.Q]
        run_in = None if result._q_run_in is None else result._q_run_in[None, :]
    else:
        starts = list(resp.starts)
        Q0s = [float(result.summary["Q0"])] * len(starts)
        q_lead = [result.Q] + [w["Q"] for w in result.wheels]
        run_in = result._q_run_in
    out = []
    for j, (x_start, Q0) in enumerate(zip(starts, Q0s, strict=True)):
        q = None
        if load == "oscillator":
            if resp.n0 and (run_in is None or run_in.shape[-1] != resp.n0):
                raise RuntimeError("this result carries no run-in history")
            q = q_lead[j] if not resp.n0 else np.concatenate((run_in[j], q_lead[j]))
        out.append((x_start, q, Q0))
    return out


def displacement_field(result, times, load="oscillator", progress=None):
    """(x_nodes, t_used, w[len(times), N+1]) for a finished run (see Result.field).

    Times and node positions are the case's (t = 0, x = 0 where the leading
    wheel's histories start); inside, the computation runs on the march's own
    clock, which starts with the run-in. A bogie's or a car's wheels all load
    the beam: their sources are summed in the same solves, and the initial
    conditions are the superposed eigenfields of their dead loads.
    progress("field", fraction), if given, is called after each chunk of
    frequencies and every PROGRESS_EVERY snapshots within it (an exception it
    raises stops the computation).
    """
    if load not in ("oscillator", "constant"):
        raise ValueError("`load` must be 'oscillator' or 'constant'")
    resp = result.stage() if result.wheels else result.track_response()
    op, dt, v, EI = resp.operator(), resp.dt, resp.v, resp.track.EI
    L = (op.n - 1) * op.h  # the grid's length, run-in included
    times = np.asarray(times, dtype=float)
    if np.any(times < 0) or not np.all(np.isfinite(times)):
        raise ValueError("field `times` must be finite and >= 0 s")
    steps = np.rint(times / dt).astype(int) + resp.n0
    t_used = steps * dt
    loads = _loads(result, resp, load)
    # The march stops a boundary margin before L; beyond it (the force has settled
    # there, status 'ok') each load goes on with its Q0 up to x = L, then its w^L
    # takes over (the time it would have reached L from node 0 shifted by its
    # start).
    nts = [int(np.floor((L - x_start) / (v * dt) + 1e-9)) for x_start, _, _ in loads]
    nt = max(nts)
    t_path = np.arange(nt + 1) * dt
    t_end = float(resp.t[-1])
    lead_time = max(x_start for x_start, _, _ in loads) / v
    t_max = max(float(t_used.max()) + lead_time, t_end) if times.size else t_end
    # (the initial conditions' own stage reports no fraction of the field's)
    ic_progress = None if progress is None else (lambda *_: progress("field", 0.0))

    ics = [resp.initial(t_end, ic_progress, load_x=x) for x, _, _ in loads]
    if t_max > ics[0].grid.period / 2.2:
        ics = [resp.initial(t_max, ic_progress, load_x=x) for x, _, _ in loads]
    grid = ics[0].grid
    last = np.minimum(steps, nt)
    # the sources of every path on the nodes and their quadrature weights of Q,
    # as columns in time order (within a step in the wheels' order);
    # quadrature_weights(Q[:l + 1]) is the full rule's for the steps before l,
    # its end weight at l is `ends`
    srcs, col_steps, col_q = [], [], []
    end_src = np.zeros((op.n, times.size))
    decay = np.exp(-grid.sigma * t_path)
    for (x_start, q, Q0), nt_j in zip(loads, nts, strict=True):
        Q = np.full(nt_j + 1, Q0)
        if q is not None:
            Q[: min(q.size, nt_j + 1)] = q[: nt_j + 1]
        x_path = x_start + v * t_path[: nt_j + 1]
        src = (interpolation_matrix(x_path, op.h, op.n).T / (EI * op.h)).tocsc()
        srcs.append(src)
        col_steps.append(np.arange(nt_j + 1))
        col_q.append(quadrature_weights(Q, dt))
        # the end point of a path the snapshot's step is still on
        on = last <= nt_j
        lj = np.minimum(last, nt_j)
        ends = np.where(lj > 0, 2 * Q[lj] + Q[np.maximum(lj - 1, 0)], 2 * Q[lj])
        ends = np.where(on, ends * (dt / 6.0), 0.0)
        end_src += src[:, lj].toarray() * (decay[lj] * ends)
    col_steps = np.concatenate(col_steps)
    by_time = np.argsort(col_steps, kind="stable")
    col_steps = col_steps[by_time]
    src = sparse_hstack(srcs).tocsc()[:, by_time]
    col_w = np.concatenate(col_q) * np.concatenate([decay[: n + 1] for n in nts])
    col_w = col_w[by_time]
    order = np.argsort(last, kind="stable")  # the running sums grow in time
    # per snapshot (in time order): the path points its running sums add
    bounds = np.searchsorted(col_steps, np.maximum.accumulate(last[order]))
    bounds = np.concatenate(([0], bounds))
    segments = [src[:, a:b] for a, b in zip(bounds[:-1], bounds[1:], strict=True)]
    weights = [col_w[a:b] for a, b in zip(bounds[:-1], bounds[1:], strict=True)]
    phases = [
        t_path[col_steps[a:b]] for a, b in zip(bounds[:-1], bounds[1:], strict=True)
    ]
    # each load after it has passed x = L: its w^L on the clock it would have
    # had from node 0
    after = [
        (t_used + x_start / v > L / v, x_start / v, Q0) for x_start, _, Q0 in loads
    ]
    ml = np.zeros((times.size, op.n))
    w_l = np.zeros((times.size, op.n))
    for sl in chunks(grid.n, IC_CHUNK):
        s = grid.s[sl]
        om, wts = grid.omega[sl], grid.weights[sl]
        lu = SymmetricBandLU(*op.diagonals(s))
        cos_sum = np.zeros((op.n, s.size))
        sin_sum = np.zeros((op.n, s.size))
        for i, k in enumerate(order):
            if bounds[i + 1] > bounds[i]:
                phase = np.multiply.outer(phases[i], om)  # (J, F)
                wj = weights[i][:, None]
                cos_sum += segments[i] @ (wj * np.cos(phase))
                sin_sum += segments[i] @ (wj * np.sin(phase))
            tk, tn = t_used[k], t_path[last[k]]
            amp = wts * np.exp(grid.sigma * tk)
            rhs = np.multiply.outer(end_src[:, k], amp * np.sin(om * (tk - tn)))
            rhs += cos_sum * (amp * np.sin(om * tk))
            rhs -= sin_sum * (amp * np.cos(om * tk))
            ml[k] -= lu.solve(rhs.astype(complex)).imag.sum(axis=1)
            if progress is not None and i % PROGRESS_EVERY == PROGRESS_EVERY - 1:
                # (within the chunk too: a caller that stops on it waits less)
                part = (i + 1) / (len(order) + 1)
                progress("field", (sl.start + part * (sl.stop - sl.start)) / grid.n)
        for a, shift, Q0 in after:
            if a.any():
                rhs_l = moving_on_rhs(op, s, v, L, Q0 / EI)
                kern = grid.kernel(t_used[a] + shift, sl)
                w_l[a] += (lu.solve(rhs_l).imag @ kern).T
        if progress is not None:
            progress("field", sl.stop / grid.n)
    out = np.empty((times.size, op.n))
    for k, tk in enumerate(t_used):
        out[k] = ml[k]
        for (_, _, Q0), ic in zip(loads, ics, strict=True):
            out[k] += Q0 * ic.on_grid(tk)
        out[k] += w_l[k]
    return resp.x_nodes, t_used - resp.n0 * dt, out

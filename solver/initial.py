"""Response to the initial conditions, w^IC (Eq. 24), and to the load moving on in the
right domain, w^L (Eq. 25).

At t = 0 the computational domain carries the eigenfield ahead of the load (Eq. 11)
and the left domain the part behind it (Eq. 10, through D1 of Eq. 32). The Laplace
spectrum of w^IC decays only like w0/s, so the analytic term

    w0/(s + a) + (w0_dot + a w0)/(s + a)^2  <->  e^{-a t} (w0 + (w0_dot + a w0) t)

is removed node by node before the truncated sine inversion and added back exactly in
the time domain. It has the same value and rate at t = 0 as w^IC, so the remainder
starts as O(t^2) and its spectrum decays like 1/s^3: the truncation at f_max then
costs nothing near t = 0, where the sine inversion would otherwise force w^IC = 0
(errata, "Initial-condition spectrum"). Scaled units as in `operator`.
"""

from __future__ import annotations

import numpy as np
from scipy import sparse

from .closure import exponential_particular, hat_transform
from .dispersion import Eigenfield
from .inversion import FrequencyGrid, chunks
from .operator import BeamOperator, SymmetricBandLU

# Frequencies per batched solve of the single-right-hand-side problems.
IC_CHUNK = 128
# The free vibration that the initial conditions start dies out: every wave of a
# beam on a viscous foundation decays at least like exp(-c_min t / (2 rho)). Along
# the path w^IC is computed until it has decayed by IC_DECAY_TOL (and taken as its
# analytic term after), so the cost of the initial conditions stops growing with L
# once the run is longer than that.
IC_DECAY_TOL = 1e-9
# ... checked a posteriori: the remainder over the last IC_TAIL of that span must be
# below IC_TAIL_TOL of its peak, else the whole run is computed.
IC_TAIL = 0.1
IC_TAIL_TOL = 1e-6
# The nodes more than IC_PAD [m] ahead of where the wheel is at that time (and
# beyond the foundation's last change) are left out of the solve.
IC_PAD = 10.0


def free_decay_time(op: BeamOperator, tol: float = IC_DECAY_TOL) -> float:
    """Time [s] after which every free wave on the grid has decayed by `tol`:
    ln(1/tol) 2 rho / c_min (inf for an undamped foundation)."""
    c_min = float(np.min(op.c))
    if not c_min > 0.0:
        return float("inf")
    return float(np.log(1.0 / tol) * 2.0 * op.rho / c_min)


def interpolation(x, h, n_nodes):
    """(i0, weight) so that f(x) ~ (1 - weight) f[i0] + weight f[i0 + 1] (linear)."""
    u = np.clip(np.asarray(x, dtype=float) / h, 0.0, n_nodes - 1)
    i0 = np.minimum(np.floor(u).astype(int), n_nodes - 2)
    return i0, u - i0


def interpolation_matrix(x, h, n_nodes):
    """Sparse (len(x), n_nodes) interpolation to the points x [m].

    Linear between the two nodes minus the interpolated nodal second difference
    times alpha (1 - alpha)/2 (the same curvature-corrected rule as the Green's
    function along the path, `kernels.gather_path`); no correction on end nodes.
    """
    i0, al = interpolation(x, h, n_nodes)
    ca = 0.5 * al * (1 - al)
    rows, cols, vals = [], [], []
    j = np.arange(i0.size)

    def add(col, val):
        rows.append(j)
        cols.append(col)
        vals.append(val)

    add(i0, 1 - al)
    add(i0 + 1, al)
    last = n_nodes - 1
    for node, wgt in ((i0, 1 - al), (i0 + 1, al)):
        inner = (node > 0) & (node < last)
        c = np.where(inner, -ca * wgt, 0.0)
        add(np.clip(node - 1, 0, last), c)
        add(node, -2 * c)
        add(np.clip(node + 1, 0, last), c)
    return sparse.csr_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
        shape=(i0.size, n_nodes),
    )


def _dense_rows(P):
    """(rows, weights), each (J, K): the nonzeros of each row of the CSR matrix P,
    padded with weight 0 on node 0 (K the longest row)."""
    P = P.tocsr()
    P.sum_duplicates()
    counts = np.diff(P.indptr)
    K = max(int(counts.max()) if counts.size else 1, 1)
    J = P.shape[0]
    rows = np.zeros((J, K), dtype=np.int64)
    wts = np.zeros((J, K))
    pos = np.arange(P.indices.size) - np.repeat(P.indptr[:-1], counts)
    line = np.repeat(np.arange(J), counts)
    rows[line, pos] = P.indices
    wts[line, pos] = P.data
    return rows, wts


def nodal_slope(f, h):
    """d f/dx on the nodes: central inside, one-sided first order at the ends."""
    out = np.empty_like(f)
    out[1:-1] = (f[2:] - f[:-2]) / (2 * h)
    out[0] = (f[1] - f[0]) / h
    out[-1] = (f[-1] - f[-2]) / h
    return out


class InitialResponse:
    """w^IC on the grid for all frequencies of `grid`, evaluated where needed.

    field: eigenfield of the left domain (scaled Q0); a [1/s]: rate of the removed
    analytic term. span [s]: the remainder (w^IC minus the analytic term) is taken
    as zero after this time (`free_decay_time`); None: it is computed wherever it
    is asked for, within the grid's period. load_x [m]: where the load stands at
    t = 0, from node 0 (0: the paper's start; a wheel behind the first one of a
    vehicle starts inside the grid, its field behind it partly on the grid and
    partly in the left domain).
    """

    def __init__(
        self,
        op: BeamOperator,
        grid: FrequencyGrid,
        field: Eigenfield,
        a: float,
        progress=None,
        span: float | None = None,
        load_x: float = 0.0,
    ):
        self.op, self.grid, self.field, self.a = op, grid, field, float(a)
        self.span = None if span is None else float(span)
        self.load_x = float(load_x)
        x = np.arange(op.n) * op.h
        self.x = x
        self.w0 = field.w(x - self.load_x, 0.0)
        self.w0_dot = field.w_dot(x - self.load_x, 0.0)
        # Im r-hat on the nodes: the inversion of Eq. (28) reads the imaginary part only
        self.remainder_imag = np.empty((op.n, grid.n))
        for sl in chunks(grid.n, IC_CHUNK):
            s = grid.s[sl]
            lu = SymmetricBandLU(*op.diagonals(s))
            rhs = np.multiply.outer(self.w0, op.rho * s) + (op.c * self.w0)[:, None]
            rhs += (op.rho * self.w0_dot)[:, None]
            left = left_particular(op, s, field, self.load_x)
            rhs += op.end_rhs(s, left=tuple(left))
            w_hat = lu.solve(rhs)
            self.remainder_imag[:, sl] = (w_hat - self._analytic(s)).imag
            if progress is not None:
                progress("initial", sl.stop / grid.n)

    def _analytic(self, s):
        sa = s + self.a
        return np.multiply.outer(self.w0, 1 / sa) + np.multiply.outer(
            self.w0_dot + self.a * self.w0, 1 / sa**2
        )

    def _analytic_time(self, w0, w0_dot, t):
        return np.exp(-self.a * t) * (w0 + (w0_dot + self.a * w0) * t)

    def along_path(self, x, t, remainder: bool = False):
        """(w^IC, dw^IC/dt at fixed x) at the points (x_j [m], t_j [s]) (1-D arrays),
        and with remainder=True also the remainder part of w^IC (`tail_ratio`).

        The rate uses d/dt [e^{sigma t} sin(omega t)] = e^{sigma t} (sigma sin +
        omega cos) on the remainder (which starts from rest) and the exact rate of
        the analytic term.
        """
        from .kernels import in_blocks, path_inversion

        t = np.ascontiguousarray(t, dtype=float)
        P = interpolation_matrix(x, self.op.h, self.op.n)
        rows, wts = _dense_rows(P)
        w = np.zeros(t.size)
        rate = np.zeros(t.size)
        grid = self.grid
        live = np.nonzero(t <= self.span)[0] if self.span is not None else None
        if live is not None:  # after span the remainder has died out: zero
            rows, wts, tl = rows[live], wts[live], t[live]
            wl, rl = np.empty(live.size), np.empty(live.size)
        else:
            tl, wl, rl = t, w, rate
        in_blocks(
            path_inversion,
            tl.size,
            rows,
            wts,
            self.remainder_imag,
            grid.d_omega,
            np.ascontiguousarray(grid.weights),
            grid.sigma,
            tl,
            wl,
            rl,
        )
        if live is not None:
            w[live], rate[live] = wl, rl
        rem = w.copy() if remainder else None
        w0, w0d = P @ self.w0, P @ self.w0_dot
        a = self.a
        ea = np.exp(-a * t)
        w += ea * (w0 + (w0d + a * w0) * t)
        rate[t == 0] = 0.0  # the remainder starts from rest: r(0) = r'(0) = 0 exactly
        wt = rate + ea * (w0d - a * (w0d + a * w0) * t)
        return (w, wt, rem) if remainder else (w, wt)

    def tail_ratio(self, t, rem) -> float:
        """Largest |remainder| rem at the times t over the last IC_TAIL of the span,
        relative to its largest value (0 without a span; see `along_path`)."""
        if self.span is None:
            return 0.0
        t, rem = np.asarray(t, dtype=float), np.asarray(rem)
        peak = np.max(np.abs(rem)) if rem.size else 0.0
        tail = (t > (1.0 - IC_TAIL) * self.span) & (t <= self.span)
        if peak == 0.0 or not tail.any():
            return 0.0
        return float(np.max(np.abs(rem[tail])) / peak)

    def on_grid(self, t: float):
        """w^IC(x_n, t) on all nodes at one time t [s]."""
        analytic = self._analytic_time(self.w0, self.w0_dot, t)
        if self.span is not None and t > self.span:
            return analytic
        kern = self.grid.kernel(np.array([t]))[:, 0]
        return self.remainder_imag @ kern + analytic


def moving_on_response(op: BeamOperator, grid: FrequencyGrid, v, L, Q0s, t):
    """w^L(x_n, t) on all nodes (Eq. 25 with the forcing of Eq. 34); Q0s = Q0/EI.

    Zero for t <= L/v, as w^L ~ H(v t - L).
    """
    if t <= L / v:
        return np.zeros(op.n)
    acc = np.zeros(op.n)
    for sl in chunks(grid.n, IC_CHUNK):
        s = grid.s[sl]
        lu = SymmetricBandLU(*op.diagonals(s))
        rhs = moving_on_rhs(op, s, v, L, Q0s)
        acc += lu.solve(rhs).imag @ grid.kernel(np.array([t]), sl)[:, 0]
    return acc


def left_particular(op: BeamOperator, s, field: Eigenfield, load_x: float = 0.0):
    """(p_-2, p_-1, p_0, p_1): the left domain's response to its initial conditions.

    At t = 0 the left domain (x < 0, the load at x = load_x >= 0) carries the
    eigenfield behind the load, w0 = sum_a A_a e^{mu_a (x - load_x)} with mu = -i
    k2, -i k3 (Eq. 10), moving as w0(x - v t), so its initial-condition load
    (rho s + c) w0 + rho w0_dot is sum_a A_a e^{-mu_a load_x} [(rho s + c) - rho v
    mu_a] e^{mu_a x}: a sum of FD eigenvectors (`closure.exponential_particular`;
    the discrete form of D1 in Eq. 32).
    """
    s = np.atleast_1d(np.asarray(s, dtype=complex))
    cl, kl = op.left
    lam = op.rho * s * s + cl * s + kl
    mus = [-1j * field.k[j] for j in (1, 2)]
    loads = [
        field.amp[j]
        * np.exp(-mu * load_x)
        * ((op.rho * s + cl) - op.rho * field.v * mu)
        for j, mu in zip((1, 2), mus, strict=True)
    ]
    x = np.arange(-2, 2) * op.h
    return exponential_particular(loads, mus, lam, x, op.h)


def moving_on_rhs(op: BeamOperator, s, v, L, Q0s):
    """Right-hand side (N+1, F) of the load Q0s (scaled, pushing down) moving on past
    x = L (the last node) at speed v from t = L/v: the discrete form of Eq. (34).

    Each node's load is the force spread over its hat function, so a node x_n > L
    carries -(Q0/v) H(q h) e^{-q x_n}, q = s/v (`closure.hat_transform`): the right
    domain's particular solution follows (`closure.exponential_particular`). The last
    node's hat reaches h past L: that part of the load enters its own row.
    """
    s = np.atleast_1d(np.asarray(s, dtype=complex))
    h = op.h
    q = s / v
    cr, kr = op.right
    lam = op.rho * s * s + cr * s + kr
    amp = -(Q0s / v) * hat_transform(q * h)
    x = L + np.array([2, 1, 0, -1]) * h
    p = exponential_particular([amp], [-q], lam, x, h)
    rhs = op.end_rhs(s, right=tuple(p))
    # the part x in [L, L + h] of the last node's hat: int_0^h (1 - y/h) e^{-q y} dy
    qh = q * h
    small = np.abs(qh) < 1e-4
    safe = np.where(small, 1.0, qh)
    part = np.where(
        small, h * (0.5 - qh / 6.0), h * (1.0 / safe - (1 - np.exp(-safe)) / safe**2)
    )
    rhs[-1] += -(Q0s / (v * h)) * np.exp(-q * L) * part
    return rhs

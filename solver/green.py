"""Time-domain Green's function along the wheel's path (Eqs. 26-28, Section 2.2.2).

The march needs G[n, m] = g(x = v t_n, xi = v t_{n-m}, t = m dt), the displacement at
the wheel's position at t_n due to a unit upward impulse delta(x - xi)/EI applied
m steps earlier (scaled source of Eq. 27, so g is in m per N s), and its slope
Gx = dg/dx at the observation point. Positions between nodes are reached by bilinear
interpolation of g-hat in (x, xi) at every frequency, with the exact lag m dt in
the sine factor of Eq. (28).

Production path (`green_path`): per chunk of frequencies, one batched pentadiagonal
factorisation, the exact lower band of the inverse (`SymmetricBandLU.inverse_band`,
only the lags the march keeps), and the sine integral as matrix products. The plain
reference (`green_path_reference`): one scipy solve per source node and frequency,
then the sine integral in loops; it is the test oracle.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_banded

from .dispersion import wavenumber
from .inversion import FrequencyGrid, chunks
from .kernels import band_inverse_imag, gather_path
from .operator import BeamOperator, SymmetricBandLU

# Frequencies per batched factorisation: bounds the band buffers to ~100-200 MB.
CHUNK_BYTES = 120e6
# Lag-cut estimate: lags subsampled every LAG_STRIDE steps, frequencies up to
# LAG_F_MAX (the tail of |g| along the path is dominated by low frequencies).
LAG_STRIDE = 4
LAG_F_MAX = 2000.0
LAG_T_MAX = 0.3  # s, longest lag considered


@dataclass(frozen=True)
class PathGeometry:
    """Bilinear corners of (x_n, xi) = (n delta, (n - m) delta) h on the node grid."""

    h: float
    v: float
    dt: float
    n_steps: int  # time steps; t_n = n dt, n = 0..n_steps
    n_lags: int  # lags kept, m = 0..n_lags
    n_nodes: int  # N + 1

    @property
    def delta(self) -> float:
        """Nodes travelled per time step, v dt / h."""
        return self.v * self.dt / self.h

    @property
    def width(self) -> int:
        """Band offsets needed: max floor(m delta) + 4 (corners and slope stencil)."""
        return int(np.floor(self.n_lags * self.delta)) + 4

    def corners(self):
        """Index arrays for the (n, m) table: source node b, offset d, weight, row a."""
        n = np.arange(self.n_steps + 1)[:, None]
        m = np.arange(self.n_lags + 1)[None, :]
        last = self.n_nodes - 1
        x = np.minimum(n * self.delta, last)
        xi = np.clip((n - m) * self.delta, 0.0, last)
        a0 = np.minimum(np.floor(x).astype(int), last - 1)
        b0 = np.minimum(np.floor(xi).astype(int), last - 1)
        al, be = x - a0, xi - b0
        a0, b0, al, be = np.broadcast_arrays(a0, b0, al, be)
        a = np.stack([a0, a0 + 1, a0, a0 + 1])
        b = np.stack([b0, b0, b0 + 1, b0 + 1])
        w = np.stack([(1 - al) * (1 - be), al * (1 - be), (1 - al) * be, al * be])
        valid = np.broadcast_to(m <= n, w.shape[1:])
        w = np.where(valid, w, 0.0)
        return a, b, w, np.broadcast_to(m, w.shape[1:])


def lag_cut(rho, c, k, v, dt, f_max, sigma, tol) -> int:
    """Number of lags M beyond which |g(v t, v (t - tau), tau)| < tol * max.

    Estimated on the homogeneous infinite beam with the given (softest, least damped)
    foundation, g-hat = -(e^{-k r} + i e^{-i k r})/(4 k^3) at r = v tau (scaled).
    """
    m = np.arange(0, int(LAG_T_MAX / dt) + 1, LAG_STRIDE)
    tau = m * dt
    grid = FrequencyGrid.for_span(min(f_max, LAG_F_MAX), tau[-1], 2.5, sigma)
    kk = wavenumber(grid.s, rho, c, k)
    r = v * tau
    gh = -(np.exp(-np.outer(r, kk)) + 1j * np.exp(-1j * np.outer(r, kk))) / (4 * kk**3)
    g = np.einsum("jf,fj->j", gh.imag, grid.kernel(tau))
    mag = np.abs(g)
    tail = np.maximum.accumulate(mag[::-1])[::-1]
    below = np.nonzero(tail < tol * mag.max())[0]
    if below.size == 0:
        return int(m[-1])
    return int(m[below[0]])


def _offset_plan(geom: PathGeometry):
    """For each band row e: the (j, m) with floor(m delta) + j == e, j = 0..5."""
    D = np.floor(np.arange(geom.n_lags + 1) * geom.delta).astype(np.int64)
    js, ms = np.meshgrid(np.arange(6), np.arange(geom.n_lags + 1), indexing="ij")
    e = (D[None, :] + js).ravel()
    order = np.argsort(e, kind="stable")
    e, js, ms = e[order], js.ravel()[order], ms.ravel()[order]
    cuts = np.nonzero(np.diff(e))[0] + 1
    plan = [
        (int(ee[0]), jj, mm)
        for ee, jj, mm in zip(
            np.split(e, cuts), np.split(js, cuts), np.split(ms, cuts), strict=True
        )
    ]
    return D, plan


def green_path(
    op: BeamOperator, grid: FrequencyGrid, geom: PathGeometry, EI: float, progress=None
):
    """Production G[n, m], Gx[n, m] (m per N s, and per N s m) for the march.

    Per chunk of frequencies: one batched LDL^T factorisation, the imaginary part of
    the inverse band (compiled Takahashi recursion), and for every band row one
    matrix product with the sine kernel of the lags that use it. progress(stage,
    fraction), if given, is called after every chunk.
    """
    W = max(geom.width, 2)
    nb = op.n
    per_freq = 8 * (W + 3) * nb + 16 * 12 * nb
    size = int(max(8, min(grid.n, CHUNK_BYTES // per_freq)))
    D, plan = _offset_plan(geom)
    T = np.zeros((6, geom.n_lags + 1, nb))
    lags = np.arange(geom.n_lags + 1) * geom.dt
    done = 0
    for sl in chunks(grid.n, size):
        s = grid.s[sl]
        lu = SymmetricBandLU(*op.diagonals(s))
        ImE = np.zeros((W + 3, nb, s.size))
        band_inverse_imag(lu.l1, lu.l2, lu.u0, W, ImE)
        kern = grid.kernel(lags, sl)
        for e, js, ms in plan:
            T[js, ms, :] += (ImE[e] @ kern[:, ms]).T
        done += s.size
        if progress is not None:
            progress("green", done / grid.n)
    return gather_path(
        T, D, geom.delta, geom.n_steps, geom.n_lags, nb, 1.0 / (EI * op.h), op.h
    )


def green_path_reference(
    op: BeamOperator, grid: FrequencyGrid, geom: PathGeometry, EI: float
):
    """Plain Eqs. (26)-(28): a scipy banded solve per source node and frequency.

    Returns the same (G, Gx) as `green_path`; slow, used as the test oracle and by
    the benchmark.
    """
    nb, h = op.n, op.h
    a, b, w, m = geom.corners()
    last = nb - 1
    lags = np.arange(geom.n_lags + 1) * geom.dt
    G = np.zeros(a.shape[1:])
    Gx = np.zeros(a.shape[1:])
    for f in range(grid.n):
        s = grid.s[f]
        d2, d1, d0 = (x[:, 0] for x in op.diagonals(np.array([s])))
        ab = np.zeros((5, nb), dtype=complex)
        ab[0, 2:] = d2[:-2]
        ab[1, 1:] = d1[:-1]
        ab[2] = d0
        ab[3, :-1] = d1[:-1]
        ab[4, :-2] = d2[:-2]
        ghat = np.empty((nb, nb), dtype=complex)  # ghat[:, src]
        for src in range(nb):
            e = np.zeros(nb, dtype=complex)
            e[src] = 1.0 / (EI * h)
            ghat[:, src] = solve_banded((2, 2), ab, e)
        im = ghat.imag
        dx_im = np.empty_like(im)
        dx_im[1:-1] = (im[2:] - im[:-2]) / (2 * h)
        dx_im[0] = (im[1] - im[0]) / h
        dx_im[last] = (im[last] - im[last - 1]) / h
        kern = (
            grid.weights[f] * np.exp(grid.sigma * lags) * np.sin(grid.omega[f] * lags)
        )
        for c in range(4):
            G += w[c] * im[a[c], b[c]] * kern[m]
            Gx += w[c] * dx_im[a[c], b[c]] * kern[m]
    return G, Gx

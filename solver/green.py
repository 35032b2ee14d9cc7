"""Time-domain Green's function along the wheel's path (Eqs. 26-28, Section 2.2.2).

The march needs G[n, m] = g(x = v t_n, xi = v t_{n-m}, t = m dt), the displacement at
the wheel's position at t_n due to a unit upward impulse delta(x - xi)/EI applied
m steps earlier (scaled source of Eq. 27, so g is in m per N s), and its rate
Gt = dg/dt at fixed x (for the beam velocity of Eq. 40), from the same spectra:
d/dt [e^{sigma t} sin(omega t)] = e^{sigma t} (sigma sin + omega cos), plus the
exact short-time singular part (`SingularRate`). Positions between nodes are
reached by bilinear interpolation of g-hat in (x, xi) at every frequency, with
the exact lag m dt in the sine factor of Eq. (28).

Production path (`green_path`): per chunk of frequencies, one batched pentadiagonal
factorisation, the exact lower band of the inverse (`SymmetricBandLU.inverse_band`,
only the lags the march keeps), and the sine integral as matrix products. The plain
reference (`green_path_reference`): one scipy solve per source node and frequency,
then the sine integral in loops; it is the test oracle.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import threading
import time
from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_banded
from threadpoolctl import ThreadpoolController

from .dispersion import wavenumber
from .closure import infinite_inverse
from .inversion import FrequencyGrid, chunks
from .kernels import band_inverse_imag, gather_path, in_blocks
from .operator import BeamOperator, SymmetricBandLU

# Frequencies per batched factorisation: bounds the band buffer (and the factors)
# to ~25 MB (larger chunks were measured no faster), but at least MIN_CHUNK
# frequencies, over which the compiled loops run innermost. At the paper's
# resolution the window's band takes 2.3 MB per frequency: 14 frequencies hold
# the process's peak at ~300 MiB (32: 360 MiB) for the same speed; where the lag
# taper lets the frequencies keep fewer band rows, a chunk takes more of them in
# the same buffer (`_chunks_by_width`).
CHUNK_BYTES = 25e6
MIN_CHUNK = 14
# Lag-cut estimate: lags subsampled every LAG_STRIDE steps, frequencies up to
# LAG_F_MAX (the tail of |g| along the path is dominated by low frequencies).
LAG_STRIDE = 8
# Stage timings [s] of the last green_path call (for the benchmark script).
LAST_TIMING: dict = {}
LAG_F_MAX = 1000.0
LAG_T_MAX = 0.25  # s, longest lag considered
# The window of source columns computed exactly (see green_path): first reach [m]
# beyond the foundation's changes, and the largest difference (relative to the
# peak of the lag tables) allowed between a window's edge column and its side;
# a side whose edge differs more gets twice the reach (the other keeps its own).
# At 3e-5 the contact force of Fig. 6 is within 5e-5 Q0 of the run with every
# column exact (tests/test_window.py), 20 times below the 1e-3 Q0 the speed issue
# allows, and the soft side of a stiff-to-soft run needs no second pass.
WINDOW_REACH = 15.0
WINDOW_TOL = 3e-5
# The precision of the band's imaginary part and of the sine kernels (their
# products are summed into double-precision tables either way). Single precision
# was measured: 10-20 % faster, Fig. 6's contact force within 5e-7 Q0, but the
# results then depend on the BLAS build and its threads (3e-6 in Q_max between a
# Dask worker and the main process, 1e-4 in small figure values between the
# lowest and newest admitted numpy): a cached result must not depend on where it
# was computed, so double it is.
BAND_DTYPE = np.float64


# The BLAS thread pools, found once, at import: a ThreadpoolController scans the
# loaded libraries (dl_iterate_phdr, whose callback needs the GIL), and a scan
# per call (`threadpool_limits`) could deadlock with another thread's dlopen
# (seen: numba launching its threading layer in a second dashboard session's
# first solve). `_BLAS.limit` reuses the libraries found here.
_BLAS = ThreadpoolController()


def one_blas_thread():
    """Context: the BLAS pools at one thread (see `_path_tables`)."""
    return _BLAS.limit(limits=1, user_api="blas")


# The memos of the enclosing `reuse_tables()` block, per thread: name -> {key:
# value} ('tables': the last `green_path` call's lag tables; 'initial': the last
# initial-condition spectra of `response.track_response`).
_REUSE = threading.local()


@contextlib.contextmanager
def reuse_tables():
    """Within this block (on this thread), `green_path` keeps its lag tables and
    reuses them for a call that differs only in the domain's length (and
    `response.track_response` its initial-condition spectra, `reused`).

    With the exact discrete ends, a domain that is cut further into its
    homogeneous right side has the same band of A^-1 in every column the window
    holds, and the same side columns: the tables (the sine sums) do not depend on
    the length, only the gather along the longer path does. `simulate` runs its
    automatic length extensions inside this block, so that an extended domain
    costs the gather, the initial conditions and the march, not a second
    Green's function. The tables (tens of MB) are dropped when the block ends.
    """
    outer = getattr(_REUSE, "memo", None) is not None
    if not outer:
        _REUSE.memo = {}
    try:
        yield
    finally:
        if not outer:
            _REUSE.memo = None


def reused(name: str) -> dict | None:
    """The memo `name` of the enclosing `reuse_tables()` block (None outside)."""
    memo = getattr(_REUSE, "memo", None)
    return None if memo is None else memo.setdefault(name, {})


def fingerprint(*parts, arrays=()) -> str:
    """A digest of numbers (their exact repr) and arrays (their bytes)."""
    h = hashlib.sha256()
    h.update(repr(parts).encode())
    for a in arrays:
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


def _tables_key(op, grid, geom, W, reach, tol, EI) -> str | None:
    """What the lag tables depend on, the domain's length aside (None: no key)."""
    if reach is None:
        return None
    _, i_r = homogeneous_extent(op)
    head = slice(0, max(min(i_r + 1, op.n), 0))
    return fingerprint(
        float(op.h),
        float(op.rho),
        *map(float, (*op.left, *op.right)),
        int(W),
        float(geom.delta),
        float(geom.dt),
        int(geom.n_lags),
        float(geom.x_shift - geom.xi_shift),  # the tables see the offset only
        float(grid.d_omega),
        int(grid.n),
        float(grid.sigma),
        float(grid.taper),
        float(grid.stretch),
        float(grid.f_max),
        *map(float, reach),
        float(tol),
        float(EI),
        np.dtype(BAND_DTYPE).str,
        arrays=(op.k[head], op.c[head]),
    )


@dataclass(frozen=True)
class PathGeometry:
    """Bilinear corners of (x_n, xi) = (n delta + x_shift, (n - m) delta + xi_shift)
    h on the node grid: the observer at step n, the source m steps earlier.

    The shifts [nodes] put the observer and the source on two paths at a fixed
    distance (two wheels of one vehicle): (x_shift - xi_shift) h [m] is how far
    the observer runs ahead of the source's path (negative: behind it). Both 0:
    the wheel's own path (the paper's G).
    """

    h: float
    v: float
    dt: float
    n_steps: int  # time steps; t_n = n dt, n = 0..n_steps
    n_lags: int  # lags kept, m = 0..n_lags
    n_nodes: int  # N + 1
    x_shift: float = 0.0
    xi_shift: float = 0.0

    @property
    def delta(self) -> float:
        """Nodes travelled per time step, v dt / h."""
        return self.v * self.dt / self.h

    def offsets(self) -> np.ndarray:
        """D[m] = floor(m delta + x_shift - xi_shift), m = 0..n_lags: the lower
        node offset between the observer and the source at lag m."""
        m = np.arange(self.n_lags + 1)
        return np.floor(m * self.delta + (self.x_shift - self.xi_shift)).astype(
            np.int64
        )

    @property
    def width(self) -> int:
        """Band offsets needed: max |D[m]| + 3 (corners and their curvature)."""
        return int(np.max(np.abs(self.offsets()))) + 3

    def corners(self):
        """Index arrays for the (n, m) table: source node b, offset d, weight, row a."""
        n = np.arange(self.n_steps + 1)[:, None]
        m = np.arange(self.n_lags + 1)[None, :]
        last = self.n_nodes - 1
        x = np.clip(n * self.delta + self.x_shift, 0.0, last)
        xi = np.clip((n - m) * self.delta + self.xi_shift, 0.0, last)
        a0 = np.minimum(np.floor(x).astype(int), last - 1)
        b0 = np.minimum(np.floor(xi).astype(int), last - 1)
        al, be = x - a0, xi - b0
        a0, b0, al, be = np.broadcast_arrays(a0, b0, al, be)
        a = np.stack([a0, a0 + 1, a0, a0 + 1])
        b = np.stack([b0, b0, b0 + 1, b0 + 1])
        w = np.stack([(1 - al) * (1 - be), al * (1 - be), (1 - al) * be, al * be])
        valid = np.broadcast_to(m <= n, w.shape[1:])
        w = np.where(valid, w, 0.0)
        return a, b, w, np.broadcast_to(m, w.shape[1:]), al, be


@functools.lru_cache(maxsize=256)
def lag_cut(rho, c, k, v, dt, f_max, sigma, tol, lead: float = 0.0) -> int:
    """Number of lags M beyond which |g(v t, v (t - tau), tau)| < tol * max.

    Estimated on the homogeneous infinite beam with the given (softest, least damped)
    foundation, g-hat = -(e^{-k r} + i e^{-i k r})/(4 k^3) at r = v tau (scaled).
    lead [m]: for an observer that runs `lead` ahead of the source's path (< 0:
    behind it, another wheel of the vehicle), r = |v tau + lead|, and the cut is
    where its |g| stays below tol times the wheel's own path's largest |g| (an
    observer behind meets the source's wake when v tau = -lead, then the wake
    decays as on the wheel's own path, from its older age). Kept per arguments:
    the dashboard's new tracks on one soft side at one speed, and an automatic
    length's extensions, ask again.
    """
    m = np.arange(0, int(LAG_T_MAX / dt) + 1, LAG_STRIDE)
    tau = m * dt
    grid = FrequencyGrid.for_span(min(f_max, LAG_F_MAX), tau[-1], 2.5, sigma)
    kk = wavenumber(grid.s, rho, c, k)
    K = grid.kernel(tau)

    def along(r):
        rk = np.outer(r, kk)
        gh = -(np.exp(-rk) + 1j * np.exp(-1j * rk)) / (4 * kk**3)
        return np.abs(np.einsum("jf,fj->j", gh.imag, K))

    own = along(v * tau)
    mag = own if lead == 0.0 else along(np.abs(v * tau + lead))
    tail = np.maximum.accumulate(mag[::-1])[::-1]
    below = np.nonzero(tail < tol * own.max())[0]
    if below.size == 0:
        return int(m[-1])
    return int(m[below[0]])


def _offset_plan(geom: PathGeometry):
    """For each offset row e: the (j, m) with D[m] + j == e, j = 0..5.

    Row e stands for the offset d = e - 2 between observer and source; the four
    bilinear corners of lag m and their curvature stencils use d = D[m] - 2 + j
    (`PathGeometry.offsets`). The band holds d >= -2 (E[d + 2, b] = Z[b + d, b],
    per source column b); an offset d < -2 (the observer behind the source, for
    two wheels) is the band's -d by symmetry, Z[a, a - d] = Z[a - d, a], per
    observer column a (`band_row`).
    """
    D = geom.offsets()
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


def band_row(e: int) -> int:
    """The band's row that holds the offset row e (d = e - 2; see `_offset_plan`)."""
    return e if e >= 0 else 4 - e


def sine_kernels(grid: FrequencyGrid, lags, sl=slice(None)):
    """Kernels of g and dg/dt for the frequencies in sl: (K_g, K_t), each (F, J)."""
    Kg = grid.kernel(lags, sl)
    om = grid.omega[sl][:, None]
    lags = np.asarray(lags, dtype=float)
    Kc = (grid.weights[sl][:, None] * np.exp(grid.sigma * lags)[None, :]) * np.cos(
        om * lags[None, :]
    )
    taper = grid.lag_weights(lags, sl)
    if taper is not None:
        Kc *= taper
    return Kg, grid.sigma * Kg + om * Kc


@dataclass(frozen=True)
class Window:
    """The source columns whose band of A^-1 is computed exactly (`green_path`).

    Columns lo..hi (grid nodes) come from the recursion on the factors of the
    short domain of nodes start..stop (stop = hi + 4 or the last node), started at
    column hi + 1 from the right side's band unless the window reaches the end;
    every column left of lo is the left side's infinite-beam band
    (`closure.infinite_inverse`), every column right of hi the right side's. With
    the exact discrete ends the short domain's factors are the full one's where
    they are used, and a column outside the window differs from the infinite beam
    only by the transition's reflection, which `green_path` checks at the window's
    edges (WINDOW_TOL).
    """

    lo: int
    hi: int
    start: int
    stop: int
    n_nodes: int

    @property
    def full(self) -> bool:
        return self.lo == 0 and self.hi == self.n_nodes - 1

    @property
    def nodes(self) -> int:
        """Nodes of the short domain the recursion runs on."""
        return max(self.stop - self.start + 1, 0)

    @property
    def columns(self) -> int:
        """Columns that need their own sine sums: the window and two sides."""
        return max(self.hi - self.lo + 1, 0) + 2


def homogeneous_extent(op: BeamOperator) -> tuple[int, int]:
    """(i_l, i_r): the nodes 0..i_l carry the left side's foundation, i_r..N the
    right side's (exactly, to 1e-12 relative); i_l = -1 / i_r = N + 1 if none."""
    out = []
    for (c, k), order in ((op.left, slice(None)), (op.right, slice(None, None, -1))):
        same = np.isclose(op.k[order], k, rtol=1e-12, atol=0.0) & np.isclose(
            op.c[order], c, rtol=1e-12, atol=0.0
        )
        run = op.n if same.all() else int(np.argmin(same))
        out.append(run)
    return out[0] - 1, op.n - out[1]


def window_for(op: BeamOperator, W: int, reach) -> Window:
    """The window of columns within `reach` [m] of the foundation's changes.

    A column left of it has its whole band (rows b - 2 .. b + W) at least the left
    reach before the first node that differs from the left side, one right of it
    lies the right reach after the last such node. reach: one distance, or
    (left, right).
    """
    r_l, r_r = (reach, reach) if np.isscalar(reach) else reach
    i_l, i_r = homogeneous_extent(op)
    last = op.n - 1
    if i_l >= last and i_r <= 0:  # homogeneous: no column needs the recursion
        return Window(lo=1, hi=0, start=0, stop=-1, n_nodes=op.n)
    # (a side whose foundation no node carries puts its change at that end)
    lo = max(0, i_l - W - int(np.ceil(r_l / op.h)))
    hi = min(last, i_r + int(np.ceil(r_r / op.h)))
    # the factors of rows <= hi + 2 do not depend on rows beyond hi + 4 (where the
    # short domain's right end closes), and the recursion starts at column hi + 1
    # from the right side's band (`_band_chunks`)
    return Window(
        lo=lo, hi=hi, start=max(0, lo - 2), stop=min(last, hi + 4), n_nodes=op.n
    )


def _band_chunks(
    op,
    grid,
    geom,
    W,
    size,
    plan,
    starts,
    stops,
    order,
    lags,
    Tg,
    Tt,
    timing,
    progress,
    window,
    more=(),
):
    """Accumulate the lag tables Tg, Tt (rows, window.columns) over the frequency
    chunks (see green_path): the window's columns, then the left and right sides.
    more: further (plan, starts, stops, order, lags, Tg, Tt) of other offsets
    between two paths, summed from the same band (W covers them all)."""
    sub = op.nodes(window.start, window.stop) if window.hi >= window.lo else None
    nwin = max(window.hi - window.lo + 1, 0)
    # One buffer per chunk size: the short domain's band with two spare columns;
    # the sides' bands go right after the window's last column (columns the
    # recursion does not write), so the window and the sides are one view.
    if sub is None:
        n_cols, first = 2, 0
    else:
        n_cols, first = sub.n + 2, window.lo - window.start
    side_col = first + nwin
    groups = ((plan, starts, stops, order, lags, Tg, Tt), *more)
    first_lags = [np.array([ms.min() for _, _, ms in g[0]]) for g in groups]
    item = np.dtype(BAND_DTYPE).itemsize
    pieces = _chunks_by_width(grid, groups, first_lags, W, n_cols * item, size)
    # one buffer for every chunk: each takes its own (columns, rows, F) view
    flat = np.empty(max(n_cols * (w + 3) * (sl.stop - sl.start) for sl, w in pieces))
    done = 0
    for sl, W_need in pieces:
        s = grid.s[sl]
        band = flat[: n_cols * (W_need + 3) * s.size].reshape(n_cols, W_need + 3, -1)
        # the offsets above the first two columns' (Z[-2, 0], Z[-1, 0], Z[-1, 1]),
        # which no recursion writes: outside the domain, nil
        band[0, :2] = 0.0
        band[1, 0] = 0.0
        t0 = time.perf_counter()
        # the sine kernels of every set, and the band rows they need in this chunk
        # (with a lag taper, the high frequencies only the short lags' rows)
        # (every set's lags are m dt, m = 0, 1, ...: the kernels of the longest
        # set's kept lags serve them all)
        kept = [grid.kept_lags(g[4], sl) for g in groups]
        longest = max(range(len(groups)), key=lambda i: kept[i])
        Kg_all, Kt_all = sine_kernels(grid, groups[longest][4][: kept[longest]], sl)
        kernels = []
        for (_, _, _, g_order, g_lags, _, _), lag0, g_kept in zip(
            groups, first_lags, kept, strict=True
        ):
            # the lags [0, kept) that keep some frequency of the chunk, in order
            K = np.zeros((2, len(g_lags), s.size))
            K[0, :g_kept], K[1, :g_kept] = Kg_all[:, :g_kept].T, Kt_all[:, :g_kept].T
            Kplan = K.reshape(-1, s.size)[g_order].astype(BAND_DTYPE, copy=False)
            kernels.append((Kplan, np.flatnonzero(lag0 < g_kept)))
        timing["band_rows"] = timing.get("band_rows", 0) + (W_need + 3) * s.size
        timing["band_rows_full"] = timing.get("band_rows_full", 0) + (W + 3) * s.size
        # the sides' infinite-beam bands, rows d + 2, d = -2..W: (W + 3, F) each
        offsets = np.arange(-2, W + 1)
        g_l, g_r = (infinite_inverse(offsets, lam, op.h) for lam in op.side_lam(s))
        if sub is not None:
            lu = SymmetricBandLU(*sub.diagonals(s))
            timing["factor"] += time.perf_counter() - t0
            t0 = time.perf_counter()
            if window.stop == op.n - 1:  # nothing beyond the domain: zeros
                p_stop = sub.n
                start = np.zeros((2, W + 1, s.size), dtype=complex)
            else:
                p_stop = window.hi + 1 - window.start
                start = np.broadcast_to(
                    g_r[2 : W_need + 3], (2, W_need + 1, s.size)
                ).copy()
            # rows d <= W_need of the band need no row beyond W_need (band_inverse_imag)
            in_blocks(
                band_inverse_imag,
                s.size,
                lu.l1,
                lu.l2,
                lu.u0,
                W_need,
                band,
                p_stop,
                start,
            )
        band[side_col] = g_l.imag[: W_need + 3]
        band[side_col + 1] = g_r.imag[: W_need + 3]
        ImE = band[first : side_col + 2]  # (window + 2 sides, W + 3, F), a view
        t1 = time.perf_counter()
        for (g_plan, g_starts, g_stops, _, _, g_Tg, g_Tt), (Kplan, active) in zip(
            groups, kernels, strict=True
        ):
            # one product per band row; the rows' table slices are disjoint, so
            # blocks of band rows run on several threads (BLAS releases the GIL)
            in_blocks(
                _sine_sums,
                len(active),
                [g_plan[i] for i in active],
                g_starts[active],
                g_stops[active],
                Kplan,
                ImE,
                g_Tg,
                g_Tt,
            )
        timing["band"] += t1 - t0
        timing["sine"] += time.perf_counter() - t1
        done += s.size
        if progress is not None:
            progress("green", done / grid.n)


def _sine_sums(plan, starts, stops, Kplan, ImE, Tg, Tt, lo, hi):
    """Tg, Tt rows of the band rows plan[lo:hi] += their sine sums over a chunk."""
    for i in range(lo, hi):
        e, a0, a1 = band_row(plan[i][0]), starts[i], stops[i]
        k = a1 - a0
        out = Kplan[2 * a0 : 2 * a1] @ ImE[:, e].T  # (2 k, columns)
        Tg[a0:a1] += out[:k]
        Tt[a0:a1] += out[k:]


def _edge_error(Tg, Tt, window: Window, rows, peaks=None) -> tuple[float, float]:
    """(left, right): largest difference, relative to the tables' peak, between a
    window's edge column and the side it borders (0 where the window reaches the
    end, and only the entries whose row b + d lies on the grid). rows: the offset
    d of each table row; peaks: (of Tg, of Tt) to measure against instead (a
    wheel's own path's, for the smaller tables between two wheels)."""
    nwin = window.hi - window.lo + 1
    err = [0.0, 0.0]
    on_grid = window.hi + rows <= window.n_nodes - 1
    for i, T in enumerate((Tg, Tt)):
        peak = np.max(np.abs(T)) if peaks is None else peaks[i]
        if peak == 0.0:
            continue
        if window.lo > 0:
            err[0] = max(err[0], np.max(np.abs(T[:, 0] - T[:, nwin])) / peak)
        if window.hi < window.n_nodes - 1 and on_grid.any():
            diff = np.abs(T[on_grid, nwin - 1] - T[on_grid, nwin + 1])
            err[1] = max(err[1], np.max(diff) / peak)
    return float(err[0]), float(err[1])


def green_path(
    op: BeamOperator,
    grid: FrequencyGrid,
    geom: PathGeometry,
    EI: float,
    progress=None,
    reach: float | None | str = "auto",
    tol: float | None = None,
    first_step: int = 0,
    info: dict | None = None,
):
    """Production G[n, m], Gt[n, m] (m per N s, and m/s per N s) for the march.

    Per chunk of frequencies: one batched LDL^T factorisation, the imaginary part of
    the inverse band (compiled Takahashi recursion), and for every band row one
    matrix product with the sine kernels of the lags that use it. progress(stage,
    fraction), if given, is called after every chunk.

    Translation invariance: with the exact discrete ends, a source column whose band
    lies `reach` [m] or more into a homogeneous side has the infinite beam's band
    (`closure.infinite_inverse`) but for the transition's reflection. Only the
    columns near the foundation's changes (`Window`) take the recursion, on a short
    domain around them, and their own sine sums; each side takes one. If an edge
    column of the window still differs from its side by more than WINDOW_TOL of the
    peak, that side's reach doubles and the stage runs again. reach: 'auto'
    (WINDOW_REACH),
    a distance [m], or None: every column exactly (the reference the window is
    tested against); tol: the edge tolerance (None: WINDOW_TOL). first_step:
    only the rows n >= first_step are gathered (the others stay zero; an
    extended domain's first rows are the shorter one's, `response`), if the
    tables were the shorter domain's (`reuse_tables`); info, if given, receives
    the first row gathered under 'first_step' (per call: LAST_TIMING is the
    last call's of any thread, for benchmarks only).
    """
    tables = _path_tables(op, grid, geom, EI, progress, reach, tol)
    # the first rows are another length's only if these tables are its own
    first_step = first_step if tables.timing.get("reused") else 0
    G, Gt = _gather(tables, op, geom, EI, first_step)
    if info is not None:
        info["first_step"] = first_step
    LAST_TIMING.clear()
    LAST_TIMING.update(tables.timing, first_step=first_step)
    return G, Gt


def _table_plan(geom: PathGeometry):
    """(D, plan, starts, stops, order, lags, row_offsets) of geom's lag tables:
    `_offset_plan`'s rows, the table rows [starts, stops) of each band row, the
    kernel rows in plan order (both kernels of a band row stacked: one product
    each), the lags [s], and the band offset |d| (d = e - 2) of every table row
    (the band's row of its entries, `band_row`)."""
    D, plan = _offset_plan(geom)
    sizes = np.array([len(ms) for _, _, ms in plan])
    stops = np.cumsum(sizes)
    starts = stops - sizes
    lags = np.arange(geom.n_lags + 1) * geom.dt
    M1 = geom.n_lags + 1
    order = np.concatenate([np.concatenate([ms, ms + M1]) for _, _, ms in plan])
    row_offsets = np.concatenate([np.full(len(ms), abs(e - 2)) for e, _, ms in plan])
    return D, plan, starts, stops, order, lags, row_offsets


def _chunks_by_width(grid, groups, first_lags, W, col_bytes, size):
    """[(slice of frequencies, band width W' they need)]: consecutive chunks of
    `size` frequencies where every frequency needs the whole width W, larger
    ones (up to 4 size) where the taper lets the high frequencies keep only the
    short lags' rows, each chunk's band buffer (col_bytes per row and frequency)
    within what `size` frequencies of the full width take."""
    budget = col_bytes * (W + 3) * size
    # W'(f) per frequency: the widest band row of a row whose first lag it keeps
    need = np.full(grid.n, 2)
    every = np.arange(grid.n)
    for (g_plan, _, _, _, g_lags, _, _), lag0 in zip(groups, first_lags, strict=True):
        rows = np.array([band_row(e) - 2 for e, _, _ in g_plan])
        widest = np.full(len(g_lags) + 1, 2)  # widest[k]: rows with first lag < k
        np.maximum.at(widest, lag0 + 1, rows)
        widest = np.maximum.accumulate(widest)
        need = np.maximum(need, widest[grid.kept_lags(g_lags, every)])
    need = np.minimum(need, W)
    out, a = [], 0
    while a < grid.n:
        w = int(need[a])  # the widest of the chunk (W' falls with f)
        b = min(grid.n, a + max(size, min(4 * size, budget // (col_bytes * (w + 3)))))
        out.append((slice(a, b), w))
        a = b
    return out


def _chunk_size(grid, W: int, window: Window) -> int:
    """Frequencies per batched factorisation: the band buffer bounded to about
    CHUNK_BYTES, at least MIN_CHUNK, in equal chunks (one reusable buffer)."""
    n_sub = window.nodes
    item = np.dtype(BAND_DTYPE).itemsize
    per_freq = item * (W + 3) * (n_sub + 2) + 16 * 12 * max(n_sub, 1)
    size = int(max(MIN_CHUNK, min(grid.n, CHUNK_BYTES // per_freq)))
    n_chunks = -(-grid.n // size)
    return -(-grid.n // n_chunks)


def _path_tables(op, grid, geom, EI, progress=None, reach="auto", tol=None, peaks=None):
    """The lag tables of `green_path` for geom's offset (band, window, sine sums);
    peaks: what the window's edge check measures against (`_edge_error`)."""
    reach = WINDOW_REACH if reach == "auto" else reach
    if reach is not None:
        reach = (float(reach), float(reach))  # (left, right), grown per side
    tol = WINDOW_TOL if tol is None else float(tol)
    W = max(geom.width, 2)
    nb = op.n
    timing = {"factor": 0.0, "band": 0.0, "sine": 0.0, "passes": 0}
    # lag tables in plan order: rows [start_e, stop_e) belong to band row e
    D, plan, starts, stops, order, lags, row_offsets = _table_plan(geom)
    memo = reused("tables")
    key = None if memo is None else _tables_key(op, grid, geom, W, reach, tol, EI)
    stored = memo.get(key) if key is not None else None
    if stored is not None and stored[2].stop < nb - 1:
        Tg, Tt, window, reach, info = stored
        window = Window(window.lo, window.hi, window.start, window.stop, nb)
        timing.update(info, reused=True)  # nothing computed but the gather
    while stored is None:
        if reach is None:
            window = Window(lo=0, hi=nb - 1, start=0, stop=nb - 1, n_nodes=nb)
        else:
            window = window_for(op, W, reach)
        size = _chunk_size(grid, W, window)
        Tg = np.zeros((int(stops[-1]), window.columns))
        Tt = np.zeros_like(Tg)
        timing["passes"] += 1
        # Many small products: one BLAS thread is as fast, and idle BLAS threads
        # spinning between calls would halve the speed of the compiled recursion.
        with one_blas_thread():
            _band_chunks(
                op,
                grid,
                geom,
                W,
                size,
                plan,
                starts,
                stops,
                order,
                lags,
                Tg,
                Tt,
                timing,
                progress,
                window,
            )
        if reach is None or window.full or window.hi < window.lo:
            break
        edge = _edge_error(Tg, Tt, window, row_offsets, peaks)
        timing.setdefault("edge_errors", []).append(max(edge))
        if max(edge) <= tol:
            break
        reach = tuple(
            r * 2.0 if e > tol else r for r, e in zip(reach, edge, strict=True)
        )
    if stored is None:
        timing.update(
            window_lo=window.lo,
            window_hi=window.hi,
            window_nodes=window.nodes,
            reach=reach,
        )
        # kept for a longer domain only if nothing in them saw this one's end:
        # the window closes before it and every row of its right edge is on it
        ends_inside = window.stop < nb - 1 and (
            window.hi + int(row_offsets.max()) <= nb - 1
        )
        if key is not None and ends_inside and not window.full:
            memo.clear()
            info = {k: timing[k] for k in ("window_lo", "window_hi", "window_nodes")}
            memo[key] = (Tg, Tt, window, reach, dict(info, reach=reach))
    return _Tables(Tg, Tt, window, plan, starts, D, timing)


@dataclass
class _Tables:
    """The lag tables of one observer-source offset and how to read them."""

    Tg: np.ndarray
    Tt: np.ndarray
    window: Window
    plan: list
    starts: np.ndarray
    D: np.ndarray
    timing: dict


def _gather(tables: _Tables, op, geom: PathGeometry, EI: float, first_step: int = 0):
    """G, Gt along geom's paths from its offset's tables (`kernels.gather_path`),
    the rows from first_step on (the others zero)."""
    # the gather reads the tables as accumulated: the row of each (j, m) and the
    # column of each grid node (the left side, the window's own, the right side)
    nb, window, timing = op.n, tables.window, tables.timing
    rows = np.empty((6, geom.n_lags + 1), dtype=np.int64)
    for (_, js, ms), a0 in zip(tables.plan, tables.starts, strict=True):
        rows[js, ms] = a0 + np.arange(len(ms))
    nwin = max(window.hi - window.lo + 1, 0)
    cols = np.full(nb, nwin, dtype=np.int64)
    cols[window.lo : window.lo + nwin] = np.arange(nwin)
    cols[window.lo + nwin :] = nwin + 1
    t0 = time.perf_counter()
    # np.zeros, not zeros_like: fresh zeroed pages from the system, not a fill
    G = np.zeros((geom.n_steps + 1, geom.n_lags + 1))
    Gt = np.zeros((geom.n_steps + 1, geom.n_lags + 1))
    shifts = (float(geom.x_shift), float(geom.xi_shift))
    args = (tables.Tg, tables.Tt, rows, cols, tables.D, geom.delta, *shifts)
    args += (geom.n_lags, nb, 1.0 / (EI * op.h))
    n0 = int(first_step)
    in_blocks(_gather_rows, geom.n_steps + 1 - n0, n0, *args, G, Gt)
    timing["gather"] = timing.get("gather", 0.0) + time.perf_counter() - t0
    return G, Gt


def _gather_rows(n0, *args):
    """`kernels.gather_path` for the steps n0 + lo .. n0 + hi - 1 (`in_blocks`
    passes lo, hi last)."""
    *args, lo, hi = args
    gather_path(*args, n0 + lo, n0 + hi)


def green_paths(op, grid, geoms, EI: float, progress=None):
    """`green_path` for several pairs of paths (the wheels of one vehicle): the
    geometries with the same offset between observer and source (x_shift -
    xi_shift; every wheel on its own path has 0) share one set of lag tables,
    and all the sets are summed from one band of A^-1 (its width the widest
    offset's); each geometry takes only its own gather. The window of exact
    columns is checked for every set, the sets between two wheels against a
    wheel's own tables' peaks (theirs are smaller, and the contact force sees
    the sum). Returns [(G, Gt), ...] in the order of geoms; progress('green',
    fraction) as for one path."""
    groups: dict[float, list[int]] = {}
    for i, g in enumerate(geoms):
        groups.setdefault(float(g.x_shift - g.xi_shift), []).append(i)
    order = sorted(groups, key=lambda d: d != 0.0)  # a wheel's own path first
    reps = [geoms[groups[d][0]] for d in order]
    W = max(max(g.width for g in reps), 2)
    plans = [_table_plan(g) for g in reps]
    reach = (WINDOW_REACH, WINDOW_REACH)
    timing = {"factor": 0.0, "band": 0.0, "sine": 0.0, "passes": 0}
    while True:
        window = window_for(op, W, reach)
        size = _chunk_size(grid, W, window)
        tables = []
        for *_, stops, _, _, _ in plans:
            Tg = np.zeros((int(stops[-1]), window.columns))
            tables.append((Tg, np.zeros_like(Tg)))
        timing["passes"] += 1
        groups_args = [
            (plan, starts, stops, korder, lags, Tg, Tt)
            for (_, plan, starts, stops, korder, lags, _), (Tg, Tt) in zip(
                plans, tables, strict=True
            )
        ]
        with one_blas_thread():
            _band_chunks(
                op,
                grid,
                reps[0],
                W,
                size,
                *groups_args[0],
                timing,
                progress,
                window,
                more=groups_args[1:],
            )
        if window.full or window.hi < window.lo:
            break
        Tg0, Tt0 = tables[0]
        peaks = (np.max(np.abs(Tg0)), np.max(np.abs(Tt0)))
        edge = [0.0, 0.0]
        for (Tg, Tt), (*_, offs) in zip(tables, plans, strict=True):
            e = _edge_error(Tg, Tt, window, offs, peaks)
            edge = [max(a, b) for a, b in zip(edge, e, strict=True)]
        timing.setdefault("edge_errors", []).append(max(edge))
        if max(edge) <= WINDOW_TOL:
            break
        reach = tuple(
            r * 2.0 if e > WINDOW_TOL else r for r, e in zip(reach, edge, strict=True)
        )
    timing.update(window_lo=window.lo, window_hi=window.hi, window_nodes=window.nodes)
    out: list = [None] * len(geoms)
    for d, (Tg, Tt), (D, plan, starts, *_rest) in zip(
        order, tables, plans, strict=True
    ):
        t = _Tables(Tg, Tt, window, plan, starts, D, timing)
        for i in groups[d]:
            out[i] = _gather(t, op, geoms[i], EI)
    LAST_TIMING.clear()
    LAST_TIMING.update(timing)
    return out


def green_path_reference(
    op: BeamOperator, grid: FrequencyGrid, geom: PathGeometry, EI: float
):
    """Plain Eqs. (26)-(28): a scipy banded solve per source node and frequency.

    Returns the same (G, Gt) as `green_path`; slow, used as the test oracle and by
    the benchmark.
    """
    nb, h = op.n, op.h
    last = nb - 1
    a, b, w, m, al, be = geom.corners()
    ca, cb = 0.5 * al * (1 - al), 0.5 * be * (1 - be)
    lags = np.arange(geom.n_lags + 1) * geom.dt
    G = np.zeros(a.shape[1:])
    Gt = np.zeros(a.shape[1:])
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
        # curvature-corrected bilinear interpolation (as `kernels.gather_path`)
        gi = np.zeros(a.shape[1:])
        for c in range(4):
            ac, bc = a[c], b[c]
            val = im[ac, bc]
            ap, am = np.minimum(ac + 1, last), np.maximum(ac - 1, 0)
            bp, bm = np.minimum(bc + 1, last), np.maximum(bc - 1, 0)
            cx = np.where((ac > 0) & (ac < last), ca, 0.0)
            cxi = np.where((bc > 0) & (bc < last), cb, 0.0)
            corr = cx * (im[ap, bc] - 2 * val + im[am, bc])
            corr += cxi * (im[ac, bp] - 2 * val + im[ac, bm])
            gi += w[c] * (val - corr)
        om, sig = grid.omega[f], grid.sigma
        amp = grid.weights[f] * np.exp(sig * lags)
        kern = amp * np.sin(om * lags)
        kern_t = sig * kern + om * amp * np.cos(om * lags)
        G += gi * kern[m]
        Gt += gi * kern_t[m]
    return G, Gt


@dataclass(frozen=True)
class SingularRate:
    """Short-time model of the rate dg/dt along the path and its exact quadrature.

    At small lags the source and the observer are close (v tau << sqrt(a tau),
    a = sqrt(EI/rho)) and the foundation has not acted yet, so the impulse response of
    the free Euler-Bernoulli beam at its source, g ~ c sqrt(tau) with
    c = 1/(rho sqrt(2 pi a)), holds: dg/dt ~ c/(2 sqrt(tau)) is integrably singular
    and the truncated sine inversion followed by linear-in-step quadrature misses
    part of it (an error ~ sqrt(dt)). The model G_s = c sqrt(tau) e^{-b tau}, with
    Laplace transform c (sqrt(pi)/2) (s + b)^{-3/2}, is removed from the numerical
    rate with the same inversion and added back with exact product-integration
    weights of its derivative against the hat functions of Q.
    """

    numeric: np.ndarray  # (M + 1,) band-limited dG_s/dt at the lags, as Gt sees it
    w_right: (
        np.ndarray
    )  # (M + 2,) int over [m dt, (m+1) dt] of dG_s/dt (1 - (t-m dt)/dt)
    w_left: np.ndarray  # (M + 2,) int over [(m-1) dt, m dt] of dG_s/dt (t-(m-1) dt)/dt

    @classmethod
    def build(cls, EI, rho_bar, grid: FrequencyGrid, dt, n_lags):
        from scipy.integrate import quad

        a = np.sqrt(EI / rho_bar)
        c = 1.0 / (rho_bar * np.sqrt(2 * np.pi * a))
        b = 5.0 / (n_lags * dt)
        lags = np.arange(n_lags + 1) * dt
        gs_hat = c * (np.sqrt(np.pi) / 2) * (grid.s + b) ** -1.5
        numeric = np.zeros(n_lags + 1)
        for sl in chunks(grid.n, 64):  # only the lags the taper keeps
            kept = grid.kept_lags(lags, sl)
            _, Kt = sine_kernels(grid, lags[:kept], sl)
            numeric[:kept] += gs_hat[sl].imag @ Kt

        def rate_times_sqrt(t):  # dG_s/dt * sqrt(t), smooth
            return c * np.exp(-b * t) * (0.5 - b * t)

        xg, wg = np.polynomial.legendre.leggauss(12)
        w_right = np.zeros(n_lags + 2)
        w_left = np.zeros(n_lags + 2)
        # the first step's integrals carry the 1/sqrt(t) singularity (quad's
        # algebraic weight); every other is smooth (12-point Gauss, all at once)
        w_right[0] = quad(
            lambda t: rate_times_sqrt(t) * (1 - t / dt),
            0,
            dt,
            weight="alg",
            wvar=(-0.5, 0.0),
        )[0]
        w_left[1] = quad(
            lambda t: rate_times_sqrt(t) * (t / dt),
            0,
            dt,
            weight="alg",
            wvar=(-0.5, 0.0),
        )[0]
        u = 0.5 * (xg + 1)  # the Gauss points on [0, 1]
        m = np.arange(1, n_lags + 2)[:, None]  # [m dt, (m + 1) dt], m >= 1
        t = (m + u[None, :]) * dt
        w_right[1:] = 0.5 * dt * ((rate_times_sqrt(t) / np.sqrt(t) * (1 - u)) @ wg)
        t = t[1:] - dt  # [(m - 1) dt, m dt], m >= 2
        w_left[2:] = 0.5 * dt * ((rate_times_sqrt(t) / np.sqrt(t) * u) @ wg)
        return cls(numeric=numeric, w_right=w_right, w_left=w_left)

    def coefficients(self, C_regular: np.ndarray, n0: int = 0) -> np.ndarray:
        """Quadrature weights of the rate: regular part plus exact singular part
        (added to C_regular in place, which is returned); its rows are the steps
        n0, n0 + 1, ..."""
        C = C_regular  # in place (the caller's regular part is not kept)
        nt, M2 = C.shape
        full = self.w_left[:M2] + self.w_right[:M2]
        steps = np.arange(n0, n0 + nt)
        n = steps[:, None]
        m = np.arange(M2)[None, :]
        np.add(C, full[None, :], out=C, where=m < n)
        C[:, 0] += np.where(steps > 0, self.w_right[0] - full[0], 0.0)
        ends = np.arange(max(1, n0), min(n0 + nt, M2))
        C[ends - n0, ends] += self.w_left[ends]
        return C

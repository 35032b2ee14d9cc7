"""Compiled inner loops (numba) of the Green's function and the contact march.

These loops are sequential recurrences (the Takahashi recursion of the inverse band,
the step-by-step Hertz solve) that numpy cannot vectorise without Python-level loops
over ~10^5-10^6 short operations; numba compiles them once (cached on disk) and runs
them 10-50 times faster. Each kernel has a plain numpy/scipy twin used as test oracle
(`operator.SymmetricBandLU.inverse_band`, `green.green_path_reference`,
`contact.march_python`).
"""

from __future__ import annotations

import os
import tempfile

if "NUMBA_CACHE_DIR" not in os.environ:  # the install dir may be read-only
    os.environ["NUMBA_CACHE_DIR"] = os.path.join(
        tempfile.gettempdir(),
        f"transzone-numba-{os.getuid() if hasattr(os, 'getuid') else 0}",
    )

import functools  # noqa: E402
from concurrent.futures import ThreadPoolExecutor  # noqa: E402

import numba  # noqa: E402
import numpy as np  # noqa: E402


def threads() -> int:
    """Threads a kernel call may use: numba's setting for the calling thread
    (`numba.set_num_threads`, which the sweeps' workers set; never more than
    numba.config.NUMBA_NUM_THREADS)."""
    return max(1, int(numba.get_num_threads()))


# numba launches its threading layer (a dlopen) at the first get_num_threads:
# here, at import, not in two solving threads at once (see `green._BLAS`)
numba.get_num_threads()


@functools.cache
def _pool() -> ThreadPoolExecutor:
    """The helper threads of `in_blocks` (the calling thread is the last one)."""
    n = max(1, int(numba.config.NUMBA_NUM_THREADS) - 1)
    return ThreadPoolExecutor(max_workers=n, thread_name_prefix="transzone")


def in_blocks(kernel, total: int, *args) -> None:
    """kernel(*args, lo, hi) over 0..total split into `threads()` blocks, at once.

    The kernels are plain compiled loops (no numba `parallel`): they release the
    GIL, so Python threads run them truly in parallel, each on its own block, and
    never wait for each other. That compiles in a fraction of the time of numba's
    parallel loops (the first solve of a fresh install compiles every kernel) and
    needs no thread-safe threading layer: any number of sessions may call at once.
    """
    n = max(1, min(int(total), threads()))
    size = -(-int(total) // n)
    bounds = [(i * size, min(int(total), (i + 1) * size)) for i in range(n)]
    futures = [_pool().submit(kernel, *args, lo, hi) for lo, hi in bounds[1:]]
    try:
        kernel(*args, *bounds[0])  # the calling thread takes the first block
    finally:
        for fut in futures:
            fut.result()


@numba.njit(cache=True, nogil=True)
def band_inverse_imag(l1, l2, u0, W, out, p_stop, start, f0, f1):
    """Im Z[p + d, p], d = -2..W, of Z = A^{-1} for A = L D L^T (see
    `SymmetricBandLU.inverse_band`), for the frequencies f0..f1-1 (last axis).

    l1, l2: (n + 2, F) sub-diagonals of L (zero-padded); u0: (n, F) pivots;
    out: (n, W + 3, F) float64, filled with out[p, d + 2, f] = Im Z_f[p + d, p]
    (each column's band one contiguous block: written in order, about twice as
    fast as the offsets outermost).
    The recursion runs over the columns p from right to left keeping three columns,
    as separate real and imaginary arrays, and the innermost loop (over the
    frequencies) has no branch, so that it vectorises (about twice as fast as
    complex arrays). The frequencies are independent: `in_blocks` runs blocks of
    them on several threads.

    p_stop: the recursion starts at column p_stop - 1 (n for the whole matrix).
    start: (2, W + 1, F) complex, Z[p + d, p] (d = 0..W) of the columns p_stop and
    p_stop + 1, the recursion's start values (zeros for p_stop = n: nothing lies
    beyond the matrix). Entries of out in columns >= p_stop are not written.
    """
    if f1 <= f0:
        return out
    nf = f1 - f0
    zr = np.zeros((3, W + 1, nf))  # Z[p + d, p] of the columns p, p+1, p+2
    zi = np.zeros((3, W + 1, nf))
    ar = np.empty(nf)
    ai = np.empty(nf)
    br = np.empty(nf)
    bi = np.empty(nf)
    for c in range(2):
        for d in range(W + 1):
            for k in range(nf):
                zr[(p_stop + c) % 3, d, k] = start[c, d, f0 + k].real
                zi[(p_stop + c) % 3, d, k] = start[c, d, f0 + k].imag
    for p in range(p_stop - 1, -1, -1):
        cur = p % 3
        nx1 = (p + 1) % 3
        nx2 = (p + 2) % 3
        for k in range(nf):
            a = l1[p + 1, f0 + k]
            b = l2[p + 2, f0 + k]
            ar[k] = a.real
            ai[k] = a.imag
            br[k] = b.real
            bi[k] = b.imag
        for d in range(1, W + 1):
            # Z[p + d, p] = -(l1 Z[p + d, p + 1] + l2 Z[p + d, p + 2]), where
            # Z[p + 1, p + 2] = Z[p + 2, p + 1] (d = 1, the symmetry)
            c2 = nx1 if d == 1 else nx2
            e2 = 1 if d == 1 else d - 2
            for k in range(nf):
                xr = zr[nx1, d - 1, k]
                xi = zi[nx1, d - 1, k]
                yr = zr[c2, e2, k]
                yi = zi[c2, e2, k]
                zr[cur, d, k] = -(ar[k] * xr - ai[k] * xi + br[k] * yr - bi[k] * yi)
                zim = -(ar[k] * xi + ai[k] * xr + br[k] * yi + bi[k] * yr)
                zi[cur, d, k] = zim
                out[p, d + 2, f0 + k] = zim
        for k in range(nf):
            u = 1.0 / u0[p, f0 + k]
            r1, i1 = zr[cur, 1, k], zi[cur, 1, k]
            r2, i2 = zr[cur, 2, k], zi[cur, 2, k]
            zr[cur, 0, k] = (
                u.real - (ar[k] * r1 - ai[k] * i1) - (br[k] * r2 - bi[k] * i2)
            )
            z0i = u.imag - (ar[k] * i1 + ai[k] * r1) - (br[k] * i2 + bi[k] * r2)
            zi[cur, 0, k] = z0i
            out[p, 2, f0 + k] = z0i
        if p + 1 < p_stop:
            for k in range(nf):
                out[p + 1, 1, f0 + k] = zi[cur, 1, k]
        if p + 2 < p_stop:
            for k in range(nf):
                out[p + 2, 0, f0 + k] = zi[cur, 2, k]
    return out


@numba.njit(cache=True, nogil=True, inline="always")
def _table_entry(T, rows, cols, D, p, q, m, j):
    """T's entry for observer node p, source node q at lag m, from offset row j
    (d = p - q = D[m] + j - 2): per source column for d >= -2, per observer
    column below (the band's symmetric half, `green._offset_plan`)."""
    k = cols[q] if p - q >= -2 else cols[p]
    return T[rows[j, m], k]


GATHER_STEPS = 64  # steps per block of `gather_path`: its G, Gt rows stay in cache


@numba.njit(cache=True, nogil=True)
def gather_path(
    Tg,
    Tt,
    rows,
    cols,
    D,
    delta,
    x_shift,
    xi_shift,
    n_lags,
    n_nodes,
    scale,
    G,
    Gt,
    n0,
    n1,
):
    """G[n, m] and Gt[n, m] (steps n0..n1-1) by curvature-corrected bilinear
    interpolation of the lag tables; G, Gt: (n_steps + 1, n_lags + 1), written in
    place.

    Tg[rows[j, m], cols[b]] = sum_f kernel[f, m] Im Z_f[b + D[m] - 2 + j, b]
    (j = 0..5; Tt the same with the rate's kernel): the tables as `green_path`
    accumulates them, one row per (j, m), one column per distinct source column
    (cols maps every grid node to its column; for an offset below -2 the
    column is the observer's, `_table_entry`). The corners of (x, xi) =
    (n delta + x_shift, (n - m) delta + xi_shift) in node units. Linear
    interpolation alone is off by alpha (1 - alpha) h^2 w''/2 between nodes, a
    ripple at the node-passing frequency v/h that the stiff Hertz spring turns into
    a spurious contact-force oscillation; subtracting the interpolated nodal second
    differences (in x and in xi, by reciprocity a displacement field too) makes the
    interpolation O(h^3) at the source kink and O(h^4) elsewhere.
    """
    last = n_nodes - 1
    # Blocks of GATHER_STEPS steps, the lags outermost within a block: along one
    # lag the steps read the same six table rows at consecutive columns, where
    # the steps outermost read a different row for every lag (Fig. 6 at L = 50
    # m: 0.24 -> 0.10-0.16 s; each entry is computed as before: bit for bit).
    for nb0 in range(n0, n1, GATHER_STEPS):
        nb1 = min(nb0 + GATHER_STEPS, n1)
        for m in range(min(nb1 - 1, n_lags) + 1):
            for n in range(max(nb0, m), nb1):
                x = min(max(n * delta + x_shift, 0.0), last * 1.0)
                a0 = min(int(np.floor(x)), last - 1)
                al = x - a0
                ca = 0.5 * al * (1.0 - al)
                xi = min(max((n - m) * delta + xi_shift, 0.0), last * 1.0)
                b0 = min(int(np.floor(xi)), last - 1)
                be = xi - b0
                cb = 0.5 * be * (1.0 - be)
                g = 0.0
                gt = 0.0
                for c in range(4):
                    a = a0 + (c & 1)
                    b = b0 + (c >> 1)
                    wa = al if (c & 1) else 1.0 - al
                    wb = be if (c >> 1) else 1.0 - be
                    j = a - b - D[m] + 2
                    j = min(max(j, 1), 4)
                    val = _table_entry(Tg, rows, cols, D, a, b, m, j)
                    valt = _table_entry(Tt, rows, cols, D, a, b, m, j)
                    corr = 0.0
                    corrt = 0.0
                    if 0 < a < last:  # second difference in x: rows a -/+ 1
                        up = _table_entry(Tg, rows, cols, D, a + 1, b, m, j + 1)
                        dn = _table_entry(Tg, rows, cols, D, a - 1, b, m, j - 1)
                        corr += ca * (up - 2.0 * val + dn)
                        up = _table_entry(Tt, rows, cols, D, a + 1, b, m, j + 1)
                        dn = _table_entry(Tt, rows, cols, D, a - 1, b, m, j - 1)
                        corrt += ca * (up - 2.0 * valt + dn)
                    if 0 < b < last:  # in xi: Z[a, b -/+ 1], offsets d +/- 1
                        lo = _table_entry(Tg, rows, cols, D, a, b - 1, m, j + 1)
                        hi = _table_entry(Tg, rows, cols, D, a, b + 1, m, j - 1)
                        corr += cb * (lo - 2.0 * val + hi)
                        lo = _table_entry(Tt, rows, cols, D, a, b - 1, m, j + 1)
                        hi = _table_entry(Tt, rows, cols, D, a, b + 1, m, j - 1)
                        corrt += cb * (lo - 2.0 * valt + hi)
                    g += wa * wb * (val - corr)
                    gt += wa * wb * (valt - corrt)
                G[n, m] = scale * g
                Gt[n, m] = scale * gt
    return G


@numba.njit(cache=True, nogil=True)
def hertz_force(R0, beta, C_H, rtol, maxiter):
    """(Q [N], Newton iterations) of one step's Hertz law z + beta C_H z^1.5 = R0,
    Q = C_H z^1.5 (module docstring of `contact`): 0 for R0 <= 0 (no contact),
    else Newton's method from the upper bound min(R0, (R0/(beta C_H))^(2/3)),
    monotone because the left side is increasing and convex in z."""
    if R0 <= 0.0:
        return 0.0, 0
    bc = beta * C_H
    z = min(R0, (R0 / bc) ** (2.0 / 3.0))
    its = 0
    for _ in range(maxiter):
        sq = z**0.5
        f = z + bc * z * sq - R0
        dz = f / (1.0 + 1.5 * bc * sq)
        z -= dz
        its += 1
        if abs(dz) <= rtol * z:
            break
    return C_H * z**1.5, its


# Compiled eagerly (an explicit signature): the kernel is loaded from numba's disk
# cache when this module is imported (~0.5-0.9 s once per process, numba's own
# start-up), not inside the first solve. A new wheel on a cached track runs
# nothing but this kernel, so its solve time is then the march's (milliseconds)
# and not numba's start-up. The arguments are what `contact.march` passes.
_F1 = "float64[::1]"
MARCH_SIGNATURE = (
    f"int64(float64[:, ::1], {_F1}, {_F1}, float64, float64, float64, float64, "
    f"{_F1}, {_F1}, {_F1}, {_F1}, int64, int64, float64, int64)"
)


@numba.njit(MARCH_SIGNATURE, cache=True, nogil=True)
def march_steps(C, w_ic, r, dt, M, Q0, C_H, Q, w, u, ud, n0, n1, rtol, maxiter):
    """Steps n0 .. n1 - 1 (n0 >= 1) of the Hertz solve of `contact.march`, in place
    on the state arrays Q, w, u, ud (filled up to n0 - 1); r [m] the rail top's
    elevation under the wheel per step (zeros: the straight rail, bit for bit);
    returns the number of Newton iterations. Same arithmetic as
    `contact.march_python`."""
    M2 = C.shape[1]
    kmass = dt * dt / (6.0 * M)
    its = 0
    for n in range(n0, n1):
        mm = min(n, M2 - 1)
        hist = 0.0
        for m in range(1, mm + 1):
            hist += C[n, m] * Q[n - m]
        w_pred = w_ic[n] - hist
        u_pred = u[n - 1] + dt * ud[n - 1] + dt * dt / M * (Q[n - 1] / 3.0 - Q0 / 2.0)
        q, k = hertz_force(w_pred - u_pred + r[n], C[n, 0] + kmass, C_H, rtol, maxiter)
        its += k
        Q[n] = q
        w[n] = w_pred - C[n, 0] * q
        u[n] = u_pred + kmass * q
        ud[n] = ud[n - 1] + dt / M * ((Q[n - 1] + q) / 2.0 - Q0)
    return its


@numba.njit(cache=True, nogil=True)
def march_sprung_steps(
    C, w_ic, r, Phi, g0, g1, Q0, C_H, Q, w, X, n0, n1, rtol, maxiter
):
    """Steps n0 .. n1 - 1 (n0 >= 1) of `contact.march_sprung`, in place on Q, w
    and the vehicle's states X (nt, 2 n_dof), filled up to n0 - 1 (r as in
    `march_steps`); returns the
    number of Newton iterations. The wheel is X[:, 0]; per step the vehicle
    moves as X[n] = Phi X[n-1] + g0 (Q[n-1] - Q0) + g1 (Q[n] - Q0)
    (`suspension.Suspension.step`), and the Hertz solve is `march_steps`' with
    the wheel's compliance within the step g1[0] in place of dt^2/(6 M)."""
    M2 = C.shape[1]
    ns = X.shape[1]
    kwheel = g1[0]
    xs = np.empty(ns)
    its = 0
    for n in range(n0, n1):
        mm = min(n, M2 - 1)
        hist = 0.0
        for m in range(1, mm + 1):
            hist += C[n, m] * Q[n - m]
        w_pred = w_ic[n] - hist
        f_prev = Q[n - 1] - Q0
        for i in range(ns):
            acc = g0[i] * f_prev - g1[i] * Q0
            for j in range(ns):
                acc += Phi[i, j] * X[n - 1, j]
            xs[i] = acc
        q, k = hertz_force(w_pred - xs[0] + r[n], C[n, 0] + kwheel, C_H, rtol, maxiter)
        its += k
        Q[n] = q
        w[n] = w_pred - C[n, 0] * q
        for i in range(ns):
            X[n, i] = xs[i] + g1[i] * q
    return its


@numba.njit(cache=True, nogil=True)
def march_wheels_steps(
    Cs,
    widths,
    obs,
    src,
    pidx,
    w_ic,
    rail,
    Phi,
    G0,
    G1,
    Q0,
    contacts,
    C_H,
    Q,
    w,
    X,
    n0,
    n1,
    rtol,
    maxiter,
    max_sweeps,
):
    """Steps n0 .. n1 - 1 (n0 >= 1) of `contact.march_wheels`, in place on Q, w
    (wheels, nt) and X (nt, 2 n_dof); rail (wheels, nt) [m] the rail top under
    each wheel (as in `march_steps`); returns (Newton iterations, largest number
    of sweeps). Cs (pairs, nt, M + 2): the weights of pair p, wheel obs[p]
    under wheel src[p]'s force, zero from widths[p] on; pidx[i, j] its index
    (-1: not coupled). Per
    step the wheels' Hertz laws are coupled only through the in-step weights
    (the beam's C_ij[n, 0], the vehicle's G1): a Gauss-Seidel sweep over the
    wheels solves each one's scalar law (`hertz_force`) with the others' forces
    held, until no force changes by more than rtol of the largest dead load."""
    J = Q.shape[0]
    P = Cs.shape[0]
    M2 = Cs.shape[2]
    ns = X.shape[1]
    xs = np.empty(ns)
    hist = np.empty(J)
    R0 = np.empty(J)
    q = np.empty(J)
    q0max = 0.0
    for i in range(J):
        q0max = max(q0max, abs(Q0[i]))
    its = 0
    sweeps_max = 0
    for n in range(n0, n1):
        mm = min(n, M2 - 1)
        for i in range(J):
            hist[i] = 0.0
        for p in range(P):
            acc = 0.0
            j = src[p]
            for m in range(1, min(mm, widths[p] - 1) + 1):
                acc += Cs[p, n, m] * Q[j, n - m]
            hist[obs[p]] += acc
        for i in range(ns):
            acc = 0.0
            for k in range(ns):
                acc += Phi[i, k] * X[n - 1, k]
            for j in range(J):
                acc += G0[i, j] * (Q[j, n - 1] - Q0[j]) - G1[i, j] * Q0[j]
            xs[i] = acc
        for i in range(J):
            R0[i] = w_ic[i, n] - hist[i] - xs[contacts[i]] + rail[i, n]
            q[i] = 0.0
        sweeps = 0
        for _ in range(max_sweeps):
            sweeps += 1
            change = 0.0
            for i in range(J):
                r = R0[i]
                beta = G1[contacts[i], i]
                for j in range(J):
                    b_ij = G1[contacts[i], j]
                    if pidx[i, j] >= 0:
                        b_ij += Cs[pidx[i, j], n, 0]
                    if j == i:
                        beta = b_ij
                    else:
                        r -= b_ij * q[j]
                qi, k = hertz_force(r, beta, C_H, rtol, maxiter)
                its += k
                change = max(change, abs(qi - q[i]))
                q[i] = qi
            if change <= rtol * q0max:
                break
        sweeps_max = max(sweeps_max, sweeps)
        for i in range(J):
            Q[i, n] = q[i]
            acc = 0.0
            for j in range(J):
                if pidx[i, j] >= 0:
                    acc += Cs[pidx[i, j], n, 0] * q[j]
            w[i, n] = w_ic[i, n] - hist[i] - acc
        for i in range(ns):
            acc = xs[i]
            for j in range(J):
                acc += G1[i, j] * q[j]
            X[n, i] = acc
    return its, sweeps_max


@numba.njit(cache=True, nogil=True)
def band_factor(d2, d1, d0, l1, l2, u0, u1, f0, f1):
    """L D L^T-type factorisation of `operator.SymmetricBandLU` for the frequencies
    f0..f1-1 (columns of the (n, F) diagonal arrays); fills l1, l2, u0, u1. The
    rows run in order, the frequencies innermost (contiguous)."""
    n = d0.shape[0]
    for i in range(n):
        for f in range(f0, f1):
            acc = d0[i, f]
            if i >= 2:
                l2[i, f] = d2[i - 2, f] / u0[i - 2, f]
                acc -= l2[i, f] * d2[i - 2, f]
            if i >= 1:
                t = d1[i - 1, f]
                if i >= 2:
                    t -= l2[i, f] * u1[i - 2, f]
                l1[i, f] = t / u0[i - 1, f]
                acc -= l1[i, f] * u1[i - 1, f]
            u0[i, f] = acc
            u1[i, f] = d1[i, f] - l1[i, f] * d2[i - 1, f] if i >= 1 else d1[i, f]


@numba.njit(cache=True, nogil=True)
def band_solve(l1, l2, u0, u1, u2, b, x, f0, f1):
    """Forward and back substitution of `SymmetricBandLU.solve` into x, for the
    frequencies f0..f1-1 (x holds the forward pass's y first)."""
    n = u0.shape[0]
    for f in range(f0, f1):
        x[0, f] = b[0, f]
        x[1, f] = b[1, f] - l1[1, f] * x[0, f]
    for i in range(2, n):
        for f in range(f0, f1):
            x[i, f] = b[i, f] - l1[i, f] * x[i - 1, f] - l2[i, f] * x[i - 2, f]
    for f in range(f0, f1):
        x[n - 1, f] = x[n - 1, f] / u0[n - 1, f]
        x[n - 2, f] = (x[n - 2, f] - u1[n - 2, f] * x[n - 1, f]) / u0[n - 2, f]
    for i in range(n - 3, -1, -1):
        for f in range(f0, f1):
            r = x[i, f] - u1[i, f] * x[i + 1, f] - u2[i, f] * x[i + 2, f]
            x[i, f] = r / u0[i, f]


@numba.njit(cache=True, nogil=True)
def path_inversion(
    rows, wts, spec, d_omega, weights, sigma, t, out_w, out_rate, j0, j1
):
    """The sine inversion (Eq. 28) of nodal spectra interpolated to moving points.

    For every point j in j0..j1-1: r_f = sum_k wts[j, k] spec[rows[j, k], f] (an
    interpolation row), then out_w[j] = e^{sigma t_j} sum_f weights[f] r_f
    sin(omega_f t_j) and out_rate[j] = e^{sigma t_j} sum_f weights[f] r_f
    (sigma sin + omega_f cos)(omega_f t_j), omega_f = (f + 1) d_omega. The phases
    e^{i omega_f t_j} come from the recurrence z^(f+1), z = e^{i d_omega t_j} (one
    complex product per term instead of a sine and a cosine; drift ~F 1e-16).
    spec: (N, F) float64 (the imaginary part of a spectrum on the nodes); rows,
    wts: (J, K).
    """
    K = rows.shape[1]
    F = spec.shape[1]
    for j in range(j0, j1):
        tj = t[j]
        z = complex(np.cos(d_omega * tj), np.sin(d_omega * tj))
        acc = z
        s1 = 0j
        s2 = 0j
        for f in range(F):
            r = 0.0
            for k in range(K):
                r += wts[j, k] * spec[rows[j, k], f]
            c = weights[f] * r
            s1 += c * acc
            s2 += (c * (f + 1) * d_omega) * acc
            acc *= z
        e = np.exp(sigma * tj)
        out_w[j] = e * s1.imag
        out_rate[j] = e * (sigma * s1.imag + s2.real)

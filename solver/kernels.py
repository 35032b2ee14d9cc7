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

import contextlib  # noqa: E402
import importlib  # noqa: E402
import threading  # noqa: E402

import numba  # noqa: E402
import numpy as np  # noqa: E402


def _threadsafe_layer() -> bool:
    """Whether numba can run parallel kernels from several threads at once.

    Its 'tbb' and 'omp' threading layers can; the 'workqueue' fallback (used when
    neither libtbb nor libgomp loads, e.g. on a slim image) aborts the whole
    process when two threads launch parallel kernels concurrently: the dashboard's
    sessions and threaded Dask workers do exactly that.
    """
    layer = numba.config.THREADING_LAYER
    if layer == "workqueue":
        return False
    if layer in ("tbb", "omp", "threadsafe", "safe"):
        return True
    for mod in ("numba.np.ufunc.tbbpool", "numba.np.ufunc.omppool"):
        try:
            importlib.import_module(mod)
            return True
        except (ImportError, OSError):
            continue
    return False


THREADSAFE = _threadsafe_layer()
# Serialises the parallel kernels (band_inverse_imag, band_factor, band_solve) when
# the threading layer is not thread-safe; free otherwise.
parallel_section = (contextlib.nullcontext if THREADSAFE else threading.Lock)()


@numba.njit(cache=True, parallel=True, nogil=True)
def band_inverse_imag(l1, l2, u0, W, out, p_stop, start, n_threads):
    """Im Z[p + d, p], d = -2..W, of Z = A^{-1} for A = L D L^T (see
    `SymmetricBandLU.inverse_band`), for every frequency f (last axis).

    l1, l2: (n + 2, F) sub-diagonals of L (zero-padded); u0: (n, F) pivots;
    out: (W + 3, n, F) float64, filled with out[d + 2, p, f] = Im Z_f[p + d, p].
    The recursion runs over the columns p from right to left keeping three columns.
    The frequencies are independent: each thread takes a block of them and runs the
    whole recursion on it, so the threads never wait for each other (a barrier per
    column made the kernel up to 90 times slower when another process held a core).

    p_stop: the recursion starts at column p_stop - 1 (n for the whole matrix).
    start: (2, W + 1, F) complex, Z[p + d, p] (d = 0..W) of the columns p_stop and
    p_stop + 1, the recursion's start values (zeros for p_stop = n: nothing lies
    beyond the matrix). Entries of out in columns >= p_stop are not written.
    n_threads: blocks of frequencies (`numba.get_num_threads()`).
    """
    n, F = u0.shape
    n_blocks = max(1, min(F, n_threads))
    size = (F + n_blocks - 1) // n_blocks
    for blk in numba.prange(n_blocks):
        f0 = blk * size
        f1 = min(F, f0 + size)
        lo = np.zeros((3, W + 1, f1 - f0), dtype=np.complex128)
        lo[p_stop % 3] = start[0, :, f0:f1]
        lo[(p_stop + 1) % 3] = start[1, :, f0:f1]
        for p in range(p_stop - 1, -1, -1):
            cur = p % 3
            nx1 = (p + 1) % 3
            nx2 = (p + 2) % 3
            for d in range(1, W + 1):
                for f in range(f0, f1):
                    k = f - f0
                    a = l1[p + 1, f]
                    b = l2[p + 2, f]
                    if d == 1:
                        z = -(a * lo[nx1, 0, k] + b * lo[nx1, 1, k])
                    else:
                        z = -(a * lo[nx1, d - 1, k] + b * lo[nx2, d - 2, k])
                    lo[cur, d, k] = z
                    out[d + 2, p, f] = z.imag
            for f in range(f0, f1):
                k = f - f0
                z0 = (
                    1.0 / u0[p, f]
                    - l1[p + 1, f] * lo[cur, 1, k]
                    - l2[p + 2, f] * lo[cur, 2, k]
                )
                lo[cur, 0, k] = z0
                out[2, p, f] = z0.imag
                if p + 1 < p_stop:
                    out[1, p + 1, f] = lo[cur, 1, k].imag
                if p + 2 < p_stop:
                    out[0, p + 2, f] = lo[cur, 2, k].imag
    return out


@numba.njit(cache=True, nogil=True)
def gather_path(T, D, delta, n_steps, n_lags, n_nodes, scale):
    """G[n, m] by curvature-corrected bilinear interpolation of T[j, m, b].

    T[j, m, b] = sum_f kernel[f, m] Im Z_f[b + D[m] - 2 + j, b] (j = 0..5); the
    corners of (x, xi) = (n delta, (n - m) delta) in node units. Linear
    interpolation alone is off by alpha (1 - alpha) h^2 w''/2 between nodes, a
    ripple at the node-passing frequency v/h that the stiff Hertz spring turns into
    a spurious contact-force oscillation; subtracting the interpolated nodal second
    differences (in x and in xi, by reciprocity a displacement field too) makes the
    interpolation O(h^3) at the source kink and O(h^4) elsewhere.
    """
    G = np.zeros((n_steps + 1, n_lags + 1))
    last = n_nodes - 1
    for n in range(n_steps + 1):
        x = min(n * delta, last * 1.0)
        a0 = min(int(np.floor(x)), last - 1)
        al = x - a0
        ca = 0.5 * al * (1.0 - al)
        for m in range(min(n, n_lags) + 1):
            xi = min(max((n - m) * delta, 0.0), last * 1.0)
            b0 = min(int(np.floor(xi)), last - 1)
            be = xi - b0
            cb = 0.5 * be * (1.0 - be)
            g = 0.0
            for c in range(4):
                a = a0 + (c & 1)
                b = b0 + (c >> 1)
                wa = al if (c & 1) else 1.0 - al
                wb = be if (c >> 1) else 1.0 - be
                j = a - b - D[m] + 2
                j = min(max(j, 1), 4)
                val = T[j, m, b]
                corr = 0.0
                if 0 < a < last:  # second difference in x: rows a -/+ 1
                    corr += ca * (T[j + 1, m, b] - 2.0 * val + T[j - 1, m, b])
                if 0 < b < last:  # in xi: Z[a, b -/+ 1] = E[b -/+ 1, d +/- 1]
                    corr += cb * (T[j + 1, m, b - 1] - 2.0 * val + T[j - 1, m, b + 1])
                g += wa * wb * (val - corr)
            G[n, m] = scale * g
    return G


# Compiled eagerly (an explicit signature): the kernel is loaded from numba's disk
# cache when this module is imported (~0.5-0.9 s once per process, numba's own
# start-up), not inside the first solve. A new wheel on a cached track runs
# nothing but this kernel, so its solve time is then the march's (milliseconds)
# and not numba's start-up. The arguments are what `contact.march` passes.
_F1 = "float64[::1]"
MARCH_SIGNATURE = (
    f"int64(float64[:, ::1], {_F1}, float64, float64, float64, float64, "
    f"{_F1}, {_F1}, {_F1}, {_F1}, int64, int64, float64, int64)"
)


@numba.njit(MARCH_SIGNATURE, cache=True, nogil=True)
def march_steps(C, w_ic, dt, M, Q0, C_H, Q, w, u, ud, n0, n1, rtol, maxiter):
    """Steps n0 .. n1 - 1 (n0 >= 1) of the Hertz solve of `contact.march`, in place
    on the state arrays Q, w, u, ud (filled up to n0 - 1); returns the number of
    Newton iterations. Same arithmetic as `contact.march_python`."""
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
        R0 = w_pred - u_pred
        beta = C[n, 0] + kmass
        q = 0.0
        if R0 > 0.0:
            bc = beta * C_H
            z = min(R0, (R0 / bc) ** (2.0 / 3.0))
            for _ in range(maxiter):
                sq = z**0.5
                f = z + bc * z * sq - R0
                dz = f / (1.0 + 1.5 * bc * sq)
                z -= dz
                its += 1
                if abs(dz) <= rtol * z:
                    break
            q = C_H * z**1.5
        Q[n] = q
        w[n] = w_pred - C[n, 0] * q
        u[n] = u_pred + kmass * q
        ud[n] = ud[n - 1] + dt / M * ((Q[n - 1] + q) / 2.0 - Q0)
    return its


@numba.njit(cache=True, parallel=True, nogil=True)
def band_factor(d2, d1, d0, l1, l2, u0, u1):
    """L D L^T-type factorisation of `operator.SymmetricBandLU`, one frequency per
    thread (columns of the (n, F) diagonal arrays); fills l1, l2, u0, u1."""
    n, F = d0.shape
    for f in numba.prange(F):
        for i in range(n):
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


@numba.njit(cache=True, parallel=True, nogil=True)
def band_solve(l1, l2, u0, u1, u2, b, x):
    """Forward and back substitution of `SymmetricBandLU.solve` into x."""
    n, F = u0.shape
    for f in numba.prange(F):
        y = np.empty(n, dtype=np.complex128)
        y[0] = b[0, f]
        y[1] = b[1, f] - l1[1, f] * y[0]
        for i in range(2, n):
            y[i] = b[i, f] - l1[i, f] * y[i - 1] - l2[i, f] * y[i - 2]
        x[n - 1, f] = y[n - 1] / u0[n - 1, f]
        x[n - 2, f] = (y[n - 2] - u1[n - 2, f] * x[n - 1, f]) / u0[n - 2, f]
        for i in range(n - 3, -1, -1):
            r = y[i] - u1[i, f] * x[i + 1, f] - u2[i, f] * x[i + 2, f]
            x[i, f] = r / u0[i, f]


@numba.njit(cache=True, parallel=True, nogil=True)
def path_inversion(rows, wts, spec, d_omega, weights, sigma, t, out_w, out_rate):
    """The sine inversion (Eq. 28) of nodal spectra interpolated to moving points.

    For every point j: r_f = sum_k wts[j, k] spec[rows[j, k], f] (an interpolation
    row), then out_w[j] = e^{sigma t_j} sum_f weights[f] r_f sin(omega_f t_j) and
    out_rate[j] = e^{sigma t_j} sum_f weights[f] r_f (sigma sin + omega_f cos)
    (omega_f t_j), omega_f = (f + 1) d_omega. The phases e^{i omega_f t_j} come
    from the recurrence z^(f+1), z = e^{i d_omega t_j} (one complex product per
    term instead of a sine and a cosine; drift ~F 1e-16). spec: (N, F) float64
    (the imaginary part of a spectrum on the nodes); rows, wts: (J, K).
    """
    J, K = rows.shape
    F = spec.shape[1]
    for j in numba.prange(J):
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

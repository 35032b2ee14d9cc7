"""The contact march (Eqs. 19-23 with errata items 11 and 13).

With the Green's function and the contact force both linear within a step, the beam
displacement under the wheel is

    w_n = w^IC_n - sum_m C[n, m] Q_{n-m},

C[n, 0] = dt G[n, 1]/6, C[n, m] = dt (2/3 G[n, m] + 1/6 (G[n, m-1] + G[n, m+1])) and
C[n, n] = dt (G[n, n]/3 + G[n, n-1]/6) (product-linear quadrature, exact for linear
g and Q), G[n, m] = g(v t_n, v t_{n-m}, m dt). The minus sign: the load -Q delta/EI
pushes down while g answers an upward unit impulse. The wheel (Eq. 21, integrated
exactly for linear Q) is u_n = u*_n + dt^2/(6 M) Q_n. The Hertz law with contact loss
(Eq. 3), (Q/C_H)^{2/3} = (w - u) H(w - u), becomes per step

    z + beta C_H z^{3/2} = R0,   Q_n = C_H z^{3/2},   beta = C[n, 0] + dt^2/(6 M),

for the penetration z >= 0, with R0 the penetration if Q_n were 0 (a rail top
that is not straight, r_n [m] its elevation at rest under the wheel, positive
upward, `params.RailGeometry`, adds r_n to R0: the compression is w + r - u).
For R0 <= 0 the wheel is off the rail and Q_n = 0; for R0 > 0 the left side is
increasing and convex in z, so Newton's method from an upper bound converges
monotonically. Re-contact is the same step with R0 > 0 again.
SI units: Q [N], w, u [m], t [s].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .kernels import march_sprung_steps, march_steps, march_wheels_steps

NEWTON_RTOL = 1e-13
NEWTON_MAXITER = 60
MARCH_ROWS = 256  # rows per block of `march_coefficients`


def march_coefficients(G: np.ndarray, dt: float, n0: int = 0) -> np.ndarray:
    """C[n, m] (m = 0..M+1) of the product-linear quadrature from G[n, m] (m = 0..M);
    the rows of G are the steps n0, n0 + 1, ... (0: the whole march)."""
    nt, M1 = G.shape
    C = np.empty((nt, M1 + 1))
    for r0 in range(0, nt, MARCH_ROWS):  # in blocks of rows: small temporaries
        r1 = min(nt, r0 + MARCH_ROWS)
        Gp = np.zeros((r1 - r0, M1 + 2))
        Gp[:, 1 : M1 + 1] = G[r0:r1]  # Gp[:, m + 1] = G[:, m]; zero beyond the cut
        C[r0:r1] = dt * (
            2.0 / 3.0 * Gp[:, 1:]
            + (Gp[:, :-1] + np.pad(Gp[:, 2:], ((0, 0), (0, 1)))) / 6.0
        )
        C[r0:r1, 0] = dt * G[r0:r1, 1] / 6.0 if M1 > 1 else 0.0
        # first step's weights at m = n (the start of the history, tau = 0)
        n = np.arange(n0 + r0, n0 + r1)
        inside = n <= M1
        idx = n[inside]
        local = np.arange(r0, r1)[inside]
        C[local, idx] = dt * (Gp[inside, idx + 1] / 3.0 + Gp[inside, idx] / 6.0)
        C[r0:r1][np.arange(M1 + 1)[None, :] > n[:, None]] = 0.0
    return C


def convolve(C: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """sum_m C[n, m] Q[n - m] for every n (the beam's response to a known Q)."""
    return convolve_rows(C, Q, 0, C.shape[0])


def convolve_rows(C: np.ndarray, Q: np.ndarray, n0: int, n1: int) -> np.ndarray:
    """Rows n0 .. n1 - 1 of `convolve(C, Q)` (needs Q[: n1] only: causal)."""
    M2 = C.shape[1]
    # row n of the lag window is Q[n], Q[n - 1], ..., Q[n - M2 + 1] (zeros before
    # the start; C[n, m] = 0 for m > n anyway): one pass over C's rows in order
    q = np.concatenate((np.zeros(M2 - 1), np.asarray(Q[:n1], dtype=float)))
    lagged = np.lib.stride_tricks.sliding_window_view(q, M2)[n0:n1, ::-1]
    return np.einsum("nm,nm->n", C[n0:n1], lagged)


@dataclass
class MarchResult:
    Q: np.ndarray  # contact force [N]
    w: np.ndarray  # beam displacement under the wheel [m]
    u: np.ndarray  # wheel displacement [m]
    u_dot: np.ndarray  # wheel velocity [m/s]
    newton_iterations: int
    # a sprung vehicle's states (nt, 2 n): its DOFs' displacements [m], then
    # their velocities [m/s] (solver.suspension); None for the one-mass oscillator
    states: np.ndarray | None = None


def _rail(r, shape) -> np.ndarray:
    """The rail top under the wheel(s) per step [m] (None: the straight rail)."""
    if r is None:
        return np.zeros(shape)
    r = np.ascontiguousarray(r, dtype=float)
    if r.shape != shape:
        raise ValueError(f"r has shape {r.shape}, expected {shape}")
    return r


def march(C, w_ic, dt, M, Q0, C_H, u0, u0_dot=0.0, chunk=None, on_chunk=None, r=None):
    """Solve Eq. (23) step by step for the contact force (compiled kernel).

    r (nt,) [m]: the rail top's elevation under the wheel per step (None: the
    straight rail); u0 is then the wheel's start on the rail at r[0].

    With `on_chunk`, the march runs in blocks of `chunk` steps and calls
    on_chunk(n0, n1, state) after each (steps n0 .. n1 - 1 are final in the
    MarchResult `state`, the first block starts at n0 = 0); the result is the same.
    """
    C = np.ascontiguousarray(C, dtype=float)
    w_ic = np.ascontiguousarray(w_ic, dtype=float)
    nt = C.shape[0]
    st = MarchResult(
        Q=np.zeros(nt),
        w=np.zeros(nt),
        u=np.zeros(nt),
        u_dot=np.zeros(nt),
        newton_iterations=0,
    )
    st.Q[0], st.w[0], st.u[0], st.u_dot[0] = Q0, w_ic[0], u0, u0_dot
    args = (C, w_ic, _rail(r, (nt,)), float(dt), float(M), float(Q0), float(C_H))
    state = (st.Q, st.w, st.u, st.u_dot)
    return _chunked(march_steps, args, state, st, chunk, on_chunk)


def _chunked(kernel, args, state, st, chunk, on_chunk):
    """Run kernel(*args, *state, n0, n1, rtol, maxiter) over the steps in blocks
    of `chunk` (all at once without on_chunk), calling on_chunk(n0, n1, st)
    after each; adds the kernel's Newton iterations to st."""
    nt = st.Q.size
    step = nt if on_chunk is None or not chunk else max(int(chunk), 1)
    n0 = 0
    while n0 < nt:
        n1 = min(n0 + step, nt)
        its = kernel(*args, *state, max(n0, 1), n1, NEWTON_RTOL, NEWTON_MAXITER)
        st.newton_iterations += int(its)
        if on_chunk is not None:
            on_chunk(n0, n1, st)
        n0 = n1
    return st


def march_sprung(C, w_ic, dt, susp, Q0, C_H, u0, chunk=None, on_chunk=None, r=None):
    """`march` for a sprung vehicle (`suspension.Suspension` susp, whose wheel is
    DOF 0): the vehicle's linear equations advance by their exact step
    (`Suspension.step`) and the Hertz law is solved per step as in `march`, with
    the wheel's compliance within the step in place of dt^2/(6 M). All DOFs start
    at the wheel's u0 at rest (the steady state on the homogeneous start); r as
    in `march`."""
    Phi, g0, g1 = susp.step(dt)
    if not g1[0] > 0.0:  # the monotone Newton solve needs it
        raise ValueError(f"the wheel's step compliance {g1[0]!r} is not positive")
    C = np.ascontiguousarray(C, dtype=float)
    w_ic = np.ascontiguousarray(w_ic, dtype=float)
    nt, n = C.shape[0], susp.n
    X = np.zeros((nt, 2 * n))
    X[0, :n] = u0
    st = MarchResult(
        Q=np.zeros(nt),
        w=np.zeros(nt),
        u=X[:, 0],
        u_dot=X[:, n],
        newton_iterations=0,
        states=X,
    )
    st.Q[0], st.w[0] = Q0, w_ic[0]
    steps = tuple(np.ascontiguousarray(a) for a in (Phi, g0, g1))
    args = (C, w_ic, _rail(r, (nt,)), *steps, float(Q0), float(C_H))
    return _chunked(march_sprung_steps, args, (st.Q, st.w, X), st, chunk, on_chunk)


MAX_SWEEPS = 100  # Gauss-Seidel sweeps over the wheels per step (2-3 are used)


@dataclass
class WheelsMarch:
    """The march of several wheels: Q, w (wheels, nt) [N, m]; states (nt, 2 n)
    [m or rad, then their rates] of the vehicle (`suspension.Suspension`)."""

    Q: np.ndarray
    w: np.ndarray
    states: np.ndarray
    newton_iterations: int
    sweeps_max: int


def march_wheels(Cs, pairs, w_ic, dt, susp, Q0, C_H, u0, r=None, widths=None):
    """`march_sprung` for a vehicle on several wheels (`suspension.Suspension`
    with its `contacts`): Cs (pairs, nt, M + 2) the weights of `pairs` ((obs,
    src) each), w_ic (wheels, nt) [m] every wheel's initial-condition response
    to all the dead loads Q0 (wheels,) [N], u0 (wheels,) [m] each wheel's start,
    r (wheels, nt) [m] the rail top under each wheel (None: straight);
    widths (pairs,): where each pair's weights end (zero beyond; None: all of
    Cs). The vehicle starts at rest in its static state (each DOF as its
    wheels)."""
    Phi, G0, G1 = susp.step(dt)
    J = len(susp.contacts)
    G0, G1 = G0.reshape(-1, J), G1.reshape(-1, J)
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    pidx = np.full((J, J), -1, dtype=np.int64)
    pidx[pairs[:, 0], pairs[:, 1]] = np.arange(len(pairs))
    if np.any(np.diag(pidx) < 0):
        raise ValueError("every wheel needs its own path's weights (pair (i, i))")
    Cs = np.ascontiguousarray(Cs, dtype=float)
    nt, n = Cs.shape[1], susp.n
    if widths is None:
        widths = np.full(len(pairs), Cs.shape[2])
    widths = np.minimum(np.asarray(widths, dtype=np.int64), Cs.shape[2])
    Q0 = np.asarray(Q0, dtype=float)
    X = np.zeros((nt, 2 * n))
    X[0, :n] = static_state(susp, np.asarray(u0, dtype=float))
    Q = np.zeros((J, nt))
    w = np.zeros((J, nt))
    Q[:, 0] = Q0
    w_ic = np.ascontiguousarray(w_ic, dtype=float)
    w[:, 0] = w_ic[:, 0]
    its, sweeps = march_wheels_steps(
        Cs,
        widths,
        np.ascontiguousarray(pairs[:, 0]),
        np.ascontiguousarray(pairs[:, 1]),
        pidx,
        w_ic,
        _rail(r, (J, nt)),
        np.ascontiguousarray(Phi),
        np.ascontiguousarray(G0),
        np.ascontiguousarray(G1),
        Q0,
        np.asarray(susp.contacts, dtype=np.int64),
        float(C_H),
        Q,
        w,
        X,
        1,
        nt,
        NEWTON_RTOL,
        NEWTON_MAXITER,
        MAX_SWEEPS,
    )
    if sweeps >= MAX_SWEEPS:
        raise RuntimeError("the wheels' coupled Hertz laws did not converge")
    return WheelsMarch(
        Q=Q, w=w, states=X, newton_iterations=int(its), sweeps_max=int(sweeps)
    )


def static_state(susp, u0) -> np.ndarray:
    """The DOFs [m, rad] of a vehicle at rest whose wheels stand at u0 [m]: each
    spring at its static length (least squares over the links' extensions,
    exact where the wheels' heights fit a rigid body: on a homogeneous track all
    wheels alike, the frames and the body at that height, no pitch)."""
    n, contacts = susp.n, list(susp.contacts)
    y = np.zeros(n)
    y[contacts] = u0
    free = [i for i in range(n) if i not in contacts]
    if free:
        K = susp.stiff
        # K_ff y_f = -K_fc y_c: the free DOFs where the springs are at rest
        y[free] = np.linalg.solve(
            K[np.ix_(free, free)], -K[np.ix_(free, contacts)] @ y[contacts]
        )
    return y


def march_python(C, w_ic, dt, M, Q0, C_H, u0, u0_dot=0.0, r=None) -> MarchResult:
    """Solve Eq. (23) step by step for the contact force (see module docstring).

    Plain-Python twin of `march`, kept as its test oracle.
    """
    nt, M2 = C.shape
    r = _rail(r, (nt,))
    Q = np.zeros(nt)
    w = np.zeros(nt)
    u = np.zeros(nt)
    ud = np.zeros(nt)
    Q[0] = Q0
    u[0], ud[0] = u0, u0_dot
    w[0] = w_ic[0]
    # Q history stored reversed so that Q[n-1], Q[n-2], ... are contiguous
    rev = np.zeros(nt + M2)
    top = nt + M2 - 1
    rev[top] = Q0
    kmass = dt * dt / (6.0 * M)
    its = 0
    for n in range(1, nt):
        mm = min(n, M2 - 1)
        start = top - n + 1
        hist = float(np.dot(C[n, 1 : mm + 1], rev[start : start + mm]))
        w_pred = w_ic[n] - hist
        u_pred = u[n - 1] + dt * ud[n - 1] + dt * dt / M * (Q[n - 1] / 3.0 - Q0 / 2.0)
        R0 = w_pred - u_pred + r[n]
        beta = C[n, 0] + kmass
        q = 0.0
        if R0 > 0.0:
            bc = beta * C_H
            z = min(R0, (R0 / bc) ** (2.0 / 3.0))
            for _ in range(NEWTON_MAXITER):
                sq = z**0.5
                f = z + bc * z * sq - R0
                dz = f / (1.0 + 1.5 * bc * sq)
                z -= dz
                its += 1
                if abs(dz) <= NEWTON_RTOL * z:
                    break
            q = C_H * z**1.5
        Q[n] = q
        rev[top - n] = q
        w[n] = w_pred - C[n, 0] * q
        u[n] = u_pred + kmass * q
        ud[n] = ud[n - 1] + dt / M * ((Q[n - 1] + q) / 2.0 - Q0)
    return MarchResult(Q=Q, w=w, u=u, u_dot=ud, newton_iterations=its)

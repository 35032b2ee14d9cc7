"""Finite-element peer of transzone: the same model, an independent method.

    python3 benchmarks/fe_peer.py [--quick]

The model is the paper's (paper.md, Eqs. 1-3 and 35-36): an infinite Euler-Bernoulli
beam (EI [N m^2], rho [kg/m]) on a Kelvin foundation k(x) [N/m^2], c(x) = 2 zeta
sqrt(rho k(x)) [N s/m^2], with a loaded one-mass oscillator (M [kg], dead load Q0 [N])
moving in +x at v = v_ratio c_ph,min(soft side), c_ph,min = (4 EI k / rho^2)^(1/4), in
Hertzian contact Q = C_H (w - u)^(3/2) when w > u and Q = 0 otherwise. Sign
convention: w (beam) and u (wheel) positive upward; Q >= 0 pushes the beam down:

    EI w'''' + rho w_tt + c(x) w_t + k(x) w = -Q(t) delta(x - v t),
    M u_tt = Q - Q0.

Extension, a sprung vehicle with one contact: above the wheel, optionally, a bogie
share m_b = m_bogie [kg] on the primary suspension (k_p = k_primary [N/m] parallel to
c_p = c_primary [N s/m]) and on it a body share m_c = m_body [kg] on the secondary one
(k_s = k_secondary, c_s = c_secondary), read with getattr(vehicle, name, 0.0).
m_bogie = 0: the one-mass oscillator above (the original code path, bit for bit);
m_body = 0: wheel and bogie only; m_body > 0 with m_bogie = 0 is an error. u_b, u_c
[m] are deviations from the static state (the springs' static compressions removed,
so how Q0 is split among the masses does not matter):

    M u_tt = Q - Q0 + k_p (u_b - u) + c_p (u_b,t - u_t),
    m_b u_b,tt = -k_p (u_b - u) - c_p (u_b,t - u_t)
                 + k_s (u_c - u_b) + c_s (u_c,t - u_b,t),
    m_c u_c,tt = -k_s (u_c - u_b) - c_s (u_c,t - u_b,t).

Method (nothing here is taken from solver/; only the input objects of solver.params
are used):

- Hermite cubic beam elements of length h on [x_start - pad, x_end + pad]: consistent
  mass, bending stiffness, and consistent (Winkler) foundation stiffness and damping
  matrices with k(x), c(x) evaluated at Gauss points (elements cut at the kinks of the
  profile). Free ends.
- Pads of length `pad` beyond the travelled stretch at both ends: undamped for
  PAD_MARGIN (the wheel's near field reaches that far), then extra damping that grows
  quadratically to PAD_DAMPING_RATIO times the critical value 2 sqrt(rho k) at the
  ends, so that outgoing waves die before they come back.
- Newmark average acceleration (gamma = 1/2, beta = 1/4), constant dt, for beam and
  vehicle together (transzone instead steps the vehicle exactly for a piecewise
  linear Q). The effective matrix K + 2/dt C + 4/dt^2 M is constant, symmetric
  and banded: it is Cholesky-factored once (scipy.linalg.cholesky_banded).
- The contact force acts through the Hermite shape functions at x = v t, and the beam
  under the wheel is interpolated with the same functions. Per step, the beam is
  linear in Q: w(Q) = w_free - G Q with G = b . A^-1 b (one extra right-hand side),
  the wheel is u(Q) = u_pred + beta_v Q, and the Hertz law is solved for Q by a
  scalar Newton iteration (monotone from Q = 0, see `contact_force`). One mass:
  beta_v = dt^2/(4 M) (`OneMass`); sprung: the vehicle's own constant Newmark matrix
  A_v = K_v + 2/dt C_v + 4/dt^2 M_v (2 x 2 or 3 x 3) is inverted once and condensed
  onto the wheel, beta_v = (A_v^-1)[0, 0], u_pred the wheel for Q = 0
  (`SprungChain`).
- Initial condition: the analytical steady state (eigenfield) of the homogeneous left
  side under the constant moving load Q0, Hermite-interpolated on the mesh (nodal w
  and w'), velocity -v dW/dx, acceleration from the discrete equation of motion; the
  wheel in static equilibrium (u = w - (Q0/C_H)^(2/3), du/dt = 0), the sprung
  masses at the same u and at rest (the steady state of the vehicle). This is the
  continuous steady state, not the discrete one, so the wheel starts RUN_IN before
  x_report[0] (time t = x/v, t = 0 at x = 0 as in transzone), which lets the small
  start transient decay (from 0.4 % to 0.05 % of Q0 at h = 0.1 m, dt = 0.25 ms).
- Vehicle energy (`fe_run`'s E_kin, E_spring, P_damp, P_in, W_in, W_damp): Newmark
  average acceleration conserves the energy of a linear system exactly when the
  works are summed with its own quadrature, so E_kin + E_spring changes by W_in -
  W_damp to round-off; the trapezoidal integrals of P_in and P_damp differ from
  those sums by O(dt^2).

main() runs Fig. 6's soft-to-stiff case, halves h and dt until Q_max/Q0 settles, and
times transzone on the same case (the only place where solver/ is called). The full
run takes about 5 minutes on a busy 2-core machine, mostly transzone at paper
resolution with its automatic length; `--length 40` or `--quick` are cheaper.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from solver.params import Track, Transition, Vehicle

GAUSS_POINTS = 5  # per smooth piece: exact for N^T N times a quadratic (pads)
PAD_DAMPING_RATIO = 5.0  # damping ratio added at the far end of each pad [-]
PAD_MARGIN = 8.0  # inner part of each pad [m] left undamped: the wheel's near field
RUN_IN = 5.0  # the wheel starts RUN_IN [m] before x_report[0]: start transient decays
DEFAULT_TAIL = 10.0  # x_end - (x_tc + lt/2) when x_end is None [m]
NEWTON_RTOL = 1e-13  # relative step at which the contact Newton iteration stops
NEWTON_MAXITER = 60


# --- the model --------------------------------------------------------------------


def c_ph_min(EI, rho, k):
    """Minimum phase velocity [m/s] of a beam on a Winkler foundation.

    omega^2 = (EI kappa^4 + k)/rho gives c^2 = (EI kappa^2 + k/kappa^2)/rho, least at
    kappa^4 = k/EI: c_min = (4 EI k / rho^2)^(1/4).
    """
    return (4.0 * EI * k / rho**2) ** 0.25


def side_stiffness(track: Track, transition: Transition):
    """(k_left, k_right) [N/m^2] of the homogeneous sides."""
    soft, stiff = track.k_soft, track.k_soft * transition.p
    if transition.direction == "soft-to-stiff":
        return soft, stiff
    return stiff, soft


def foundation_stiffness(x, track: Track, transition: Transition):
    """k(x) [N/m^2], the sine-squared transition of Eq. (35); lt = 0 is a jump."""
    x = np.asarray(x, dtype=float)
    kl, kr = side_stiffness(track, transition)
    x_tc, lt = transition.x_tc, transition.lt
    if lt == 0.0:
        return np.where(x < x_tc, kl, kr)
    s = np.clip((x - x_tc) / lt + 0.5, 0.0, 1.0)
    return kl + (kr - kl) * np.sin(0.5 * np.pi * s) ** 2


def foundation_damping(k, track: Track):
    """c = 2 zeta sqrt(rho k) [N s/m^2] for stiffness k [N/m^2] (Eq. 36)."""
    return 2.0 * track.zeta * np.sqrt(track.rho * np.asarray(k, dtype=float))


def pad_damping(x, x_lo, x_hi, ramp, c_left, c_right):
    """Absorbing damping [N s/m^2] outside [x_lo, x_hi], quadratic in the distance.

    It rises from 0 at x_lo (x_hi) to c_left (c_right) at ramp [m] beyond them.
    """
    x = np.asarray(x, dtype=float)
    left = np.clip((x_lo - x) / ramp, 0.0, None) ** 2 * c_left
    right = np.clip((x - x_hi) / ramp, 0.0, None) ** 2 * c_right
    return left + right


def steady_state_roots(EI, rho, k, c, v):
    """Exponents lam of W = e^{lam xi}, xi = x - v t, of the homogeneous moving frame.

    EI lam^4 + rho v^2 lam^2 - c v lam + k = 0. Returns (ahead, behind): the two roots
    with Re < 0 (decay for xi > 0) and the two with Re > 0. With c > 0 no root lies on
    the imaginary axis, so the split is always two and two.
    """
    lam = np.roots([EI, 0.0, rho * v**2, -c * v, k])
    ahead, behind = lam[lam.real < 0], lam[lam.real > 0]
    if ahead.size != 2 or behind.size != 2:
        raise ValueError(f"steady state: unexpected roots {lam}")
    return ahead, behind


def steady_state(xi, EI, rho, k, c, v, Q0):
    """Steady deflection W [m], W' and W'' under a constant load Q0 [N] moving at v.

    Homogeneous Kelvin foundation; xi = x - v t [m]. W, W', W'' continuous at the load
    and EI [W'''] = -Q0 (the load pushes down). Returns three real arrays.
    """
    ahead, behind = steady_state_roots(EI, rho, k, c, v)
    lam = np.concatenate((ahead, behind))
    sign = np.array([1.0, 1.0, -1.0, -1.0])
    A = np.array([sign * lam**n for n in range(4)])
    amp = np.linalg.solve(A, np.array([0.0, 0.0, 0.0, -Q0 / EI], dtype=complex))
    xi = np.asarray(xi, dtype=float)
    ahead_exp = np.exp(np.outer(np.maximum(xi, 0.0), ahead))  # (n, 2), no overflow
    behind_exp = np.exp(np.outer(np.minimum(xi, 0.0), behind))
    out = []
    for n in range(3):  # W, W', W''
        w_ahead = ahead_exp @ (amp[:2] * ahead**n)
        w_behind = behind_exp @ (amp[2:] * behind**n)
        out.append(np.where(xi >= 0, w_ahead, w_behind).real)
    return tuple(out)


# --- finite elements --------------------------------------------------------------


def hermite(xi, h):
    """Hermite cubic shape functions (w1, th1, w2, th2) at local xi in [0, 1].

    xi of shape (n,), h [m] element length; returns (n, 4).
    """
    xi = np.asarray(xi, dtype=float)
    return np.stack(
        (
            1 - 3 * xi**2 + 2 * xi**3,
            h * (xi - 2 * xi**2 + xi**3),
            3 * xi**2 - 2 * xi**3,
            h * (-(xi**2) + xi**3),
        ),
        axis=-1,
    )


def bending_matrix(EI, h):
    """Element bending stiffness EI int N''^T N'' dx (4 x 4) [N/m, N, N m]."""
    return (EI / h**3) * np.array(
        [
            [12.0, 6 * h, -12.0, 6 * h],
            [6 * h, 4 * h**2, -6 * h, 2 * h**2],
            [-12.0, -6 * h, 12.0, -6 * h],
            [6 * h, 2 * h**2, -6 * h, 4 * h**2],
        ]
    )


def element_quadrature(x0, h, breaks):
    """Gauss points (local xi) and weights [m] on [x0, x0 + h], cut at `breaks`."""
    g, wg = np.polynomial.legendre.leggauss(GAUSS_POINTS)
    inner = [b for b in breaks if x0 < b < x0 + h]
    cuts = np.array([x0, *inner, x0 + h])
    xs, ws = [], []
    for a, b in zip(cuts[:-1], cuts[1:], strict=True):
        xs.append(0.5 * (a + b) + 0.5 * (b - a) * g)
        ws.append(0.5 * (b - a) * wg)
    xq = np.concatenate(xs)
    return (xq - x0) / h, np.concatenate(ws)


def winkler_matrices(x_nodes, h, fields, breaks):
    """Element matrices int f(x) N^T N dx for each field f, shape (n_el, 4, 4) each.

    fields: callables of x [m]; breaks: x [m] where a field has a kink or jump.
    """
    n_el = len(x_nodes) - 1
    g, wg = np.polynomial.legendre.leggauss(GAUSS_POINTS)
    xi = 0.5 * (g + 1.0)
    N = hermite(xi, h)
    xq = x_nodes[:-1, None] + h * xi[None, :]
    out = []
    for f in fields:
        fq = f(xq) * (0.5 * h * wg)[None, :]
        out.append(np.einsum("eq,qi,qj->eij", fq, N, N))
    cut = np.unique(np.searchsorted(x_nodes, np.asarray(breaks, dtype=float)) - 1)
    for e in cut[(cut >= 0) & (cut < n_el)]:
        xi_e, w_e = element_quadrature(x_nodes[e], h, breaks)
        Ne = hermite(xi_e, h)
        for mat, f in zip(out, fields, strict=True):
            fq = f(x_nodes[e] + h * xi_e) * w_e
            mat[e] = np.einsum("q,qi,qj->ij", fq, Ne, Ne)
    return out


def assemble(element_mats):
    """Global sparse matrix (CSR) from element matrices (n_el, 4, 4); dofs (w, th)."""
    n_el = element_mats.shape[0]
    dofs = 2 * np.arange(n_el)[:, None] + np.arange(4)[None, :]
    rows = np.repeat(dofs, 4, axis=1).ravel()
    cols = np.tile(dofs, (1, 4)).ravel()
    n = 2 * (n_el + 1)
    return sp.csr_matrix((element_mats.ravel(), (rows, cols)), shape=(n, n))


def lower_banded(A, bandwidth=3):
    """Lower banded storage ab[i, j] = A[i + j, j] for scipy's *_banded routines."""
    n = A.shape[0]
    ab = np.zeros((bandwidth + 1, n))
    for i in range(bandwidth + 1):
        ab[i, : n - i] = A.diagonal(-i)
    return ab


class Mesh:
    """Uniform Hermite mesh: nodes x [m], element length h [m]."""

    def __init__(self, x_lo, x_hi, h):
        self.n_el = int(np.ceil((x_hi - x_lo) / h - 1e-9))
        self.h = h
        self.x = x_lo + h * np.arange(self.n_el + 1)
        self.n_dof = 2 * (self.n_el + 1)

    def load_vector(self, x):
        """(dofs (4,), shape-function values (4,)) of a point at x [m]."""
        e = int(np.clip((x - self.x[0]) // self.h, 0, self.n_el - 1))
        xi = (x - self.x[e]) / self.h
        return 2 * e + np.arange(4), hermite(np.array([xi]), self.h)[0]


def build_system(track, transition, mesh, x_lo, x_hi, ramp):
    """Global M, C, K (CSR) of beam, foundation and pads on `mesh`.

    The pads' extra damping is zero on [x_lo, x_hi] and reaches PAD_DAMPING_RATIO
    times the critical value 2 sqrt(rho k_side) at ramp [m] beyond (the mesh ends).
    """
    kl, kr = side_stiffness(track, transition)
    c_pad_l = PAD_DAMPING_RATIO * 2.0 * np.sqrt(track.rho * kl)
    c_pad_r = PAD_DAMPING_RATIO * 2.0 * np.sqrt(track.rho * kr)

    def k_of(x):
        return foundation_stiffness(x, track, transition)

    def c_of(x):
        return foundation_damping(k_of(x), track) + pad_damping(
            x, x_lo, x_hi, ramp, c_pad_l, c_pad_r
        )

    def rho_of(x):
        return np.full_like(x, track.rho)

    lt, x_tc = transition.lt, transition.x_tc
    breaks = [x_tc - lt / 2, x_tc + lt / 2, x_lo, x_hi]
    m_e, k_e, c_e = winkler_matrices(mesh.x, mesh.h, (rho_of, k_of, c_of), breaks)
    k_e = k_e + bending_matrix(track.EI, mesh.h)[None, :, :]
    return assemble(m_e), assemble(c_e), assemble(k_e)


# --- the vehicle ------------------------------------------------------------------

# (mass, spring, dashpot) field names of the stages above the wheel, from the wheel
# up; read with getattr(vehicle, name, 0.0), so any object with these attributes
# (or without them: the one-mass oscillator) is a vehicle
SPRUNG_STAGES = (
    ("m_bogie", "k_primary", "c_primary"),
    ("m_body", "k_secondary", "c_secondary"),
)


def vehicle_chain(vehicle):
    """(masses [kg], springs [N/m], dashpots [N s/m]) of the vehicle, wheel first.

    masses has 1 (the one-mass oscillator: m_bogie = 0), 2 (wheel and bogie: m_body
    = 0) or 3 entries; springs[i] and dashpots[i] join masses[i] and masses[i + 1].
    The springs and dashpots of an absent stage are ignored. Raises ValueError for
    a negative field or for m_body > 0 with m_bogie = 0.
    """
    values = {
        name: float(getattr(vehicle, name, 0.0))
        for stage in SPRUNG_STAGES
        for name in stage
    }
    for name, value in values.items():
        if not value >= 0.0:  # also NaN
            raise ValueError(f"`{name}` = {value!r} must be >= 0.")
    if values["m_body"] > 0.0 and values["m_bogie"] == 0.0:
        raise ValueError(
            f"`m_body` = {values['m_body']!r} kg > 0 needs `m_bogie` > 0 kg (the "
            "body rests on the bogie)."
        )
    masses, springs, dashpots = [float(vehicle.M)], [], []
    for mass, k, c in SPRUNG_STAGES:
        if values[mass] == 0.0:
            break
        masses.append(values[mass])
        springs.append(values[k])
        dashpots.append(values[c])
    return masses, springs, dashpots


def chain_matrices(springs, dashpots):
    """Stiffness and damping matrices (n, n) of a chain of n = len(springs) + 1
    masses joined by springs [N/m] and dashpots [N s/m] in parallel."""
    n = len(springs) + 1
    K, C = np.zeros((n, n)), np.zeros((n, n))
    for i, (k, c) in enumerate(zip(springs, dashpots, strict=True)):
        e = np.zeros(n)
        e[i], e[i + 1] = 1.0, -1.0
        K += k * np.outer(e, e)
        C += c * np.outer(e, e)
    return K, C


class OneMass:
    """The paper's one-mass oscillator M u'' = Q - Q0, Newmark average acceleration.

    (u, u_dot, u_ddot) [m, m/s, m/s^2] at the current step. Per step, `predict`
    gives (u_pred, beta_v): the wheel at the end of the step is u_pred + beta_v Q
    [m, m/N]; `advance(Q)` completes the step. These are the expressions of the
    original peer, operation for operation (its results are kept bit for bit).
    """

    n_dof = 1

    def __init__(self, u, u_dot, u_ddot, M, Q0, dt):
        self.u, self.u_dot, self.u_ddot = u, u_dot, u_ddot
        self.M, self.Q0, self.dt = M, Q0, dt
        self.beta = 0.25 * dt**2 / M

    def predict(self):
        dt = self.dt
        self.u_pred = (
            self.u + dt * self.u_dot + 0.25 * dt**2 * (self.u_ddot - self.Q0 / self.M)
        )
        return self.u_pred, self.beta

    def advance(self, Q):
        dt = self.dt
        u_ddot_new = (Q - self.Q0) / self.M
        self.u = self.u_pred + 0.25 * dt**2 * Q / self.M
        self.u_dot += 0.5 * dt * (self.u_ddot + u_ddot_new)
        self.u_ddot = u_ddot_new

    def row(self):
        """(u, u_dot, u_ddot) of every DOF, wheel first, as one flat tuple."""
        return self.u, self.u_dot, self.u_ddot


class SprungChain:
    """Wheel, bogie (and body) joined by springs and dashpots, Newmark average
    acceleration:

        diag(m) y'' + C y' + K y = e_0 (Q - Q0),

    y [m] deviations from the static state, wheel first. The effective matrix
    A_v = K + 2/dt C + 4/dt^2 diag(m) is constant: its inverse is taken once, and
    the end-of-step state is linear in Q, y = y_free + Q A_v^-1 e_0, so that the
    wheel is u_pred + beta_v Q with u_pred = y_free[0], beta_v = (A_v^-1)[0, 0] > 0
    (A_v is symmetric positive definite). Same interface as `OneMass`.
    """

    def __init__(self, y, y_dot, y_ddot, masses, springs, dashpots, Q0, dt):
        self.y = np.array(y, dtype=float)
        self.y_dot = np.array(y_dot, dtype=float)
        self.y_ddot = np.array(y_ddot, dtype=float)
        self.n_dof = self.y.size
        self.m = np.asarray(masses, dtype=float)
        self.K, self.C = chain_matrices(springs, dashpots)
        self.Q0, self.dt = Q0, dt
        A_v = self.K + (2.0 / dt) * self.C + np.diag((4.0 / dt**2) * self.m)
        self.A_inv = np.linalg.inv(A_v)
        self.g = self.A_inv[:, 0].copy()  # response to a unit Q
        self.beta = float(self.g[0])

    def predict(self):
        dt, y, y_dot = self.dt, self.y, self.y_dot
        r = self.m * ((4.0 / dt**2) * y + (4.0 / dt) * y_dot + self.y_ddot)
        r += self.C @ ((2.0 / dt) * y + y_dot)
        r[0] -= self.Q0
        self.y_free = self.A_inv @ r
        return float(self.y_free[0]), self.beta

    def advance(self, Q):
        dt = self.dt
        y_new = self.y_free + Q * self.g
        y_ddot_new = (
            (4.0 / dt**2) * (y_new - self.y) - (4.0 / dt) * self.y_dot - self.y_ddot
        )
        self.y_dot = self.y_dot + 0.5 * dt * (self.y_ddot + y_ddot_new)
        self.y, self.y_ddot = y_new, y_ddot_new

    def row(self):
        return (*self.y, *self.y_dot, *self.y_ddot)


def vehicle_energy(y, y_dot, masses, springs, dashpots):
    """Energy pieces of the vehicle along a history.

    y, y_dot: (n_t, n) deviations [m] and velocities [m/s], wheel first. Returns
    (kinetic [J], spring [J], dashpot power [W]) arrays of shape (n_t,).
    """
    m = np.asarray(masses, dtype=float)
    kinetic = 0.5 * (y_dot**2) @ m
    spring = np.zeros(y.shape[0])
    damp = np.zeros(y.shape[0])
    for i, (k, c) in enumerate(zip(springs, dashpots, strict=True)):
        spring += 0.5 * k * (y[:, i + 1] - y[:, i]) ** 2
        damp += c * (y_dot[:, i + 1] - y_dot[:, i]) ** 2
    return kinetic, spring, damp


# --- the time march ---------------------------------------------------------------


def contact_force(R0, beta, C_H, Q_guess=0.0):
    """Q [N] >= 0 with (Q/C_H)^(2/3) = (R0 - beta Q) H(R0 - beta Q).

    R0 [m] is the penetration w - u if Q were 0, beta [m/N] the compliance of beam plus
    wheel for this step. f(Q) = Q - C_H (R0 - beta Q)^(3/2) is increasing and concave
    on [0, R0/beta), so Newton from any Q with f(Q) <= 0 rises monotonically to the
    root and never leaves the interval. R0 <= 0: contact lost, Q = 0.
    """
    if R0 <= 0.0:
        return 0.0, 0
    Q = Q_guess if 0.0 < Q_guess < R0 / beta else 0.0
    if Q > 0.0 and Q - C_H * (R0 - beta * Q) ** 1.5 > 0.0:
        Q = 0.0
    for it in range(1, NEWTON_MAXITER + 1):
        s = R0 - beta * Q
        f = Q - C_H * s**1.5
        df = 1.0 + 1.5 * C_H * beta * np.sqrt(s)
        step = -f / df
        Q += step
        if abs(step) <= NEWTON_RTOL * max(Q, 1.0):
            return Q, it
    raise RuntimeError(f"contact Newton did not converge (R0={R0}, beta={beta})")


def initial_state(track, vehicle, mesh, v, x0, system, k_left):
    """Nodal (d, d_dot, d_ddot) of the steady state with the load Q0 at x0 [m].

    Eigenfield of the homogeneous left side, Hermite-interpolated (w, w' at nodes);
    velocity -v dW/dxi; acceleration solved from M a = f - C d_dot - K d.
    """
    M_mat, C_mat, K_mat = system
    c_left = float(foundation_damping(k_left, track))
    W, W1, W2 = steady_state(
        mesh.x - x0, track.EI, track.rho, k_left, c_left, v, vehicle.Q0
    )
    d = np.empty(mesh.n_dof)
    d[0::2], d[1::2] = W, W1
    d_dot = np.empty(mesh.n_dof)
    d_dot[0::2], d_dot[1::2] = -v * W1, -v * W2
    f = np.zeros(mesh.n_dof)
    dofs, b = mesh.load_vector(x0)
    f[dofs] -= vehicle.Q0 * b
    mass = sla.cholesky_banded(lower_banded(M_mat), lower=True)
    a = sla.cho_solve_banded((mass, True), f - C_mat @ d_dot - K_mat @ d)
    return d, d_dot, a


def march(mesh, system, state, wheel, vehicle, x0, v, dt, n_steps):
    """Newmark average acceleration for beam and vehicle, n_steps from x0 [m].

    state: nodal (d, d_dot, d_ddot) at x0; wheel: the vehicle's stepper at x0
    (`OneMass` or `SprungChain`, which carries the vehicle's state). Returns
    ((n_steps + 1, 2 + 3 n) rows Q [N], w [m], then the vehicle's `row()`: its n
    displacements [m] (the wheel u first), velocities [m/s] and accelerations
    [m/s^2]; largest Newton count).
    """
    M_mat, C_mat, K_mat = system
    A = K_mat + (2.0 / dt) * C_mat + (4.0 / dt**2) * M_mat
    factor = (sla.cholesky_banded(lower_banded(A), lower=True), True)
    Q0, C_H = vehicle.Q0, vehicle.C_H
    d, d_dot, d_ddot = state
    dofs, b = mesh.load_vector(x0)
    hist = np.empty((n_steps + 1, 2 + 3 * wheel.n_dof))
    hist[0] = Q0, float(b @ d[dofs]), *wheel.row()
    Q, newton_max = Q0, 0
    rhs = np.zeros((mesh.n_dof, 2), order="F")  # LAPACK's layout: no copies
    for n in range(1, n_steps + 1):
        dofs, b = mesh.load_vector(x0 + v * n * dt)
        rhs[:, 0] = M_mat @ ((4.0 / dt**2) * d + (4.0 / dt) * d_dot + d_ddot)
        rhs[:, 0] += C_mat @ ((2.0 / dt) * d + d_dot)
        rhs[:, 1] = 0.0
        rhs[dofs, 1] = b
        sol = sla.cho_solve_banded(factor, rhs, check_finite=False)
        # beam under the wheel: w_free - G Q (the load -Q b pushes down); the
        # wheel: u_pred + beta_v Q
        w_free, G = float(b @ sol[dofs, 0]), float(b @ sol[dofs, 1])
        u_pred, beta_v = wheel.predict()
        Q, it = contact_force(w_free - u_pred, G + beta_v, C_H, Q)
        newton_max = max(newton_max, it)

        d_new = sol[:, 0] - Q * sol[:, 1]
        d_ddot_new = (4.0 / dt**2) * (d_new - d) - (4.0 / dt) * d_dot - d_ddot
        d_dot = d_dot + 0.5 * dt * (d_ddot + d_ddot_new)
        d, d_ddot = d_new, d_ddot_new
        wheel.advance(Q)
        hist[n] = Q, float(b @ d[dofs]), *wheel.row()
    return hist, newton_max


def fe_run(
    track: Track,
    transition: Transition,
    vehicle: Vehicle,
    h: float,
    dt: float,
    x_end: float | None = None,
    pad: float = 30.0,
    x_report=(0.0, None),
) -> dict:
    """Run the moving vehicle over the transition with the FE peer.

    vehicle: a `Vehicle`, or any object with its attributes v_ratio, M, Q0, C_H and,
    for a sprung vehicle, m_bogie, k_primary, c_primary, m_body, k_secondary,
    c_secondary (absent ones read as 0; see `vehicle_chain`). h [m] element length,
    dt [s] time step, x_end [m] last wheel position (None: x_tc + lt/2 +
    DEFAULT_TAIL), pad [m] mesh beyond the travelled stretch at each end (undamped
    for PAD_MARGIN, then the absorbing ramp), x_report (x0, x1) [m] wheel positions
    to return (x1 None: x_end). The wheel starts in the steady state at x_start = x0
    - RUN_IN (the sprung masses at the wheel's displacement, all at rest); time is
    t = x/v (t = 0 at x = 0, as in transzone).

    Returns a dict of arrays over the reported steps: t [s], x = v t [m], Q [N]
    (>= 0 pushes the beam down), w [m] beam under the wheel and u [m] wheel (both
    positive upward), u_dot [m/s] wheel velocity; for a sprung vehicle u_b [m] the
    bogie and, with a body, u_c [m] the body (deviations from the static state);
    vehicle_y [m], vehicle_y_dot [m/s] (n_t, n_vehicle_dof) all the vehicle's
    displacements and velocities, wheel first; a_body [m/s^2] Newmark's
    acceleration of the top mass (body, else bogie, else wheel); the vehicle's
    energy: E_kin [J] kinetic, E_spring [J] in its springs, P_damp [W] dissipated in
    its dashpots, P_in = (Q - Q0) u_dot [W] delivered by the contact, and W_in,
    W_damp [J] the work of (Q - Q0) and of the dashpots from x_start, summed step
    by step with Newmark's own quadrature (du (f_n + f_n+1)/2, dt c v_mid^2), for
    which E_kin + E_spring - (W_in - W_damp) is constant to round-off. Also
    elapsed_s [s] (mesh, matrices and march) and the parameters used (h, dt, v,
    x_start, x_end, pad, x_mesh, n_dof, n_steps, newton_max, n_vehicle_dof,
    vehicle_masses, initial_condition).
    """
    if transition.profile is not None or transition.x_tc is None:
        raise ValueError("fe_run needs an Eq. (35) transition with an explicit `x_tc`.")
    if h <= 0 or dt <= 0:
        raise ValueError("`h` and `dt` must be positive.")
    if pad <= PAD_MARGIN:
        raise ValueError(f"`pad` must exceed PAD_MARGIN = {PAD_MARGIN} m.")
    masses, springs, dashpots = vehicle_chain(vehicle)
    t_start = time.perf_counter()
    k_left, _ = side_stiffness(track, transition)
    v = vehicle.v_ratio * c_ph_min(track.EI, track.rho, track.k_soft)
    if x_end is None:
        x_end = transition.x_tc + transition.lt / 2 + DEFAULT_TAIL
    x0, x1 = x_report
    x1 = float(x_end) if x1 is None else x1
    x_start, x_end = x0 - RUN_IN, float(x_end)
    mesh = Mesh(x_start - pad, x_end + pad, h)
    system = build_system(
        track,
        transition,
        mesh,
        x_start - PAD_MARGIN,
        x_end + PAD_MARGIN,
        pad - PAD_MARGIN,
    )
    state = initial_state(track, vehicle, mesh, v, x_start, system, k_left)
    dofs, b = mesh.load_vector(x_start)
    w_start = float(b @ state[0][dofs])
    u_start = w_start - (vehicle.Q0 / vehicle.C_H) ** (2.0 / 3.0)
    n_v = len(masses)
    if n_v == 1:
        wheel = OneMass(u_start, 0.0, 0.0, vehicle.M, vehicle.Q0, dt)
    else:
        zero = np.zeros(n_v)
        wheel = SprungChain(
            np.full(n_v, u_start), zero, zero, masses, springs, dashpots, vehicle.Q0, dt
        )
    n_steps = int(np.floor((x_end - x_start) / (v * dt) + 1e-9))
    hist, newton_max = march(
        mesh, system, state, wheel, vehicle, x_start, v, dt, n_steps
    )
    x = x_start + v * dt * np.arange(n_steps + 1)
    keep = (x >= x0 - 1e-9) & (x <= x1 + 1e-9)

    Q = hist[:, 0]
    y = hist[:, 2 : 2 + n_v]
    y_dot = hist[:, 2 + n_v : 2 + 2 * n_v]
    y_ddot = hist[:, 2 + 2 * n_v :]
    kinetic, spring, p_damp = vehicle_energy(y, y_dot, masses, springs, dashpots)
    f = Q - vehicle.Q0
    w_in = np.diff(y[:, 0]) * 0.5 * (f[:-1] + f[1:])
    y_dot_mid = 0.5 * (y_dot[:-1] + y_dot[1:])
    w_damp = dt * vehicle_energy(y[:-1], y_dot_mid, masses, springs, dashpots)[2]
    out = {
        "t": x[keep] / v,
        "x": x[keep],
        "Q": hist[keep, 0],
        "w": hist[keep, 1],
        "u": hist[keep, 2],
        "u_dot": y_dot[keep, 0],
    }
    for i, name in enumerate(("u_b", "u_c")[: n_v - 1], start=1):
        out[name] = y[keep, i]
    out.update(
        {
            "vehicle_y": y[keep],
            "vehicle_y_dot": y_dot[keep],
            "a_body": y_ddot[keep, -1],
            "E_kin": kinetic[keep],
            "E_spring": spring[keep],
            "P_damp": p_damp[keep],
            "P_in": (f * y_dot[:, 0])[keep],
            "W_in": np.concatenate(([0.0], np.cumsum(w_in)))[keep],
            "W_damp": np.concatenate(([0.0], np.cumsum(w_damp)))[keep],
            "elapsed_s": time.perf_counter() - t_start,
            "h": h,
            "dt": dt,
            "v": v,
            "x_start": x_start,
            "x_end": x_end,
            "pad": pad,
            "x_mesh": (float(mesh.x[0]), float(mesh.x[-1])),
            "n_dof": mesh.n_dof,
            "n_steps": n_steps,
            "newton_max": newton_max,
            "n_vehicle_dof": n_v,
            "vehicle_masses": tuple(masses),
            "initial_condition": f"left-side eigenfield at x = {x_start:g} m, run-in "
            f"{RUN_IN:g} m"
            + ("" if n_v == 1 else "; the sprung masses at rest at the wheel's u"),
        }
    )
    return out


# --- comparison helpers and the benchmark -----------------------------------------


def rms_difference(xa, Qa, xb, Qb, Q0, x0=0.0, x1=30.0, dx=0.005):
    """RMS of (Q_a - Q_b)/Q0 [-], both linearly interpolated on x in [x0, x1]."""
    grid = np.arange(x0, x1 + 0.5 * dx, dx)
    diff = np.interp(grid, xa, Qa) - np.interp(grid, xb, Qb)
    return float(np.sqrt(np.mean(diff**2)) / Q0)


def fig6_case():
    """Fig. 6 of the paper, soft to stiff: Table 1, p = 5, lt = 0.1 m, x_tc = 19 m."""
    return (
        Track(),
        Transition(p=5.0, lt=0.1, direction="soft-to-stiff", x_tc=19.0),
        Vehicle(),
    )


def convergence(case, h0, dt0, x_end, tol, max_levels):
    """FE runs halving h and dt until Q_max/Q0 changes by < tol; list of rows."""
    track, transition, vehicle = case
    rows = []
    for level in range(max_levels):
        h, dt = h0 / 2**level, dt0 / 2**level
        res = fe_run(track, transition, vehicle, h, dt, x_end=x_end)
        q = res["Q"] / vehicle.Q0
        rows.append(dict(h=h, dt=dt, qmax=q.max(), qmin=q.min(), res=res))
        print(
            f"{h:9.5f} {dt:11.3e} {q.max():11.5f} {q.min():11.5f} "
            f"{res['elapsed_s']:9.2f} {res['n_dof']:7d} {res['n_steps']:7d}",
            flush=True,
        )
        if len(rows) > 1 and abs(rows[-1]["qmax"] - rows[-2]["qmax"]) < tol:
            break
    return rows


def time_transzone(case, numerics):
    """(Result, wall time [s]) of transzone on the case (after a compile warm-up)."""
    from solver.params import Numerics
    from solver.simulate import simulate

    track, transition, vehicle = case
    simulate(
        track,
        Transition(p=transition.p, lt=transition.lt, x_tc=5.0),
        vehicle,
        Numerics(dx=0.2, f_max=500.0, length=9.0),
    )
    t0 = time.perf_counter()
    res = simulate(track, transition, vehicle, numerics)
    return res, time.perf_counter() - t0


def main(argv=None):
    from solver.params import Numerics

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="coarse settings (< 1 min)")
    ap.add_argument(
        "--length",
        type=float,
        default=None,
        help="transzone's computational length L [m] (default: automatic)",
    )
    args = ap.parse_args(argv)
    case = fig6_case()
    Q0, x_end = case[2].Q0, 30.0
    if args.quick:
        levels, tol = 3, 1e-2
        numerics = Numerics(dx=0.1, f_max=2000.0, length=args.length or 40.0)
    else:
        levels, tol = 7, 1e-3
        numerics = Numerics(dx=0.05, f_max=8000.0, length=args.length)

    print("Fig. 6 soft-to-stiff (p = 5, lt = 0.1 m, x_tc = 19 m, M = 750 kg, 0.9 c)")
    print(f"FE peer, halving h and dt until Q_max/Q0 changes by < {tol:g}:")
    print(
        f"{'h [m]':>9} {'dt [s]':>11} {'Q_max/Q0':>11} {'min Q/Q0':>11} "
        f"{'wall [s]':>9} {'dofs':>7} {'steps':>7}"
    )
    rows = convergence(case, 0.2, 5e-4, x_end, tol, levels)
    ref = rows[-1]
    change = abs(ref["qmax"] - rows[-2]["qmax"])
    state = "converged" if change < tol else "NOT converged, coarse reference"
    print(
        f"reference FE (finest run): Q_max/Q0 = {ref['qmax']:.5f}, last change "
        f"{change:.1e} ({state})"
    )

    tz, tz_time = time_transzone(case, numerics)
    tz_qmax, tz_qmin = tz.Q.max() / Q0, tz.Q.min() / Q0
    tz_err = abs(tz_qmax - ref["qmax"])
    tz_rms = rms_difference(tz.x, tz.Q, ref["res"]["x"], ref["res"]["Q"], Q0, 0, x_end)
    print(
        f"\ntranszone dx = {numerics.dx} m, f_max = {numerics.f_max:g} Hz, "
        f"length = {numerics.length} (used L = {tz.summary['length']:g} m): "
        f"status {tz.status}"
    )
    print(
        f"  Q_max/Q0 = {tz_qmax:.5f}, min Q/Q0 = {tz_qmin:.5f}, wall {tz_time:.2f} s "
        f"(solver's own elapsed_s {tz.summary['elapsed_s']:.2f} s)"
    )
    print(
        f"  vs reference FE: |dQ_max|/Q0 = {tz_err:.2e}, "
        f"RMS(dQ)/Q0 over [0, {x_end:g}] m = {tz_rms:.2e}"
    )
    equal = next(r for r in rows if abs(r["qmax"] - ref["qmax"]) <= tz_err)
    eq_rms = rms_difference(
        equal["res"]["x"], equal["res"]["Q"], ref["res"]["x"], ref["res"]["Q"], Q0
    )
    eq_tz = rms_difference(equal["res"]["x"], equal["res"]["Q"], tz.x, tz.Q, Q0)
    print(
        f"\nFE at equal accuracy (coarsest run with |dQ_max| <= transzone's): "
        f"h = {equal['h']:g} m, dt = {equal['dt']:.3e} s"
    )
    print(
        f"  Q_max/Q0 = {equal['qmax']:.5f}, min Q/Q0 = {equal['qmin']:.5f}, "
        f"wall {equal['res']['elapsed_s']:.2f} s ({tz_time:.2f} s for transzone)"
    )
    print(
        f"  RMS(dQ)/Q0 over [0, {x_end:g}] m: vs reference FE {eq_rms:.2e}, "
        f"vs transzone {eq_tz:.2e}"
    )
    if equal is ref:
        print("  (only the finest FE run, the reference itself, is that accurate)")


if __name__ == "__main__":
    main()

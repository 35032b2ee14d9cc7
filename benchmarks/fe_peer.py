"""Finite-element peer of transzone: the same model, an independent method.

    python3 benchmarks/fe_peer.py [--quick]

The model is the paper's (paper.md, Eqs. 1-3 and 35-36): an infinite Euler-Bernoulli
beam (EI [N m^2], rho [kg/m]) on a Kelvin foundation k(x) [N/m^2], c(x) = 2 zeta
sqrt(rho k(x)) [N s/m^2], with a loaded one-mass oscillator (M [kg], dead load Q0 [N])
moving in +x at v = v_ratio c_ph,min(k_soft), c_ph,min = (4 EI k / rho^2)^(1/4), in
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

Extension, several contact points (`fe_run_vehicle`; `fe_run` and its `Vehicle`
path are unchanged): a linear vehicle on J wheels on the one rail (all masses one
rail's share), wheel j at x_j(t) = v t - d_j (d_0 = 0 the leading wheel, d_j > 0
behind it), each with its own Hertz contact Q_j = C_H (w(x_j) - u_j)^(3/2) when
positive, else 0 (loss and re-contact per wheel). A `VehicleModel` holds M, C, K
(deviations from the static state), the contacts' kinematics B (u = B^T y) and the
offsets d_j:

    M y'' + C y' + K y = B (Q - Q0),   beam load sum_j -Q_j delta(x - x_j).

Builders from named parameters: `bogie_model` (2 wheels, bogie bounce and pitch,
a body share's bounce: 5 DOFs), `car_model` (4 wheels, 2 bogies, body bounce and
pitch: 10 DOFs), `rigid_bogie_model` (one rigid body on 2 wheels), `chain_model`
(the one-contact chain of `fe_run`), and `rose_double_deck` (Deltares ROSE's Dutch
double-deck coach, `ROSE_DOUBLE_DECK`). Pitch is positive nose-up (the end ahead
rises). Per step the J contacts are coupled through the beam (G_ij = b_i . A^-1
b_j: one extra right-hand side per wheel with the factored effective matrix) and
through the vehicle's condensed Newmark compliance beta = B^T A_v^-1 B; the J
coupled Hertz equations are solved by a damped Newton iteration on the
penetrations with an implicit active set (`contact_forces`). The initial beam state
is the superposed steady state of all the moving dead loads (the single-load
eigenfields shifted by d_j), every wheel in static equilibrium on it and the
vehicle at rest in its unstrained static state (`VehicleModel.static_state`).
Numerical coupling of far-apart wheels: at h = 0.1 m, dt = 0.25 ms a wheel 50 to
300 m behind another, with the suspension decoupled, differs from the same wheel
alone by 0.9e-4 to 2.1e-4 Q0 (high-frequency waves, which Newmark's average
acceleration hardly damps: 1.0e-5 Q0 at h/2, dt/2), the leading wheel by 1e-7 to
7e-6 Q0 (tests/test_fe_peer.py).

Extension, rail-top geometry (unevenness; `fe_run` and `fe_run_vehicle`, argument
`rail`): r(x) [m], the rail top's elevation at rest at the absolute position x
(positive upward: a settlement dip has r < 0), a numpy-vectorised callable. It
enters only the Hertz law, whose compression at wheel j becomes d_j = w(x_j) +
r(x_j) - u_j; the beam's equations do not change. The wheels start in static
equilibrium on the rail top, u_j = w(x_j) + r(x_j) - (Q0_j/C_H)^(2/3), and the
vehicle in its static state on them. rail = None: the straight rail, the
original code path bit for bit (r = 0 gives the same numbers too).

Extension, track shapes (`fe_run` and `fe_run_vehicle`; the fields are read with
getattr, absent ones as the paper's single change): Transition.shape
'sine-squared' (Eq. 35), 'linear' or 'steps', each change of stiffness centred at c
acting over [c - lt/2, c + lt/2] (lt = 0: a jump at c); 'steps' is a staircase of
n = Transition.steps (default 4, 1 <= n <= 50) equal jumps of (k_after -
k_before)/n, the i-th (i = 1..n) at x_i = c - lt/2 + (i - 1/2) lt/n (n = 1 or lt
= 0: one jump at c; `step_positions`); structure_length Ls [m] > 0 a
structure (bridge, culvert) whose two changes are Ls apart; slab_length Lb [m] > 0
an approach slab at k_b = slab_p k_soft (slab_p None: sqrt(p)) between the soft and
the stiff level, Lb between the centres of its changes. Along +x, soft-to-stiff
(stiff-to-soft swaps k_s = k_soft and k_t = p k_s; k_b stays):
[k_s] @x_tc [k_b] @x_tc + Lb [k_t] @x_tc + Lb + Ls [k_b] @x_tc + 2 Lb + Ls [k_s],
without the k_b levels when Lb = 0 and without the last two changes when Ls = 0
(`stiffness_changes`). A user profile (Transition.profile = (xs, ks), linear in
between, constant beyond its ends) is placed with the last sample of its leading
constant run at x_tc; the speed reference is then min(ks[0], ks[-1]) and the left
side (the initial eigenfield) ks[0]. The elements are cut at every kink (every c
+- lt/2, every jump x_i of 'steps', every sample), and the pads' critical damping
is that of the two far sides. The paper's single change computes what it did
before, bit for bit.

Extension, a damping ratio per profile sample: Transition.profile may also be a
triple (xs, ks, zetas), zetas [-] >= 0 at the same placed positions as ks; the
foundation damping is then c(x) = 2 zeta(x) sqrt(rho k(x)), zeta(x) linear between
the samples and constant beyond the first and last (`damping_ratio`,
`foundation_damping_field`), and Track.zeta is not used at all: neither in the
matrices (the pads' foundation part included: zetas[0], zetas[-1] beyond the
ends; their absorbing part is a multiple of the critical 2 sqrt(rho k) and never
used Track.zeta) nor in the left side's steady state, whose c is 2 zetas[0]
sqrt(rho ks[0]) (`side_damping_ratio`). A pair (xs, ks) computes what it did
before, bit for bit.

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
DEFAULT_TAIL = 10.0  # x_end - (the last change's end) when x_end is None [m]
NEWTON_RTOL = 1e-13  # relative step at which the contact Newton iteration stops
NEWTON_MAXITER = 60
SHAPES = ("sine-squared", "linear", "steps")  # Transition.shape: a change of k
DEFAULT_STEPS = 4  # Transition.steps when absent: the jumps of a 'steps' change
MAX_STEPS = 50  # the largest Transition.steps the peer accepts


# --- the model --------------------------------------------------------------------


def c_ph_min(EI, rho, k):
    """Minimum phase velocity [m/s] of a beam on a Winkler foundation.

    omega^2 = (EI kappa^4 + k)/rho gives c^2 = (EI kappa^2 + k/kappa^2)/rho, least at
    kappa^4 = k/EI: c_min = (4 EI k / rho^2)^(1/4).
    """
    return (4.0 * EI * k / rho**2) ** 0.25


def reference_stiffness(track: Track, transition: Transition):
    """k [N/m^2] of the speed reference c_ph,min: Track.k_soft, or for a user
    profile the softer of its two ends."""
    if transition.profile is not None:
        ks = profile_samples(transition)[1]
        return float(min(ks[0], ks[-1]))
    return track.k_soft


def profile_arrays(transition: Transition):
    """(xs [m], ks [N/m^2], zetas [-] or None) of Transition.profile as given (xs
    not yet placed), validated: a pair (xs, ks) or a triple (xs, ks, zetas), each
    a 1-D array of >= 2 samples, xs increasing, ks > 0, zetas finite and >= 0.
    Raises ValueError naming `profile` otherwise."""
    try:
        arrays = [np.asarray(a, dtype=float) for a in transition.profile]
    except (TypeError, ValueError):
        arrays = []
    if len(arrays) not in (2, 3):
        raise ValueError(
            "`profile` must be a pair (x [m], k [N/m^2]) or a triple (x [m], k "
            "[N/m^2], zeta [-])."
        )
    xs, ks = arrays[:2]
    ok = xs.ndim == 1 and xs.shape == ks.shape and xs.size >= 2
    if not (ok and np.all(np.diff(xs) > 0) and np.all(ks > 0)):
        raise ValueError(
            "`profile` must be two 1-D arrays of >= 2 samples, x [m] increasing and "
            "k [N/m^2] > 0."
        )
    if len(arrays) == 2:
        return xs, ks, None
    zetas = arrays[2]
    if not (zetas.shape == xs.shape and np.all(np.isfinite(zetas) & (zetas >= 0))):
        raise ValueError(
            "`profile`'s third array, the damping ratios zeta [-], must have one "
            "finite value >= 0 per sample."
        )
    return xs, ks, zetas


def profile_samples(transition: Transition):
    """(x [m], k [N/m^2]) of the user profile at their absolute positions.

    The last sample of the leading constant run (the largest i with ks[0] = ... =
    ks[i]) lies at x_tc: x = x_tc + xs - xs[i]. Raises ValueError naming `profile`
    for samples that are not a profile (`profile_arrays`). A triple's zetas lie at
    the same x (`profile_damping_ratios`).
    """
    xs, ks, _ = profile_arrays(transition)
    changed = np.flatnonzero(ks != ks[0])
    i0 = int(changed[0]) - 1 if changed.size else ks.size - 1
    return transition.x_tc + (xs - xs[i0]), ks


def profile_damping_ratios(transition: Transition):
    """(x [m], zeta [-]) of a triple profile (xs, ks, zetas), at the absolute
    positions of `profile_samples`; None without a profile or for a pair (the
    damping ratio is then Track.zeta)."""
    if transition.profile is None:
        return None
    zetas = profile_arrays(transition)[2]
    if zetas is None:
        return None
    return profile_samples(transition)[0], zetas


def stiffness_changes(track: Track, transition: Transition):
    """(levels [N/m^2], centres [m]) of a track shape: its n + 1 constant levels
    along +x and the centres of the n changes of stiffness between them.

    k_s = k_soft, k_t = p k_s, k_b = slab_p k_s (slab_p None: sqrt(p)); "@c" a
    change centred at c, Lb = slab_length, Ls = structure_length (0: none):

        neither:   [k_s] @x_tc [k_t]
        slab:      [k_s] @x_tc [k_b] @x_tc + Lb [k_t]
        structure: [k_s] @x_tc [k_t] @x_tc + Ls [k_s]
        both:      [k_s] @x_tc [k_b] @x_tc + Lb [k_t] @x_tc + Lb + Ls [k_b]
                   @x_tc + 2 Lb + Ls [k_s]

    for 'soft-to-stiff'; 'stiff-to-soft' swaps k_s and k_t (k_b stays). The new
    fields are read with getattr (absent: the paper's single change); raises
    ValueError naming a field outside its range (`steps` only for 'steps').
    """
    shape = getattr(transition, "shape", "sine-squared")
    if shape not in SHAPES:
        raise ValueError(f"`shape` = {shape!r} must be one of {SHAPES}.")
    if shape == "steps":
        step_count(transition)
    lt = transition.lt
    lengths = {}
    for name in ("slab_length", "structure_length"):
        value = float(getattr(transition, name, 0.0))
        if not (np.isfinite(value) and (value == 0.0 or value >= lt)):
            raise ValueError(
                f"`{name}` = {value!r} m must be 0 or >= `lt` = {lt!r} m (the "
                "changes of stiffness must not overlap)."
            )
        lengths[name] = value
    Lb, Ls = lengths["slab_length"], lengths["structure_length"]
    soft, stiff = track.k_soft, track.k_soft * transition.p
    slab_p = getattr(transition, "slab_p", None)
    slab_p = np.sqrt(transition.p) if slab_p is None else float(slab_p)
    if not (np.isfinite(slab_p) and slab_p > 0.0):
        raise ValueError(f"`slab_p` = {slab_p!r} must be > 0.")
    slab = soft * slab_p
    near, far = (soft, stiff)
    if transition.direction != "soft-to-stiff":
        near, far = far, near
    levels, centres, c = [near], [], transition.x_tc
    if Lb > 0.0:
        levels.append(slab)
        centres.append(c)
        c = c + Lb
    levels.append(far)
    centres.append(c)
    if Ls > 0.0:
        c = c + Ls
        if Lb > 0.0:
            levels.append(slab)
            centres.append(c)
            c = c + Lb
        levels.append(near)
        centres.append(c)
    return levels, centres


def step_count(transition: Transition):
    """n = Transition.steps (absent: DEFAULT_STEPS), the jumps of each 'steps'
    change, as an int; raises ValueError naming `steps` unless it is a whole
    number (an int, or a float such as 4.0, as the solver's Transition accepts;
    not a bool) in [1, MAX_STEPS]."""
    n = getattr(transition, "steps", DEFAULT_STEPS)
    number = isinstance(n, (int, float, np.integer, np.floating))
    if not (number and not isinstance(n, bool) and 1 <= n <= MAX_STEPS and n == int(n)):
        raise ValueError(
            f"`steps` = {n!r} must be a whole number of jumps in [1, {MAX_STEPS}]."
        )
    return int(n)


def step_positions(c, lt, n):
    """x [m] of the n jumps of a 'steps' change centred at c over lt: x_i = c -
    lt/2 + (i - 1/2) lt/n, i = 1..n, written as c + lt (2 i - 1 - n)/(2 n) so that
    n = 1 (and lt = 0) gives c exactly and the jumps are symmetric about c."""
    i = np.arange(1, n + 1)
    return c + lt * ((2 * i - 1 - n) / (2 * n))


def side_stiffness(track: Track, transition: Transition):
    """(k_left, k_right) [N/m^2]: the foundation before the first change of
    stiffness and after the last (a structure's far side is its near side; a
    profile's first and last samples)."""
    if transition.profile is not None:
        ks = profile_samples(transition)[1]
        return float(ks[0]), float(ks[-1])
    levels = stiffness_changes(track, transition)[0]
    return levels[0], levels[-1]


def foundation_stiffness(x, track: Track, transition: Transition):
    """k(x) [N/m^2] at x [m] (an array).

    A track shape: its levels (`stiffness_changes`) joined by changes over [c -
    lt/2, c + lt/2], sine-squared k_before + (k_after - k_before) sin^2(pi/2 s)
    (Eq. 35) or linear k_before + (k_after - k_before) s, s = (x - c)/lt + 1/2;
    lt = 0 a jump at c. 'steps': k_before + (k_after - k_before) j/n, j the
    number of jumps x_i <= x (`step_positions`; j = n is k_after itself, so n =
    1 is the jump at c bit for bit). A user profile: its samples
    (`profile_samples`), linear in between and constant beyond its ends (it
    replaces the shape: p, lt, direction and the shape's fields are then
    ignored); a triple's zetas are read by `damping_ratio`, not here.
    """
    x = np.asarray(x, dtype=float)
    if transition.profile is not None:
        xs, ks = profile_samples(transition)
        return np.interp(x, xs, ks)
    levels, centres = stiffness_changes(track, transition)
    lt = transition.lt
    shape = getattr(transition, "shape", "sine-squared")
    sine = shape == "sine-squared"
    k = np.full(x.shape, levels[0])
    for c, k_before, k_after in zip(centres, levels[:-1], levels[1:], strict=True):
        if lt == 0.0:
            k = np.where(x < c, k, k_after)
            continue
        if shape == "steps":
            n = step_count(transition)
            j = np.searchsorted(step_positions(c, lt, n), x, side="right")
            stair = k_before + (k_after - k_before) * (j / n)
            k = np.where(j > 0, np.where(j == n, k_after, stair), k)
            continue
        # for the paper's single change, the expressions of Eq. (35) as before
        # (k_before + (k_after - k_before) sin^2(0) = k_before), bit for bit
        s_raw = (x - c) / lt + 0.5
        s = np.clip(s_raw, 0.0, 1.0)
        ramp = np.sin(0.5 * np.pi * s) ** 2 if sine else s
        k = np.where(s_raw > 0.0, k_before + (k_after - k_before) * ramp, k)
    return k


def foundation_breaks(track: Track, transition: Transition):
    """x [m] of the kinks and jumps of k(x), increasing: every c +- lt/2 of the
    changes (c twice for a jump), every jump x_i of a 'steps' change (k is
    continuous at c +- lt/2 there; lt = 0: c twice, as the jump), or every sample
    of a profile."""
    if transition.profile is not None:
        return [float(x) for x in profile_samples(transition)[0]]
    lt = transition.lt
    centres = stiffness_changes(track, transition)[1]
    if getattr(transition, "shape", "sine-squared") == "steps" and lt != 0.0:
        n = step_count(transition)
        return [float(b) for c in centres for b in step_positions(c, lt, n)]
    return [b for c in centres for b in (c - lt / 2, c + lt / 2)]


def foundation_end(track: Track, transition: Transition):
    """x [m] where the last change of stiffness ends (c_last + lt/2; for 'steps'
    its last jump, c_last + lt/2 - lt/(2 n); or the profile's last sample)."""
    return foundation_breaks(track, transition)[-1]


def foundation_damping(k, track: Track, zeta=None):
    """c = 2 zeta sqrt(rho k) [N s/m^2] for stiffness k [N/m^2] (Eq. 36); zeta [-]
    a number or an array broadcasting with k (None: Track.zeta)."""
    zeta = track.zeta if zeta is None else zeta
    return 2.0 * zeta * np.sqrt(track.rho * np.asarray(k, dtype=float))


def damping_ratio(x, track: Track, transition: Transition):
    """zeta(x) [-] at x [m] (an array): a triple profile's zetas, linear between
    its samples and constant beyond its ends (`profile_damping_ratios`); else
    Track.zeta everywhere."""
    x = np.asarray(x, dtype=float)
    samples = profile_damping_ratios(transition)
    if samples is None:
        return np.full(x.shape, track.zeta)
    return np.interp(x, *samples)


def side_damping_ratio(track: Track, transition: Transition):
    """(zeta_left, zeta_right) [-] of the two far sides: a triple profile's first
    and last zetas, else Track.zeta twice."""
    samples = profile_damping_ratios(transition)
    if samples is None:
        return track.zeta, track.zeta
    return float(samples[1][0]), float(samples[1][-1])


def foundation_damping_field(x, track: Track, transition: Transition):
    """c(x) = 2 zeta(x) sqrt(rho k(x)) [N s/m^2] of the foundation at x [m] (an
    array; without the pads' absorbing damping): `foundation_stiffness` and, for
    a triple profile, `damping_ratio` (else Track.zeta, as `foundation_damping`)."""
    k = foundation_stiffness(x, track, transition)
    samples = profile_damping_ratios(transition)
    if samples is None:
        return foundation_damping(k, track)
    return foundation_damping(k, track, np.interp(np.asarray(x, dtype=float), *samples))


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
    breaks = np.asarray(breaks, dtype=float)
    inner = np.sort(breaks[(breaks > x0) & (breaks < x0 + h)])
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
        return foundation_damping_field(x, track, transition) + pad_damping(
            x, x_lo, x_hi, ramp, c_pad_l, c_pad_r
        )

    def rho_of(x):
        return np.full_like(x, track.rho)

    # sorted, so that an element's cuts are in order (as they were for the
    # paper's single change: its two kinks lie between x_lo and x_hi)
    breaks = sorted([*foundation_breaks(track, transition), x_lo, x_hi])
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

    R0 [m] is the penetration w + r - u (r the rail geometry, 0 for a straight rail)
    if Q were 0, beta [m/N] the compliance of beam plus wheel for this step. f(Q) =
    Q - C_H (R0 - beta Q)^(3/2) is increasing and concave on [0, R0/beta), so
    Newton from any Q with f(Q) <= 0 rises monotonically to the root and never
    leaves the interval. R0 <= 0: contact lost, Q = 0.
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


def rail_elevation(rail, x):
    """r(x) [m] of the rail geometry `rail` (a callable, see fe_run) at the positions
    x [m], an array of x's shape; raises ValueError naming `rail` otherwise."""
    x = np.asarray(x, dtype=float)
    if not callable(rail):
        raise ValueError(f"`rail` must be None or a callable r(x) [m], not {rail!r}.")
    try:
        r = np.broadcast_to(np.asarray(rail(x), dtype=float), x.shape)
    except (TypeError, ValueError) as exc:
        raise ValueError(
            f"`rail`(x) must return elevations [m] of x's shape {x.shape}: {exc}"
        ) from None
    if not np.all(np.isfinite(r)):
        raise ValueError("`rail`(x) must return finite elevations [m].")
    return np.array(r)


def initial_state(track, vehicle, mesh, v, x0, system, k_left, zeta_left=None):
    """Nodal (d, d_dot, d_ddot) of the steady state with the load Q0 at x0 [m].

    Eigenfield of the homogeneous left side (k_left [N/m^2], damping ratio
    zeta_left [-], None: Track.zeta), Hermite-interpolated (w, w' at nodes);
    velocity -v dW/dxi; acceleration solved from M a = f - C d_dot - K d.
    """
    M_mat, C_mat, K_mat = system
    c_left = float(foundation_damping(k_left, track, zeta_left))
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


def march(mesh, system, state, wheel, vehicle, x0, v, dt, n_steps, rail_r=None):
    """Newmark average acceleration for beam and vehicle, n_steps from x0 [m].

    state: nodal (d, d_dot, d_ddot) at x0; wheel: the vehicle's stepper at x0
    (`OneMass` or `SprungChain`, which carries the vehicle's state); rail_r
    (n_steps + 1,) [m] the rail geometry at the wheel, x0 + v n dt, or None (a
    straight rail: the original expressions). Returns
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
        if rail_r is None:
            R0 = w_free - u_pred
        else:
            R0 = w_free + rail_r[n] - u_pred
        Q, it = contact_force(R0, G + beta_v, C_H, Q)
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
    rail=None,
) -> dict:
    """Run the moving vehicle over the transition with the FE peer.

    transition: a `Transition` with an explicit x_tc (any track shape or a user
    profile, see `foundation_stiffness`; a triple profile (xs, ks, zetas) also
    sets the damping ratio per sample, `damping_ratio`); vehicle: a `Vehicle`, or
    any object with its attributes v_ratio, M, Q0, C_H and, for a sprung vehicle,
    m_bogie, k_primary, c_primary, m_body, k_secondary, c_secondary (absent ones
    read as 0; see `vehicle_chain`). h [m] element length, dt [s] time step, x_end
    [m] last wheel position (None: DEFAULT_TAIL behind the end of the last change
    of stiffness, `foundation_end`), pad [m] mesh beyond the travelled stretch at
    each end (undamped for PAD_MARGIN, then the absorbing ramp), x_report (x0, x1) [m]
    wheel positions to return (x1 None: x_end). The wheel starts in the steady state
    at x_start = x0 - RUN_IN (the sprung masses at the wheel's displacement, all at
    rest); time is t = x/v (t = 0 at x = 0, as in transzone). rail: None (a straight
    rail) or a numpy-vectorised callable r(x) [m], the rail top's elevation at rest
    at the absolute position x [m] (positive upward: a dip has r < 0); the Hertz
    compression is then w + r - u, and the wheel starts at u = w + r(x_start) -
    (Q0/C_H)^(2/3).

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
    which E_kin + E_spring - (W_in - W_damp) is constant to round-off; with a
    rail, r [m] its elevation under the wheel (Q = C_H (w + r - u)^(3/2)). Also
    elapsed_s [s] (mesh, matrices and march) and the parameters used (h, dt, v,
    x_start, x_end, pad, x_mesh, n_dof, n_steps, newton_max, n_vehicle_dof,
    vehicle_masses, initial_condition).
    """
    if transition.x_tc is None:
        raise ValueError("fe_run needs a transition with an explicit `x_tc`.")
    if h <= 0 or dt <= 0:
        raise ValueError("`h` and `dt` must be positive.")
    if pad <= PAD_MARGIN:
        raise ValueError(f"`pad` must exceed PAD_MARGIN = {PAD_MARGIN} m.")
    masses, springs, dashpots = vehicle_chain(vehicle)
    t_start = time.perf_counter()
    k_left, _ = side_stiffness(track, transition)
    k_ref = reference_stiffness(track, transition)
    v = vehicle.v_ratio * c_ph_min(track.EI, track.rho, k_ref)
    if x_end is None:
        x_end = foundation_end(track, transition) + DEFAULT_TAIL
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
    n_steps = int(np.floor((x_end - x_start) / (v * dt) + 1e-9))
    # the wheel's positions as `march` computes them (x0 + v n dt)
    rail_r = None
    if rail is not None:
        rail_r = rail_elevation(rail, x_start + v * np.arange(n_steps + 1) * dt)
    zeta_left = side_damping_ratio(track, transition)[0]
    state = initial_state(track, vehicle, mesh, v, x_start, system, k_left, zeta_left)
    dofs, b = mesh.load_vector(x_start)
    w_start = float(b @ state[0][dofs])
    top = w_start if rail_r is None else w_start + float(rail_r[0])  # rail top
    u_start = top - (vehicle.Q0 / vehicle.C_H) ** (2.0 / 3.0)
    n_v = len(masses)
    if n_v == 1:
        wheel = OneMass(u_start, 0.0, 0.0, vehicle.M, vehicle.Q0, dt)
    else:
        zero = np.zeros(n_v)
        wheel = SprungChain(
            np.full(n_v, u_start), zero, zero, masses, springs, dashpots, vehicle.Q0, dt
        )
    hist, newton_max = march(
        mesh, system, state, wheel, vehicle, x_start, v, dt, n_steps, rail_r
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
            + ("" if n_v == 1 else "; the sprung masses at rest at the wheel's u")
            + ("" if rail_r is None else "; the wheel on the rail top r(x_start)"),
        }
    )
    if rail_r is not None:
        out["r"] = rail_r[keep]
    return out


# --- several contact points: vehicles on J wheels ----------------------------------

G_ACC = 9.81  # [m/s^2], for the default static wheel loads
C_H_TABLE1 = 1.1864e11  # Hertz constant [N/m^1.5] (Table 1)
ARMIJO = 1e-4  # sufficient decrease of |F|_2 in the damped Newton iteration
MAX_HALVINGS = 40  # line-search halvings before a step is taken as it is
# run-in of `fe_run_vehicle` [m]: closely spaced wheels start with a larger transient
# (the continuous eigenfields' mismatch with the discrete steady state adds up at
# the neighbours: |Q/Q0 - 1| up to 1.9e-3 in the first metres at h = 0.1 m, dt =
# 0.25 ms, against 0.7e-3 for one wheel), which decays to the node-crossing floor
# (~5e-4) after about 13 m
RUN_IN_VEHICLE = 15.0

# Dutch double-deck coach (VIRM), one rail's share, Deltares ROSE,
# rose/pre_process/default_trains.py, set_double_dekker_train: cart mass 50e3/2,
# inertia 128.8e3/2, secondary 2708e3 N/m and 64e3 N s/m per bogie, bogie distances
# +-9.95 m; bogie mass 6e3/2, inertia 0.31e3/2, primary 4800e3 N/m and 0.25e3 N s/m
# per wheel, wheel distances +-1.25 m; wheel 1.5e3 kg
ROSE_DOUBLE_DECK = dict(
    m_w=1500.0,
    m_b=3000.0,
    I_b=155.0,
    m_c=25000.0,
    I_c=64.4e3,
    k_p=4.8e6,
    c_p=250.0,
    k_s=2.708e6,
    c_s=64e3,
    a=1.25,
    b=9.95,
)


class VehicleModel:
    """A linear vertical vehicle on J wheels, in deviations from its static state:

        M y'' + C y' + K y = B (Q - Q0),    u = B^T y,

    y (n,) [m, rad] the DOFs, Q, Q0 (J,) [N] the contact forces and static wheel
    loads, u (J,) [m] the wheels' displacements at the contacts (positive upward),
    B (n, J) [-, m] the contacts' kinematics (a column of the identity for a wheel
    DOF; the force Q_j does the work Q_j u_j). Wheel j runs at x_j(t) = v t - d_j,
    d_0 = 0 the leading wheel. At Q = Q0 a y in the null space of K (no spring
    strained) is static: that is the vehicle's static state whatever the wheels'
    heights, and how the dead load is split among the masses does not matter.

    Attributes: name, mass, damping, stiffness (n, n) [kg | kg m^2, N s/m, N/m],
    contact (n, J), offsets d (J,) [m], Q0 (J,) [N], C_H [N/m^1.5], v_ratio [-] (of
    c_ph,min of the soft side, as Vehicle.v_ratio), dof_names (n,), contact_dofs
    (J,) the wheel DOFs (None when the contacts are not DOFs, the rigid bogie),
    body_dof the index of the body's bounce (a_body), springs: tuples (name, k
    [N/m], c [N s/m], e (n,)) whose elongation is e . y (K = sum k e e^T, C = sum
    c e e^T; kept for inspection, empty for the rigid bogie).
    """

    def __init__(
        self,
        name,
        mass,
        stiffness,
        damping,
        contact,
        offsets,
        Q0,
        *,
        C_H=C_H_TABLE1,
        v_ratio=0.9,
        dof_names=None,
        contact_dofs=None,
        body_dof=None,
        springs=(),
    ):
        self.name = name
        self.mass = np.array(mass, dtype=float)
        self.stiffness = np.array(stiffness, dtype=float)
        self.damping = np.array(damping, dtype=float)
        self.contact = np.array(contact, dtype=float)
        n = self.mass.shape[0]
        if self.contact.ndim == 1:
            self.contact = self.contact[:, None]
        J = self.contact.shape[1]
        self.offsets = np.array(offsets, dtype=float).reshape(J)
        self.Q0 = np.broadcast_to(np.asarray(Q0, dtype=float), (J,)).copy()
        self.C_H, self.v_ratio = float(C_H), float(v_ratio)
        self.dof_names = tuple(dof_names or (f"y{i}" for i in range(n)))
        self.contact_dofs = None if contact_dofs is None else tuple(contact_dofs)
        self.body_dof = n - 1 if body_dof is None else int(body_dof)
        self.springs = tuple(springs)
        for mat, what in ((self.stiffness, "stiffness"), (self.damping, "damping")):
            if mat.shape != (n, n) or not np.allclose(mat, mat.T, rtol=1e-14, atol=0):
                raise ValueError(f"{name}: `{what}` must be symmetric ({n} x {n}).")
        if self.contact.shape[0] != n or len(self.dof_names) != n:
            raise ValueError(f"{name}: contact/dof_names do not match {n} DOFs.")
        if np.any(np.linalg.eigvalsh(self.mass) <= 0.0):
            raise ValueError(f"{name}: the mass matrix must be positive definite.")
        if self.offsets[0] != 0.0 or np.any(np.diff(self.offsets) <= 0.0):
            raise ValueError(f"{name}: offsets must be 0 = d_0 < d_1 < ... [m].")
        if not (np.all(self.Q0 > 0.0) and self.C_H > 0.0 and self.v_ratio > 0.0):
            raise ValueError(f"{name}: Q0, C_H and v_ratio must be positive.")

    @property
    def n_wheels(self):
        return self.contact.shape[1]

    @property
    def n_dof(self):
        return self.mass.shape[0]

    def static_state(self, u):
        """y (n,) [m, rad] in the null space of K with B^T y = u (the wheels' static
        heights u (J,) [m]): all springs unstrained, so at Q = Q0 it is at rest.

        Raises ValueError if no such y exists (the suspension cannot take the
        wheels to these heights without straining a spring)."""
        K = self.stiffness
        scale = max(float(np.abs(K).max()), 1.0)
        N = sla.null_space(K / scale, rcond=1e-10)
        coef = np.linalg.lstsq(self.contact.T @ N, u, rcond=None)[0]
        y = N @ coef
        if not np.allclose(self.contact.T @ y, u, rtol=1e-12, atol=1e-18):
            raise ValueError(f"{self.name}: no static state with these wheel heights.")
        return y


def _assemble_suspension(n, springs):
    """K, C (n, n) from springs (name, k, c, e): K = sum k e e^T, C = sum c e e^T."""
    K, C = np.zeros((n, n)), np.zeros((n, n))
    for _, k, c, e in springs:
        K += k * np.outer(e, e)
        C += c * np.outer(e, e)
    return K, C


def _unit(n, *pairs):
    """Vector (n,) with e[i] = value for the (i, value) pairs (accumulated)."""
    e = np.zeros(n)
    for i, value in pairs:
        e[i] += value
    return e


def _default_q0(Q0, total_mass, J):
    """Q0 (J,) [N]: given, or the symmetric vehicle's weight shared equally."""
    if Q0 is None:
        return np.full(J, G_ACC * total_mass / J)
    return np.broadcast_to(np.asarray(Q0, dtype=float), (J,)).copy()


def bogie_model(
    *,
    m_w,
    m_b,
    I_b,
    m_c,
    k_p,
    c_p,
    k_s,
    c_s,
    a,
    Q0=None,
    C_H=C_H_TABLE1,
    v_ratio=0.9,
    name="bogie",
):
    """A bogie on two wheels with a car body share: 5 DOFs, one rail's share.

    m_w [kg] each wheel, m_b [kg] and I_b [kg m^2] the bogie frame (bounce, pitch),
    m_c [kg] the body share on the bogie (bounce only), k_p [N/m], c_p [N s/m] the
    primary suspension of each wheel, k_s, c_s the secondary at the bogie centre,
    a [m] half the wheelbase (wheels at d = 0 and 2a). DOFs y = (u0, u1, z_b, th_b,
    z_c): the leading and trailing wheel, the bogie's bounce and pitch (positive
    nose-up: the leading end, at +a, rises by a th_b) and the body's bounce. Q0
    None: g (2 m_w + m_b + m_c)/2 per wheel. Returns a `VehicleModel` (contact_dofs
    (0, 1), offsets (0, 2a)).
    """
    n = 5
    springs = (
        ("primary 0", k_p, c_p, _unit(n, (2, 1.0), (3, a), (0, -1.0))),
        ("primary 1", k_p, c_p, _unit(n, (2, 1.0), (3, -a), (1, -1.0))),
        ("secondary", k_s, c_s, _unit(n, (4, 1.0), (2, -1.0))),
    )
    K, C = _assemble_suspension(n, springs)
    return VehicleModel(
        name,
        np.diag([m_w, m_w, m_b, I_b, m_c]),
        K,
        C,
        np.eye(n)[:, :2],
        (0.0, 2.0 * a),
        _default_q0(Q0, 2 * m_w + m_b + m_c, 2),
        C_H=C_H,
        v_ratio=v_ratio,
        dof_names=("u0", "u1", "z_b", "th_b", "z_c"),
        contact_dofs=(0, 1),
        body_dof=4,
        springs=springs,
    )


def car_model(
    *,
    m_w,
    m_b,
    I_b,
    m_c,
    I_c,
    k_p,
    c_p,
    k_s,
    c_s,
    a,
    b,
    Q0=None,
    C_H=C_H_TABLE1,
    v_ratio=0.9,
    name="car",
):
    """A car on two bogies and four wheels: the usual 10-DOF vertical model.

    m_w [kg] each wheel, m_b [kg], I_b [kg m^2] each bogie frame, m_c [kg], I_c
    [kg m^2] the car body, k_p [N/m], c_p [N s/m] the primary of each wheel, k_s,
    c_s the secondary of each bogie (at its centre), a [m] half the wheelbase, b [m]
    half the distance between the bogie centres (b > a). Wheels at d = 0, 2a, 2b,
    2b + 2a. DOFs y = (u0, u1, u2, u3, z_b1, th_b1, z_b2, th_b2, z_c, th_c): the
    wheels from the front, the leading bogie's bounce and pitch, the trailing
    bogie's, the body's. Pitch positive nose-up: a point at +s ahead of a centre
    rises by s th. Q0 None: g (4 m_w + 2 m_b + m_c)/4 per wheel. Returns a
    `VehicleModel` (contact_dofs (0, 1, 2, 3)).
    """
    if not b > a:
        raise ValueError(f"car: b = {b!r} m must exceed a = {a!r} m.")
    n = 10
    springs = []
    for i in range(2):  # bogie i: z at 4 + 2i, th at 5 + 2i, wheels 2i (front), 2i+1
        z, th = 4 + 2 * i, 5 + 2 * i
        for j, s in ((2 * i, a), (2 * i + 1, -a)):
            springs.append(
                (f"primary {j}", k_p, c_p, _unit(n, (z, 1.0), (th, s), (j, -1.0)))
            )
        s = b if i == 0 else -b
        springs.append(
            (f"secondary {i + 1}", k_s, c_s, _unit(n, (8, 1.0), (9, s), (z, -1.0)))
        )
    K, C = _assemble_suspension(n, springs)
    return VehicleModel(
        name,
        np.diag([m_w] * 4 + [m_b, I_b, m_b, I_b, m_c, I_c]),
        K,
        C,
        np.eye(n)[:, :4],
        (0.0, 2.0 * a, 2.0 * b, 2.0 * b + 2.0 * a),
        _default_q0(Q0, 4 * m_w + 2 * m_b + m_c, 4),
        C_H=C_H,
        v_ratio=v_ratio,
        dof_names=(
            "u0",
            "u1",
            "u2",
            "u3",
            "z_b1",
            "th_b1",
            "z_b2",
            "th_b2",
            "z_c",
            "th_c",
        ),
        contact_dofs=(0, 1, 2, 3),
        body_dof=8,
        springs=tuple(springs),
    )


def rigid_bogie_model(
    *, m, inertia, a, Q0, C_H=C_H_TABLE1, v_ratio=0.9, name="rigid bogie"
):
    """One rigid body on two wheels (no suspension): DOFs (z, th), bounce and pitch
    (positive nose-up) about the centre; m [kg], inertia [kg m^2] about the centre,
    a [m] half the wheelbase. The wheels are not DOFs: u0 = z + a th, u1 = z - a th
    (contact matrix B = [[1, 1], [a, -a]]). The rigid limit of `bogie_model` is
    m = 2 m_w + m_b + m_c, inertia = I_b + 2 m_w a^2."""
    return VehicleModel(
        name,
        np.diag([m, inertia]),
        np.zeros((2, 2)),
        np.zeros((2, 2)),
        np.array([[1.0, 1.0], [a, -a]]),
        (0.0, 2.0 * a),
        Q0,
        C_H=C_H,
        v_ratio=v_ratio,
        dof_names=("z", "th"),
        body_dof=0,
    )


def chain_model(vehicle, name="chain"):
    """The one-contact sprung chain of `fe_run` (wheel, bogie share, body share;
    `vehicle_chain`) as a J = 1 `VehicleModel` (Q0, C_H, v_ratio from vehicle)."""
    masses, springs_k, dashpots = vehicle_chain(vehicle)
    n = len(masses)
    springs = tuple(
        (f"stage {i + 1}", k, c, _unit(n, (i + 1, 1.0), (i, -1.0)))
        for i, (k, c) in enumerate(zip(springs_k, dashpots, strict=True))
    )
    K, C = _assemble_suspension(n, springs)
    return VehicleModel(
        name,
        np.diag(masses),
        K,
        C,
        np.eye(n)[:, :1],
        (0.0,),
        vehicle.Q0,
        C_H=vehicle.C_H,
        v_ratio=vehicle.v_ratio,
        dof_names=("u", "u_b", "u_c")[:n],
        contact_dofs=(0,),
        body_dof=n - 1,
        springs=springs,
    )


def rose_double_deck(kind="car", **overrides):
    """The ROSE double-deck coach (ROSE_DOUBLE_DECK, one rail's share) as a
    `car_model` (kind 'car': 4 wheels, Q0 = 90742.5 N each) or a `bogie_model`
    (kind 'bogie': one bogie with half the car body, m_c = 12 500 kg, same Q0);
    overrides replace any builder argument."""
    p = dict(ROSE_DOUBLE_DECK)
    if kind == "bogie":
        p["m_c"] = p["m_c"] / 2
        p.pop("I_c")
        p.pop("b")
        p.update(overrides)
        return bogie_model(**p)
    if kind != "car":
        raise ValueError(f"kind = {kind!r}: 'car' or 'bogie'.")
    p.update(overrides)
    return car_model(**p)


class LinearVehicle:
    """Newmark average acceleration of a `VehicleModel`:

        M y'' + C y' + K y = B (Q - Q0).

    The effective matrix A_v = K + 2/dt C + 4/dt^2 M is constant and symmetric
    positive definite: it is factored once (Cholesky), and the end-of-step state
    is linear in Q, y = y_free + A_v^-1 B Q, so the wheels are u = u_pred + beta Q
    with u_pred = B^T y_free and the condensed compliance beta = B^T A_v^-1 B (J x
    J, symmetric positive definite). `predict()` returns (u_pred, beta),
    `advance(Q)` completes the step. For one wheel: `SprungChain`'s equations.
    """

    def __init__(self, model, y, y_dot, y_ddot, dt):
        self.M, self.C = model.mass, model.damping
        self.B, self.Q0, self.dt = model.contact, model.Q0, dt
        self.y = np.array(y, dtype=float)
        self.y_dot = np.array(y_dot, dtype=float)
        self.y_ddot = np.array(y_ddot, dtype=float)
        A_v = model.stiffness + (2.0 / dt) * self.C + (4.0 / dt**2) * self.M
        self.factor = sla.cho_factor(A_v)
        self.g = sla.cho_solve(self.factor, self.B)  # (n, J): response to unit Q_j
        beta = self.B.T @ self.g
        self.beta = 0.5 * (beta + beta.T)
        self.BQ0 = self.B @ self.Q0

    def predict(self):
        dt, y, y_dot = self.dt, self.y, self.y_dot
        r = self.M @ ((4.0 / dt**2) * y + (4.0 / dt) * y_dot + self.y_ddot)
        r += self.C @ ((2.0 / dt) * y + y_dot)
        r -= self.BQ0
        self.y_free = sla.cho_solve(self.factor, r)
        return self.B.T @ self.y_free, self.beta

    def advance(self, Q):
        dt = self.dt
        y_new = self.y_free + self.g @ Q
        y_ddot_new = (
            (4.0 / dt**2) * (y_new - self.y) - (4.0 / dt) * self.y_dot - self.y_ddot
        )
        self.y_dot = self.y_dot + 0.5 * dt * (self.y_ddot + y_ddot_new)
        self.y, self.y_ddot = y_new, y_ddot_new


def contact_forces(R0, S, C_H, z_guess=None):
    """The J coupled Hertz contacts of one step: (z, Q, iterations, damped).

    Unknowns the penetrations z (J,) [m]; the forces are Q_j = phi(z_j) =
    C_H max(z_j, 0)^(3/2) [N] (zero exactly when z_j <= 0: contact lost), and

        F(z) = z + S phi(z) - R0 = 0,

    with R0 (J,) [m] the penetrations w + r - u if no wheel pushed (beam and vehicle
    predicted with Q = 0) and S = G + beta (J x J) [m/N] the compliance of beam
    plus vehicle within the step, symmetric positive definite (G_ij = b_i . A^-1
    b_j, beta the vehicle's condensed Newmark compliance).

    Existence and uniqueness: the solution is the minimiser over Q >= 0 of the
    strictly convex 1/2 Q.S Q - R0.Q + sum_j (3/5) C_H^(-2/3) Q_j^(5/3) (its KKT
    conditions are F = 0 with z_j <= 0 where Q_j = 0).

    Method: Newton on z with the Jacobian I + S D, D = diag(phi'(z)) = diag(1.5 C_H
    max(z, 0)^(1/2)) >= 0. It is nonsingular for every z (S D has the eigenvalues
    of D^(1/2) S D^(1/2) >= 0), and phi is C^1, so the Newton step is a descent
    direction of |F|_2^2: the step is damped by halving until |F|_2 falls by the
    Armijo factor (1 - ARMIJO t). The active set is implicit: a wheel with z_i <=
    0 has phi = phi' = 0, so its equation is linear and one step sets z_i to R0_i
    - sum_(j != i) S_ij Q_j, its penetration with the others' forces; at the
    solution Q_i = 0 exactly when that is <= 0 (the wheel is off the rail), and
    the set is re-decided at every iteration (re-contact included). For J = 1, F
    is convex and increasing with F' >= 1: from any start the first full step lands
    at or above the root, and from there the full Newton iterates decrease
    monotonically to it, each reducing F by the factor 1 - 1/F' or better (so the
    Armijo test accepts them; the damping can act on the first step only). Wheels
    coupled weakly (S nearly diagonal: 3e-6 off the diagonal, normalised, for the
    ROSE car) behave alike; the damping did not act in any FE run of the tests.

    Convergence check: stop after the first full step with max_i |dz_i| <=
    NEWTON_RTOL * scale, scale = max(max_i |R0_i|, max_i |z_i|), a bound of the
    penetrations. The error after that step is O(dz^2): round-off. Start from
    z_guess (the previous step's z) or R0. `damped` counts the damped steps.
    """
    R0 = np.asarray(R0, dtype=float)
    J = R0.size
    eye = np.eye(J)
    z = R0.copy() if z_guess is None else np.array(z_guess, dtype=float)

    def residual(z):
        zp = np.maximum(z, 0.0)
        Q = C_H * zp * np.sqrt(zp)
        return z + S @ Q - R0, zp

    F, zp = residual(z)
    damped = 0
    for it in range(1, NEWTON_MAXITER + 1):
        jac = eye + S * (1.5 * C_H * np.sqrt(zp))[None, :]
        step = -np.linalg.solve(jac, F)
        scale = max(float(np.abs(R0).max()), float(np.abs(z).max()), 1e-300)
        if np.abs(step).max() <= NEWTON_RTOL * scale:
            z = z + step
            zp = np.maximum(z, 0.0)
            return z, C_H * zp * np.sqrt(zp), it, damped
        norm, t = float(np.sqrt(F @ F)), 1.0
        for _ in range(MAX_HALVINGS):
            F_try, zp_try = residual(z + t * step)
            if np.sqrt(F_try @ F_try) <= (1.0 - ARMIJO * t) * norm:
                break
            t *= 0.5
        damped += t < 1.0
        z = z + t * step
        F, zp = F_try, zp_try
    raise RuntimeError(f"coupled contact Newton did not converge (R0={R0}, S={S})")


def initial_state_loads(
    track, mesh, v, positions, loads, system, k_left, zeta_left=None
):
    """Nodal (d, d_dot, d_ddot) of the superposed steady state of the constant loads
    `loads` (J,) [N] at `positions` (J,) [m], all moving at v [m/s].

    The sum of the single-load eigenfields of the homogeneous left side (k_left
    [N/m^2], damping ratio zeta_left [-], None: Track.zeta; linear), each shifted
    to its load; Hermite-interpolated (w, w' at nodes), velocity -v dW/dxi,
    acceleration solved from M a = f - C d_dot - K d.
    """
    M_mat, C_mat, K_mat = system
    c_left = float(foundation_damping(k_left, track, zeta_left))
    d, d_dot = np.zeros(mesh.n_dof), np.zeros(mesh.n_dof)
    f = np.zeros(mesh.n_dof)
    for x_j, Q0_j in zip(positions, loads, strict=True):
        W, W1, W2 = steady_state(
            mesh.x - x_j, track.EI, track.rho, k_left, c_left, v, Q0_j
        )
        d[0::2] += W
        d[1::2] += W1
        d_dot[0::2] -= v * W1
        d_dot[1::2] -= v * W2
        dofs, b = mesh.load_vector(x_j)
        f[dofs] -= Q0_j * b
    mass = sla.cholesky_banded(lower_banded(M_mat), lower=True)
    a = sla.cho_solve_banded((mass, True), f - C_mat @ d_dot - K_mat @ d)
    return d, d_dot, a


def march_vehicle(
    mesh, system, state, stepper, model, x_start, v, dt, n_steps, rail_r=None
):
    """Newmark average acceleration for the beam and a `LinearVehicle` on J wheels,
    the leading wheel from x_start [m], wheel j at x_start - d_j + v n dt; rail_r
    (n_steps + 1, J) [m] the rail geometry under the wheels there, or None (a
    straight rail: the original expressions).

    Per step: one banded solve with J + 1 right-hand sides (the beam with no
    contact force and the J unit loads b_j), so w_i = w_free_i - sum_j G_ij Q_j with
    G_ij = b_i . A^-1 b_j; the vehicle's u = u_pred + beta Q; the coupled Hertz
    contacts by `contact_forces` (R0 = w_free + r - u_pred). Returns (history
    (n_steps + 1, 3 J + 3 n): Q, w under each wheel, z the solved penetrations
    (w + r - u), then y, y_dot, y_ddot; the final nodal beam state d; stats dict
    newton_max, newton_damped, coupling_max = max over steps of |S_ij| /
    sqrt(S_ii S_jj), i != j).
    """
    M_mat, C_mat, K_mat = system
    A = K_mat + (2.0 / dt) * C_mat + (4.0 / dt**2) * M_mat
    factor = (sla.cholesky_banded(lower_banded(A), lower=True), True)
    C_H, J, n_v = model.C_H, model.n_wheels, model.n_dof
    d, d_dot, d_ddot = state

    def loads(x_lead):
        return [mesh.load_vector(x) for x in x_lead - model.offsets]

    def under(vectors, field):
        return np.array([b @ field[dofs] for dofs, b in vectors])

    hist = np.empty((n_steps + 1, 3 * J + 3 * n_v))
    vec = loads(x_start)
    w0 = under(vec, d)
    top = w0 if rail_r is None else w0 + rail_r[0]  # the rail top under the wheels
    z = top - model.contact.T @ stepper.y
    hist[0] = (*model.Q0, *w0, *z, *stepper.y, *stepper.y_dot, *stepper.y_ddot)
    stats = dict(newton_max=0, newton_damped=0, coupling_max=0.0)
    rhs = np.zeros((mesh.n_dof, 1 + J), order="F")
    for n in range(1, n_steps + 1):
        vec = loads(x_start + v * n * dt)
        rhs[:, 0] = M_mat @ ((4.0 / dt**2) * d + (4.0 / dt) * d_dot + d_ddot)
        rhs[:, 0] += C_mat @ ((2.0 / dt) * d + d_dot)
        rhs[:, 1:] = 0.0
        for j, (dofs, b) in enumerate(vec):
            rhs[dofs, 1 + j] = b
        sol = sla.cho_solve_banded(factor, rhs, check_finite=False)
        w_free = under(vec, sol[:, 0])
        G = np.array([[b @ sol[dofs, 1 + j] for j in range(J)] for dofs, b in vec])
        u_pred, beta = stepper.predict()
        S = 0.5 * (G + G.T) + beta
        if rail_r is None:
            R0 = w_free - u_pred
        else:
            R0 = w_free + rail_r[n] - u_pred
        z, Q, it, damped = contact_forces(R0, S, C_H, z)
        stats["newton_max"] = max(stats["newton_max"], it)
        stats["newton_damped"] += damped
        if J > 1:
            diag = np.sqrt(np.diag(S))
            off = np.abs(S / np.outer(diag, diag) - np.eye(J)).max()
            stats["coupling_max"] = max(stats["coupling_max"], float(off))

        d_new = sol[:, 0] - sol[:, 1:] @ Q
        d_ddot_new = (4.0 / dt**2) * (d_new - d) - (4.0 / dt) * d_dot - d_ddot
        d_dot = d_dot + 0.5 * dt * (d_ddot + d_ddot_new)
        d, d_ddot = d_new, d_ddot_new
        stepper.advance(Q)
        hist[n] = (
            *Q,
            *under(vec, d),
            *z,
            *stepper.y,
            *stepper.y_dot,
            *stepper.y_ddot,
        )
    return hist, d, stats


def fe_run_vehicle(
    track: Track,
    transition: Transition,
    model: VehicleModel,
    h: float,
    dt: float,
    x_end: float | None = None,
    pad: float = 30.0,
    x_report=(0.0, None),
    run_in: float = RUN_IN_VEHICLE,
    rail=None,
) -> dict:
    """Run a vehicle on J wheels (a `VehicleModel`) over the transition.

    The FE track, the pads and Newmark are those of `fe_run`; `fe_run` itself (the
    `Vehicle` path, one contact) is unchanged. Positions: x [m] is the leading
    wheel's, x = v t (t = 0 at x = 0), wheel j at x - d_j. run_in [m]: see below
    (RUN_IN_VEHICLE; RUN_IN = 5 m starts the wheels where `fe_run` does). rail:
    None (a straight rail) or a numpy-vectorised callable r(x) [m], the rail top's
    elevation at rest at the absolute position x [m] (positive upward), the same
    for every wheel: wheel j's Hertz compression is w(x_j) + r(x_j) - u_j.

    Stretch: x_report (x0, x1) and x_end [m] are the stretch that *every* wheel
    covers. The leading wheel starts at x_start = x0 - run_in (wheel j run_in + d_j
    before x0, all on the homogeneous left side, in the superposed steady state of
    all the dead loads Q0_j at their positions and each wheel in its static
    equilibrium on it: u_j = w(x_j) + r(x_j) - (Q0_j/C_H)^(2/3) (r = 0 without a
    rail), the vehicle at rest in its unstrained static state
    `VehicleModel.static_state` through these heights), and runs until the trailing
    wheel reaches x_end (None: `foundation_end` + DEFAULT_TAIL), i.e. to x_end +
    d_max. The reported rows are those with x in [x0, x1 + d_max] (x1 None: x_end),
    so wheel j's rows cover [x0 - d_j, x1 + d_max - d_j], which contains [x0, x1];
    `wheel_rows(res, j, x0, x1)` selects wheel j's part. The mesh spans [x_start -
    d_max - pad, x_end + d_max + pad].

    Returns a dict of arrays over the reported steps: t [s], x [m] (the leading
    wheel), x_wheels (n_t, J) [m]; per wheel (n_t, J): Q [N] (>= 0 pushes the beam
    down), w [m] the beam under it, u [m] the wheel at the contact (B^T y), u_dot
    [m/s], z [m] the solved penetration of the coupled Hertz solve (Q = C_H z^1.5
    where z > 0, Q = 0 exactly where z <= 0; z = w + r - u to round-off); with a
    rail, r (n_t, J) [m] its elevation under each wheel (at x_wheels); vehicle_y,
    vehicle_y_dot, vehicle_y_ddot (n_t, n) [m, rad, /s, /s^2] all the DOFs
    (Newmark's accelerations); a_body [m/s^2] the body's bounce acceleration
    (model.body_dof); energy: E_kin = y'.M y'/2 and E_spring = y.K y/2 [J], P_damp =
    y'.C y' [W], P_in = sum_j (Q_j - Q0_j) u_j' [W], and W_in, W_damp [J] summed
    from x_start with Newmark's quadrature (du . (f_n + f_n+1)/2, dt v_mid.C
    v_mid), for which E_kin + E_spring - (W_in - W_damp) is constant to round-off.
    Also beam_x [m] (the mesh nodes), beam_w_start, beam_w_end [m] (nodal w at
    the first and the last step of the march), t_end [s] (that last step's time),
    elapsed_s and the parameters: h, dt, v, x_start, x_end, pad, run_in, x_mesh, n_dof,
    n_steps, newton_max, newton_damped, coupling_max (largest normalised
    off-diagonal of S = G + beta over the run), offsets, Q0, C_H, n_wheels,
    n_vehicle_dof, dof_names, contact_dofs, model (its name), initial_condition.
    """
    if transition.x_tc is None:
        raise ValueError("fe_run_vehicle needs a transition with an explicit `x_tc`.")
    if h <= 0 or dt <= 0:
        raise ValueError("`h` and `dt` must be positive.")
    if pad <= PAD_MARGIN:
        raise ValueError(f"`pad` must exceed PAD_MARGIN = {PAD_MARGIN} m.")
    t_start = time.perf_counter()
    J, n_v = model.n_wheels, model.n_dof
    d_max = float(model.offsets[-1])
    k_left, _ = side_stiffness(track, transition)
    k_ref = reference_stiffness(track, transition)
    v = model.v_ratio * c_ph_min(track.EI, track.rho, k_ref)
    if x_end is None:
        x_end = foundation_end(track, transition) + DEFAULT_TAIL
    x0, x1 = x_report
    x1 = float(x_end) if x1 is None else x1
    if not run_in >= 0.0:
        raise ValueError("`run_in` must be >= 0 m.")
    x_start, x_end = x0 - run_in, float(x_end)
    mesh = Mesh(x_start - d_max - pad, x_end + d_max + pad, h)
    system = build_system(
        track,
        transition,
        mesh,
        x_start - d_max - PAD_MARGIN,
        x_end + d_max + PAD_MARGIN,
        pad - PAD_MARGIN,
    )
    positions = x_start - model.offsets
    n_steps = int(np.floor((x_end + d_max - x_start) / (v * dt) + 1e-9))
    rail_r = None
    if rail is not None:  # the wheels' positions as `march_vehicle` computes them
        x_lead = x_start + v * np.arange(n_steps + 1) * dt
        rail_r = rail_elevation(rail, x_lead[:, None] - model.offsets[None, :])
    zeta_left = side_damping_ratio(track, transition)[0]
    state = initial_state_loads(
        track, mesh, v, positions, model.Q0, system, k_left, zeta_left
    )
    w_start = np.array(
        [b @ state[0][dofs] for dofs, b in map(mesh.load_vector, positions)]
    )
    top = w_start if rail_r is None else w_start + rail_r[0]  # the rail top
    u_start = top - (model.Q0 / model.C_H) ** (2.0 / 3.0)
    zero = np.zeros(n_v)
    stepper = LinearVehicle(model, model.static_state(u_start), zero, zero, dt)
    hist, d_end, stats = march_vehicle(
        mesh, system, state, stepper, model, x_start, v, dt, n_steps, rail_r
    )
    x = x_start + v * dt * np.arange(n_steps + 1)
    keep = (x >= x0 - 1e-9) & (x <= x1 + d_max + 1e-9)

    Q, w, z = hist[:, :J], hist[:, J : 2 * J], hist[:, 2 * J : 3 * J]
    y = hist[:, 3 * J : 3 * J + n_v]
    y_dot = hist[:, 3 * J + n_v : 3 * J + 2 * n_v]
    y_ddot = hist[:, 3 * J + 2 * n_v :]
    Mv, Cv, Kv, B = model.mass, model.damping, model.stiffness, model.contact
    kinetic = 0.5 * np.einsum("ti,ij,tj->t", y_dot, Mv, y_dot)
    spring = 0.5 * np.einsum("ti,ij,tj->t", y, Kv, y)
    p_damp = np.einsum("ti,ij,tj->t", y_dot, Cv, y_dot)
    u, u_dot = y @ B, y_dot @ B
    f = Q - model.Q0
    w_in = np.sum(np.diff(u, axis=0) * 0.5 * (f[:-1] + f[1:]), axis=1)
    v_mid = 0.5 * (y_dot[:-1] + y_dot[1:])
    w_damp = dt * np.einsum("ti,ij,tj->t", v_mid, Cv, v_mid)
    out = {
        "t": x[keep] / v,
        "x": x[keep],
        "x_wheels": x[keep, None] - model.offsets[None, :],
        "Q": Q[keep],
        "w": w[keep],
        "u": u[keep],
        "u_dot": u_dot[keep],
        "z": z[keep],
        "vehicle_y": y[keep],
        "vehicle_y_dot": y_dot[keep],
        "vehicle_y_ddot": y_ddot[keep],
        "a_body": y_ddot[keep, model.body_dof],
        "E_kin": kinetic[keep],
        "E_spring": spring[keep],
        "P_damp": p_damp[keep],
        "P_in": np.sum(f * u_dot, axis=1)[keep],
        "W_in": np.concatenate(([0.0], np.cumsum(w_in)))[keep],
        "W_damp": np.concatenate(([0.0], np.cumsum(w_damp)))[keep],
        "beam_x": mesh.x.copy(),
        "beam_w_start": state[0][0::2].copy(),
        "beam_w_end": d_end[0::2].copy(),
        "t_end": float(x[-1] / v),
        "elapsed_s": time.perf_counter() - t_start,
        "h": h,
        "dt": dt,
        "v": v,
        "x_start": x_start,
        "x_end": x_end,
        "pad": pad,
        "run_in": run_in,
        "x_mesh": (float(mesh.x[0]), float(mesh.x[-1])),
        "n_dof": mesh.n_dof,
        "n_steps": n_steps,
        **stats,
        "offsets": model.offsets.copy(),
        "Q0": model.Q0.copy(),
        "C_H": model.C_H,
        "n_wheels": J,
        "n_vehicle_dof": n_v,
        "dof_names": model.dof_names,
        "contact_dofs": model.contact_dofs,
        "model": model.name,
        "initial_condition": (
            f"superposed left-side eigenfields of the {J} dead loads, leading wheel "
            f"at x = {x_start:g} m, run-in {run_in:g} m (+ d_j); the vehicle at rest "
            "in its unstrained static state"
            + ("" if rail_r is None else "; the wheels on the rail top r(x_j)")
        ),
    }
    if rail_r is not None:
        out["r"] = rail_r[keep]
    return out


def wheel_rows(res, j, x0=0.0, x1=None):
    """Boolean mask of the rows of `fe_run_vehicle`'s result where wheel j is in
    [x0, x1] [m] (x1 None: res['x_end'])."""
    x1 = res["x_end"] if x1 is None else x1
    xj = res["x_wheels"][:, j]
    return (xj >= x0 - 1e-9) & (xj <= x1 + 1e-9)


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

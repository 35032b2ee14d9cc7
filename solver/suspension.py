"""The vehicle above the wheel: its linear equations and their exact time step.

Degrees of freedom y [m], positive upward, from the wheel up: y_0 = u the wheel,
y_1 the bogie share, y_2 the car body share (`params.Vehicle`; absent stages are
left out). They are deviations from the static state (each spring's static
compression removed), so the rigid translation y_i = u carries exactly the static
loads, whichever share of the dead load Q0 each mass weighs. With the contact
force Q [N] pushing the wheel up and Q0 down:

    Mass y'' + Damp y' + Stiff y = e_0 (Q - Q0).

In first-order form x = (y, y') [m, m/s], x' = A x + b (Q - Q0). The march takes Q
linear within a step (as for the beam), for which the step is exact (a
first-order hold):

    x_n = Phi x_{n-1} + g0 (Q_{n-1} - Q0) + g1 (Q_n - Q0),

Phi = e^{A dt}, g0 = int_0^dt e^{A (dt - s)} b (1 - s/dt) ds and g1 the same with
s/dt, all from one matrix exponential of the augmented matrix [[A, b, 0], [0, 0,
1/dt], [0, 0, 0]] dt. For the one-mass oscillator (Eq. 21) this is u_n = u_{n-1} +
dt u'_{n-1} + dt^2/M ((Q_{n-1} - Q0)/3 + (Q_n - Q0)/6), the form `contact.march`
uses. The step is exact for any stiffness (an infinitely stiff suspension is the
rigid vehicle, a vanishing mass the wheel alone): no stability limit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from .params import STAGES, Vehicle


@dataclass(frozen=True)
class Suspension:
    """The linear vehicle: Mass, Damp, Stiff [kg or kg m^2, N s/m, N/m], (n, n).

    names: the DOFs (displacements [m] and pitch angles [rad], positive upward
    and nose up); contacts: the DOF of each wheel, the leading one first;
    offsets [m]: how far each wheel runs behind the leading one. One wheel: the
    chain from the wheel up ('wheel', 'bogie', 'body').
    """

    mass: np.ndarray
    damp: np.ndarray
    stiff: np.ndarray
    names: tuple
    contacts: tuple = (0,)
    offsets: tuple = (0.0,)

    @property
    def n(self) -> int:
        return len(self.names)

    def first_order(self) -> tuple[np.ndarray, np.ndarray]:
        """(A, B) of x' = A x + B (Q - Q0), x = (y, y'); B is (2 n, wheels), a
        vector for one wheel."""
        n = self.n
        minv = np.diag(1.0 / np.diag(self.mass))
        A = np.zeros((2 * n, 2 * n))
        A[:n, n:] = np.eye(n)
        A[n:, :n] = -minv @ self.stiff
        A[n:, n:] = -minv @ self.damp
        B = np.zeros((2 * n, len(self.contacts)))
        for j, dof in enumerate(self.contacts):
            B[n + dof, j] = 1.0 / self.mass[dof, dof]
        return A, (B[:, 0] if B.shape[1] == 1 else B)

    def step(self, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(Phi, g0, g1) of the exact step for Q linear within it (module
        docstring); g0, g1 are (2 n, wheels), vectors for one wheel."""
        A, B = self.first_order()
        B = B.reshape(A.shape[0], -1)
        m, J = B.shape
        Z = np.zeros((m + 2 * J, m + 2 * J))
        Z[:m, :m] = A * dt
        Z[:m, m : m + J] = B * dt
        Z[m : m + J, m + J :] = np.eye(J)
        # balancing (powers of two, exact) keeps the tiny entries of g0, g1
        # (dt^2/M ~ 1e-12) accurate relative to themselves
        Bal, (scale, _) = sla.matrix_balance(Z, permute=False, separate=True)
        E = scale[:, None] * sla.expm(Bal) / scale[None, :]
        Phi = E[:m, :m]
        g1 = E[:m, m + J :]
        g0 = E[:m, m : m + J] - g1
        if J == 1:
            return Phi, g0[:, 0], g1[:, 0]
        return Phi, g0, g1

    def energy(self, y: np.ndarray, y_dot: np.ndarray) -> np.ndarray:
        """Kinetic plus spring energy [J] of states y, y' of shape (nt, n)."""
        kin = 0.5 * np.einsum("ti,ij,tj->t", y_dot, self.mass, y_dot)
        pot = 0.5 * np.einsum("ti,ij,tj->t", y, self.stiff, y)
        return kin + pot

    def dissipation(self, y_dot: np.ndarray) -> np.ndarray:
        """Power dissipated in the dashpots [W], y' of shape (nt, n)."""
        return np.einsum("ti,ij,tj->t", y_dot, self.damp, y_dot)


def assemble(masses, links, names, contacts, offsets) -> Suspension:
    """A vehicle from its masses (or pitch inertias) and links: (k [N/m], c [N s/m],
    e) with e the n-vector whose product with the DOFs is the link's extension
    [m] (a spring between a wheel and a bogie's end: the bogie's bounce plus the
    arm times its pitch, less the wheel)."""
    n = len(masses)
    stiff = np.zeros((n, n))
    damp = np.zeros((n, n))
    for k, c, e in links:
        e = np.asarray(e, dtype=float)
        stiff += k * np.outer(e, e)
        damp += c * np.outer(e, e)
    return Suspension(
        mass=np.diag(np.asarray(masses, dtype=float)),
        damp=damp,
        stiff=stiff,
        names=tuple(names),
        contacts=tuple(int(c) for c in contacts),
        offsets=tuple(float(d) for d in offsets),
    )


def bogie_model(m_w, m_b, I_b, m_c, k_p, c_p, k_s, c_s, a) -> Suspension:
    """One rail's share of a bogie: two wheels (m_w [kg] each) 2 a [m] apart, the
    frame (m_b [kg], pitch inertia I_b [kg m^2]) on a primary (k_p, c_p) over
    each wheel, and the car body's share m_c [kg] on the secondary (k_s, c_s) at
    the frame's centre. DOFs: the wheels, the frame's bounce and pitch (nose up:
    its leading end rises by a theta), the body's bounce (left out when m_c =
    0: the frame alone on the primaries)."""
    names = ("wheel_1", "wheel_2", "bogie", "bogie_pitch", "body")
    masses = [m_w, m_w, m_b, I_b, m_c]
    n = 5 if m_c > 0 else 4
    e = np.eye(n)
    links = [
        (k_p, c_p, e[2] + a * e[3] - e[0]),  # over the leading wheel
        (k_p, c_p, e[2] - a * e[3] - e[1]),
    ]
    if m_c > 0:
        links.append((k_s, c_s, e[4] - e[2]))
    return assemble(masses[:n], links, names[:n], (0, 1), (0.0, 2 * a))


def car_model(m_w, m_b, I_b, m_c, I_c, k_p, c_p, k_s, c_s, a, b) -> Suspension:
    """One rail's share of a car: four wheels (m_w [kg] each), two bogies with
    wheelbase 2 a [m] (frames m_b [kg], I_b [kg m^2]) whose centres are 2 b [m]
    apart, and the car body (m_c [kg], pitch inertia I_c [kg m^2]) on the two
    secondaries (k_s, c_s); primaries (k_p, c_p) over each wheel. DOFs: the
    four wheels, each bogie's bounce and pitch, the body's bounce and pitch (10,
    the usual vertical model); pitch nose up."""
    names = (
        "wheel_1",
        "wheel_2",
        "wheel_3",
        "wheel_4",
        "bogie_1",
        "bogie_1_pitch",
        "bogie_2",
        "bogie_2_pitch",
        "body",
        "body_pitch",
    )
    e = np.eye(10)
    links = []
    for bogie, (w_front, w_rear), arm in ((4, (0, 1), b), (6, (2, 3), -b)):
        links.append((k_p, c_p, e[bogie] + a * e[bogie + 1] - e[w_front]))
        links.append((k_p, c_p, e[bogie] - a * e[bogie + 1] - e[w_rear]))
        links.append((k_s, c_s, e[8] + arm * e[9] - e[bogie]))
    masses = [m_w] * 4 + [m_b, I_b, m_b, I_b, m_c, I_c]
    offsets = (0.0, 2 * a, 2 * b, 2 * b + 2 * a)
    return assemble(masses, links, names, (0, 1, 2, 3), offsets)


def chain(masses, springs, dashpots, names) -> Suspension:
    """Masses [kg] in a vertical chain, each on a spring [N/m] and a dashpot
    [N s/m] in parallel to the one below (springs[i] between masses i and i+1)."""
    n = len(masses)
    stiff = np.zeros((n, n))
    damp = np.zeros((n, n))
    for i, (k, c) in enumerate(zip(springs, dashpots, strict=True)):
        for mat, val in ((stiff, k), (damp, c)):
            mat[i, i] += val
            mat[i + 1, i + 1] += val
            mat[i, i + 1] -= val
            mat[i + 1, i] -= val
    return Suspension(
        mass=np.diag(np.asarray(masses, dtype=float)),
        damp=damp,
        stiff=stiff,
        names=tuple(names),
    )


def suspension(vehicle: Vehicle) -> Suspension:
    """The chain wheel - primary - bogie - secondary - body of `vehicle`, or
    for a bogie (wheelbase > 0) its two wheels, the frame's bounce and pitch
    and the body (`bogie_model`), for a car (bogie_distance > 0) its four
    wheels, two bogies and the body's bounce and pitch (`car_model`; the
    shares as `params.Vehicle` defines them)."""
    if vehicle.wheelbase > 0:
        # the frame's share on this rail carries two wheels' shares, the body's
        # (its secondaries) a bogie's two or a car's four
        body = 4.0 if vehicle.bogie_distance > 0 else 2.0
        shares = dict(
            m_w=vehicle.M,
            m_b=2.0 * vehicle.m_bogie,
            I_b=vehicle.I_bogie,
            m_c=body * vehicle.m_body,
            k_p=vehicle.k_primary,
            c_p=vehicle.c_primary,
            k_s=2.0 * vehicle.k_secondary,
            c_s=2.0 * vehicle.c_secondary,
            a=vehicle.wheelbase / 2.0,
        )
        if vehicle.bogie_distance > 0:
            return car_model(
                **shares, I_c=vehicle.I_body, b=vehicle.bogie_distance / 2.0
            )
        return bogie_model(**shares)
    masses, springs, dashpots = [vehicle.M], [], []
    names = ["wheel"]
    for (mass, k, c), name in zip(STAGES, ("bogie", "body"), strict=True):
        if getattr(vehicle, mass) == 0:
            break
        masses.append(getattr(vehicle, mass))
        springs.append(getattr(vehicle, k))
        dashpots.append(getattr(vehicle, c))
        names.append(name)
    return chain(masses, springs, dashpots, names)


def natural_frequencies(vehicle) -> np.ndarray:
    """Undamped natural frequencies [Hz] of the sprung masses with the wheel held
    (a `Vehicle` or a `Suspension`), lowest first; empty for the one-mass
    oscillator."""
    s = vehicle if isinstance(vehicle, Suspension) else suspension(vehicle)
    free = [i for i in range(s.n) if i not in s.contacts]  # the wheels held
    if not free:
        return np.zeros(0)
    sub = np.ix_(free, free)
    w2 = sla.eigh(s.stiff[sub], s.mass[sub], eigvals_only=True)
    return np.sqrt(np.maximum(w2, 0.0)) / (2.0 * np.pi)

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
    """The linear vehicle over one wheel: Mass, Damp, Stiff [kg, N s/m, N/m], (n, n).

    names: the DOFs from the wheel up ('wheel', 'bogie', 'body').
    """

    mass: np.ndarray
    damp: np.ndarray
    stiff: np.ndarray
    names: tuple

    @property
    def n(self) -> int:
        return len(self.names)

    def first_order(self) -> tuple[np.ndarray, np.ndarray]:
        """(A, b) of x' = A x + b (Q - Q0), x = (y, y')."""
        n = self.n
        minv = np.diag(1.0 / np.diag(self.mass))
        A = np.zeros((2 * n, 2 * n))
        A[:n, n:] = np.eye(n)
        A[n:, :n] = -minv @ self.stiff
        A[n:, n:] = -minv @ self.damp
        b = np.zeros(2 * n)
        b[n] = 1.0 / self.mass[0, 0]
        return A, b

    def step(self, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(Phi, g0, g1) of the exact step for Q linear within it (module docstring)."""
        A, b = self.first_order()
        m = A.shape[0]
        Z = np.zeros((m + 2, m + 2))
        Z[:m, :m] = A * dt
        Z[:m, m] = b * dt
        Z[m, m + 1] = 1.0
        # balancing (powers of two, exact) keeps the tiny entries of g0, g1
        # (dt^2/M ~ 1e-12) accurate relative to themselves
        B, (scale, _) = sla.matrix_balance(Z, permute=False, separate=True)
        E = scale[:, None] * sla.expm(B) / scale[None, :]
        Phi = E[:m, :m]
        g1 = E[:m, m + 1]
        g0 = E[:m, m] - g1
        return Phi, g0, g1

    def energy(self, y: np.ndarray, y_dot: np.ndarray) -> np.ndarray:
        """Kinetic plus spring energy [J] of states y, y' of shape (nt, n)."""
        kin = 0.5 * np.einsum("ti,ij,tj->t", y_dot, self.mass, y_dot)
        pot = 0.5 * np.einsum("ti,ij,tj->t", y, self.stiff, y)
        return kin + pot

    def dissipation(self, y_dot: np.ndarray) -> np.ndarray:
        """Power dissipated in the dashpots [W], y' of shape (nt, n)."""
        return np.einsum("ti,ij,tj->t", y_dot, self.damp, y_dot)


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
    """The chain wheel - primary - bogie - secondary - body of `vehicle`."""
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
    if s.n == 1:
        return np.zeros(0)
    w2 = sla.eigh(s.stiff[1:, 1:], s.mass[1:, 1:], eigvals_only=True)
    return np.sqrt(np.maximum(w2, 0.0)) / (2.0 * np.pi)

"""Dispersion of a beam on a homogeneous Kelvin foundation and its eigenfield.

Scaled quantities as in the paper: rho, c, k are divided by EI (units 1/m^4 * s^2,
1/m^4 * s, 1/m^4). The eigenfield w^e is the steady-state deflection under a constant
load Q0 moving at speed v (Eq. 9); w positive upward, the load pushes down.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def c_ph_min(EI: float, rho: float, k: float) -> float:
    """Minimum phase velocity [m/s] of free waves, sqrt(2 sqrt(k EI)/rho) (SI)."""
    return float(np.sqrt(2.0 * np.sqrt(k * EI) / rho))


def cutoff_frequency(rho: float, k: float) -> float:
    """Cut-off frequency [Hz] sqrt(k/rho)/(2 pi) of the undamped beam on foundation."""
    return float(np.sqrt(k / rho) / (2.0 * np.pi))


def wavenumber(s, rho: float, c: float, k: float):
    """Fourth root k_h of -rho s^2 - c s - k with Re > 0, Im < 0 (errata item 1).

    The semi-infinite domain's equation reads w'''' - k_h^4 w = F (Eq. 29). Since
    Im(k_h^4) = -omega (2 rho sigma + c) and k_h^4 < 0 at omega = 0, exactly one of
    the four roots lies in the open fourth quadrant whenever sigma > 0 or c > 0
    (s may be an array; scaled rho, c, k). In the undamped limit sigma = c = 0 above
    the cut-off (k_h^4 real positive) the limit sigma -> 0+ is returned: +|k| for
    omega > 0 (outgoing wave), -i|k| for omega < 0.
    """
    s = np.asarray(s, dtype=complex)
    k4 = -rho * s * s - c * s - k
    r = np.abs(k4) ** 0.25
    phi = np.angle(k4) / 4.0  # in (-pi/4, pi/4]
    base = r * np.exp(1j * phi)
    roots = base[..., None] * np.array([1.0, 1j, -1.0, -1j])
    ok = (roots.real > 0) & (roots.imag < 0)
    fallback = np.where(s.imag >= 0, 0, 3)
    idx = np.where(ok.any(axis=-1), ok.argmax(axis=-1), fallback)
    return np.take_along_axis(roots, idx[..., None], axis=-1)[..., 0]


@dataclass(frozen=True)
class Eigenfield:
    """Steady-state field of a constant load moving over a homogeneous Kelvin beam.

    w^e(x, t) = A1 e^{-i k2 z} + B1 e^{-i k3 z} for z = x - v t < 0 and
    A2 e^{-i k1 z} + B2 e^{-i k4 z} for z >= 0 (Eq. 9); k1..k4 obey the sign rules
    A.6-A.9 and the amplitudes carry -i Q0 behind and +i Q0 ahead (errata item 8).
    Built with the scaled load Q0/EI [1/m^2], the amplitudes are displacements [m];
    lengths in m, time in s.
    """

    k: np.ndarray  # (4,) complex wavenumbers k1, k2, k3, k4 [1/m]
    amp: np.ndarray  # (4,) complex amplitudes A2 (k1), A1 (k2), B1 (k3), B2 (k4) [m]
    v: float

    def _terms(self, z):
        z = np.asarray(z, dtype=float)
        behind = z < 0
        # each side's terms only where they decay (the others would overflow)
        zb = np.where(behind, z, 0.0)[..., None]
        za = np.where(behind, 0.0, z)[..., None]
        out = np.empty(z.shape + (4,), dtype=complex)
        out[..., 1:3] = np.exp(-1j * zb * self.k[1:3]) * self.amp[1:3]
        out[..., 0::3] = np.exp(-1j * za * self.k[0::3]) * self.amp[0::3]
        out[..., 1:3] *= behind[..., None]
        out[..., 0::3] *= ~behind[..., None]
        return out

    def w(self, x, t=0.0):
        """Displacement w^e(x, t) [m] (real; upward positive)."""
        return self._terms(np.asarray(x) - self.v * t).sum(-1).real

    def w_dot(self, x, t=0.0):
        """Time derivative dw^e/dt at fixed x [m/s]."""
        terms = self._terms(np.asarray(x) - self.v * t)
        return (terms * (1j * self.k * self.v)).sum(-1).real

    def w_x(self, x, t=0.0):
        """Slope dw^e/dx [-]."""
        terms = self._terms(np.asarray(x) - self.v * t)
        return (terms * (-1j * self.k)).sum(-1).real

    def imag_residual(self, x, t=0.0) -> float:
        """max |Im w^e| / max |w^e| on x: the eigenfield must be real (round-off)."""
        s = self._terms(np.asarray(x) - self.v * t).sum(-1)
        return float(np.max(np.abs(s.imag)) / np.max(np.abs(s)))

    def envelope(self, z):
        """Upper bound |A2 e^{-ik1 z}| + |B2 e^{-ik4 z}| ahead (z >= 0), same behind."""
        z = np.asarray(z, dtype=float)
        mag = np.abs(self.amp) * np.exp(np.multiply.outer(z, self.k.imag))
        ahead = mag[..., 0] + mag[..., 3]
        behind = mag[..., 1] + mag[..., 2]
        return np.where(z >= 0, ahead, behind)


def eigenfield_wavenumbers(v: float, rho: float, c: float, k: float) -> np.ndarray:
    """Roots k1..k4 of k^4 - rho v^2 k^2 + i v c k + k = 0 (A.3), ordered by A.6-A.9.

    A companion-matrix root finder replaces the closed form A.4-A.5; the roots are
    classified by the signs of their real and imaginary parts. Scaled rho, c, k.
    """
    roots = np.roots([1.0, 0.0, -rho * v * v, 1j * v * c, k])
    out = np.empty(4, dtype=complex)
    quads = [(1, -1), (1, 1), (-1, 1), (-1, -1)]  # (sign Re, sign Im) for k1..k4
    for n, (sr, si) in enumerate(quads):
        sel = [r for r in roots if np.sign(r.real) == sr and np.sign(r.imag) == si]
        if len(sel) != 1:
            raise ValueError(
                "eigenfield wavenumbers do not satisfy the sign rules A.6-A.9 "
                f"(roots {roots}); repeated roots need damping or v != c_ph,min"
            )
        out[n] = sel[0]
    return out


def eigenfield(v: float, rho: float, c: float, k: float, Q0: float) -> Eigenfield:
    """Eigenfield for the scaled load Q0 (= Q0_bar/EI) at speed v (Eq. 9, A.1-A.2)."""
    kk = eigenfield_wavenumbers(v, rho, c, k)

    def den(j):
        return np.prod([kk[j] - kk[m] for m in range(4) if m != j])

    # A1 <-> k2, B1 <-> k3 (behind, -i Q0); A2 <-> k1, B2 <-> k4 (ahead, +i Q0).
    amp = np.array(
        [1j * Q0 / den(0), -1j * Q0 / den(1), -1j * Q0 / den(2), 1j * Q0 / den(3)]
    )
    return Eigenfield(k=kk, amp=amp, v=float(v))

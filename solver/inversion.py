"""Imaginary-part inverse Laplace transform (Eq. 28) and its frequency grids.

For a causal f(t) with Laplace transform F(s), s = sigma + i omega,

    f(t) = -(2/pi) e^{sigma t} int_0^inf Im F(sigma + i omega) sin(omega t) d omega,

which is exactly zero at t = 0 even when the integral is truncated at omega_max. The
integral is evaluated with the trapezoid rule on omega_f = f d_omega, f = 0..n_f; it
rebuilds the odd, (2 pi/d_omega)-periodic extension of f(t) e^{-sigma t}, so
2 pi/d_omega must exceed twice the longest time over which f is not negligible
(errata, "Frequency step").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


# The lag taper (`FrequencyGrid.taper`): frequency f is kept up to the lag
# tau_cut(f) = max(taper (TAPER_F_REF/f)^TAPER_EXPONENT, TAPER_MIN_CYCLES) / f and
# faded out by a cos^2 ramp up to (1 + TAPER_RAMP) tau_cut(f).
TAPER_F_REF = 1000.0  # Hz
TAPER_EXPONENT = 1.0
TAPER_MIN_CYCLES = 4.0
TAPER_RAMP = 2.0


@dataclass(frozen=True)
class FrequencyGrid:
    """omega_f = f d_omega, f = 0..n (rad/s) with trapezoid weights, and s_f.

    taper [cycles]: 0 for the plain truncated inversion; otherwise every kernel
    fades frequency f out after the lag tau_cut(f) (see `lag_weights`): a smooth,
    lag-dependent low-pass for functions whose high frequencies have cancelled at
    long lags (the Green's function along the path, docs/method.md section 2).
    """

    d_omega: float
    n: int
    sigma: float
    taper: float = 0.0

    @classmethod
    def for_span(
        cls,
        f_max: float,
        t_span: float,
        period_factor: float,
        sigma: float,
        taper: float = 0.0,
    ):
        """Grid up to f_max [Hz] whose period 2 pi/d_omega is period_factor * t_span."""
        period = period_factor * t_span
        d_omega = 2 * np.pi / period
        n = max(int(np.ceil(2 * np.pi * f_max / d_omega)), 8)
        return cls(
            d_omega=2 * np.pi * f_max / n, n=n, sigma=float(sigma), taper=float(taper)
        )

    @property
    def omega(self) -> np.ndarray:
        """Angular frequencies [rad/s], f = 1..n (the f = 0 term has sin(0) = 0)."""
        return self.d_omega * np.arange(1, self.n + 1)

    @property
    def s(self) -> np.ndarray:
        return self.sigma + 1j * self.omega

    @property
    def weights(self) -> np.ndarray:
        """Trapezoid weights times -(2/pi) for f = 1..n."""
        w = np.full(self.n, self.d_omega)
        w[-1] *= 0.5
        return -(2.0 / np.pi) * w

    @property
    def period(self) -> float:
        return 2 * np.pi / self.d_omega

    def cut_lag(self, sl=slice(None)) -> np.ndarray:
        """tau_cut [s] of the frequencies in sl (inf without a taper)."""
        f = self.omega[sl] / (2 * np.pi)
        if not self.taper:
            return np.full(f.shape, np.inf)
        cycles = np.maximum(
            self.taper * (TAPER_F_REF / f) ** TAPER_EXPONENT, TAPER_MIN_CYCLES
        )
        return cycles / f

    def kept_lags(self, t, sl=slice(None)):
        """How many of the ascending lags t [s] keep some frequency of sl (the
        taper drops every one from (1 + TAPER_RAMP) tau_cut of the lowest on);
        sl an int array of frequencies: that count for each one's own cut."""
        last = (1.0 + TAPER_RAMP) * self.cut_lag(sl)  # inf without a taper
        if isinstance(sl, slice):
            return int(np.searchsorted(t, np.max(last), "left"))
        return np.searchsorted(t, last, "left")

    def lag_weights(self, t, sl=slice(None)) -> np.ndarray | None:
        """The taper's weights (F, J) of the lags t [s], frequencies in sl: 1 up to
        tau_cut(f), a cos^2 ramp to 0 at (1 + TAPER_RAMP) tau_cut(f); None without
        a taper."""
        if not self.taper:
            return None
        t = np.asarray(t, dtype=float)
        x = (t[None, :] / self.cut_lag(sl)[:, None] - 1.0) / TAPER_RAMP
        return np.where(x < 1.0, np.cos(0.5 * np.pi * np.clip(x, 0.0, 1.0)) ** 2, 0.0)

    def kernel(self, t, sl=slice(None)) -> np.ndarray:
        """K[f, j] = weight_f e^{sigma t_j} sin(omega_f t_j) (times the taper's
        weight), frequencies in sl."""
        t = np.asarray(t, dtype=float)
        om = self.omega[sl]
        K = (self.weights[sl][:, None] * np.exp(self.sigma * t)[None, :]) * np.sin(
            np.multiply.outer(om, t)
        )
        taper = self.lag_weights(t, sl)
        return K if taper is None else K * taper


def invert(F_imag, grid: FrequencyGrid, t) -> np.ndarray:
    """f(t_j) from Im F(s_f) given as (..., n) for every t_j: returns (..., len(t))."""
    return F_imag @ grid.kernel(t)


def chunks(n: int, size: int):
    """Consecutive slices covering range(n) in pieces of at most `size`."""
    for a in range(0, n, size):
        yield slice(a, min(a + size, n))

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

import functools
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
    """omega_f, f = 1..n (rad/s) with trapezoid weights, and s_f.

    Uniform: omega_f = f d_omega, up to n d_omega. taper [cycles]: 0 for the plain
    truncated inversion; otherwise every kernel fades frequency f out after the
    lag tau_cut(f) (see `lag_weights`): a smooth, lag-dependent low-pass for
    functions whose high frequencies have cancelled at long lags (the Green's
    function along the path, docs/method.md section 2).

    stretch [s] (with a taper; 0: uniform): the lag span the uniform step d_omega
    was made for (2 pi/d_omega >= period_factor stretch). A frequency that the taper
    keeps only up to the lag last(f) = (1 + TAPER_RAMP) tau_cut(f) < stretch needs
    a period of only period_factor last(f): from the first frequency f_a whose
    last(f) falls below the span, the grid's points are spaced in proportion to
    1/last(f) (`_stretched_points`: the step grows like f^2 at the paper's 50
    cycles; Fig. 6's 1040 frequencies become 395) up to f_max [Hz]; below f_a
    they are the uniform grid's own points, bit for bit.
    """

    d_omega: float
    n: int
    sigma: float
    taper: float = 0.0
    stretch: float = 0.0
    f_max: float = 0.0  # Hz, the stretched grid's last frequency

    @classmethod
    def for_span(
        cls,
        f_max: float,
        t_span: float,
        period_factor: float,
        sigma: float,
        taper: float = 0.0,
        stretch: bool = False,
    ):
        """Grid up to f_max [Hz] whose period 2 pi/d_omega is period_factor * t_span;
        stretch (with a taper): above f_a each frequency's step made for the lags
        that keep it only (see the class; the uniform grid if that saves none)."""
        period = period_factor * t_span
        d_omega = 2 * np.pi / period
        n = max(int(np.ceil(2 * np.pi * f_max / d_omega)), 8)
        uniform = cls(
            d_omega=2 * np.pi * f_max / n, n=n, sigma=float(sigma), taper=float(taper)
        )
        if not (stretch and taper):
            return uniform
        df = uniform.d_omega / (2 * np.pi)
        n_low, m = _stretched_counts(
            df, float(f_max), float(taper), float(t_span), float(period_factor)
        )
        if n_low + m >= n:
            return uniform
        return cls(
            d_omega=uniform.d_omega,
            n=n_low + m,
            sigma=float(sigma),
            taper=float(taper),
            stretch=float(t_span),
            f_max=float(f_max),
        )

    @property
    def stretched(self) -> bool:
        return bool(self.stretch and self.taper)

    @functools.cached_property
    def _points(self):
        """(omega [rad/s], trapezoid weights [rad/s]) of f = 1..n."""
        if not self.stretched:
            w = np.full(self.n, self.d_omega)
            w[-1] *= 0.5
            return self.d_omega * np.arange(1, self.n + 1), w
        df = self.d_omega / (2 * np.pi)
        n_low, f_hi, w_hi, w_a = _stretched_points(
            df, self.n, self.f_max, self.taper, self.stretch
        )
        # the uniform part exactly as the uniform grid's points and weights
        om = np.concatenate([self.d_omega * np.arange(1, n_low + 1), 2 * np.pi * f_hi])
        w = np.concatenate([np.full(n_low, self.d_omega), 2 * np.pi * w_hi])
        w[n_low - 1] = 0.5 * self.d_omega + 2 * np.pi * w_a
        return om, w

    @property
    def omega(self) -> np.ndarray:
        """Angular frequencies [rad/s], f = 1..n (the f = 0 term has sin(0) = 0)."""
        return self._points[0]

    @property
    def s(self) -> np.ndarray:
        return self.sigma + 1j * self.omega

    @property
    def weights(self) -> np.ndarray:
        """Trapezoid weights times -(2/pi) for f = 1..n (stretched: the trapezoid
        rule in the points' uniform variable, `_stretched_points`)."""
        return -(2.0 / np.pi) * self._points[1]

    @property
    def period(self) -> float:
        """2 pi / d_omega [s]: the period of the uniform (or the stretched grid's
        lowest) frequencies."""
        return 2 * np.pi / self.d_omega

    def cut_lag(self, sl=slice(None)) -> np.ndarray:
        """tau_cut [s] of the frequencies in sl (inf without a taper)."""
        f = self.omega[sl] / (2 * np.pi)
        if not self.taper:
            return np.full(f.shape, np.inf)
        return _cut_lag(f, self.taper)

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


def _cut_lag(f, taper: float) -> np.ndarray:
    """tau_cut(f) [s] of the frequencies f [Hz] for a taper of `taper` cycles."""
    cycles = np.maximum(taper * (TAPER_F_REF / f) ** TAPER_EXPONENT, TAPER_MIN_CYCLES)
    return cycles / f


def _last_lag(f, taper: float) -> np.ndarray:
    """last(f) = (1 + TAPER_RAMP) tau_cut(f) [s]: the last lag that keeps f."""
    return (1.0 + TAPER_RAMP) * _cut_lag(np.asarray(f, dtype=float), taper)


# intervals of the table of 1/last(f) over the stretched part (`_stretched_points`)
DENSITY_SAMPLES = 16384


def _uniform_points(df, f_max, taper, span) -> tuple[int, int]:
    """(n_low, n_uniform): of the uniform grid's n_uniform points f = k df up to
    f_max, the first n_low have last(f) >= span (the taper keeps them over the
    whole span: the stretched grid keeps them as they are)."""
    f = df * np.arange(1, int(np.ceil(f_max / df - 1e-9)) + 1)
    return int(np.count_nonzero(_last_lag(f, taper) >= span)), len(f)


@functools.lru_cache(maxsize=64)
def _stretched_counts(df, f_max, taper, span, period_factor) -> tuple[int, int]:
    """(n_low, m): the uniform points f = k df, k = 1..n_low, kept below f_a =
    n_low df (`_uniform_points`), and the m points above it up to f_max, each
    step at most 1/(period_factor last(f))."""
    n_low, n_uniform = _uniform_points(df, f_max, taper, span)
    f_a = n_low * df
    if n_low == 0 or f_a >= f_max:
        return n_uniform, 0
    m = int(np.ceil(period_factor * _span_integral(f_a, f_max, taper)))
    return n_low, max(m, 1)


@functools.lru_cache(maxsize=64)
def _density_table(f_a: float, f_max: float, taper: float):
    """(f [Hz], the integral of last(f) df from f_a [s Hz]) on a fine grid of
    [f_a, f_max]."""
    f = np.linspace(f_a, f_max, DENSITY_SAMPLES + 1)
    last = _last_lag(f, taper)
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (last[1:] + last[:-1]))])
    return f, cum * (f[1] - f[0])


def _span_integral(f_a: float, f_max: float, taper: float) -> float:
    """int_{f_a}^{f_max} last(f) df [s Hz]: the stretched part's point count over
    period_factor."""
    return float(_density_table(float(f_a), float(f_max), float(taper))[1][-1])


@functools.lru_cache(maxsize=64)
def _stretched_points(df, n, f_max, taper, span):
    """(n_low, f_hi, w_hi, w_a) of a stretched grid of n points: the uniform part
    f = k df, k = 1..n_low (`_stretched_counts`), and the m = n - n_low points
    f_hi [Hz] above f_a = n_low df at equal shares of the integral of last(f);
    their weights w_hi [Hz] are the trapezoid rule in that uniform variable (the
    share over last(f), the last halved), and f_a's weight is half df plus w_a,
    half the share over last(f_a)."""
    n_low = _uniform_points(df, f_max, taper, span)[0]
    m = n - n_low
    f_a = n_low * df
    f, cum = _density_table(f_a, f_max, taper)
    share = cum[-1] / m
    f_hi = np.interp(share * np.arange(1, m + 1), cum, f)
    f_hi[-1] = f_max
    w_hi = share / _last_lag(f_hi, taper)
    w_hi[-1] *= 0.5
    for arr in (f_hi, w_hi):
        arr.flags.writeable = False
    return n_low, f_hi, w_hi, 0.5 * share / float(_last_lag(f_a, taper))


def invert(F_imag, grid: FrequencyGrid, t) -> np.ndarray:
    """f(t_j) from Im F(s_f) given as (..., n) for every t_j: returns (..., len(t))."""
    return F_imag @ grid.kernel(t)


def chunks(n: int, size: int):
    """Consecutive slices covering range(n) in pieces of at most `size`."""
    for a in range(0, n, size):
        yield slice(a, min(a + size, n))

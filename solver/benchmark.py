"""Semi-analytical benchmark: constant moving load on a piecewise-homogeneous track.

Reference solution of Faragau et al. (2021), Section 3.2, kept independent of the
rest of the package (no imports from other project modules). An infinite
Euler-Bernoulli beam rests on a Kelvin foundation whose stiffness and damping jump
at ``x = x_j``::

    EI w'''' + rho w_tt + c(x) w_t + k(x) w = -Q0 delta(x - v t),

    k(x), c(x) = (k_left, c_left)  for x <  x_j,
                 (k_right, c_right) for x >= x_j.

The load ``Q0`` moves along +x at constant speed ``v`` and sits at ``x = v t`` for
all ``t`` in (-inf, inf), so there is no start-up transient: long before and long
after the passage of ``x_j`` the response near the load is the steady-state
eigenfield of the local homogeneous track.

Units (SI, unscaled): EI [N m^2], rho [kg/m], k [N/m^2], c [N s/m^2], Q0 [N],
v [m/s], x, x_j [m], t [s], f_max, df [Hz]; w [m], w_dot [m/s].

Sign convention: w is positive UPWARD and Q0 > 0 pushes the beam DOWN, so the
static deflection under the load is negative.

Method: Fourier transform over time,
``w_hat(x, omega) = int w(x, t) exp(-i omega t) dt``; per frequency the equation
``w_hat'''' - kappa_h^4 w_hat = -(Q0 / (EI v)) exp(-i omega x / v)`` with
``kappa_h^4 = (rho omega^2 - i c_h omega - k_h) / EI`` is solved analytically in each
domain (particular solution plus the two decaying free modes), the four amplitudes
follow from continuity of w, w', w'', w''' at ``x_j``; the inverse transform
``w = (1/pi) Re int_0^inf w_hat exp(i omega t) d omega`` is evaluated with the
trapezoid rule on ``[0, 2 pi f_max]`` with step ``2 pi df``. The discrete inversion
is periodic in time with period ``1/df``, which must be much longer than the time
the load needs to pass the region of interest.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["benchmark_path", "benchmark_field"]

# Upper bound on (number of points) x (number of frequencies) per chunk; each of the
# few complex128 work arrays of that size takes 16 bytes per element (~80 MB each).
_CHUNK_ELEMENTS = 5_000_000


class _Spectrum(NamedTuple):
    """Per-frequency spatial solution (all arrays of shape (n_omega,)).

    In the left domain (x < x_j), with s = x - x_j::

        w_hat = P_l exp(-i omega x / v) + A1 exp(kappa_l s) + A2 exp(i kappa_l s)

    and in the right domain (x >= x_j)::

        w_hat = P_r exp(-i omega x / v) + B1 exp(-kappa_r s) + B2 exp(-i kappa_r s)

    Units: P, A, B in m s (transform of metres over time).
    """

    kappa_l: np.ndarray
    kappa_r: np.ndarray
    P_l: np.ndarray
    P_r: np.ndarray
    A1: np.ndarray
    A2: np.ndarray
    B1: np.ndarray
    B2: np.ndarray


def _kappa(omega, EI, rho, k, c):
    """Fourth root of kappa^4 = (rho w^2 - i c w - k)/EI with Re > 0, Im < 0 [1/m].

    The argument of kappa^4 is taken in (-2 pi, 0] so that kappa = |.|^(1/4)
    exp(i arg / 4) has argument in (-pi/2, 0]; for omega = 0 this is -pi/4.
    """
    k4 = (rho * omega**2 - k) / EI - 1j * (c * omega / EI)
    theta = np.angle(k4)
    theta = np.where(theta > 0.0, theta - 2.0 * np.pi, theta)
    return np.abs(k4) ** 0.25 * np.exp(0.25j * theta), k4


def _spatial_solution(omega, *, EI, rho, k_left, k_right, c_left, c_right, Q0, v, x_j):
    """Solve the transformed beam equation analytically in x for each omega >= 0.

    ``omega`` [rad/s] is a 1-D array; returns a :class:`_Spectrum`. The 4x4 interface
    systems (continuity of w, w', w'', w''' at x_j) are solved in one stacked
    ``numpy.linalg.solve`` call; row n is divided by a wavenumber scale to the
    power n (the free modes are normalised to 1 at x_j) to keep them well
    conditioned.
    """
    omega = np.asarray(omega, dtype=float)
    kl, kl4 = _kappa(omega, EI, rho, k_left, c_left)
    kr, kr4 = _kappa(omega, EI, rho, k_right, c_right)
    F0 = -Q0 / (EI * v)
    q = omega / v  # wavenumber of the load's forcing exp(-i q x)
    P_l = F0 / (q**4 - kl4)
    P_r = F0 / (q**4 - kr4)

    # Unknowns (A1, A2, B1, B2); derivative n of each mode at x_j is lambda^n with
    # lambda = kl, i kl (left) and -kr, -i kr (right). Jump of the particular
    # solutions: (P_l - P_r) exp(-i q x_j) (-i q)^n must be compensated.
    scale = 0.5 * (np.abs(kl) + np.abs(kr))
    lam = np.stack([kl, 1j * kl, -kr, -1j * kr], axis=-1) / scale[:, None]
    sign = np.array([1.0, 1.0, -1.0, -1.0])
    n = np.arange(4)
    M = sign[None, None, :] * lam[:, None, :] ** n[None, :, None]
    jump = (P_l - P_r) * np.exp(-1j * q * x_j)
    rhs = -jump[:, None] * (-1j * q / scale)[:, None] ** n[None, :]
    amp = np.linalg.solve(M, rhs[..., None])[..., 0]
    return _Spectrum(kl, kr, P_l, P_r, amp[:, 0], amp[:, 1], amp[:, 2], amp[:, 3])


def _accumulate(out_w, out_wd, r, mu, coef, wt, omega):
    """Add (1/pi) Re sum_omega wt coef exp(r mu) to out_w (and i omega coef to out_wd).

    ``r`` (n_points,) is real, ``mu`` and ``coef`` (n_omega,) complex, ``wt`` are the
    trapezoid weights times d_omega / pi. Callers guarantee Re(r mu) <= 0 (decaying
    modes evaluated on their own domain) so the exponential cannot overflow.
    """
    e = np.exp(np.multiply.outer(r, mu))
    if out_wd is None:
        out_w += (e @ (wt * coef)).real
    else:
        res = e @ np.stack([wt * coef, 1j * omega * wt * coef], axis=1)
        out_w += res[:, 0].real
        out_wd += res[:, 1].real


def _synthesise(x, t, params, f_max, df, along_path):
    """Inverse transform of the spectral solution.

    along_path=True: ``t`` [s] is a flat array and the points are x = v t; returns
    (w, w_dot). along_path=False: ``x`` [m] is a flat array and ``t`` [s] a scalar;
    returns (w, None). Exponents are grouped as exp(r mu) with a real point
    coordinate r and unit-modulus phase factors absorbed in the coefficients, so
    that only one complex exponential per point, frequency and term is needed.
    """
    if not (f_max > 0 and df > 0 and f_max >= df):
        raise ValueError("need f_max >= df > 0 [Hz].")
    v, x_j = params["v"], params["x_j"]
    if not v > 0:
        raise ValueError("the load speed v must be > 0 [m/s].")
    n_f = int(round(f_max / df))
    d_omega = 2.0 * np.pi * df
    t_j = x_j / v  # time at which the load passes x_j
    if along_path:
        r_mode = t - t_j  # = (x - x_j) / v along the path
        r_part = None  # particular part is exp(0) on the path
    else:
        r_mode = x - x_j
        r_part = x - v * t
    left = r_mode < 0.0
    groups = [(m, r_mode[m], None if r_part is None else r_part[m])
              for m in (left, ~left)]  # fmt: skip

    n_pts = r_mode.size
    w = np.zeros(n_pts)
    wd = np.zeros(n_pts) if along_path else None
    chunk = max(1, _CHUNK_ELEMENTS // max(1, n_pts))
    for start in range(0, n_f + 1, chunk):
        idx = np.arange(start, min(n_f + 1, start + chunk))
        omega = idx * d_omega
        wt = np.full(omega.shape, d_omega / np.pi)
        wt[idx == 0] *= 0.5
        wt[idx == n_f] *= 0.5
        sp = _spatial_solution(omega, **params)
        if along_path:
            phase = np.exp(1j * omega * t_j)
        else:
            phase = np.exp(1j * omega * t)
        domains = (
            (sp.P_l, ((sp.A1, sp.kappa_l), (sp.A2, 1j * sp.kappa_l))),
            (sp.P_r, ((sp.B1, -sp.kappa_r), (sp.B2, -1j * sp.kappa_r))),
        )
        for (mask, rm, rp), (P, modes) in zip(groups, domains, strict=True):
            if rm.size == 0:
                continue
            w_m = np.zeros(rm.size)
            wd_m = np.zeros(rm.size) if along_path else None
            # particular part P exp(i omega (t - x/v))
            if along_path:
                w_m += np.sum(wt * P.real)
                wd_m -= np.sum(wt * omega * P.imag)
            else:
                _accumulate(w_m, None, rp, -1j * omega / v, P, wt, omega)
            # free modes C exp(lam (x - x_j) + i omega t)
            for C, lam in modes:
                if along_path:
                    mu = lam * v + 1j * omega
                else:
                    mu = lam
                _accumulate(w_m, wd_m, rm, mu, C * phase, wt, omega)
            w[mask] += w_m
            if along_path:
                wd[mask] += wd_m
    return w, wd


def benchmark_path(
    t,
    *,
    EI,
    rho,
    k_left,
    k_right,
    c_left,
    c_right,
    Q0,
    v,
    x_j,
    f_max=16000.0,
    df=0.5,
):
    """Beam response under the moving load: w(v t, t) and dw/dt(v t, t).

    Parameters (SI): t [s] array (any shape); EI [N m^2]; rho [kg/m];
    k_left, k_right [N/m^2] foundation stiffness for x < x_j and x >= x_j;
    c_left, c_right [N s/m^2] foundation damping (should be > 0); Q0 [N] load
    magnitude (> 0 pushes down); v [m/s] load speed (> 0, along +x); x_j [m]
    position of the stiffness jump; f_max [Hz] highest frequency and df [Hz]
    frequency step of the numerical inverse Fourier transform (1/df [s] is the
    period of the discrete inversion).

    Returns ``(w, w_dot)``, arrays with the shape of ``t``: w [m] is the beam
    displacement at the load point (positive UPWARD, so negative under a
    downward load) and w_dot [m/s] the partial time derivative at fixed x,
    evaluated at x = v t (not the total derivative along the path).
    """
    t = np.asarray(t, dtype=float)
    params = dict(
        EI=EI, rho=rho, k_left=k_left, k_right=k_right, c_left=c_left,
        c_right=c_right, Q0=Q0, v=v, x_j=x_j,
    )  # fmt: skip
    w, wd = _synthesise(None, t.ravel(), params, f_max, df, along_path=True)
    return w.reshape(t.shape), wd.reshape(t.shape)


def benchmark_field(
    x,
    t,
    *,
    EI,
    rho,
    k_left,
    k_right,
    c_left,
    c_right,
    Q0,
    v,
    x_j,
    f_max=16000.0,
    df=0.5,
):
    """Beam displacement w(x, t) [m] on the grid ``x`` [m] at ONE time ``t`` [s].

    ``x`` is a 1-D array (any array is accepted; the result has its shape);
    ``t`` is a scalar. Parameters as in :func:`benchmark_path` (SI units).
    w is positive UPWARD; Q0 > 0 pushes the beam down (negative deflection).
    The load is at x = v t at this instant.
    """
    x = np.asarray(x, dtype=float)
    t = float(t)
    params = dict(
        EI=EI, rho=rho, k_left=k_left, k_right=k_right, c_left=c_left,
        c_right=c_right, Q0=Q0, v=v, x_j=x_j,
    )  # fmt: skip
    w, _ = _synthesise(x.ravel(), t, params, f_max, df, along_path=False)
    return w.reshape(x.shape)

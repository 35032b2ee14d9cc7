"""Tests of solver.benchmark against independent references.

References: (1) the steady-state eigenfield of a moving load on a homogeneous
Kelvin-supported beam, computed here in the moving frame from the roots of its
characteristic quartic (numpy.roots) and the jump conditions under the load;
(2) the static Winkler formula; (3) continuity across the stiffness jump and the
eigenfields of the two homogeneous sides far from it; (4) self-convergence in df.
Parameters: Table 1 of Faragau et al. (2021), SI units; w positive upward.
"""

from __future__ import annotations

import numpy as np
import pytest

from solver.benchmark import benchmark_field, benchmark_path

EI = 6.42e6  # N m^2
RHO = 268.33  # kg/m
K_SOFT = 83.33e6  # N/m^2
ZETA = 0.25  # damping ratio, c = 2 zeta sqrt(rho k)
Q0 = 80e3  # N


def damping(k, zeta=ZETA):
    return 2.0 * zeta * np.sqrt(RHO * k)


def c_min(k):
    """Minimum phase velocity of the beam on an elastic foundation [m/s]."""
    return np.sqrt(2.0 * np.sqrt(k * EI) / RHO)


def params(k_left, k_right, v, x_j=10.0, zeta=ZETA):
    return dict(
        EI=EI,
        rho=RHO,
        k_left=k_left,
        k_right=k_right,
        c_left=damping(k_left, zeta),
        c_right=damping(k_right, zeta),
        Q0=Q0,
        v=v,
        x_j=x_j,
    )


def eigenfield(zeta, *, k, c, v, return_imag=False):
    """Steady state W(zeta), zeta = x - v t, and dW/dzeta of the homogeneous track.

    W = sum_j a_j exp(-i k_j zeta) with the roots k_j of
    EI k^4 - rho v^2 k^2 + i c v k + k = 0: Im k > 0 behind the load (zeta < 0),
    Im k < 0 ahead; w, w', w'' continuous and EI [w'''] = -Q0 at zeta = 0.
    """
    roots = np.roots([EI, 0.0, -RHO * v**2, 1j * c * v, k])
    behind = roots[roots.imag > 0]
    ahead = roots[roots.imag < 0]
    assert behind.size == 2 and ahead.size == 2
    lam_b, lam_a = -1j * behind, -1j * ahead  # d/dzeta eigenvalues
    n = np.arange(4)[:, None]
    M = np.hstack([-(lam_b[None, :] ** n), lam_a[None, :] ** n])
    rhs = np.array([0.0, 0.0, 0.0, -Q0 / EI], dtype=complex)
    amp = np.linalg.solve(M, rhs)
    a_b, a_a = amp[:2], amp[2:]
    zeta = np.asarray(zeta, dtype=float)
    z = zeta[..., None]
    neg = zeta[..., None] < 0
    eb = np.exp(lam_b * np.where(neg, z, 0.0))
    ea = np.exp(lam_a * np.where(neg, 0.0, z))
    W = np.where(zeta < 0, eb @ a_b, ea @ a_a)
    dW = np.where(zeta < 0, eb @ (lam_b * a_b), ea @ (lam_a * a_a))
    if return_imag:
        return W, dW
    return W.real, dW.real


@pytest.mark.parametrize("ratio", [0.5, 0.95])
def test_homogeneous_matches_eigenfield(ratio):
    k = K_SOFT
    v = ratio * c_min(k)
    p = params(k, k, v)
    zeta = np.linspace(-15.0, 15.0, 601)
    W, dW = eigenfield(zeta, k=k, c=p["c_left"], v=v, return_imag=True)
    scale = np.max(np.abs(W))
    # the eigenfield of a real equation is real
    assert np.max(np.abs(W.imag)) < 1e-12 * scale
    assert np.max(np.abs(dW.imag)) < 1e-12 * np.max(np.abs(dW))
    W, dW = W.real, dW.real
    assert W[300] < 0  # downward deflection under the load

    # along the path: zeta = 0 at every time, w_dot = -v W'(0)
    t = np.linspace(-0.05, 0.05, 11)
    w, wd = benchmark_path(t, **p)
    W0, dW0 = eigenfield(np.array([0.0]), k=k, c=p["c_left"], v=v)
    assert np.max(np.abs(w - W0[0])) < 1e-3 * scale
    assert np.max(np.abs(wd + v * dW0[0])) < 1e-3 * v * np.max(np.abs(dW))

    # field at one time (load position v t away from the origin and from x_j)
    t1 = 0.013
    wf = benchmark_field(v * t1 + zeta, t1, **p)
    assert np.max(np.abs(wf - W)) < 1e-3 * scale


def test_static_limit_winkler():
    k = K_SOFT
    v = 0.05 * c_min(k)
    p = params(k, k, v, zeta=0.05)
    w, _ = benchmark_path(np.array([0.0, 0.02]), **p)
    beta = (k / (4.0 * EI)) ** 0.25
    w_static = -Q0 * beta / (2.0 * k)
    assert np.allclose(w, w_static, rtol=1e-2, atol=0.0)


# piecewise case: soft left, 5x stiffer right, load at 0.95 c_min of the left side
K_L, K_R, X_J = K_SOFT, 5.0 * K_SOFT, 10.0
V_PW = 0.95 * c_min(K_L)
P_PW = params(K_L, K_R, V_PW, x_j=X_J)


@pytest.mark.parametrize("dt", [-0.004, 0.0005, 0.003, 0.02])
def test_piecewise_continuity_at_jump(dt):
    """w and w' from the left and the right of x_j agree (one-sided cubic fits)."""
    t = X_J / V_PW + dt
    h = 5e-3
    offs = h * np.arange(1, 7)
    x = np.concatenate([X_J - offs, X_J + offs])
    w = benchmark_field(x, t, **P_PW)
    fit_l = np.polyfit(-offs, w[:6], 3)
    fit_r = np.polyfit(offs, w[6:], 3)
    w_l, w_r = np.polyval(fit_l, 0.0), np.polyval(fit_r, 0.0)
    s_l, s_r = np.polyval(np.polyder(fit_l), 0.0), np.polyval(np.polyder(fit_r), 0.0)
    # scales: the deflection and slope magnitudes of the left eigenfield
    zeta = np.linspace(-10.0, 10.0, 2001)
    W, dW = eigenfield(zeta, k=K_L, c=P_PW["c_left"], v=V_PW)
    assert abs(w_l - w_r) < 1e-6 * np.max(np.abs(W))
    assert abs(s_l - s_r) < 1e-4 * np.max(np.abs(dW))


def test_piecewise_far_fields():
    zeta = np.linspace(-10.0, 10.0, 401)
    # load 40 m left of the jump: left eigenfield
    t_before = (X_J - 40.0) / V_PW
    w_before = benchmark_field(V_PW * t_before + zeta, t_before, **P_PW)
    W_l, _ = eigenfield(zeta, k=K_L, c=P_PW["c_left"], v=V_PW)
    assert np.max(np.abs(w_before - W_l)) < 1e-2 * np.max(np.abs(W_l))
    # load 60 m past the jump (0.15 s later): right eigenfield
    t_after = (X_J + 60.0) / V_PW
    w_after = benchmark_field(V_PW * t_after + zeta, t_after, **P_PW)
    W_r, _ = eigenfield(zeta, k=K_R, c=P_PW["c_right"], v=V_PW)
    assert np.max(np.abs(w_after - W_r)) < 1e-2 * np.max(np.abs(W_r))
    # and along the path
    w, _ = benchmark_path(np.array([t_before, t_after]), **P_PW)
    assert abs(w[0] - W_l[200]) < 1e-2 * np.max(np.abs(W_l))
    assert abs(w[1] - W_r[200]) < 1e-2 * np.max(np.abs(W_r))
    # the transition really changes the response (stiff side deflects less)
    assert abs(W_r[200]) < 0.5 * abs(W_l[200])


def test_convergence_in_df():
    t = X_J / V_PW + np.linspace(-0.03, 0.08, 111)
    w1, wd1 = benchmark_path(t, **P_PW, df=0.5)
    w2, wd2 = benchmark_path(t, **P_PW, df=0.25)
    assert np.max(np.abs(w1 - w2)) < 1e-4 * np.max(np.abs(w2))
    assert np.max(np.abs(wd1 - wd2)) < 1e-4 * np.max(np.abs(wd2))

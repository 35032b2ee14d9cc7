"""Dispersion, eigenfield and its power balance (Appendix A, errata items 7, 8, 15)."""

import numpy as np
import pytest
from conftest import C_SOFT, EI, K_SOFT, Q0, RHO, TRACK

from solver.dispersion import (
    c_ph_min,
    cutoff_frequency,
    eigenfield,
    eigenfield_wavenumbers,
    wavenumber,
)

CMIN = c_ph_min(TRACK.EI, TRACK.rho, TRACK.k_soft)


def test_c_ph_min_is_the_minimum_of_the_undamped_phase_velocity():
    k = np.linspace(0.1, 10, 200001)
    c = np.sqrt((TRACK.EI * k**4 + TRACK.k_soft) / (TRACK.rho * k**2))
    assert CMIN == pytest.approx(c.min(), rel=1e-8)
    assert CMIN == pytest.approx(415.2, abs=0.1)  # paper: "approximately 410 m/s"
    assert cutoff_frequency(TRACK.rho, TRACK.k_soft) == pytest.approx(
        np.sqrt(TRACK.k_soft / TRACK.rho) / (2 * np.pi)
    )


def closed_form_roots(v, rho, c, k, delta1_typo=False):
    """Eqs. A.4-A.5 with Delta_1 = 2c^3 + 27 d^2 - 72 c e (errata item 7)."""
    cc, d, e = -rho * v * v, 1j * v * c, k
    D0 = cc * cc + 12 * e
    D1 = 2 * cc**3 + 27 * (d if delta1_typo else d * d) - 72 * cc * e
    U = 2 ** (-1 / 3) * (D1 + np.sqrt(D1 * D1 - 4 * D0**3)) ** (1 / 3)
    S = np.sqrt(-2 * cc + U + D0 / U) / (2 * np.sqrt(3))
    r1 = np.sqrt(-4 * S * S - 2 * cc - d / S) / 2
    r2 = np.sqrt(-4 * S * S - 2 * cc + d / S) / 2
    return np.array([S + r1, S - r1, -S + r2, -S - r2])


@pytest.mark.parametrize("ratio", [0.13, 0.5, 0.9, 0.95, 1.1, 1.5])
def test_wavenumbers_solve_A3_with_the_sign_rules(ratio):
    v = ratio * CMIN
    kk = eigenfield_wavenumbers(v, RHO, C_SOFT, K_SOFT)
    res = kk**4 - RHO * v * v * kk**2 + 1j * v * C_SOFT * kk + K_SOFT
    assert np.max(np.abs(res)) < 1e-9 * K_SOFT
    signs = np.sign(np.c_[kk.real, kk.imag])
    assert signs.tolist() == [[1, -1], [1, 1], [-1, 1], [-1, -1]]  # A.6-A.9
    # closed form with the corrected Delta_1 gives the same set; the printed one not
    cf = closed_form_roots(v, RHO, C_SOFT, K_SOFT)
    dist = np.abs(np.subtract.outer(cf, kk)).min(axis=1)
    assert dist.max() < 1e-8 * np.abs(kk).max()
    typo = closed_form_roots(v, RHO, C_SOFT, K_SOFT, delta1_typo=True)
    res_typo = np.abs(typo**4 - RHO * v * v * typo**2 + 1j * v * C_SOFT * typo + K_SOFT)
    assert res_typo.max() > 1e-4 * K_SOFT


@pytest.mark.parametrize("ratio", [0.3, 0.9, 1.1])
def test_eigenfield_jump_conditions_and_realness(ratio):
    ef = eigenfield(ratio * CMIN, RHO, C_SOFT, K_SOFT, Q0 / EI)
    ahead, behind = [0, 3], [1, 2]

    def deriv(n, idx):
        return sum(ef.amp[j] * (-1j * ef.k[j]) ** n for j in idx)

    for n in range(3):  # w, w', w'' continuous under the load
        assert abs(deriv(n, ahead) - deriv(n, behind)) < 1e-12 * abs(deriv(n, ahead))
    # shear jump of the downward load -Q0 delta/EI (errata item 8)
    jump = deriv(3, ahead) - deriv(3, behind)
    assert jump.real == pytest.approx(-Q0 / EI, rel=1e-10)
    x = np.linspace(-30, 30, 2001)
    assert ef.imag_residual(x) < 1e-12
    assert ef.w(0.0) < 0  # the load pushes the beam down


def test_eigenfield_is_the_steady_state_of_the_beam_equation():
    """The eigenfield satisfies EI w'''' + rho w_tt + c w_t + k w = 0 off the load."""
    v = 0.9 * CMIN
    ef = eigenfield(v, RHO, C_SOFT, K_SOFT, Q0 / EI)
    for z in (-3.0, -0.5, 0.7, 4.0):
        terms = ef._terms(np.array(z))
        kk = ef.k
        lhs = terms * (kk**4 - RHO * v * v * kk**2 + 1j * v * C_SOFT * kk + K_SOFT)
        assert abs(lhs.sum()) < 1e-9 * K_SOFT * abs(ef.w(0.0))


@pytest.mark.parametrize("ratio, kw", [(0.90, 28.1), (0.95, 37.0)])
def test_steady_power_input_equals_dashpot_dissipation(ratio, kw):
    """P_in = -Q0 dw/dt under the load (errata item 15) = int c (dw/dt)^2 dx."""
    v = ratio * CMIN
    ef = eigenfield(v, RHO, C_SOFT, K_SOFT, Q0 / EI)
    p_in = -Q0 * ef.w_dot(0.0)
    x = np.linspace(-60, 60, 600001)
    c_bar = C_SOFT * EI
    dissipated = np.trapezoid(c_bar * ef.w_dot(x) ** 2, x)
    assert p_in == pytest.approx(dissipated, rel=1e-5)
    assert p_in / 1e3 == pytest.approx(kw, abs=0.05)


def test_wavenumber_branch_is_unique_in_the_fourth_quadrant():
    s = np.concatenate([2.0 + 2j * np.pi * np.linspace(0, 8000, 51), [0.5, 3.0 + 0j]])
    k4 = -RHO * s * s - C_SOFT * s - K_SOFT
    base = np.abs(k4) ** 0.25 * np.exp(1j * np.angle(k4) / 4)
    roots = base[:, None] * np.array([1, 1j, -1, -1j])
    inq = (roots.real > 0) & (roots.imag < 0)
    assert np.all(inq.sum(axis=1) == 1)
    kh = wavenumber(s, RHO, C_SOFT, K_SOFT)
    assert np.allclose(kh**4, k4, rtol=1e-12)
    assert np.all(kh.real > 0) and np.all(kh.imag < 0)

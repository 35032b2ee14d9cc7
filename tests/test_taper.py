"""The lag taper (`inversion.FrequencyGrid.lag_weights`, `Numerics.lag_taper`):
the Green's function along the path keeps frequency f only for the lags up to
tau_cut(f) and fades it out by 3 tau_cut(f), so that the band of A^-1 and the
sine sums of the high frequencies are needed at short lags only.

With the taper the frequency grid is stretched (`FrequencyGrid.stretch`, solver
0.5): a frequency kept only up to the lag last(f) = 3 tau_cut(f) needs a step of
only 1/(period_factor last(f)).

References, independent of the taper: the same run with every frequency at
every lag (lag_taper = 0, the plain truncated inversion of solver 0.3), the
same run with the taper on the uniform grid (a given df), and the taper's and
the stretched grid's definitions themselves.
"""

from dataclasses import replace

import numpy as np
import pytest

from solver import green
from solver.inversion import FrequencyGrid
from solver.params import Numerics, ParameterError, Track, Transition, Vehicle
from solver.simulate import simulate


def test_weights_keep_each_frequency_until_its_cut_and_drop_it_after_three():
    """1 up to tau_cut(f) = max(50 (1 kHz/f), 4)/f, 0 from 3 tau_cut(f) on,
    non-increasing in between; no taper: the plain kernel."""
    grid = FrequencyGrid.for_span(20000.0, 0.05, 2.5, 2.0, taper=50.0)
    f = grid.omega / (2 * np.pi)
    cut = grid.cut_lag()
    expected = np.maximum(50.0 * 1000.0 / f, 4.0) / f
    np.testing.assert_allclose(cut, expected, rtol=1e-14)
    i1k = np.argmin(np.abs(f - 1000.0))
    assert cut[i1k] == pytest.approx(50.0 / f[i1k] * 1000.0 / f[i1k], rel=1e-14)
    assert cut[-1] == pytest.approx(4.0 / 20000.0, rel=1e-14)  # the 4-cycle floor
    t = np.linspace(0.0, 0.2, 4001)
    w = grid.lag_weights(t)
    assert np.all(w[t[None, :] <= cut[:, None]] == 1.0)
    assert np.all(w[t[None, :] >= 3.0 * cut[:, None]] == 0.0)
    assert np.all(np.diff(w, axis=1) <= 0.0)
    plain = FrequencyGrid(grid.d_omega, grid.n, grid.sigma)
    assert plain.lag_weights(t) is None
    np.testing.assert_array_equal(grid.kernel(t), plain.kernel(t) * w)


@pytest.mark.parametrize(
    "numerics, q_tol, rows_at_most",
    [
        # measured: 5.6e-5 / 2.7e-5 Q0 (draft); 9.2e-6 / 8.7e-6 Q0 (paper,
        # solver 0.4); the band rows 0.30 of the plain run's (0.40 on 0.4's
        # uniform grid)
        (Numerics(dx=0.1, f_max=2000.0, length=50.0), 1e-4, 1.0),
        (Numerics(length=50.0), 2e-5, 0.35),
    ],
    ids=["draft", "paper"],
)
@pytest.mark.parametrize(
    "direction, x_tc", [("soft-to-stiff", 19.0), ("stiff-to-soft", 11.0)]
)
def test_fig6_with_the_taper_is_the_run_without_it(
    numerics, q_tol, rows_at_most, direction, x_tc
):
    """Fig. 6 (p = 5, l_t = 0.1 m, 0.9 c_ph,min): the contact force with the
    default taper within q_tol of the run without it (and not equal to it: the
    taper acts), the power input within 1e-4 of its peak; at the paper's
    resolution the band of A^-1 is computed on at most 35 % of the rows the run
    without the taper computes (band rows times frequencies)."""
    case = (Track(), Transition(p=5.0, lt=0.1, x_tc=x_tc, direction=direction))
    r = simulate(*case, Vehicle(), numerics)
    tapered_rows = green.LAST_TIMING["band_rows"]
    ref = simulate(*case, Vehicle(), replace(numerics, lag_taper=0.0))
    assert green.LAST_TIMING["band_rows"] == green.LAST_TIMING["band_rows_full"]
    rows = tapered_rows / green.LAST_TIMING["band_rows"]
    Q0 = r.summary["Q0"]
    err = np.max(np.abs(r.Q - ref.Q)) / Q0
    print(direction, numerics.dx, "taper error", err, "band rows", rows)
    assert 0.0 < err < q_tol
    assert np.max(np.abs(r.P - ref.P)) < 1e-4 * np.max(np.abs(ref.P))
    assert rows <= rows_at_most
    assert r.status == ref.status == "ok"


def test_lag_taper_outside_its_range_names_the_field():
    for bad in (0.5, -1.0, 2e5, float("nan")):
        with pytest.raises(ParameterError, match="lag_taper") as e:
            Numerics(lag_taper=bad)
        assert e.value.field == "lag_taper"
    assert Numerics(lag_taper=0.0).lag_taper == 0.0


def test_the_stretched_grid_steps_each_frequency_for_the_lags_that_keep_it():
    """Fig. 6's lag span (832 lags of 62.5 us) at 50 cycles: below f_a = 1.69 kHz,
    where 3 tau_cut(f) falls below the span, the stretched grid's points and
    weights are the uniform grid's bit for bit; above it each step is
    1/(period_factor 3 tau_cut(f)) at its midpoint within 2 % (the point count is
    rounded up), never coarser at lower f, ~20 times the uniform step at 8 kHz;
    it ends at f_max; its weights are the trapezoid rule in the points' uniform
    variable, within 0.3 % of the mean of the two steps beside each point and
    summing to f_max but the omega = 0 term's half step (within 1e-4); without a
    taper it is the uniform grid."""
    span, P = 832 * 62.5e-6, 2.5
    grid = FrequencyGrid.for_span(8000.0, span, P, 2.0, taper=50.0, stretch=True)
    uniform = FrequencyGrid.for_span(8000.0, span, P, 2.0, taper=50.0)
    assert uniform.stretch == 0.0 and uniform.n == 1040
    assert grid.stretch == span and 380 <= grid.n <= 410  # 395
    f, fu = grid.omega / (2 * np.pi), uniform.omega / (2 * np.pi)
    f_a = np.sqrt(3.0 * 50e3 / span)  # 3 tau_cut(f_a) = span
    assert f_a == pytest.approx(1698.6, rel=1e-3)
    low = np.count_nonzero(fu <= f_a)
    assert low == 220
    np.testing.assert_array_equal(grid.omega[:low], uniform.omega[:low])
    np.testing.assert_array_equal(grid.weights[: low - 1], uniform.weights[: low - 1])
    assert f[-1] == pytest.approx(8000.0, rel=1e-12)
    step = np.diff(f[low - 1 :])
    f_mid = f[low - 1 : -1] + 0.5 * step
    rule = 1.0 / (P * 3.0 * np.maximum(50.0 * 1000.0 / f_mid, 4.0) / f_mid)
    np.testing.assert_allclose(step, rule, rtol=0.02)
    assert np.all(np.diff(step) > 0.0)
    assert step[-1] / uniform.d_omega * 2 * np.pi > 18.0
    w = -grid.weights * np.pi / 2 / (2 * np.pi)  # Hz
    beside = 0.5 * (np.diff(f)[:-1] + np.diff(f)[1:])
    np.testing.assert_allclose(w[1:-1], beside, rtol=3e-3)  # 0.22 % at f_a
    # (the rule integrates a constant up to its end terms, O(step^2 d^2f/du^2))
    assert w.sum() == pytest.approx(f[-1] - 0.5 * f[0], rel=1e-4)
    plain = FrequencyGrid.for_span(8000.0, span, P, 2.0, taper=0.0, stretch=True)
    assert plain == FrequencyGrid.for_span(8000.0, span, P, 2.0)


@pytest.mark.parametrize(
    "direction, x_tc", [("soft-to-stiff", 19.0), ("stiff-to-soft", 11.0)]
)
def test_fig6_on_the_stretched_grid_is_the_run_on_the_uniform_grid(direction, x_tc):
    """Fig. 6 at the paper's resolution with the default taper: on the stretched
    grid (the default, 395 frequencies) the contact force within 5e-6 Q0 of the
    same run on the uniform grid (df given: 1040 frequencies), and not equal to
    it; measured 1.3e-6 and 5.4e-7 Q0."""
    case = (Track(), Transition(p=5.0, lt=0.1, x_tc=x_tc, direction=direction))
    numerics = Numerics(length=50.0)
    r = simulate(*case, Vehicle(), numerics)
    n_lags = r.summary["n_lags"]
    df = 1.0 / (numerics.period_factor * n_lags * numerics.dt)
    n_uniform = int(np.ceil(numerics.f_max / df))
    ref = simulate(*case, Vehicle(), replace(numerics, df=numerics.f_max / n_uniform))
    assert ref.summary["n_freq_green"] == n_uniform > 2.4 * r.summary["n_freq_green"]
    err = np.max(np.abs(r.Q - ref.Q)) / r.summary["Q0"]
    print(direction, "stretched grid error", err, r.summary["n_freq_green"], n_uniform)
    assert 0.0 < err < 5e-6
    assert np.max(np.abs(r.P - ref.P)) < 1e-5 * np.max(np.abs(ref.P))
    assert r.status == ref.status == "ok"

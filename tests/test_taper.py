"""The lag taper (`inversion.FrequencyGrid.lag_weights`, `Numerics.lag_taper`):
the Green's function along the path keeps frequency f only for the lags up to
tau_cut(f) and fades it out by 3 tau_cut(f), so that the band of A^-1 and the
sine sums of the high frequencies are needed at short lags only.

References, independent of the taper: the same run with every frequency at
every lag (lag_taper = 0, the plain truncated inversion of solver 0.3), and the
taper's definition itself.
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
        # measured: 5.6e-5 / 2.7e-5 Q0 (draft); 9.2e-6 / 8.7e-6 Q0 (paper)
        (Numerics(dx=0.1, f_max=2000.0, length=50.0), 1e-4, 1.0),
        (Numerics(length=50.0), 2e-5, 0.45),  # measured 0.40 of the band rows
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
    resolution the band of A^-1 is computed on at most 45 % of its rows."""
    case = (Track(), Transition(p=5.0, lt=0.1, x_tc=x_tc, direction=direction))
    r = simulate(*case, Vehicle(), numerics)
    rows = green.LAST_TIMING["band_rows"] / green.LAST_TIMING["band_rows_full"]
    ref = simulate(*case, Vehicle(), replace(numerics, lag_taper=0.0))
    assert green.LAST_TIMING["band_rows"] == green.LAST_TIMING["band_rows_full"]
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

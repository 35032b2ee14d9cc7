"""The translation-invariance lever (`solver.green`, `Window`): source columns away
from the foundation's changes take the infinite beam's band instead of the
recursion.

References, computed independently of the window: the same Green's function with
every column exact (`green_path(..., reach=None)`), and, for the march, the same
run with the window switched off (WINDOW_REACH = None).
"""

import numpy as np
import pytest
from conftest import EI, K_SOFT, RHO, TRACK, path_geometry, rel_err

from solver import green
from solver.green import (
    green_path,
    homogeneous_extent,
    window_for,
)
from solver.operator import BeamOperator
from solver.params import Numerics, Transition, Vehicle
from solver.simulate import simulate


def _op(n, h, x_step=None, p=5.0):
    x = np.arange(n) * h
    k = (
        np.full(n, K_SOFT)
        if x_step is None
        else np.where(x < x_step, K_SOFT, p * K_SOFT)
    )
    c = 2 * TRACK.zeta * np.sqrt(RHO * k)
    return BeamOperator(h, RHO, c, k, c[0], k[0], c[-1], k[-1])


def test_homogeneous_track_needs_no_recursion_and_is_exact():
    """p = 1 over 60 m: no column takes the recursion (every one is the infinite
    beam's band), and G, Gt equal the all-exact computation to 1e-10 of the peak:
    with the exact discrete ends the domain's inverse is the infinite beam's."""
    op = _op(n=301, h=0.2)
    geom, grid = path_geometry(op)
    assert homogeneous_extent(op) == (300, 0)
    win = window_for(op, geom.width, 15.0)
    assert win.hi < win.lo  # empty
    G, Gt = green_path(op, grid, geom, EI)
    assert green.LAST_TIMING["window_nodes"] == 0
    Gr, Gtr = green_path(op, grid, geom, EI, reach=None)
    assert rel_err(G, Gr).max() < 1e-10 and rel_err(Gt, Gtr).max() < 1e-10


def test_window_around_a_step_matches_the_exact_columns():
    """A p = 5 step at 20 m of a 70 m domain (dx 0.2 m, 800 Hz): the window covers
    the columns within reach of the step only; G and Gt within 1e-5 of the peak of
    the all-exact computation. With a tolerance the first reach cannot meet, the
    reach doubles until the edge columns agree with their sides."""
    op = _op(n=351, h=0.2, x_step=20.0)
    geom, grid = path_geometry(op)
    i_l, i_r = homogeneous_extent(op)
    assert (i_l, i_r) == (99, 100)
    Gr, Gtr = green_path(op, grid, geom, EI, reach=None)
    G, Gt = green_path(op, grid, geom, EI, reach=10.0)
    timing = dict(green.LAST_TIMING)
    assert timing["window_hi"] < op.n - 100 and timing["window_nodes"] < op.n / 2
    assert rel_err(G, Gr).max() < 1e-5 and rel_err(Gt, Gtr).max() < 1e-5
    G2, _ = green_path(op, grid, geom, EI, reach=2.0, tol=1e-9)
    assert green.LAST_TIMING["passes"] > 1
    assert (
        green.LAST_TIMING["edge_errors"][-1] <= 1e-9
        or green.LAST_TIMING["window_hi"] == op.n - 1
    )
    assert rel_err(G2, Gr).max() < 1e-7


@pytest.mark.parametrize(
    "direction, x_tc", [("soft-to-stiff", 19.0), ("stiff-to-soft", 11.0)]
)
def test_fig6_contact_force_unchanged_by_the_window(monkeypatch, direction, x_tc):
    """Fig. 6 (p = 5, 0.9 c_ph,min) at the draft resolution on a 60 m domain: the
    contact force with the window (default reach and tolerance) against the run with
    every column exact: within 1e-4 Q0 everywhere (measured at the paper's
    resolution, L = 50 m: 2e-7 soft-to-stiff, 4e-5 stiff-to-soft, whose soft right
    side keeps the first reach at WINDOW_TOL = 3e-5)."""
    case = (
        TRACK,
        Transition(p=5.0, lt=0.1, x_tc=x_tc, direction=direction),
        Vehicle(v_ratio=0.9),
        Numerics(dx=0.1, f_max=2000.0, length=60.0),
    )
    r = simulate(*case)
    assert green.LAST_TIMING["window_nodes"] < 0.8 * r.track_response().k_nodes.size
    monkeypatch.setattr(green, "WINDOW_REACH", None)
    ref = simulate(*case)
    Q0 = r.summary["Q0"]
    err = np.max(np.abs(r.Q - ref.Q)) / Q0
    print(direction, "window error", err)
    assert err < 1e-4
    assert r.status == ref.status == "ok"


def test_a_change_at_the_domain_end_takes_the_window():
    """Every node soft but the right side stiff (the change at x = L): not mistaken
    for a homogeneous track; the window reaches the end and G is within 1e-5 of the
    peak of the all-exact computation (measured 4e-6)."""
    n, h = 301, 0.2
    k = np.full(n, K_SOFT)
    c = 2 * TRACK.zeta * np.sqrt(RHO * k)
    kr = 5 * K_SOFT
    op = BeamOperator(h, RHO, c, k, c[0], k[0], 2 * TRACK.zeta * np.sqrt(RHO * kr), kr)
    geom, grid = path_geometry(op)
    win = window_for(op, geom.width, 15.0)
    assert win.lo > 0 and win.hi == n - 1
    G, Gt = green_path(op, grid, geom, EI)
    Gr, Gtr = green_path(op, grid, geom, EI, reach=None)
    assert rel_err(G, Gr).max() < 1e-5 and rel_err(Gt, Gtr).max() < 1e-5


def test_single_precision_band_changes_the_force_by_less_than_1e_5_q0(monkeypatch):
    """The band's imaginary part and the sine kernels in single precision (the
    `green.BAND_DTYPE` option, sums in double) against double precision (the
    default), Fig. 6 soft-to-stiff at the draft resolution: within 1e-5 Q0
    (measured 5e-7 Q0 at the paper's resolution)."""
    case = (
        TRACK,
        Transition(p=5.0, lt=0.1, x_tc=19.0),
        Vehicle(v_ratio=0.9),
        Numerics(dx=0.1, f_max=2000.0, length=50.0),
    )
    assert green.BAND_DTYPE == np.float64
    ref = simulate(*case)
    monkeypatch.setattr(green, "BAND_DTYPE", np.float32)
    r = simulate(*case)
    err = np.max(np.abs(r.Q - ref.Q)) / r.summary["Q0"]
    assert 0.0 < err < 1e-5  # 0 would mean that the setting had no effect


def test_an_extended_domain_reuses_the_lag_tables_exactly():
    """The automatic length of p = 10 (draft resolution, x_tc 8 m) is extended
    twice; the extended domains reuse the first one's lag tables (only the
    gather along the longer path is new) and the shorter domain's march weights
    (only the new steps' rows are gathered and weighted), and the result is bit
    for bit the independent run at the decided length, whose tables and weights
    are its own."""
    case = (TRACK, Transition(p=10.0, lt=0.1, x_tc=8.0), Vehicle())
    auto = simulate(*case, Numerics(dx=0.1, f_max=2000.0))
    assert auto.summary["length_extensions"] >= 1
    assert green.LAST_TIMING.get("reused") is True
    assert green.LAST_TIMING["first_step"] > auto.summary["n_lags"] + 1
    length = auto.summary["length"]
    direct = simulate(*case, Numerics(dx=0.1, f_max=2000.0, length=length))
    assert "reused" not in green.LAST_TIMING  # outside simulate's own block
    assert green.LAST_TIMING["first_step"] == 0
    assert direct.summary["length"] == length
    np.testing.assert_array_equal(auto.Q, direct.Q)
    np.testing.assert_array_equal(auto.w, direct.w)
    np.testing.assert_array_equal(auto.P, direct.P)
    ra, rd = auto.track_response(), direct.track_response()
    np.testing.assert_array_equal(ra.C, rd.C)
    np.testing.assert_array_equal(ra.Ct, rd.Ct)


def test_tables_are_not_reused_for_another_track_or_outside_simulate():
    """Inside one reuse block, another transition has other tables (its key
    differs): its G equals its own computation outside any block."""
    a, b = _op(301, 0.1, x_step=12.0), _op(301, 0.1, x_step=12.0, p=3.0)
    geom, grid = path_geometry(a)
    with green.reuse_tables():
        green_path(a, grid, geom, EI)
        Gb, _ = green_path(b, grid, geom, EI)
        assert "reused" not in green.LAST_TIMING
    Gb_ref, _ = green_path(b, grid, geom, EI)
    np.testing.assert_array_equal(Gb, Gb_ref)

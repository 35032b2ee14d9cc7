"""Validation of the whole method against independent references (Section 3.2).

Default tests run at reduced resolution; the paper-resolution checks (dx = 0.05 m,
f_max up to 8 kHz) are marked slow and run in CI.
"""

import numpy as np
import pytest
from conftest import EI, Q0, TRACK

from solver.benchmark import benchmark_field, benchmark_path
from solver.params import Numerics, Transition, Vehicle
from solver.simulate import _check, simulate, with_mass

K_L = TRACK.k_soft
BENCH = dict(
    EI=TRACK.EI,
    rho=TRACK.rho,
    k_left=K_L,
    k_right=5 * K_L,
    c_left=float(TRACK.damping(K_L)),
    c_right=float(TRACK.damping(5 * K_L)),
    Q0=Q0,
    x_j=10.0,
)
# Limit case A of the paper: abrupt jump at x_tc = 10 m, p = 5, v = 0.95 c_ph,min.
CASE_A = dict(
    transition=Transition(p=5.0, lt=0.0, x_tc=10.0), vehicle=Vehicle(v_ratio=0.95)
)


def run_a(**numerics):
    num = dict(length=20.0)
    num.update(numerics)
    return simulate(TRACK, numerics=Numerics(**num), **CASE_A)


def path_error(res, w=None):
    """Eq. (39): |w_bench - w| / |w_bench| along the path."""
    wb, wdb = benchmark_path(res.t, v=res.summary["v"], **BENCH)
    w = res.w_const if w is None else w
    return np.abs(wb - w) / np.abs(wb), wb, wdb


@pytest.fixture(scope="module")
def case_a_quick():
    # at low f_max two time steps per Nyquist step halve the quadrature error
    return run_a(dx=0.1, f_max=2000.0, substeps=2)


def test_limit_case_a_quick(case_a_quick):
    e, wb, wdb = path_error(case_a_quick)
    assert e.max() < 0.01  # 0.58 % measured at dx = 0.1 m, f_max = 2 kHz
    ev = np.abs(wdb - case_a_quick.w_dot_const) / np.abs(wdb).max()
    assert ev[case_a_quick.x > 0.5].max() < 0.02  # velocity at fixed x (Eq. 40)


def test_limit_case_b_error_decreases_as_mass_vanishes(case_a_quick):
    """Fig. 3b: the oscillator tends to the constant load as M -> 0; in the steady
    soft part its error equals that of limit case A."""
    e_a, wb, _ = path_error(case_a_quick)
    errs = []
    for M in (750.0, 75.0, 7.5):
        res = with_mass(case_a_quick, M)
        errs.append(np.max(np.abs(wb - res.w) / np.abs(wb)))
        if M == 7.5:
            steady = (case_a_quick.x > 3) & (case_a_quick.x < 8)
            e_b = np.abs(wb - res.w) / np.abs(wb)
            assert e_b[steady].max() == pytest.approx(e_a[steady].max(), abs=1.5e-3)
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 0.03


def test_full_field_quick(case_a_quick):
    """Fig. 4: w(x, t) against the benchmark at the paper's six times."""
    times = [0.0, 0.0187, 0.0246, 0.0299, 0.0368, 0.0618]
    x, t_used, W = case_a_quick.field(times, load="constant")
    assert np.allclose(t_used, times, atol=case_a_quick.summary["dt"])
    peak = None
    for k, t in enumerate(t_used):
        wb = benchmark_field(x, t, v=case_a_quick.summary["v"], **BENCH)
        peak = np.abs(wb).max() if peak is None else peak
        assert np.abs(W[k] - wb).max() < 0.015 * peak


def test_jump_on_a_node_is_not_shifted():
    """Errata item 16: with cell-averaged k and c, a jump that falls on a node is as
    accurate as one between nodes (sampling k_r on the node shifts the interface by
    O(dx) and costs several per cent)."""
    errs = []
    for x_j in (10.0, 10.05):  # on the node / midway between nodes for dx = 0.1 m
        r = simulate(
            TRACK,
            Transition(p=5.0, lt=0.0, x_tc=x_j),
            Vehicle(v_ratio=0.95),
            Numerics(dx=0.1, f_max=2000.0, length=20.0, substeps=2),
        )
        wb, _ = benchmark_path(r.t, v=r.summary["v"], **dict(BENCH, x_j=x_j))
        errs.append(np.max(np.abs(wb - r.w_const) / np.abs(wb)))
    assert max(errs) < 0.01
    assert errs[0] < 1.5 * errs[1]


def test_constant_load_row_sums_are_the_convolution(case_a_quick):
    """The moving unit load's response (row sums of the causal weights) equals the
    step-by-step convolution of the weights with Q = 1 (to rounding)."""
    from solver.contact import convolve

    resp = case_a_quick.track_response()
    ones = np.ones(resp.n_steps + 1)
    c1, ct1 = resp.unit_constant_load()
    for got, C in ((c1, resp.C), (ct1, resp.Ct)):
        want = convolve(C, ones)
        assert np.max(np.abs(got - want)) <= 1e-12 * np.max(np.abs(want))


def test_with_mass_equals_full_run(case_a_quick):
    """Reusing the Green's function for another wheel mass gives the same result."""
    fast = with_mass(case_a_quick, 500.0)
    full = simulate(
        TRACK,
        CASE_A["transition"],
        Vehicle(v_ratio=0.95, M=500.0),
        Numerics(dx=0.1, f_max=2000.0, length=20.0, substeps=2),
    )
    assert np.allclose(fast.Q, full.Q, rtol=1e-10, atol=1e-6)
    assert fast.summary["q_max_ratio"] == pytest.approx(full.summary["q_max_ratio"])


def test_homogeneous_track_stays_in_steady_state(homogeneous_quick):
    """p = 1: the beam follows the eigenfield and Q stays at Q0."""
    r = homogeneous_quick
    ef = r._response.eigenfield(Q0)
    we = ef.w(0.0)
    assert np.abs(r.w_const / we - 1).max() < 2e-3
    assert np.abs(r.w / we - 1).max() < 2e-3
    settled = r.x > 1.0
    assert np.abs(r.Q / Q0 - 1).max() < 2e-3
    # power input equals the analytic steady value -Q0 dw^e/dt (errata item 15)
    p_exact = -Q0 * ef.w_dot(0.0)
    assert np.abs(r.P_const[settled] / p_exact - 1).max() < 0.01
    assert abs(r.summary["energy_difference"]) < 1e-3 * p_exact * r.t[-1]


# resolution -> (numerics, allowed |Q/Q0 - 1| over the first metre)
START_LIMITS = {
    "draft": (Numerics(dx=0.1, f_max=2000.0), 0.02),
    "paper": (Numerics(dx=0.05, f_max=8000.0), 0.005),
}


@pytest.mark.parametrize("resolution", list(START_LIMITS))
def test_homogeneous_track_is_steady_from_start_to_end(resolution):
    """p = 1: Q = Q0 from the first step (the run-in absorbs the beam's ringing
    as it settles from the analytic eigenfield into its own discrete steady
    state), and the last metres before L are as clean as the middle (the run
    stops where the boundary closure's error has decayed)."""
    num, start_tol = START_LIMITS[resolution]
    r = simulate(
        TRACK,
        Transition(p=1.0, x_tc=10.0),
        Vehicle(),
        Numerics(dx=num.dx, f_max=num.f_max, length=40.0),
    )
    dev = np.abs(r.Q / Q0 - 1)
    end = r.x[-1]
    assert dev[r.x <= 1.0].max() <= start_tol
    middle = dev[(r.x > 3.0) & (r.x < end - 6.0)].max()
    last = dev[r.x >= end - 3.0].max()
    assert last <= 1.5 * middle + 1e-4, (last, middle)
    assert middle < 1e-3  # the numerical floor of a steady run
    assert r.status == "ok", r.message


@pytest.mark.slow
@pytest.mark.parametrize(
    "direction, x_tc", [("soft-to-stiff", 19.0), ("stiff-to-soft", 11.0)]
)
@pytest.mark.parametrize("resolution", list(START_LIMITS))
def test_paper_cases_start_in_the_steady_state(resolution, direction, x_tc):
    """Fig. 6: before the transition the wheel rolls in its steady state."""
    num, start_tol = START_LIMITS[resolution]
    r = simulate(
        TRACK, Transition(p=5.0, direction=direction, x_tc=x_tc), Vehicle(), num
    )
    assert np.abs(r.Q[r.x <= 1.0] / Q0 - 1).max() <= start_tol
    assert r.status == "ok", r.message


def test_energy_balance_in_steady_state(homogeneous_quick):
    """Steady state: power input = power dissipated by the dashpots over the beam,
    int c (dw/dt)^2 dx with dw/dt = -v dw/dx from a computed field snapshot."""
    r = homogeneous_quick
    t_mid = r.t[len(r.t) // 2]
    x, t_used, W = r.field([t_mid])
    v = r.summary["v"]
    w_dot = -v * np.gradient(W[0], x)
    c = r._response.c_nodes
    dissipated = np.trapezoid(c * w_dot**2, x)
    p_in = r.P[len(r.t) // 2]
    # the field covers [0, L] only; the eigenfield behind and ahead decays within it
    assert p_in == pytest.approx(dissipated, rel=0.01)


class _Stop(Exception):
    pass


def test_field_progress_reports_and_stops_it(homogeneous_quick):
    """Result.field's progress goes up to 1 in order; an exception it raises stops
    the computation, and what was computed before stays as it would have been: a
    field after the stopped one equals one with progress reported throughout."""
    r = homogeneous_quick
    times = [r.t[len(r.t) // 3], r.t[len(r.t) // 2]]

    def stop(stage, fraction):
        raise _Stop

    with pytest.raises(_Stop):
        r.field(times, progress=stop)
    seen = []
    _, _, w1 = r.field(times, progress=lambda stage, f: seen.append((stage, f)))
    assert {s for s, _ in seen} == {"field"}
    fractions = [f for _, f in seen]
    assert fractions == sorted(fractions) and fractions[-1] == 1.0
    _, _, w2 = r.field(times)
    np.testing.assert_array_equal(w1, w2)


def test_the_field_reuses_the_marchs_initial_conditions():
    """A result's field takes the initial-condition spectra its track stage made
    for the march (`track_response` keeps them under `GridStage.initial_key`),
    and gives the field it gives when they are computed again."""
    r = simulate(
        TRACK,
        Transition(p=5.0, lt=0.1, x_tc=8.0),
        Vehicle(),
        Numerics(dx=0.1, f_max=2000.0, length=20.0),
    )
    resp = r.track_response()
    key = resp.initial_key(resp.t[-1])
    kept = resp._cache[key]
    times = [0.0, 0.01, 0.02]
    _, _, w = r.field(times)
    assert resp._cache[key] is kept
    assert [k for k in resp._cache if k[0] == "ic"] == [key]
    del resp._cache[key]
    _, _, w_again = r.field(times)
    assert resp._cache[key] is not kept
    np.testing.assert_array_equal(w, w_again)


def test_static_limit_winkler():
    """A slow load on a homogeneous track: w = -Q0 beta/(2 k), beta = (k/4EI)^(1/4)."""
    r = simulate(
        TRACK,
        Transition(p=1.0, lt=0.0, x_tc=4.0),
        Vehicle(v_ratio=0.03),
        Numerics(dx=0.1, f_max=2000.0, length=8.0),
    )
    beta = (K_L / (4 * EI)) ** 0.25
    w_static = -Q0 * beta / (2 * K_L)
    settled = r.x > 1.0
    assert np.abs(r.w_const[settled] / w_static - 1).max() < 0.01


def test_convergence_in_dx_is_second_order():
    """Self-convergence of the constant-load path displacement at fixed f_max."""
    sols = {}
    for dx in (0.2, 0.1, 0.05):
        r = run_a(dx=dx, f_max=1000.0)
        sols[dx] = np.interp(np.linspace(0.5, 18.0, 200), r.x, r.w_const)
    d1 = np.max(np.abs(sols[0.2] - sols[0.1]))
    d2 = np.max(np.abs(sols[0.1] - sols[0.05]))
    order = np.log2(d1 / d2)
    assert abs(order - 2.0) < 0.4


def test_status_reports_failures():
    n = 200
    ok = dict(Q=np.full(n, Q0), w=np.zeros(n))
    assert _check(ok, Q0, 2000.0, 1e-4, 2e-3)[0] == "ok"
    bad = dict(Q=np.full(n, Q0), w=np.r_[np.zeros(n - 1), np.nan])
    status, msg = _check(bad, Q0, 2000.0, 1e-4, 2e-3)
    assert status == "diverged" and "w" in msg
    t = np.arange(n) * 1e-4
    grow = dict(Q=Q0 * (1 + 1e-3 * np.exp(t / 2e-3) * np.sin(2 * np.pi * 300 * t)))
    assert _check(grow, Q0, 2000.0, 1e-4, 2e-3)[0] == "unstable"
    ring = dict(Q=Q0 * (1 + 0.05 * np.sin(2 * np.pi * 1900 * t) * np.exp(-t / 3e-3)))
    assert _check(ring, Q0, 2000.0, 1e-4, 2e-3)[0] == "unresolved"


def test_short_domain_is_reported_unsettled():
    r = simulate(
        TRACK,
        Transition(p=5.0, lt=0.1, x_tc=8.0),
        Vehicle(v_ratio=0.9),
        Numerics(dx=0.1, f_max=1500.0, length=11.0),
    )
    assert r.status == "unsettled" and not r.success
    assert "length" in r.message


def test_supercritical_stiff_to_soft_draft_rings_at_the_node_passing_frequency():
    """Breaking the wave-velocity barrier from the stiff into the soft domain (v =
    1.2 c_ph,min of the soft side, 498 m/s) at the draft resolution: the wheel does
    not settle, but what keeps ringing is the grid, not the physics. Reference,
    independent of the status code: the tail's spectral peak lies at the wheel's
    node-passing frequency v/dx = 4.98 kHz folded by the march's sampling rate
    1/dt = 4 kHz (982 Hz), within 5 %. The run says 'unresolved' and names it
    (before the exact discrete ends it was called 'unstable': the continuum
    closure's reflection made the last metres grow)."""
    r = simulate(
        TRACK,
        Transition(p=5.0, lt=0.1, direction="stiff-to-soft"),
        Vehicle(v_ratio=1.2),
        Numerics(dx=0.1, f_max=2000.0),
    )
    assert r.status == "unresolved" and "node-passing" in r.message
    tail = r.Q[-len(r.Q) // 5 :] / Q0 - 1
    assert np.abs(tail).max() > 0.002  # above settle_tol: it really does not settle
    dt = r.t[1] - r.t[0]
    spec = np.abs(np.fft.rfft((tail - tail.mean()) * np.hanning(tail.size)))
    f_peak = np.fft.rfftfreq(tail.size, dt)[np.argmax(spec)]
    folded = abs(r.summary["v"] / 0.1 - 1.0 / dt)
    assert abs(f_peak - folded) < 0.05 * folded, (f_peak, folded)


@pytest.mark.slow
def test_supercritical_stiff_to_soft_settles_at_paper_resolution():
    """The same crossing at the paper's resolution (dx 0.05 m, f_max 8 kHz, L = 45 m):
    the wheel's vibration after breaking through the barrier dies out: status 'ok'
    and |Q/Q0 - 1| < 1e-3 over the last 10 % (measured 3e-4; 4.6e-3 at the draft
    resolution, the grid's node-passing line)."""
    r = simulate(
        TRACK,
        Transition(p=5.0, lt=0.1, direction="stiff-to-soft"),
        Vehicle(v_ratio=1.2),
        Numerics(dx=0.05, f_max=8000.0, length=45.0),
    )
    assert r.status == "ok", r.message
    tail = r.Q[-len(r.Q) // 10 :] / Q0 - 1
    assert np.abs(tail).max() < 1e-3


def test_stiff_mass_is_reported_unresolved(case_a_quick):
    """M = 7.5 kg puts the contact resonance above f_max = 2 kHz: flagged."""
    assert with_mass(case_a_quick, 7.5).status == "unresolved"


# ---------------------------------------------------------------- paper resolution


@pytest.mark.slow
def test_limit_case_a_paper_resolution_converges_in_f_max():
    """Fig. 3a: error below 0.5 % at 8 kHz, decreasing 2 -> 4 -> 8 kHz."""
    errs = []
    for f_max in (2000.0, 4000.0, 8000.0):
        e, _, _ = path_error(run_a(dx=0.05, f_max=f_max))
        errs.append(e.max())
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 0.005


@pytest.mark.slow
def test_full_field_paper_resolution():
    r = run_a(dx=0.05, f_max=8000.0)
    times = [0.0, 0.0187, 0.0246, 0.0299, 0.0368, 0.0618]
    x, t_used, W = r.field(times, load="constant")
    peak = None
    for k, t in enumerate(t_used):
        wb = benchmark_field(x, t, v=r.summary["v"], **BENCH)
        peak = np.abs(wb).max() if peak is None else peak
        assert np.abs(W[k] - wb).max() < 0.005 * peak  # no visible reflection


@pytest.mark.slow
@pytest.mark.parametrize(
    "p, direction, x_tc, q_lo, q_hi, events",
    [
        (5.0, "soft-to-stiff", 19.0, 2.5, 3.0, 1),  # Fig. 6: almost 3 Q0, brief loss
        (5.0, "stiff-to-soft", 11.0, 1.05, 1.3, 0),  # Fig. 6: much smaller, no loss
        (10.0, "soft-to-stiff", 26.0, 2.8, 4.0, 2),  # Fig. 8: two loss events
        (10.0, "stiff-to-soft", 15.0, 1.05, 1.4, 0),  # Fig. 8: no loss
    ],
)
def test_paper_reported_behaviour(p, direction, x_tc, q_lo, q_hi, events):
    r = simulate(
        TRACK,
        Transition(p=p, lt=0.1, direction=direction, x_tc=x_tc),
        Vehicle(v_ratio=0.9),
        Numerics(),
    )
    assert r.status == "ok", r.message
    assert q_lo < r.summary["q_max_ratio"] < q_hi
    assert len(r.summary["contact_loss"]) == events
    for a, b in r.summary["contact_loss"]:
        assert 0 < b - a < 0.01  # brief

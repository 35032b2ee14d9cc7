"""Building blocks against independent computations: inverse Laplace (Eq. 28),
the banded solver and inverse band, the Green's function (production vs plain
reference, reciprocity, causality) and the contact march (compiled vs Python)."""

import numpy as np
import pytest
from scipy.integrate import simpson
from conftest import EI, K_SOFT, RHO, TRACK, path_geometry

from solver.contact import march, march_coefficients, march_python
from solver.dispersion import c_ph_min
from solver.green import PathGeometry, green_path, green_path_reference
from solver.inversion import FrequencyGrid, invert
from solver.operator import BeamOperator, SymmetricBandLU


def test_imaginary_part_inversion_of_a_damped_sine():
    """Errata item 9: e^{-50 t} sin(300 t) from Im F(sigma + i omega), Eq. (28)."""
    grid = FrequencyGrid.for_span(
        f_max=20000.0, t_span=0.5, period_factor=2.5, sigma=2.0
    )
    F = 300.0 / ((grid.s + 50.0) ** 2 + 300.0**2)
    t = np.linspace(0, 0.2, 401)
    f = invert(F.imag, grid, t)
    exact = np.exp(-50 * t) * np.sin(300 * t)
    assert f[0] == 0.0
    assert np.max(np.abs(f - exact)) < 1e-6  # truncation at 20 kHz ~ 1/omega^3 tail


def _op(n=61, h=0.1, p=5.0):
    x = np.arange(n) * h
    k = np.where(x < x[n // 2], K_SOFT, p * K_SOFT)
    c = 2 * TRACK.zeta * np.sqrt(RHO * k)
    return BeamOperator(h, RHO, c, k, c[0], k[0], c[-1], k[-1])


def test_band_lu_solve_and_inverse_band_match_dense():
    op = _op()
    s = np.array([2 + 2j * np.pi * 30, 2 + 2j * np.pi * 900, 2 + 2j * np.pi * 5000])
    lu = SymmetricBandLU(*op.diagonals(s))
    band = lu.inverse_band(12)
    rng = np.random.default_rng(1)
    b = rng.standard_normal((op.n, s.size)) + 0j
    x = lu.solve(b)
    for f in range(s.size):
        A = op.dense(s[f])
        assert np.allclose(A, A.T, rtol=0, atol=0)  # complex symmetric
        Z = np.linalg.inv(A)
        assert np.allclose(x[:, f], np.linalg.solve(A, b[:, f]), rtol=1e-10)
        for d in range(-2, 13):
            p = np.arange(max(0, -d), min(op.n, op.n - d))
            assert np.allclose(band[d + 2, p, f], Z[p + d, p], rtol=1e-9, atol=1e-13)


def test_green_path_production_equals_reference(monkeypatch):
    """Band inverse + matrix products + compiled gather vs one solve per source:
    within 1e-10 of the peak (double precision, the default), and within 1e-6 with
    the band and the sine kernels in single precision (`green.BAND_DTYPE`)."""
    from solver import green

    op = _op(n=41, h=0.2)
    geom, grid = path_geometry(op)
    G, Gt = green_path(op, grid, geom, EI)
    Gr, Gtr = green_path_reference(op, grid, geom, EI)
    assert np.max(np.abs(G - Gr)) < 1e-10 * np.max(np.abs(Gr))
    assert np.max(np.abs(Gt - Gtr)) < 1e-10 * np.max(np.abs(Gtr))
    monkeypatch.setattr(green, "BAND_DTYPE", np.float32)
    G, Gt = green_path(op, grid, geom, EI)
    assert np.max(np.abs(G - Gr)) < 1e-6 * np.max(np.abs(Gr))
    assert np.max(np.abs(Gt - Gtr)) < 1e-6 * np.max(np.abs(Gtr))


@pytest.mark.parametrize(
    "x_shift, xi_shift",
    [(0.0, 12.5), (12.5, 0.0), (3.3, 0.0), (0.0, 40.2), (40.2, 0.0)],
)
def test_green_path_between_two_paths_equals_reference(x_shift, xi_shift):
    """Two wheels at a fixed distance (PathGeometry's shifts, in nodes): the
    observer ahead of the source's path (offsets beyond the one-wheel band) or
    behind it (negative offsets, from the band's symmetric half) gives the plain
    solves' G to 1e-10 of the peak (measured 1e-14), wherever both paths are on
    the grid; the window of exact columns to its tolerance."""
    import dataclasses

    op = _op(n=121, h=0.2)
    geom, grid = path_geometry(op)
    geom = dataclasses.replace(geom, x_shift=x_shift, xi_shift=xi_shift)
    G, Gt = green_path(op, grid, geom, EI)
    Gr, Gtr = green_path_reference(op, grid, geom, EI)
    inside = slice(0, int((op.n - 2 - max(x_shift, xi_shift)) / geom.delta) + 1)
    for a, b in ((G, Gr), (Gt, Gtr)):
        a, b = a[inside], b[inside]
        assert np.max(np.abs(a - b)) < 1e-10 * np.max(np.abs(b))


def test_green_paths_share_one_band_and_equal_each_path_alone():
    """Several pairs of paths (a wheel's own at two places, the pair both ways)
    from one band of A^-1: where the window holds every column, bit for bit each
    path's own `green_path`; with a window on a longer domain, within its
    tolerance of the exact columns (3e-5 of the peak, as for one path)."""
    import dataclasses

    from solver.green import green_paths

    def pairs(geom, s):
        return [
            dataclasses.replace(geom, x_shift=a, xi_shift=b)
            for a, b in ((0.0, 0.0), (s, s), (s, 0.0), (0.0, s))
        ]

    op = _op(n=121, h=0.2)
    geom, grid = path_geometry(op)
    geoms = pairs(geom, 12.5)
    for g, (G, Gt) in zip(geoms, green_paths(op, grid, geoms, EI), strict=True):
        G1, Gt1 = green_path(op, grid, g, EI)
        assert np.array_equal(G, G1) and np.array_equal(Gt, Gt1)
    op = _op(n=601, h=0.1)
    geom, grid = path_geometry(op)
    geoms = pairs(geom, 25.0)
    inside = slice(0, int((op.n - 2 - 25.0) / geom.delta) + 1)
    peak = None
    for g, (G, _) in zip(geoms, green_paths(op, grid, geoms, EI), strict=True):
        exact, _ = green_path(op, grid, g, EI, reach=None)
        peak = np.abs(exact[inside]).max() if peak is None else peak
        assert np.abs(G - exact)[inside].max() <= 1e-4 * peak


def test_green_path_on_nodes_is_exactly_the_reference():
    """With v dt = h every path point is a node: no interpolation, identical sums."""
    op = _op(n=41, h=0.2)
    v = 0.9 * c_ph_min(EI, TRACK.rho, TRACK.k_soft)
    dt = op.h / v
    f_max = 0.5 / dt
    geom = PathGeometry(h=op.h, v=v, dt=dt, n_steps=op.n - 1, n_lags=20, n_nodes=op.n)
    grid = FrequencyGrid.for_span(f_max, 20 * dt, 2.5, 2.0)
    G, Gt = green_path(op, grid, geom, EI)
    Gr, Gtr = green_path_reference(op, grid, geom, EI)
    assert np.allclose(G, Gr, rtol=1e-9, atol=1e-12 * np.abs(Gr).max())
    assert np.allclose(Gt, Gtr, rtol=1e-9, atol=1e-12 * np.abs(Gtr).max())


def test_green_function_reciprocity_and_causality():
    """g(x_a, x_b, t) = g(x_b, x_a, t), and Kramers-Kronig: the real-part inversion
    (2/pi) e^{sigma t} int Re g-hat cos(omega t) d omega and the imaginary-part one
    agree for t > 0 only if g-hat is the transform of a causal function."""
    op = _op(n=81, h=0.1)
    grid = FrequencyGrid.for_span(3000.0, 0.08, 2.5, 2.0)
    lu = SymmetricBandLU(*op.diagonals(grid.s))
    a, b = 20, 55
    ea = np.zeros((op.n, grid.n), dtype=complex)
    ea[a] = 1.0
    eb = np.zeros_like(ea)
    eb[b] = 1.0
    gab = lu.solve(eb)[a]  # response at a to a source at b
    gba = lu.solve(ea)[b]
    assert np.allclose(gab, gba, rtol=1e-10)
    t = np.linspace(0.002, 0.04, 60)
    g_im = invert(gab.imag, grid, t)
    w = -grid.weights  # (2/pi) d_omega with trapezoid weights, f = 1..n
    # the real part also has an omega = 0 term (trapezoid weight d_omega/2)
    lu0 = SymmetricBandLU(*op.diagonals(np.array([grid.sigma + 0j])))
    g0 = lu0.solve(eb[:, :1])[a, 0].real
    g_re = np.exp(grid.sigma * t) * (
        (gab.real * w) @ np.cos(np.outer(grid.omega, t)) + grid.d_omega / np.pi * g0
    )
    scale = np.max(np.abs(g_im))
    err = np.max(np.abs(g_re - g_im)) / scale
    assert err < 0.02
    # a non-causal spectrum (time-reversed: conjugate) fails the same check
    g_im_bad = invert(-gab.imag, grid, t)
    assert np.max(np.abs(g_re - g_im_bad)) / scale > 0.5


def test_compiled_march_equals_python_march():
    rng = np.random.default_rng(0)
    nt, M = 300, 40
    G = np.zeros((nt, M + 1))
    lag = np.arange(M + 1)
    G[:, :] = (
        2e-6 * np.sqrt(lag) * np.exp(-lag / 15.0) * (1 + 0.1 * rng.random((nt, 1)))
    )
    C = march_coefficients(G, 3e-5)
    w_ic = -8.6e-4 + 2e-5 * np.sin(np.arange(nt) / 7.0)
    args = (C, w_ic, 3e-5, 750.0, 80e3, 1.1864e11, -9.4e-4)
    a, b = march(*args), march_python(*args)
    assert np.allclose(a.Q, b.Q, rtol=1e-12, atol=1e-9)
    assert np.allclose(a.u, b.u, rtol=1e-12)


def test_march_satisfies_hertz_law_and_mass_equation():
    """Q = C_H (w - u)^1.5 when in contact, Q = 0 otherwise; u from Eq. (21)."""
    nt, M, dt = 400, 40, 3e-5
    lag = np.arange(M + 1)
    G = np.broadcast_to(2e-6 * np.sqrt(lag) * np.exp(-lag / 15.0), (nt, M + 1))
    C = march_coefficients(np.ascontiguousarray(G), dt)
    w_ic = -8.6e-4 + 3e-4 * np.sin(np.arange(nt) / 9.0)  # strong excitation
    Q0, CH, Mw = 80e3, 1.1864e11, 750.0
    r = march(C, w_ic, dt, Mw, Q0, CH, -8.6e-4 - (Q0 / CH) ** (2 / 3))
    pen = r.w - r.u
    on = r.Q > 0
    assert on.any() and (~on).any()  # contact is lost and regained
    assert np.allclose(r.Q[on], CH * pen[on] ** 1.5, rtol=1e-9)
    assert np.all(pen[~on] <= 1e-15)
    t = np.arange(nt) * dt
    # Eq. (21) with Q piecewise linear, integrated independently by fine quadrature
    tf = np.linspace(0, t[-1], 40 * (nt - 1) + 1)  # Simpson: exact per sub-pair
    Qf = np.interp(tf, t, r.Q)
    u_end = -Q0 * t[-1] ** 2 / (2 * Mw) + simpson((t[-1] - tf) * Qf, x=tf) / Mw + r.u[0]
    assert r.u[-1] == pytest.approx(u_end, rel=1e-6)


def test_march_in_blocks_equals_one_march():
    """Streaming blocks (on_chunk) cover the steps once, in order, same numbers."""
    nt, M, dt = 333, 40, 3e-5
    lag = np.arange(M + 1)
    G = np.broadcast_to(2e-6 * np.sqrt(lag) * np.exp(-lag / 15.0), (nt, M + 1))
    C = march_coefficients(np.ascontiguousarray(G), dt)
    w_ic = -8.6e-4 + 3e-4 * np.sin(np.arange(nt) / 9.0)
    args = (C, w_ic, dt, 750.0, 80e3, 1.1864e11, -9.4e-4)
    whole = march(*args)
    blocks = []
    r = march(*args, chunk=50, on_chunk=lambda a, b, st: blocks.append((a, b)))
    assert blocks[0][0] == 0 and blocks[-1][1] == nt
    assert all(b0[1] == b1[0] for b0, b1 in zip(blocks[:-1], blocks[1:], strict=True))
    assert len(blocks) == 7
    for name in ("Q", "w", "u", "u_dot"):
        assert np.array_equal(getattr(r, name), getattr(whole, name))
    assert r.newton_iterations == whole.newton_iterations


CONCURRENT_SOLVES = """
import threading
from solver.params import Numerics, Transition
from solver.simulate import simulate
num = Numerics(dx=0.2, f_max=800.0, length=14.0)
out = {}
def run(i):
    for _ in range(3):
        res = simulate(None, Transition(x_tc=6.0, p=3.0 + i), None, num)
        out[i] = res.summary["q_max_ratio"]
threads = [threading.Thread(target=run, args=(i,)) for i in range(2)]
[t.start() for t in threads]
[t.join() for t in threads]
print(out[0], out[1])
"""


@pytest.mark.parametrize("layer", ["workqueue", "default"])
def test_concurrent_solves_on_any_threading_layer(layer):
    """Two threads solving at once (dashboard sessions), also on numba's
    non-thread-safe 'workqueue' layer (which aborts the process when two threads
    launch numba-parallel loops at once; the kernels use none, `kernels.in_blocks`
    runs their blocks on Python threads): the results equal a single solve."""
    import os
    import subprocess
    import sys

    from solver.params import Numerics, Transition
    from solver.simulate import simulate

    env = dict(os.environ)
    env.pop("NUMBA_THREADING_LAYER", None)
    if layer == "workqueue":
        env["NUMBA_THREADING_LAYER"] = "workqueue"
    proc = subprocess.run(
        [sys.executable, "-c", CONCURRENT_SOLVES],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    q0, q1 = proc.stdout.split()
    num = Numerics(dx=0.2, f_max=800.0, length=14.0)
    for p, q in ((3.0, q0), (4.0, q1)):
        ref = simulate(None, Transition(x_tc=6.0, p=p), None, num)
        assert float(q) == pytest.approx(ref.summary["q_max_ratio"], rel=1e-12)


def test_path_inversion_equals_the_sine_kernels():
    """The compiled inversion along moving points (phases by recurrence) against the
    sine and cosine kernels of Eq. (28) evaluated directly (`green.sine_kernels`),
    with the same interpolation rows: within 1e-11 of the peak, for 3000
    frequencies and times up to 0.5 s."""
    from solver.green import sine_kernels
    from solver.initial import _dense_rows, interpolation_matrix
    from solver.kernels import in_blocks, path_inversion

    rng = np.random.default_rng(5)
    n, h = 200, 0.1
    grid = FrequencyGrid.for_span(8000.0, 0.15, 2.5, 2.0)
    spec = rng.standard_normal((n, grid.n)) / np.arange(1, grid.n + 1) ** 1.5
    t = np.linspace(0.0, 0.5, 401)
    x = np.linspace(0.0, (n - 1) * h, t.size)
    P = interpolation_matrix(x, h, n)
    rows, wts = _dense_rows(P)
    w, rate = np.empty(t.size), np.empty(t.size)
    args = (rows, wts, spec, grid.d_omega, grid.weights, grid.sigma, t, w, rate)
    in_blocks(path_inversion, t.size, *args)
    Kg, Kt = sine_kernels(grid, t)
    r = P @ spec
    w_ref = np.einsum("jf,fj->j", r, Kg)
    rate_ref = np.einsum("jf,fj->j", r, Kt)
    assert np.max(np.abs(w - w_ref)) < 1e-11 * np.max(np.abs(w_ref))
    assert np.max(np.abs(rate - rate_ref)) < 1e-11 * np.max(np.abs(rate_ref))


def test_initial_conditions_stop_where_the_free_vibration_has_died_out(monkeypatch):
    """On a 100 m run (0.27 s) the initial conditions along the path are computed
    for free_decay_time (0.148 s: exp(-c_min t / 2 rho) = 1e-9) on the nodes the
    wheel reaches by then, and zero remainder after: against the whole run on
    every node (and its own, longer frequency grid), w^IC within 1e-6 of its peak
    (measured 1.1e-7) and Q within 1e-5 Q0 (measured 3.3e-6 here, 1.2e-7 at the
    paper's resolution: the two frequency grids differ)."""
    from solver import initial, response
    from solver.params import Numerics, Track, Transition, Vehicle
    from solver.simulate import simulate

    case = (
        Track(),
        Transition(p=5.0, lt=0.1, x_tc=19.0),
        Vehicle(v_ratio=0.9),
        Numerics(dx=0.1, f_max=2000.0, length=100.0),
    )
    r = simulate(*case)
    resp = r.track_response()
    span, t_end = resp.meta["initial_span_s"], float(resp.t[-1])
    decay = np.log(1e9) * 2.0 * TRACK.rho / float(TRACK.damping(TRACK.k_soft))
    assert span == pytest.approx(decay, rel=1e-12) and span < 0.6 * t_end
    monkeypatch.setattr(response, "free_decay_time", lambda op: np.inf)
    ref = simulate(*case)
    ref_resp = ref.track_response()
    assert ref_resp.meta["initial_span_s"] == pytest.approx(t_end)
    w, w_ref = resp.w_ic1, ref_resp.w_ic1
    assert np.max(np.abs(w - w_ref)) < 1e-6 * np.max(np.abs(w_ref))
    assert np.max(np.abs(r.Q - ref.Q)) / r.summary["Q0"] < 1e-5
    assert initial.IC_DECAY_TOL == 1e-9
    # a span too short for the decay fails the tail check: the whole run is taken
    monkeypatch.setattr(response, "free_decay_time", lambda op: 0.02)
    short = simulate(*case)
    assert short.track_response().meta["initial_span_s"] == pytest.approx(t_end)
    np.testing.assert_allclose(short.Q, ref.Q, rtol=0, atol=1e-9 * r.summary["Q0"])

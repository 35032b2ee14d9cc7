"""Solver benchmark: prints figures, asserts nothing (see README, "Performance").

    python benchmarks/bench_solver.py [--quick]

1. Cold run of the paper's Fig. 6 soft-to-stiff case at paper resolution
   (dx = 0.05 m, f_max = 8 kHz, x_tc = 19 m, L = 50 m): Green's function + march,
   with the stage timings and the peak memory.
2. The same track with another wheel mass: only the march is repeated.
3. Production path against the plain reference of Eqs. (26)-(28) (one scipy solve
   per source node and frequency, sine integral in loops) on identical inputs: the
   paper's dx, dt and frequency step on a 12 m domain and a subset of frequencies,
   both timed in this run.
"""

from __future__ import annotations

import argparse
import resource
import time
import tracemalloc

import numpy as np

from solver import green
from solver.dispersion import c_ph_min
from solver.green import PathGeometry, green_path, green_path_reference, lag_cut
from solver.inversion import FrequencyGrid
from solver.operator import BeamOperator
from solver.params import Numerics, Track, Transition, Vehicle
from solver.simulate import simulate, with_mass


def warm_up():
    """Compile the numba kernels (cached on disk after the first run)."""
    simulate(
        Track(),
        Transition(p=5.0, lt=0.1, x_tc=5.0),
        Vehicle(),
        Numerics(dx=0.2, f_max=500.0, length=9.0),
    )


def cold_and_mass(length):
    track, tr, veh = Track(), Transition(p=5.0, lt=0.1, x_tc=19.0), Vehicle()
    t0 = time.perf_counter()
    res = simulate(track, tr, veh, Numerics(length=length))
    cold = time.perf_counter() - t0
    # the stages of this run (the traced one below would overwrite them) and the
    # process's peak so far: the imports, the warm-up and this run
    stages = dict(
        res.summary["timing"], **{"green." + k: v for k, v in green.LAST_TIMING.items()}
    )
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    # memory in a second, traced run (tracing slows allocations, so not timed)
    tracemalloc.start()
    simulate(track, tr, veh, Numerics(length=length))
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    t0 = time.perf_counter()
    res2 = with_mass(res, 500.0)
    remass = time.perf_counter() - t0
    return res, res2, cold, remass, peak, stages, rss


def production_vs_reference(n_freq):
    track = Track()
    EI = track.EI
    rho, k = track.rho / EI, track.k_soft / EI
    c = float(track.damping(track.k_soft)) / EI
    num = Numerics()
    h, L = num.dx, 12.0
    n = int(round(L / h)) + 1
    x = np.arange(n) * h
    kx = np.where(x < 6.0, k, 5 * k)
    cx = 2 * track.zeta * np.sqrt(rho * kx)
    op = BeamOperator(h, rho, cx, kx, c, k, cx[-1], kx[-1])
    v = 0.9 * c_ph_min(EI, track.rho, track.k_soft)
    dt = num.dt
    nt = int((L - 1.0) / (v * dt))
    M = min(lag_cut(rho, c, k, v, dt, num.f_max, num.sigma, num.lag_tol), nt)
    geom = PathGeometry(h=h, v=v, dt=dt, n_steps=nt, n_lags=M, n_nodes=n)
    full = FrequencyGrid.for_span(num.f_max, M * dt, num.period_factor, num.sigma)
    # the same frequency step and the highest frequencies' cost: a subset of the grid
    sub = FrequencyGrid(full.d_omega, n_freq, full.sigma)
    t0 = time.perf_counter()
    G, Gt = green_path(op, sub, geom, EI)
    t_prod = time.perf_counter() - t0
    t0 = time.perf_counter()
    Gr, Gtr = green_path_reference(op, sub, geom, EI)
    t_ref = time.perf_counter() - t0
    err = np.max(np.abs(G - Gr)) / np.max(np.abs(Gr))
    return t_prod, t_ref, err, full.n, n, nt, M


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smaller reference subset")
    args = ap.parse_args()
    warm_up()
    res, res2, cold, remass, peak, stages, rss = cold_and_mass(50.0)
    s = res.summary
    print("Fig. 6 soft-to-stiff, paper resolution (dx = 0.05 m, f_max = 8 kHz)")
    print(
        f"  grid: {int(round(s['length'] / s['dx'])) + 1} nodes, {s['n_steps']} steps "
        f"(dt = {s['dt'] * 1e6:.2f} us), {s['n_lags']} lags, "
        f"{s['n_freq_green']} + {s['n_freq_initial']} frequencies"
    )
    print(
        f"  cold run (Green's function + IC + march): {cold:.2f} s   "
        f"[target <= 1 s]  status {s['status']}"
    )
    for key, val in stages.items():
        if isinstance(val, float) and key != "green.reach":
            print(f"    {key:16s} {val:7.3f} s")
    print(
        f"    window: {stages['green.window_nodes']} of "
        f"{int(round(s['length'] / s['dx'])) + 1 + int(round(2.0 / s['dx']))} nodes "
        f"take the recursion (columns {stages['green.window_lo']}-"
        f"{stages['green.window_hi']}, reach left/right "
        f"{'/'.join(f'{r:g}' for r in stages['green.reach'])} m, "
        f"{stages['green.passes']} pass(es))"
    )
    print(
        f"  peak traced memory:                      {peak / 2**20:.0f} MiB; "
        f"max RSS {rss:.0f} MiB (the process: imports, warm-up, the cold run) "
        "[target <= 300 MiB]"
    )
    res100, _, cold100, _, _, stages100, _ = cold_and_mass(100.0)
    solver_50 = s["timing"]["green_s"] + s["timing"]["initial_s"]
    t100 = res100.summary["timing"]
    solver_100 = t100["green_s"] + t100["initial_s"]
    print(
        f"  cost against the domain (Green's function + IC): "
        f"L = 50 m {solver_50:.2f} s, "
        f"L = 100 m {solver_100:.2f} s: ratio {solver_100 / solver_50:.2f}   "
        f"[target <= 1.2]"
    )
    print(
        f"    L = 100 m: green {t100['green_s']:.2f} s (window "
        f"{stages100['green.window_nodes']} nodes), initial {t100['initial_s']:.2f} s, "
        f"cold run {cold100:.2f} s"
    )
    print(
        f"  another wheel mass (march only):         {remass:.3f} s   "
        "[target <= 0.02 s]"
    )
    print(
        f"  q_max/Q0 = {s['q_max_ratio']:.3f} (M = 750 kg), "
        f"{res2.summary['q_max_ratio']:.3f} (M = 500 kg)"
    )
    nf = 8 if args.quick else 24
    t_prod, t_ref, err, nf_full, n, nt, M = production_vs_reference(nf)
    print(
        f"Production vs plain reference, {nf} of {nf_full} frequencies, "
        f"{n} nodes, {nt} steps, {M} lags (same inputs, same run)"
    )
    print(
        f"  production {t_prod:.3f} s, reference {t_ref:.2f} s: "
        f"ratio {t_ref / t_prod:.0f}x   [target >= 10x]; max rel. difference {err:.1e}"
    )


if __name__ == "__main__":
    main()

"""Sweep benchmark: prints figures, asserts nothing.

    python benchmarks/bench_sweep.py [--quick]

At a reduced resolution (dx = 0.1 m, f_max = 1500 Hz, x_tc = 6 m, L = 30 m):

1. A 6 x 4 sweep (lt x v_ratio, 24 cases) run serially (an in-process loop of
   `simulate`, no cache) and on a 2-worker `distributed.LocalCluster` (no cache).
   The workers run one thread each with numba_threads=1 (set in each task: the
   NUMBA_NUM_THREADS=1 of the workers' environment does not reach numba here,
   because spawning a worker re-imports this script, and numba with it, first) and
   one BLAS thread, so the two workers use the two cores without
   oversubscription; the serial
   loop is timed with numba's default threads (all cores, as a user would run it)
   and with one thread (the pure parallel efficiency). Worker start-up and numba
   loading are excluded (the workers are warmed up first).
2. The same sweep through the cache: cold (fills it, on the cluster) and again
   from the warm cache (every cell is read from the 'results' layer in this
   process; nothing is submitted).
3. A wheel-mass sweep (24 masses on one track) through the cache against 24 cold
   cases of the same masses: one Green's function and 24 marches against 24
   full runs.

Targets (2 cores): cluster speed-up >= 1.7 over the serial loop on one core (the
loop with numba's default threads already uses the second core in its kernels, so
it is printed too), warm >= 50x faster than cold. Each
figure is the best of --repeat runs (default 5): on a shared 2-vCPU machine the
second core is not always free, which shows first in the parallel speed-up (the
script also times a pure-Python 2-process loop as a yardstick of that).
"""

from __future__ import annotations

import argparse
import math
import multiprocessing
import os
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

# run from a checkout without installing: the repository root first on the path
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from cache.service import Case, SolverService  # noqa: E402
from cache.sweep import sweep  # noqa: E402
from solver.params import Numerics, Transition  # noqa: E402
from solver.simulate import simulate  # noqa: E402

BASE = Case(
    transition=Transition(p=5.0, lt=0.1, x_tc=6.0),
    numerics=Numerics(dx=0.1, f_max=1500.0, length=30.0),
)
AXES = {"lt": [0.1, 1.0, 2.0, 3.0, 4.0, 6.0], "v_ratio": [0.5, 0.7, 0.9, 1.1]}
MASSES = list(np.linspace(300.0, 2000.0, 24))


def warm_up():
    """Load (or compile) the numba kernels in this process."""
    tiny = Numerics(dx=0.2, f_max=500.0, length=9.0)
    simulate(None, Transition(p=5.0, lt=0.1, x_tc=5.0), None, tiny)
    return os.getpid()


def cases(base, axes):
    names = list(axes)
    grid = np.meshgrid(*axes.values(), indexing="ij")
    return [
        base.replace(**{n: float(g.flat[i]) for n, g in zip(names, grid, strict=True)})
        for i in range(grid[0].size)
    ]


def _burn(n):
    s = 0
    for i in range(n):
        s += i * i
    return s


def core_yardstick(repeat):
    """Best serial and 2-process times of a pure-Python loop (the cores' scaling)."""
    import multiprocessing

    n = 3_000_000
    ts, tp = [], []
    with multiprocessing.get_context("spawn").Pool(2) as pool:
        pool.map(_burn, [10, 10])
        for _ in range(repeat):
            t0 = time.perf_counter()
            _burn(n)
            _burn(n)
            ts.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            pool.map(_burn, [n, n])
            tp.append(time.perf_counter() - t0)
    return min(ts) / min(tp)


def best(repeat, fn, *args, **kwargs):
    """(best time, output of the last run) of `repeat` runs of fn."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn(*args, **kwargs)
        times.append(time.perf_counter() - t0)
    return min(times), out


def fresh_cache_sweep(*args, **kwargs):
    """A sweep into a new, empty cache directory."""
    with tempfile.TemporaryDirectory() as d:
        return sweep(*args, service=SolverService(d), **kwargs)


def serial_loop(case_list):
    """Summaries of the cases, one cold `simulate` after the other (no cache)."""
    return [
        simulate(c.track, c.transition, c.vehicle, c.numerics).summary
        for c in case_list
    ]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a 3 x 2 grid, 6 masses")
    ap.add_argument("--repeat", type=int, default=5, help="runs per figure (best)")
    args = ap.parse_args()
    r = max(1, args.repeat)
    axes, masses = AXES, MASSES
    if args.quick:
        axes = {"lt": AXES["lt"][:3], "v_ratio": AXES["v_ratio"][:2]}
        masses = MASSES[::4]
    import distributed
    import numba

    warm_up()
    grid = cases(BASE, axes)
    n = len(grid)
    num = BASE.numerics
    print(
        f"cores: {os.cpu_count()}, numba threads in this process: "
        f"{numba.get_num_threads()}, cases: {n}, best of {r} runs"
    )
    print(
        f"resolution: dx={num.dx} m, f_max={num.f_max} Hz, "
        f"x_tc={BASE.transition.x_tc} m, L={num.length} m"
    )
    print(f"yardstick: pure-Python loop, 2 processes vs 1: {core_yardstick(r):.2f}x")

    # 1. serial vs cluster (interleaved, so that a load change hits both) ----
    one = {k: "1" for k in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS")}
    one.update(OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    with (
        distributed.LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            env=one,
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        client.run(warm_up)
        on = {"executor": client, "numba_threads": 1}  # see the docstring
        nocache = SolverService(enabled=False)
        default_threads = numba.get_num_threads()
        t_serial = t_serial1 = t_cluster = t_pool = math.inf
        ctx = multiprocessing.get_context("spawn")
        pool = ProcessPoolExecutor(2, mp_context=ctx)
        for f in [pool.submit(warm_up) for _ in range(2)]:
            f.result()
        for ex in (client, pool):  # import cache.sweep on the workers (untimed)
            sweep(BASE, {"lt": [0.1, 1.0]}, executor=ex, service=nocache)
        for _ in range(r):
            t, ref = best(1, serial_loop, grid)
            t_serial = min(t_serial, t)
            numba.set_num_threads(1)
            t_serial1 = min(t_serial1, best(1, serial_loop, grid)[0])
            numba.set_num_threads(default_threads)
            t, ds = best(1, sweep, BASE, axes, service=nocache, **on)
            t_cluster = min(t_cluster, t)
            t, _ = best(
                1, sweep, BASE, axes, executor=pool, service=nocache, numba_threads=1
            )
            t_pool = min(t_pool, t)
        pool.shutdown()
        statuses = sorted({s["status"] for s in ref})
        q = np.array([s["q_max_ratio"] for s in ref]).reshape(ds["q_max_ratio"].shape)
        same = np.allclose(ds["q_max_ratio"].values, q, rtol=1e-9, equal_nan=True)
        print(
            f"\n1. serial loop (numba threads={default_threads}): {t_serial:.2f} s, "
            f"{t_serial / n * 1e3:.0f} ms/case (statuses {statuses})"
        )
        print(f"   serial loop (numba threads=1): {t_serial1:.2f} s")
        print(
            f"   2-worker LocalCluster (1 thread and 1 numba thread per worker): "
            f"{t_cluster:.2f} s; equal to the serial results: {same}"
        )
        print(
            f"   speed-up: {t_serial1 / t_cluster:.2f} vs the serial loop on one "
            f"core (target >= 1.7), {t_serial / t_cluster:.2f} vs the serial loop "
            "with default threads (its kernels already use both cores)"
        )
        print(
            f"   (the same sweep on a warm 2-process concurrent.futures pool: "
            f"{t_pool:.2f} s, {t_serial / t_pool:.2f}x: Dask adds "
            f"{(t_cluster - t_pool) / n * 1e3:+.1f} ms/case)"
        )

        # 2. cold vs warm cache -------------------------------------------
        t_cold, _ = best(r, fresh_cache_sweep, BASE, axes, **on)
        with tempfile.TemporaryDirectory() as d:
            svc = SolverService(d)
            sweep(BASE, axes, service=svc, **on)
            t_warm, warm = best(r, sweep, BASE, axes, service=svc, **on)
        same = np.array_equal(
            warm["q_max_ratio"].values, ds["q_max_ratio"].values, equal_nan=True
        )
        print(
            f"\n2. through the cache: cold (cluster, fills it) {t_cold:.2f} s; "
            f"warm {t_warm * 1e3:.1f} ms ({t_warm / n * 1e3:.2f} ms/cell, nothing "
            f"submitted); equal: {same}"
        )
        print(
            f"   warm vs cold: {t_cold / t_warm:.0f}x (target >= 50x); vs the cold "
            f"serial loop {t_serial / t_warm:.0f}x, vs the cold cluster sweep "
            f"{t_cluster / t_warm:.0f}x"
        )

        # 3. wheel masses on one track --------------------------------------
        base9 = BASE.replace(v_ratio=0.9)
        mass_cases = [base9.replace(M=float(m)) for m in masses]
        mass_axes = {"mass": masses}
        t_mcold, mref = best(r, serial_loop, mass_cases)
        t_mser, mds = best(r, fresh_cache_sweep, base9, mass_axes, executor="serial")
        t_mclu, _ = best(r, fresh_cache_sweep, base9, mass_axes, **on)
        t_mmem, _ = best(r, sweep, base9, mass_axes, executor="serial", service=nocache)
        same = np.allclose(
            mds["q_max_ratio"].values, [s["q_max_ratio"] for s in mref], rtol=1e-12
        )
        k = len(masses)
        print(
            f"\n3. {k} wheel masses on one track: {k} cold cases {t_mcold:.2f} s; "
            f"mass sweep through a cold cache: in-process {t_mser:.2f} s "
            f"({t_mcold / t_mser:.1f}x faster), on the cluster {t_mclu:.2f} s "
            f"({t_mcold / t_mclu:.1f}x); without the cache (one task, the response "
            f"kept in memory) {t_mmem:.2f} s ({t_mcold / t_mmem:.1f}x); "
            f"equal: {same}"
        )


if __name__ == "__main__":
    main()

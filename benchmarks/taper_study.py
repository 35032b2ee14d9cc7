"""The lag taper's effect on the results: prints figures, asserts nothing.

    python3 benchmarks/taper_study.py [CYCLES ...] [--cases NAME ...]

Each case runs without the taper (`Numerics.lag_taper` = 0, every frequency at
every lag) and with each CYCLES given (default: 25 and 50, the default of
solver 0.4.0); printed per case: the run time, the band and sine sums' time, and
for each taper the largest change of the contact force (max |dQ|/Q0) and of the
power input (relative to its peak) against the run without it. Cases: Fig. 6 in
both directions, a slower and a lighter wheel, other transitions, a lightly
damped and a softer track, a bogie; at the paper's resolution (dx 0.05 m,
f_max 8 kHz) and some at the draft's (0.1 m, 2 kHz); L = 50 m. docs/speed-study.md
("Levers measured in session 14") quotes a run.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np

from solver import green
from solver.params import Numerics, Track, Transition, Vehicle
from solver.presets import PRESETS
from solver.simulate import simulate

PAPER = Numerics(length=50.0)
DRAFT = Numerics(dx=0.1, f_max=2000.0, length=50.0)
FIG6 = Transition(p=5.0, lt=0.1, x_tc=19.0)
CASES = {
    "fig6 s2s paper": (Track(), FIG6, Vehicle(), PAPER),
    "fig6 t2s paper": (
        Track(),
        Transition(p=5.0, lt=0.1, x_tc=11.0, direction="stiff-to-soft"),
        Vehicle(),
        PAPER,
    ),
    "v 0.5 paper": (Track(), FIG6, Vehicle(v_ratio=0.5), PAPER),
    "p 10 lt 0 paper": (
        Track(),
        Transition(p=10.0, lt=0.0, x_tc=19.0),
        Vehicle(),
        PAPER,
    ),
    "p 2 lt 5 v 0.7 paper": (
        Track(),
        Transition(p=2.0, lt=5.0, x_tc=19.0),
        Vehicle(v_ratio=0.7),
        PAPER,
    ),
    "fig6 s2s draft": (Track(), FIG6, Vehicle(), DRAFT),
    "zeta 0.05 draft": (Track(zeta=0.05), FIG6, Vehicle(), DRAFT),
    "zeta 0.05 paper": (Track(zeta=0.05), FIG6, Vehicle(), PAPER),
    "k 20 MN/m2 paper": (Track(k_soft=20e6), FIG6, Vehicle(), PAPER),
    "200 kg wheel paper": (Track(), FIG6, Vehicle(M=200.0), PAPER),
    "bogie draft": (Track(), FIG6, PRESETS["coach-bogie"].vehicle, DRAFT),
}


def run(track, transition, vehicle, numerics):
    t0 = time.perf_counter()
    res = simulate(track, transition, vehicle, numerics)
    elapsed = time.perf_counter() - t0
    t = green.LAST_TIMING
    return res, elapsed, t.get("band", 0.0) + t.get("sine", 0.0)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("cycles", nargs="*", type=float, default=[25.0, 50.0])
    ap.add_argument("--cases", nargs="+", choices=list(CASES), default=list(CASES))
    args = ap.parse_args(argv)
    # compile the kernels first (cached on disk after the first run)
    warm = Numerics(dx=0.2, f_max=500.0, length=9.0)
    simulate(Track(), Transition(p=5.0, lt=0.1, x_tc=5.0), Vehicle(), warm)
    for name in args.cases:
        track, transition, vehicle, numerics = CASES[name]
        ref, el, bs = run(track, transition, vehicle, replace(numerics, lag_taper=0.0))
        q0 = ref.summary["Q0"]
        line = f"{name:22s} no taper {el:5.2f} s (band + sine {bs:.2f}) {ref.status}"
        for cycles in args.cycles:
            res, el, bs = run(
                track, transition, vehicle, replace(numerics, lag_taper=cycles)
            )
            dq = np.max(np.abs(res.Q - ref.Q)) / q0
            dp = np.max(np.abs(res.P - ref.P)) / np.max(np.abs(ref.P))
            line += (
                f" | {cycles:g}: {el:5.2f} s ({bs:.2f}) dQ {dq:.1e} Q0, dP {dp:.1e}"
                f" {res.status}"
            )
        print(line, flush=True)


if __name__ == "__main__":
    main()

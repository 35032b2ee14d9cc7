"""What a track beyond the paper's costs, and what a rail geometry adds: one run.

    python3 benchmarks/bench_tracks.py [--draft]

At the paper's resolution (dx 0.05 m, f_max 8 kHz; --draft: 0.1 m, 2 kHz), cold,
with the length given (x_tc 19 m): Fig. 6's transition, a 20 m bridge with the
same changes of stiffness, and the bridge with 3 m approach slabs, each at L 50
and 80 m (the solver's wall time, its Green's-function and initial-condition
stages). Then, on Fig. 6's computed track (L 45 m), the march of the one-mass
oscillator and of the `coach` preset on a straight rail and over a 1 mm, 10 m
settlement (best of 5): a rail geometry costs only the march (docs/tracks.md).
"""

from __future__ import annotations

import argparse
import time

from solver.params import Numerics, RailGeometry, Track, Transition, Vehicle
from solver.presets import PRESETS
from solver.simulate import simulate, vehicle_run

TRACKS = {
    "Fig. 6's transition": Transition(x_tc=19.0),
    "a 20 m bridge": Transition(x_tc=19.0, structure_length=20.0),
    "a 20 m bridge, 3 m slabs": Transition(
        x_tc=19.0, structure_length=20.0, slab_length=3.0
    ),
}
DIP = RailGeometry(dip_depth=0.001, dip_length=10.0, dip_at=-5.0)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--draft", action="store_true", help="dx 0.1 m, f_max 2 kHz")
    args = ap.parse_args(argv)
    res = dict(dx=0.1, f_max=2000.0) if args.draft else {}
    print("cold track stages (s): total, Green's function, initial conditions")
    for name, tr in TRACKS.items():
        for length in (50.0, 80.0):
            t0 = time.perf_counter()
            r = simulate(Track(), tr, Vehicle(), Numerics(length=length, **res))
            wall = time.perf_counter() - t0
            tm = r.summary["timing"]
            print(
                f"  {name:26s} L {length:3.0f} m: {wall:6.2f} "
                f"{tm['green_s']:6.2f} {tm['initial_s']:6.2f}",
                flush=True,
            )
    known = simulate(
        Track(), TRACKS["Fig. 6's transition"], Vehicle(), Numerics(length=45.0, **res)
    ).track_response()
    print("the march on the known track (ms, best of 5): straight rail, 1 mm dip")
    for name, veh in (("one-mass", Vehicle()), ("coach", PRESETS["coach"].vehicle)):
        best = []
        for rail in (None, DIP):
            times = []
            for _ in range(5):
                t0 = time.perf_counter()
                vehicle_run(known, veh, rail=rail)
                times.append(time.perf_counter() - t0)
            best.append(min(times) * 1e3)
        print(f"  {name:10s} {best[0]:6.2f} {best[1]:6.2f}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

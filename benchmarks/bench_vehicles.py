"""What a vehicle costs on the track: the track's stage and the march, one run.

    python3 benchmarks/bench_vehicles.py [--draft]

Fig. 6's soft-to-stiff track (p 5, l_t 0.1 m, x_tc 19 m, L 45 m) at the paper's
resolution (dx 0.05 m, f_max 8 kHz; --draft: 0.1 m, 2 kHz). Prints, for one wheel
and for a bogie of two wheels 2.5 m apart (the coach's, docs/vehicles.md), the
vehicle-independent stage (the Green's function's lag tables and gathers, the
initial conditions) and then the march of each vehicle on that computed track:
the one-mass oscillator, the sprung wheel (`coach` preset), the bogie and the
whole car (`coach-car`: four wheels, its two bogies 19.9 m apart, every pair of
wheels coupled; its track is L 45 + 22.4 m so that its last wheel runs as far).
The march times are the median of 5. The vehicles issue asks: a vehicle on a
known track <= 0.2 s, the cross tables <= 3 times one wheel's.
"""

from __future__ import annotations

import argparse
import statistics
import time

from solver.params import Numerics, Track, Transition, Vehicle
from solver.presets import COACH_BOGIE, PRESETS, ROSE_COACH
from solver.response import track_response
from solver.simulate import speed, vehicle_run
from solver.suspension import bogie_model, car_model
from solver.wheels import wheels_response, wheels_run

BOGIE = COACH_BOGIE  # the ROSE coach's bogie with half the car body
Q0_BOGIE = PRESETS["coach"].vehicle.Q0  # per wheel: the masses' weight


def median_time(fn, repeat=5) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--draft", action="store_true", help="dx 0.1 m, f_max 2 kHz")
    args = ap.parse_args(argv)
    num = Numerics(dx=0.1, f_max=2000.0) if args.draft else Numerics()
    track, tr = Track(), Transition(p=5.0, lt=0.1, x_tc=19.0)
    v = speed(track, tr, Vehicle())
    bogie = bogie_model(**BOGIE)
    # warm up the compiled kernels on a small case
    small = Numerics(dx=0.2, f_max=500.0)
    warm = wheels_response(track, tr, small, 19.0, 25.0, v, bogie.offsets)
    wheels_run(warm, bogie, Q0_BOGIE, Vehicle().C_H)
    vehicle_run(track_response(track, tr, 0.9, small, 19.0, 25.0, v), Vehicle())

    t0 = time.perf_counter()
    one = track_response(track, tr, 0.9, num, 19.0, 45.0, v)
    t_one = time.perf_counter() - t0
    t0 = time.perf_counter()
    two = wheels_response(track, tr, num, 19.0, 45.0, v, bogie.offsets)
    t_two = time.perf_counter() - t0
    car = car_model(**ROSE_COACH)
    t0 = time.perf_counter()
    four = wheels_response(track, tr, num, 19.0, 45.0 + 22.4, v, car.offsets)
    t_four = time.perf_counter() - t0
    m = one.meta
    print(f"resolution dx {num.dx} m, f_max {num.f_max:g} Hz, L 45 m")
    print("track stage [s]           green   initial   total")
    print(
        f"  one wheel               {m['green_s']:6.2f}   {m['initial_s']:6.2f}  "
        f"{t_one:6.2f}"
    )
    w = two.meta
    print(
        f"  bogie (2 wheels, {len(w['pairs'])} pairs) {w['green_s']:6.2f}   "
        f"{w['initial_s']:6.2f}  {t_two:6.2f}"
    )
    print(
        f"  bogie / one wheel: Green's function {w['green_s'] / m['green_s']:.2f}x "
        f"(target <= 3x), whole stage {t_two / t_one:.2f}x; lags {m['n_lags']} / "
        f"{w['n_lags']}"
    )
    c = four.meta
    print(
        f"  car (4 wheels, {len(c['pairs'])} pairs)  {c['green_s']:6.2f}   "
        f"{c['initial_s']:6.2f}  {t_four:6.2f}"
    )
    print(
        f"  car / one wheel: Green's function {c['green_s'] / m['green_s']:.2f}x "
        f"(target <= 3x), whole stage {t_four / t_one:.2f}x; lags {c['n_lags']}"
    )
    coach = PRESETS["coach"].vehicle
    C_H = Vehicle().C_H
    marches = {
        "one-mass oscillator": lambda: vehicle_run(one, Vehicle()),
        "sprung wheel (coach)": lambda: vehicle_run(one, coach),
        "bogie (2 wheels, 5 DOF)": lambda: wheels_run(two, bogie, Q0_BOGIE, C_H),
        "car (4 wheels, 10 DOF)": lambda: wheels_run(four, car, Q0_BOGIE, C_H),
    }
    print("a vehicle on the known track [s] (median of 5; target <= 0.2 s)")
    for name, fn in marches.items():
        print(f"  {name:<26} {median_time(fn):.4f}")


if __name__ == "__main__":
    main()

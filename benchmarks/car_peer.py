"""The whole coach (4 wheels, 10 DOF) against the converged FE peer, one run.

    python3 benchmarks/car_peer.py [--draft]

Fig. 6's track both ways (p 5, l_t 0.1 m, 0.9 c_ph,min; x_tc 19 m soft-to-stiff,
11 m stiff-to-soft), the ROSE coach (`coach-car`, docs/vehicles.md), transzone at
the paper's resolution (dx 0.05 m, f_max 8 kHz; L 45 + 22.4 m) against the FE
peer (`benchmarks/fe_peer.py`, Hermite elements, Newmark) at h 12.5 mm, dt
31.25 us, where its Q_max/Q0 has converged to ~0.1 % (docs/vehicles.md). Per
wheel, over its own 0..30 m: Q_max/Q0 of each and their difference, the largest
and the RMS difference of Q in units of Q0, and both methods' time. The vehicles
issue asks for 1 % and 2 %. --draft: both at h = dx = 0.1 m, dt 0.25 ms (each
then carries its own few-percent error). Prints figures, asserts nothing.
"""

from __future__ import annotations

import argparse
import importlib.util
import time
from pathlib import Path

import numpy as np

from solver.params import Numerics, Track, Transition, Vehicle
from solver.presets import PRESETS, ROSE_COACH
from solver.simulate import speed
from solver.suspension import car_model
from solver.wheels import wheels_response, wheels_run

CROSSINGS = {
    "soft-to-stiff": (Transition(p=5.0, lt=0.1, x_tc=19.0), 19.0),
    "stiff-to-soft": (
        Transition(p=5.0, lt=0.1, x_tc=11.0, direction="stiff-to-soft"),
        11.0,
    ),
}


def load_peer():
    path = Path(__file__).with_name("fe_peer.py")
    spec = importlib.util.spec_from_file_location("fe_peer", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--draft", action="store_true", help="h = dx 0.1 m, dt 0.25 ms")
    args = ap.parse_args(argv)
    num = Numerics(dx=0.1, f_max=2000.0) if args.draft else Numerics()
    h, dt = (0.1, 2.5e-4) if args.draft else (0.0125, 3.125e-5)
    fe = load_peer()
    track = Track()
    v = speed(track, Transition(), Vehicle())
    car = car_model(**ROSE_COACH)
    Q0, C_H = PRESETS["coach-car"].vehicle.Q0, Vehicle().C_H
    print(f"transzone dx {num.dx} m, f_max {num.f_max:g} Hz; FE h {h} m, dt {dt} s")
    for direction, (tr, x_tc) in CROSSINGS.items():
        t0 = time.perf_counter()
        r = wheels_response(track, tr, num, x_tc, 45.0 + 22.4, v, car.offsets)
        res = wheels_run(r, car, Q0, C_H)
        t_tz = time.perf_counter() - t0
        t0 = time.perf_counter()
        f = fe.fe_run_vehicle(track, tr, fe.rose_double_deck("car"), h, dt, x_end=30.0)
        t_fe = time.perf_counter() - t0
        print(f"{direction}: transzone {t_tz:.1f} s, FE peer {t_fe:.1f} s")
        print("  wheel  offset  Q_max/Q0 FE  transzone  diff     max|dQ|/Q0  RMS")
        for j, d in enumerate(car.offsets):
            rows = fe.wheel_rows(f, j, 0.0, 30.0)
            x, q_fe = f["x"][rows], f["Q"][rows, j]
            own = (res.x - d >= 0.0) & (res.x - d <= 30.0)
            diff = (np.interp(x, res.x, res.Q[j]) - q_fe) / Q0
            q_a, q_b = q_fe.max() / Q0, res.Q[j][own].max() / Q0
            print(
                f"  {j + 1:>5}  {d:6.1f}  {q_a:11.4f}  {q_b:9.4f}  "
                f"{100 * (q_b / q_a - 1):+.2f} %  {100 * np.abs(diff).max():8.2f} %  "
                f"{100 * np.sqrt(np.mean(diff**2)):.2f} %"
            )


if __name__ == "__main__":
    main()

"""Work against precision: transzone and the FE peer on Fig. 6, one run.

    python3 benchmarks/precision_study.py [--finest LEVEL]

Fig. 6 soft-to-stiff (p 5, l_t 0.1 m, x_tc 19 m, M 750 kg, 0.9 c_ph,min). The FE
peer (`fe_peer.fe_run`) halves h and dt together from h 0.2 m, dt 0.5 ms to the
level `--finest` (default 6: h 3.125 mm, dt 7.8 us, about a minute); the reference
is the second-order Richardson extrapolation of its two finest runs, Q_ref =
Q_f + (Q_f - Q_{f-1}) / 3, pointwise on x in [0, 30] m, and the distance of the
finest run from it is printed as the reference's own uncertainty. transzone then
runs cold (a new case each, its automatic length) at the paper's resolution and
finer: dx 0.05, 0.0375, 0.025 m at f_max 8 kHz, and dx 0.025 m at 16 kHz. For every
run: the error of Q_max/Q0, the RMS and the largest pointwise error of Q/Q0 over
[0, 30] m against the reference, and its wall time; for each transzone run the
FE wall time that matches its Q_max/Q0 error and the one that matches its
history's (both the RMS and the largest error), each a power law between the two
FE levels around it, and their ratios to transzone's time (the speed issue asks
for transzone >= 5 times faster at equal accuracy of both).
Prints figures, asserts nothing.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import fe_peer  # noqa: E402

X_END = 30.0  # m: the histories are compared on [0, X_END]
GRID = np.arange(0.0, X_END + 0.0025, 0.005)
TRANSZONE = (
    ("paper (dx 0.05 m, 8 kHz)", dict(dx=0.05, f_max=8000.0)),
    ("dx 0.0375 m, 8 kHz", dict(dx=0.0375, f_max=8000.0)),
    ("dx 0.025 m, 8 kHz", dict(dx=0.025, f_max=8000.0)),
    ("dx 0.025 m, 16 kHz", dict(dx=0.025, f_max=16000.0)),
)


def errors(x, Q, ref, Q0) -> dict:
    """Q_max/Q0 error, RMS and max |dQ|/Q0 on GRID against the reference."""
    q = np.interp(GRID, x, Q)
    return {
        "dqmax": (Q.max() - ref.max()) / Q0,
        "rms": float(np.sqrt(np.mean((q - ref) ** 2)) / Q0),
        "max": float(np.max(np.abs(q - ref)) / Q0),
    }


def main(argv=None) -> None:
    from solver.params import Numerics

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--finest",
        type=int,
        default=6,
        choices=range(3, 8),
        help="the FE peer's finest level: h = 0.2 m / 2**LEVEL (default 6)",
    )
    args = ap.parse_args(argv)
    case = fe_peer.fig6_case()
    track, transition, vehicle = case
    Q0 = vehicle.Q0
    fe = []
    print("Fig. 6 soft-to-stiff, M 750 kg, 0.9 c_ph,min; Q over x in [0, 30] m")
    for level in range(2, args.finest + 1):
        h, dt = 0.2 / 2**level, 5e-4 / 2**level
        res = fe_peer.fe_run(track, transition, vehicle, h, dt, x_end=X_END)
        fe.append(dict(level=level, h=h, dt=dt, res=res))
        print(f"  FE level {level}: h {h:g} m, dt {dt:.3g} s, {res['elapsed_s']:.2f} s")
    q_f = np.interp(GRID, fe[-1]["res"]["x"], fe[-1]["res"]["Q"])
    q_c = np.interp(GRID, fe[-2]["res"]["x"], fe[-2]["res"]["Q"])
    ref = q_f + (q_f - q_c) / 3.0
    for row in fe:
        row.update(errors(row["res"]["x"], row["res"]["Q"], ref, Q0))
        row["time"] = row["res"]["elapsed_s"]
    floor = fe[-1]  # the finest run's distance from the reference
    print(
        f"reference: Richardson of FE levels {fe[-2]['level']} and {fe[-1]['level']}, "
        f"Q_max/Q0 = {ref.max() / Q0:.6f}; the finest run differs from it by "
        f"{floor['dqmax']:+.1e} in Q_max/Q0, {floor['rms']:.1e} RMS"
    )
    tz = []
    for label, kw in TRANSZONE:
        # (each after a compile warm-up on a small case, not timed)
        res, wall = fe_peer.time_transzone(case, Numerics(**kw))
        tz.append(dict(label=label, time=wall, L=res.summary["length"]))
        tz[-1].update(errors(res.x, res.Q, ref, Q0))
    head = f"{'run':34}{'dQ_max/Q0':>11}{'RMS dQ/Q0':>11}{'max|dQ|/Q0':>12}{'wall':>8}"
    print("\n" + head)
    names = [f"FE level {r['level']} (h {r['h'] * 1e3:g} mm)" for r in fe]
    names += [f"transzone {r['label']}" for r in tz]
    for name, row in zip(names, fe + tz, strict=True):
        print(
            f"{name:34}{row['dqmax']:+11.2e}{row['rms']:11.2e}{row['max']:12.2e}"
            f"{row['time']:7.2f}s"
        )
    print(
        "\nat equal accuracy: the FE wall time that matches each error, a power law"
        "\nbetween the two FE levels around it (an error below the finest run's"
        "\ndistance from the reference counts as that distance); the history's is"
        "\nthe larger of its RMS's and its largest error's:"
    )
    for row in tz:
        need = {k: fe_cost(fe, k, max(abs(row[k]), abs(floor[k]))) for k in METRICS}
        hist = max(need["rms"], need["max"])
        print(
            f"  transzone {row['label']}, {row['time']:.2f} s: FE for Q_max "
            f"{_cost(need['dqmax'])} ({_ratio(need['dqmax'], row['time'])}), for "
            f"the history {_cost(hist)} ({_ratio(hist, row['time'])})"
        )


def _ratio(fe_time: float, tz_time: float) -> str:
    if not np.isfinite(fe_time):
        return "transzone more accurate than every FE level"
    return f"transzone {fe_time / tz_time:.2f}x as fast"


METRICS = ("dqmax", "rms", "max")


def _cost(v: float) -> str:
    return f"{v:.2f} s" if np.isfinite(v) else "beyond the finest"


def fe_cost(fe, key: str, target: float) -> float:
    """FE wall time [s] to reach |error| `target` in `key`: log-log interpolation
    between the levels around it (the coarsest level's time if it is already
    as accurate, inf if even the finest is not)."""
    err = np.array([abs(f[key]) for f in fe])
    cost = np.array([f["time"] for f in fe])
    if target >= err[0]:
        return float(cost[0])
    for i in range(1, len(fe)):
        if err[i] <= target:
            slope = np.log(cost[i] / cost[i - 1]) / np.log(err[i - 1] / err[i])
            return float(cost[i - 1] * (err[i - 1] / target) ** slope)
    return float("inf")


if __name__ == "__main__":
    main()

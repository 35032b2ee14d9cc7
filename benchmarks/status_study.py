"""How often is a run's status right? A calibration study of `Result.status`.

Runs CASES (p, v/c_ph,min, l_t, direction, M) at the two resolutions the dashboard
offers (draft: dx 0.1 m, f_max 2 kHz; paper: dx 0.05 m, f_max 8 kHz) and compares
each with a converged run of the same case and domain (dx 0.025 m, f_max 12 kHz).
A result is *accurate* when Q_max/Q0 and min Q/Q0 are within ACCURACY_Q (in units
of Q0) and the energy difference within ACCURACY_E (relative, or ACCURACY_E_ABS J
when it is small) of the converged values. The status 'ok' claims accuracy:

* a miss is 'ok' on an inaccurate result (the claim is false);
* a false alarm is a non-ok status on an accurate result.

Prints one row per run and the two rates; writes the numbers to --out (JSON) so
that docs/status.md can quote them. Usage:

    python3 benchmarks/status_study.py [--out benchmarks/status_study.json]
        [--quick]   # 4 cases, for a look (the full study takes ~1 h here)
    python3 benchmarks/status_study.py --rescore benchmarks/status_study.json
    python3 benchmarks/status_study.py --tracks   # bridges, slabs, steps, dips
    python3 benchmarks/status_study.py --vehicles [draft] [paper]  # 'unsettled'

--rescore re-reads a study and scores it with the current RESOLVE_TOL: the
resolution check is the last of the checks and reads only the run's recorded
`resolution_level`, so a settled run's status follows from it without a rerun.
"""

from __future__ import annotations

import argparse
import itertools
import json
import random
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from solver.params import Numerics, Track, Transition, Vehicle  # noqa: E402
from solver.simulate import ACCURACY_E, ACCURACY_E_ABS, ACCURACY_Q  # noqa: E402
from solver.simulate import RESOLVE_TOL, simulate  # noqa: E402

RESOLUTIONS = {
    "draft": Numerics(dx=0.1, f_max=2000.0),
    "paper": Numerics(dx=0.05, f_max=8000.0),
}
CONVERGED = dict(dx=0.025, f_max=12000.0)
P = (2.0, 5.0, 10.0)
V = (0.5, 0.8, 0.95)
LT = (0.1, 3.0)
DIRECTIONS = ("soft-to-stiff", "stiff-to-soft")
MASSES = (300.0, 750.0, 1500.0)


# Cases chosen to be hard: a light wheel whose contact resonance (~1.5 kHz at 30 kg)
# sits at the draft f_max, an abrupt stiff jump near the critical speed, a heavy
# wheel at the critical speed. --stress runs them and adds them to --out.
STRESS = [
    (5.0, 0.9, 0.1, "soft-to-stiff", 30.0),
    (5.0, 0.9, 0.1, "soft-to-stiff", 100.0),
    (10.0, 0.95, 0.0, "soft-to-stiff", 750.0),
    (20.0, 0.9, 0.0, "soft-to-stiff", 2000.0),
]


# Tracks beyond the paper's (issue 15): (name, Transition fields, RailGeometry
# fields, v_ratio), each with the automatic x_tc and length. --tracks runs them
# (to --out, default benchmarks/status_study_tracks.json).
_KS = Track().k_soft
TRACK_CASES = [
    ("bridge 10 m, lt 0.1", dict(lt=0.1, structure_length=10.0), {}, 0.9),
    (
        "bridge 20 m, slabs 3 m, lt 0.5",
        dict(lt=0.5, structure_length=20.0, slab_length=3.0),
        {},
        0.5,
    ),
    ("4 steps over 4 m", dict(lt=4.0, shape="steps", steps=4), {}, 0.5),
    ("linear 2 m, p 10", dict(p=10.0, lt=2.0, shape="linear"), {}, 0.8),
    (
        "soft spot 6 m",
        dict(lt=0.1, structure_length=6.0, direction="stiff-to-soft"),
        {},
        0.9,
    ),
    (
        "culvert profile, zeta 0.05",
        dict(
            profile=(
                (0.0, 0.5, 4.5, 5.0),
                (_KS, 4 * _KS, 4 * _KS, _KS),
                (0.25, 0.05, 0.05, 0.25),
            )
        ),
        {},
        0.7,
    ),
    ("dip 1 mm / 10 m", {}, dict(dip_depth=0.001, dip_length=10.0, dip_at=-5.0), 0.5),
    ("dip 2 mm / 3 m", {}, dict(dip_depth=0.002, dip_length=3.0, dip_at=-1.5), 0.5),
    ("hump 0.5 mm / 2 m", {}, dict(dip_depth=-5e-4, dip_length=2.0, dip_at=3.0), 0.8),
]


def run_tracks(out: Path) -> int:
    """The TRACK_CASES at both resolutions against their converged runs."""
    from solver.params import RailGeometry

    rows = []
    t_start = time.perf_counter()
    for name, tr_kw, rail_kw, vr in TRACK_CASES:
        rail = RailGeometry(**rail_kw)
        vehicle = Vehicle(v_ratio=vr)
        runs = {
            res: metrics(
                simulate(Track(), Transition(**tr_kw), vehicle, num, rail=rail)
            )
            for res, num in RESOLUTIONS.items()
        }
        dom = runs["paper"]
        ref_num = Numerics(length=dom["length"], **CONVERGED)
        ref_tr = Transition(**{**tr_kw, "x_tc": dom["x_tc"]})
        ref = metrics(simulate(Track(), ref_tr, vehicle, ref_num, rail=rail))
        for res, run in runs.items():
            good, err = accurate(run, ref)
            rows.append(
                dict(
                    case=dict(name=name, v_ratio=vr),
                    resolution=res,
                    run=run,
                    converged=ref,
                    error=err,
                    accurate=good,
                )
            )
            print(
                f"{name:32s} v {vr:4g} {res:5s} {run['status']:10s} acc={good!s:5s}"
                f" dQmax={err['q_max']:.4f} dQmin={err['q_min']:.4f}"
                f" dE={err['energy']:.3g} J (ref {ref['status']})",
                flush=True,
            )
    return write_study(rows, t_start, out)


# Sprung vehicles (issue 14): does 'unsettled' say the truth? The claim is that
# the force has not settled before x = L and a longer `length` changes the
# results. --vehicles runs each case with the automatic length and again 100 m
# longer, and calls the first run *settled* when the longer one moves Q_max/Q0
# and min Q/Q0 by at most ACCURACY_Q and the energy difference by at most the
# larger of ACCURACY_E (relative), ACCURACY_E_ABS and the run's own
# `energy_tail` (what an 'ok' says may still move while the sprung masses ring).
VEHICLE_PRESETS = ("coach", "high-speed", "coach-bogie")
VEHICLE_CASES = [  # p, v_ratio, l_t, direction
    (5.0, 0.9, 0.1, "soft-to-stiff"),
    (5.0, 0.9, 0.1, "stiff-to-soft"),
    (10.0, 0.5, 3.0, "soft-to-stiff"),
    (2.0, 0.95, 0.1, "soft-to-stiff"),
    (10.0, 0.8, 0.1, "stiff-to-soft"),
    (5.0, 0.5, 0.1, "soft-to-stiff"),
]


def run_vehicles(out: Path, resolutions) -> int:
    """VEHICLE_CASES x VEHICLE_PRESETS at `resolutions`: the status against the
    same run 100 m longer (see VEHICLE_CASES)."""
    from dataclasses import replace

    from solver.presets import PRESETS

    rows = []
    t_start = time.perf_counter()
    for name in VEHICLE_PRESETS:
        for p, vr, lt, direction in VEHICLE_CASES:
            vehicle = replace(PRESETS[name].vehicle, v_ratio=vr)
            transition = Transition(p=p, lt=lt, direction=direction, x_tc=None)
            for res in resolutions:
                num = RESOLUTIONS[res]
                first = simulate(Track(), transition, vehicle, num)
                s = first.summary
                longer = simulate(
                    Track(),
                    replace(transition, x_tc=s["x_tc"]),
                    vehicle,
                    replace(num, length=s["length"] + 100.0),
                )
                a, b = metrics(first), metrics(longer)
                tail = float(s.get("vehicle", {}).get("energy_tail", 0.0))
                err = {
                    "q_max": abs(a["q_max_ratio"] - b["q_max_ratio"]),
                    "q_min": abs(a["q_min_ratio"] - b["q_min_ratio"]),
                    "energy": abs(a["energy_difference"] - b["energy_difference"]),
                }
                e_tol = max(
                    ACCURACY_E * abs(b["energy_difference"]), ACCURACY_E_ABS, tail
                )
                settled = (
                    err["q_max"] <= ACCURACY_Q
                    and err["q_min"] <= ACCURACY_Q
                    and err["energy"] <= e_tol
                )
                rows.append(
                    dict(
                        case=dict(
                            vehicle=name, p=p, v_ratio=vr, lt=lt, direction=direction
                        ),
                        resolution=res,
                        run=a,
                        longer=b,
                        energy_tail=tail,
                        change=err,
                        settled=settled,
                    )
                )
                print(
                    f"{name:12s} {direction:13s} p {p:4g} v {vr:4g} lt {lt:3g} {res:5s}"
                    f" {a['status']:10s} settled={settled!s:5s}"
                    f" dQmax={err['q_max']:.2e} dQmin={err['q_min']:.2e}"
                    f" dE={err['energy']:.3g} J (tail {tail:.3g} J,"
                    f" L {a['length']:.1f} m)",
                    flush=True,
                )
    unsettled = [r for r in rows if r["run"]["status"] == "unsettled"]
    ok = [r for r in rows if r["run"]["status"] == "ok"]
    summary = {
        "runs": len(rows),
        "unsettled": len(unsettled),
        "unsettled_but_settled": sum(r["settled"] for r in unsettled),
        "ok": len(ok),
        "ok_but_not_settled": sum(not r["settled"] for r in ok),
        "statuses": {
            st: sum(r["run"]["status"] == st for r in rows)
            for st in sorted({r["run"]["status"] for r in rows})
        },
        "wall_s": time.perf_counter() - t_start,
    }
    print(json.dumps(summary, indent=2))
    out.write_text(json.dumps({"summary": summary, "rows": rows}, indent=1))
    return 0


def write_study(rows, t_start: float, out: Path) -> int:
    """Score the rows, print the summary and write both to `out` (JSON)."""
    summary = score(rows)
    summary["wall_s"] = time.perf_counter() - t_start
    print(json.dumps(summary, indent=2))
    out.write_text(json.dumps({"summary": summary, "rows": rows}, indent=1))
    return 0


def cases(quick: bool):
    """20 cases (4 with --quick) spread over the grid of the five inputs (108
    combinations), each at both resolutions: 40 runs."""
    fig6 = [(5.0, 0.9, 0.1, d, 750.0) for d in DIRECTIONS]  # the paper's Fig. 6
    grid = list(itertools.product(P, V, LT, DIRECTIONS, MASSES))
    n = 4 if quick else 20
    return fig6 + random.Random(7).sample(grid, n - len(fig6))


def metrics(res) -> dict:
    s = res.summary
    return {
        "q_max_ratio": s["q_max_ratio"],
        "q_min_ratio": s["q_min_ratio"],
        "energy_difference": s["energy_difference"],
        "status": res.status,
        "message": res.message,
        "x_tc": s["x_tc"],
        "length": s["length"],
        "resolution_level": s.get("resolution_level"),
        "elapsed_s": s["elapsed_s"],
    }


def accurate(run: dict, ref: dict) -> tuple[bool, dict]:
    err = {
        "q_max": abs(run["q_max_ratio"] - ref["q_max_ratio"]),
        "q_min": abs(run["q_min_ratio"] - ref["q_min_ratio"]),
        "energy": abs(run["energy_difference"] - ref["energy_difference"]),
    }
    e_tol = max(ACCURACY_E * abs(ref["energy_difference"]), ACCURACY_E_ABS)
    ok = err["q_max"] <= ACCURACY_Q and err["q_min"] <= ACCURACY_Q
    return ok and err["energy"] <= e_tol, err


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "status_study.json"))
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--rescore", metavar="JSON", help="score a finished study again")
    ap.add_argument(
        "--stress", action="store_true", help="run STRESS and add them to --out"
    )
    ap.add_argument(
        "--tracks",
        action="store_true",
        help="run TRACK_CASES (bridges, slabs, steps, profiles, rail dips)",
    )
    ap.add_argument(
        "--vehicles",
        nargs="*",
        metavar="RESOLUTION",
        help="sprung vehicles: is 'unsettled' right? (VEHICLE_CASES; default draft)",
    )
    args = ap.parse_args(argv)
    if args.vehicles is not None:
        default = str(ROOT / "benchmarks" / "status_study.json")
        out = args.out if args.out != default else default[:-5] + "_vehicles.json"
        return run_vehicles(Path(out), args.vehicles or ["draft"])
    if args.tracks:
        default = str(ROOT / "benchmarks" / "status_study.json")
        out = args.out if args.out != default else default[:-5] + "_tracks.json"
        return run_tracks(Path(out))
    if args.rescore:
        data = json.loads(Path(args.rescore).read_text())
        data["summary"] = {**data["summary"], **score(data["rows"])}
        print(json.dumps(data["summary"], indent=2))
        Path(args.rescore).write_text(json.dumps(data, indent=1))
        return 0
    rows = []
    t_start = time.perf_counter()
    todo = STRESS if args.stress else cases(args.quick)
    if args.stress and Path(args.out).exists():
        rows = json.loads(Path(args.out).read_text())["rows"]
    for p, vr, lt, direction, M in todo:
        transition = Transition(p=p, lt=lt, direction=direction, x_tc=None)
        vehicle = Vehicle(v_ratio=vr, M=M)
        runs = {
            name: metrics(simulate(Track(), transition, vehicle, num))
            for name, num in RESOLUTIONS.items()
        }
        dom = runs["paper"]
        ref_num = Numerics(length=dom["length"], **CONVERGED)
        ref_tr = Transition(p=p, lt=lt, direction=direction, x_tc=dom["x_tc"])
        ref = metrics(simulate(Track(), ref_tr, vehicle, ref_num))
        for name, run in runs.items():
            good, err = accurate(run, ref)
            row = dict(
                case=dict(p=p, v_ratio=vr, lt=lt, direction=direction, M=M),
                stress=bool(args.stress),
                resolution=name,
                run=run,
                converged=ref,
                error=err,
                accurate=good,
            )
            rows.append(row)
            print(
                f"{direction:13s} p {p:4g} v {vr:4g} lt {lt:3g} M {M:5g} {name:5s}"
                f" {run['status']:10s} acc={good!s:5s} dQmax={err['q_max']:.4f}"
                f" dQmin={err['q_min']:.4f} dE={err['energy']:.3g} J"
                f" (ref E {ref['energy_difference']:.3g} J, status {ref['status']})"
                f" res={run['resolution_level']}",
                flush=True,
            )
    return write_study(rows, t_start, Path(args.out))


def rescored(status: str, level: float) -> str:
    """The status with the current RESOLVE_TOL (settled runs only change)."""
    if status in ("ok", "unresolved"):
        return "unresolved" if level > RESOLVE_TOL else "ok"
    return status


def score(rows) -> dict:
    """Misses and false alarms of the statuses (rescored with RESOLVE_TOL)."""
    for r in rows:
        r["status"] = rescored(r["run"]["status"], r["run"]["resolution_level"])
    ok_rows = [r for r in rows if r["status"] == "ok"]
    misses = [r for r in ok_rows if not r["accurate"]]
    good_rows = [r for r in rows if r["accurate"]]
    alarms = [r for r in good_rows if r["status"] != "ok"]
    return {
        "runs": len(rows),
        "ok": len(ok_rows),
        "accurate": len(good_rows),
        "misses": len(misses),
        "miss_rate": len(misses) / max(len(ok_rows), 1),
        "false_alarms": len(alarms),
        "false_alarm_rate": len(alarms) / max(len(good_rows), 1),
        "resolve_tol": RESOLVE_TOL,
        "accuracy": {
            "q": ACCURACY_Q,
            "energy_rel": ACCURACY_E,
            "energy_abs_J": ACCURACY_E_ABS,
        },
        "converged": CONVERGED,
        "max_error": {
            k: max(r["error"][k] for r in ok_rows) if ok_rows else None
            for k in ("q_max", "q_min", "energy")
        },
    }


if __name__ == "__main__":
    sys.exit(main())

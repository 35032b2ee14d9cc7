"""Is a run that says `unstable` unstable? A calibration study of that status.

`unstable` claims that the wheel's vibration grows, or does not die out, behind the
transition, well above the numerical floor (a verdict on the physics, exit code 0).
This study runs CASES (direction, p, v/c_ph,min, M; l_t 0.1 m) as a user would: the
dashboard's draft resolution (dx 0.1 m, f_max 2 kHz) with the automatic x_tc and
length, and a subset (--paper) at the paper's resolution (dx 0.05 m, 8 kHz). Each
case is compared with a reference verdict that does not use the status code.

The reference run. The same case (same x_tc) on a fixed domain REF_STRETCH times the
automatic tail behind the transition (x_end + REF_STRETCH (L_auto - x_end)), at the
finer resolution REFERENCE (dx 0.05 m, f_max 4 kHz). Its histories are read only
through the envelope e_k = max |Q/Q0 - 1| over consecutive windows of WINDOW metres,
starting SKIP metres behind the end of the transition (the transient of the passage
itself) and ending at the last reported step.

The rule (`verdict`). Over the far half of that stretch (the windows whose start lies
in its second half) fit log e_k = a + b x. The vibration is

* ``non-decaying`` when it is significant at the end, e_last > A_SIG (0.006 Q0, the
  level the status itself calls "well above the floor", UNSTABLE_FACTOR *
  settle_tol, fixed here at its value of this study; the node-passing floor of
  the reference resolution is ~5e-4 Q0 and of the draft ~5e-3 Q0 at super-critical
  speeds) AND it does not fall by DECAY_FACTOR (2) or more over the far half
  (exp(b * span) > 1 / DECAY_FACTOR): a vibration that does not halve over
  ~50-100 m of track is not dying out. It is ``growing``
  when it also rises by more than GROW_FACTOR (1.5) over the far half;
* ``non-decaying`` also when the wheel loses contact (Q = 0) in at least a
  LOSS_FRACTION (1/4) of the far-half windows: a persistent bounce;
* ``floor`` when it is flat but ends below A_SIG (it has died out to the
  reference's own floor), ``decaying`` when it halves or more over the far half.
  Both count as dying out.

Score. 'unstable' on a decaying reference is a false alarm; a status 'ok' or
'unsettled' on a non-decaying reference is a miss. ('unsettled' on a decaying
reference is recorded too: it is not this status's error, but it is a doubt the
numbers did not deserve.) Prints one row per run and the rates; writes the numbers
(and every envelope, so that the rule can be re-applied) to --out. Usage:

    python3 benchmarks/unstable_study.py [--out benchmarks/unstable_study.json]
        [--quick]      # 2 track cases x 2 wheels, for a look (~3 min here)
        [--paper N]    # also the first N track cases at the paper's resolution
    python3 benchmarks/unstable_study.py --rescore benchmarks/unstable_study.json

--rescore re-applies `verdict` (its constants may have changed) to the recorded
envelopes and scores again, without a rerun.

Cost: the vehicle-independent stage (the Green's function) is computed once per
track case (direction, p, v) and domain and shared by the wheels (an in-memory
provider, as the cache does); only the march is per wheel.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from solver.params import Numerics, Track, Transition, Vehicle  # noqa: E402
from solver.simulate import compute_response, simulate  # noqa: E402

DRAFT = Numerics(dx=0.1, f_max=2000.0)
PAPER = Numerics(dx=0.05, f_max=8000.0)
REFERENCE = dict(dx=0.05, f_max=4000.0)
REF_STRETCH = 1.5  # reference tail / automatic tail behind the transition
LT = 0.1  # m, the paper's Fig. 6 transition
MASSES = (300.0, 750.0, 2000.0)
# (direction, p, v/c_ph,min of the soft side): near- and super-critical speeds,
# then sub-critical controls (their status should not be 'unstable')
TRACKS = [  # the first ones are also run at the paper's resolution with --paper
    ("stiff-to-soft", 5.0, 1.1),
    ("stiff-to-soft", 2.0, 1.2),
    ("soft-to-stiff", 5.0, 1.1),
    ("stiff-to-soft", 5.0, 1.0),
    ("stiff-to-soft", 2.0, 1.1),
] + [
    (d, p, v)
    for d in ("stiff-to-soft", "soft-to-stiff")
    for p in (5.0, 2.0)
    for v in (0.95, 1.05, 1.2)
    if (d, p, v) != ("stiff-to-soft", 2.0, 1.2)
]
CONTROLS = [("stiff-to-soft", 5.0, 0.8), ("soft-to-stiff", 5.0, 0.8)]
QUICK = [("stiff-to-soft", 5.0, 1.1), ("soft-to-stiff", 5.0, 0.8)]
QUICK_MASSES = (750.0, 2000.0)

# the rule (see the module docstring)
WINDOW = 5.0  # m
SKIP = 5.0  # m behind the end of the transition
# 0.006 Q0: UNSTABLE_FACTOR x settle_tol of the status code when this study was
# made (3 x 0.002), fixed here so that a change of those constants does not move
# the reference verdict
A_SIG = 6e-3
DECAY_FACTOR = 2.0
GROW_FACTOR = 1.5
LOSS_FRACTION = 0.25


class MemoProvider:
    """The vehicle-independent stage, computed once per track and domain."""

    def __init__(self):
        self.store = {}

    def __call__(self, track, transition, v_ratio, numerics, x_tc, length, v, prog):
        key = (
            repr(track.canonical()),
            repr(transition.canonical()),
            float(v_ratio),
            repr(numerics.canonical()),
            float(x_tc),
            float(length),
        )
        if key not in self.store:
            self.store[key] = compute_response(
                track, transition, v_ratio, numerics, x_tc, length, v, prog
            )
        return self.store[key]


def envelope(x, Q, Q0, x_start) -> dict:
    """Windows of WINDOW m from x_start to the end: starts, max |Q/Q0 - 1|, and
    whether the wheel lost contact (Q <= 0) in each."""
    dev = np.abs(np.asarray(Q) / Q0 - 1.0)
    starts, peaks, loss = [], [], []
    a = x_start
    while a + WINDOW <= x[-1] + 1e-9:
        sel = (x >= a) & (x < a + WINDOW)
        if sel.any():
            starts.append(round(float(a), 3))
            peaks.append(float(dev[sel].max()))
            loss.append(bool(np.any(np.asarray(Q)[sel] <= 0.0)))
        a += WINDOW
    return {"x": starts, "peak": peaks, "loss": loss}


def verdict(env: dict) -> dict:
    """'non-decaying' (or 'growing') vs 'decaying' from an envelope (the rule)."""
    x = np.asarray(env["x"], dtype=float)
    e = np.maximum(np.asarray(env["peak"], dtype=float), 1e-12)
    if x.size < 4:
        return {"verdict": "too short", "far_change": None, "e_last": None}
    mid = x[0] + 0.5 * (x[-1] + WINDOW - x[0])
    far = x >= mid
    if far.sum() < 3:
        far = np.zeros_like(far)
        far[-3:] = True
    span = x[far][-1] - x[far][0]
    slope = np.polyfit(x[far], np.log(e[far]), 1)[0]
    change = float(np.exp(slope * span))  # the fitted factor over the far half
    e_last = float(e[-1])
    loss_frac = float(np.mean(np.asarray(env["loss"])[far]))
    if loss_frac >= LOSS_FRACTION:
        v = "non-decaying"
    elif e_last > A_SIG and change > 1.0 / DECAY_FACTOR:
        v = "growing" if change > GROW_FACTOR else "non-decaying"
    elif change > 1.0 / DECAY_FACTOR:
        v = "floor"  # flat, but below A_SIG: died out to the reference's floor
    else:
        v = "decaying"
    return {
        "verdict": v,
        "far_change": change,
        "e_last": e_last,
        "e_far_max": float(e[far].max()),
        "loss_fraction": loss_frac,
        "far_from_m": float(x[far][0]),
    }


def decays(v: str) -> bool:
    """The reference's vibration dies out (below A_SIG, or halving)."""
    return v in ("decaying", "floor")


def tail_tone(res, x_from) -> dict:
    """The strongest frequency of Q - Q0 behind x_from [m], and where the grid's
    node-passing tone (the wheel passing nodes at v / dx) lands after sampling at
    1 / dt: |v / dx - k / dt| for the nearest k."""
    s = res.summary
    sel = res.x >= x_from
    q = res.Q[sel] / s["Q0"] - 1.0
    if q.size < 16:
        return {"tail_peak_hz": None, "node_alias_hz": None}
    q = q - q.mean()
    f = np.fft.rfftfreq(q.size, s["dt"])
    amp = np.abs(np.fft.rfft(q * np.hanning(q.size)))
    fs, f_node = 1.0 / s["dt"], s["v"] / s["dx"]
    return {
        "tail_peak_hz": float(f[int(np.argmax(amp))]),
        "node_alias_hz": float(abs(f_node - fs * round(f_node / fs))),
    }


def run_summary(res, x_end) -> dict:
    s = res.summary
    env = envelope(res.x, res.Q, s["Q0"], x_end + SKIP)
    return {
        "status": res.status,
        "message": res.message,
        "x_tc": s["x_tc"],
        "length": s["length"],
        "length_extensions": s.get("length_extensions"),
        "q_max_ratio": s["q_max_ratio"],
        "q_min_ratio": s["q_min_ratio"],
        "contact_loss_events": len(s["contact_loss"]),
        "resolution_level": s["resolution_level"],
        "dev_end": float(
            np.max(np.abs(res.Q[-max(len(res.Q) // 10, 4) :] / s["Q0"] - 1))
        ),
        "envelope": env,
        "own_verdict": verdict(env),
        **tail_tone(res, x_end + 0.5 * (res.x[-1] - x_end)),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "unstable_study.json"))
    ap.add_argument("--quick", action="store_true")
    ap.add_argument(
        "--paper",
        type=int,
        default=0,
        metavar="N",
        help="run the first N track cases at the paper's resolution too",
    )
    ap.add_argument("--rescore", metavar="JSON", help="score a finished study again")
    args = ap.parse_args(argv)
    if args.rescore:
        data = json.loads(Path(args.rescore).read_text())
        for r in data["rows"]:
            r["reference"]["verdict"] = verdict(r["reference"]["envelope"])
        data["summary"] = {**data["summary"], **score(data["rows"])}
        print_table(data["rows"])
        print(json.dumps(data["summary"], indent=2))
        Path(args.rescore).write_text(json.dumps(data, indent=1))
        return 0
    tracks = QUICK if args.quick else TRACKS + CONTROLS
    masses = QUICK_MASSES if args.quick else MASSES
    rows = []
    t_start = time.perf_counter()
    for i, (direction, p, vr) in enumerate(tracks):
        t_case = time.perf_counter()
        control = (direction, p, vr) in CONTROLS
        track = Track()
        transition = Transition(p=p, lt=LT, direction=direction, x_tc=None)
        resolutions = {"draft": DRAFT}
        if i < args.paper:
            resolutions["paper"] = PAPER
        runs = {}
        for name, num in resolutions.items():
            memo = MemoProvider()
            for M in masses:
                res = simulate(
                    track, transition, Vehicle(v_ratio=vr, M=M), num, provider=memo
                )
                x_tc = res.summary["x_tc"]
                runs[(name, M)] = (res, x_tc + LT / 2)
            del memo
        res0, x_end = runs[("draft", masses[0])]
        x_tc = res0.summary["x_tc"]
        # the longest automatic domain of the case's wheels (a wheel that rings
        # longer than the reference wheel extends its own)
        tail_auto = max(r.summary["length"] for r, _ in runs.values()) - x_end
        L_ref = round(x_end + REF_STRETCH * tail_auto, 1)
        ref_tr = Transition(p=p, lt=LT, direction=direction, x_tc=x_tc)
        ref_num = Numerics(length=L_ref, **REFERENCE)
        memo = MemoProvider()
        for M in masses:
            ref = simulate(
                track, ref_tr, Vehicle(v_ratio=vr, M=M), ref_num, provider=memo
            )
            ref_sum = run_summary(ref, x_end)
            ref_sum["verdict"] = ref_sum.pop("own_verdict")
            for name in resolutions:
                res, _ = runs[(name, M)]
                row = dict(
                    case=dict(p=p, v_ratio=vr, lt=LT, direction=direction, M=M),
                    control=control,
                    resolution=name,
                    run=run_summary(res, x_end),
                    reference=ref_sum,
                )
                rows.append(row)
                print_row(row)
        del memo
        print(
            f"  ({time.perf_counter() - t_case:.0f} s, L_ref {L_ref:g} m)", flush=True
        )
    summary = score(rows)
    summary["wall_s"] = time.perf_counter() - t_start
    print_table(rows)
    print(json.dumps(summary, indent=2))
    Path(args.out).write_text(json.dumps({"summary": summary, "rows": rows}, indent=1))
    return 0


def print_row(r) -> None:
    c, run, ref = r["case"], r["run"], r["reference"]
    v = ref["verdict"]
    print(
        f"{c['direction']:13s} p {c['p']:3g} v {c['v_ratio']:4g} M {c['M']:5g}"
        f" {r['resolution']:5s} {run['status']:10s} dev_end {run['dev_end']:.4f}"
        f" L {run['length']:6.1f} | ref {v['verdict']:12s}"
        f" e_last {v['e_last']:.2e} change {v['far_change']:.2f}"
        f" loss {v['loss_fraction']:.2f} (status {ref['status']}, L {ref['length']:g})"
        f" tone {run['tail_peak_hz']:.0f}/{run['node_alias_hz']:.0f} Hz"
        f" -> {outcome(r)}",
        flush=True,
    )


def print_table(rows) -> None:
    for r in rows:
        print_row(r)


def outcome(r) -> str:
    status = r["run"]["status"]
    dec = decays(r["reference"]["verdict"]["verdict"])
    if status == "unstable":
        return "right" if not dec else "FALSE ALARM"
    if status in ("ok", "unsettled"):
        if not dec:
            return "MISS"
        return "right" if status == "ok" else "unsettled (decays)"
    return f"{status} (not scored)"


def rate(part, whole) -> float | None:
    """len(part) / len(whole), None when there is nothing to count (0 of 0)."""
    return len(part) / len(whole) if whole else None


def score(rows) -> dict:
    """False alarms and misses of 'unstable' against the reference verdicts.

    false_alarm_rate: of the runs that say 'unstable', the share whose reference
    dies out; miss_rate: of the runs whose reference does not die out, the share
    that say 'ok' or 'unsettled' (None when no reference is non-decaying)."""
    for r in rows:
        r["outcome"] = outcome(r)
    out = {}
    for res in sorted({r["resolution"] for r in rows}):
        sub = [r for r in rows if r["resolution"] == res]
        unstable = [r for r in sub if r["run"]["status"] == "unstable"]
        decaying = [r for r in sub if decays(r["reference"]["verdict"]["verdict"])]
        dec_ids = {id(r) for r in decaying}
        non_dec = [r for r in sub if id(r) not in dec_ids]
        alarms = [r for r in unstable if id(r) in dec_ids]
        misses = [r for r in non_dec if r["run"]["status"] in ("ok", "unsettled")]
        out[res] = {
            "runs": len(sub),
            "status_counts": {
                s: sum(r["run"]["status"] == s for r in sub)
                for s in sorted({r["run"]["status"] for r in sub})
            },
            "reference_decaying": len(decaying),
            "reference_non_decaying": len(non_dec),
            "unstable": len(unstable),
            "false_alarms": len(alarms),
            "false_alarm_rate": rate(alarms, unstable),
            "false_alarm_rate_of_decaying": rate(alarms, decaying),
            "misses": len(misses),
            "miss_rate": rate(misses, non_dec),
            "unsettled_on_decaying": sum(
                r["run"]["status"] == "unsettled" for r in decaying
            ),
        }
    out["rule"] = {
        "window_m": WINDOW,
        "skip_m": SKIP,
        "a_sig": A_SIG,
        "decay_factor": DECAY_FACTOR,
        "grow_factor": GROW_FACTOR,
        "loss_fraction": LOSS_FRACTION,
        "reference": REFERENCE,
        "ref_stretch": REF_STRETCH,
    }
    return out


if __name__ == "__main__":
    sys.exit(main())

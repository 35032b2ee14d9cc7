"""A new wheel on a known track, through the command line as a user runs it.

A cold default `transzone solve` on a fresh cache, then `--mass 300`, `--mass 900`
and `--mass 2000` on the same cache: prints each command's wall time, its solver
time (`elapsed_s`), the cache layer it was served from, its status, the domain and
the number of length extensions (0: the Green's function was computed once), and
each new wheel's solver time as a fraction of the cold one (target <= 1/20).
The wall time includes the process's start (Python imports; numba loads the compiled
march kernel when `solver.kernels` is imported), which `elapsed_s` does not.
Extra arguments go to every `solve` (e.g. --dx 0.1 --f-max 2000).

    python3 benchmarks/bench_new_wheel.py [solve options]
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def solve(cache: Path, work: Path, name: str, extra: list[str]) -> dict:
    out, js = work / f"{name}.csv", work / f"{name}.json"
    cmd = [
        sys.executable,
        "-m",
        "app.cli",
        "solve",
        "--quiet",
        "--cache-dir",
        str(cache),
    ]
    cmd += ["--out", str(out), "--json", str(js), *extra]
    t0 = time.perf_counter()
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if done.returncode not in (0, 3):
        raise SystemExit(f"{' '.join(cmd)} failed ({done.returncode}): {done.stderr}")
    summary = json.loads(js.read_text())
    summary["wall_s"], summary["exit"] = wall, done.returncode
    return summary


def main(argv=None) -> int:
    extra = list(sys.argv[1:] if argv is None else argv)
    with tempfile.TemporaryDirectory() as tmp:
        cache, work = Path(tmp) / "cache", Path(tmp)
        rows = [("cold (M 750 kg)", solve(cache, work, "cold", extra))]
        for M in (300, 900, 2000):
            rows.append(
                (f"--mass {M}", solve(cache, work, f"m{M}", [*extra, "--mass", str(M)]))
            )
    cold = rows[0][1]["elapsed_s"]
    print(
        f"{'command':16s} {'wall s':>7s} {'solver s':>9s} {'/cold':>7s} "
        f"{'layer':>9s} {'status':>10s} {'exit':>4s} {'x_tc m':>7s} {'L m':>7s} "
        f"{'ext':>3s}"
    )
    for label, s in rows:
        print(
            f"{label:16s} {s['wall_s']:7.2f} {s['elapsed_s']:9.3f} "
            f"{s['elapsed_s'] / cold:7.3f} {str(s.get('cache_layer')):>9s} "
            f"{s['status']:>10s} {s['exit']:4d} {s['x_tc']:7.2f} {s['length']:7.2f} "
            f"{s.get('length_extensions', 0):3d}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())

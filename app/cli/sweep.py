"""`transzone sweep`: a grid of cases run in parallel through the disk cache,
written as NetCDF or CSV (one row per cell).

The axes are parsed here (`--x`, `--y`, `--axis`) and checked against the base
case by `cache.sweep.check_axes`; an error names the option and the axis as the
user typed them.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from .execution import add_execution_arguments, cell_run, executor_from_args
from .exits import (
    EXIT_INVALID,
    EXIT_IO,
    EXIT_NOT_OK,
    EXIT_OK,
    PROG,
    add_strict_argument,
    error,
    status_exit,
    warning,
)
from .options import (
    HelpFormatter,
    add_cache_arguments,
    add_case_arguments,
    add_refine_argument,
    case_from_args,
    check_output_path,
    flag_message,
    service_from_args,
)


SWEEP_EXIT_CODES_HELP = f"""\
exit codes:
  {EXIT_OK}  every cell finished 'ok' (or 'unstable', without --strict)
  {EXIT_IO}  the output file could not be written, or the scheduler could not
     be reached
  {EXIT_INVALID}  invalid input (an unknown or malformed axis, an axis value outside
     its valid range for every cell, an unknown metric, an output path in a
     missing directory or with another suffix than .nc/.csv)
  {EXIT_NOT_OK}  some cells' numbers are in doubt ('unsettled', 'unresolved',
     'diverged'), are missing (an invalid combination, an error) or, with
     --strict, did not finish 'ok'; the file is still written. Cells that
     are 'unstable' (a vibration that does not die out) are data: they exit 0
  130  interrupted (Ctrl-C): the cells finished so far are written, the others
     are marked 'cancelled' (a second Ctrl-C stops at once, writing nothing)
"""


SWEEP_EPILOG = f"""\
Axes. --x NAME=START:STOP:N and --y NAME=START:STOP:N give N evenly spaced
values from START to STOP (both included); --axis NAME=V1,V2,... (or
NAME=START:STOP:N) adds further axes, e.g. --axis mass=500,750,1000 or
--axis direction=soft-to-stiff,stiff-to-soft. The dimensions of the result are
(the --axis axes in order, then y, then x). NAME is a case field: EI, rho,
k_soft, zeta, p, lt, direction, x_tc, v_ratio, M, Q0, C_H, dx, f_max, length,
df, sigma, lag_tol, eigenfield_tol, settle_tol, period_factor, substeps, lag_taper
('-' may stand for '_'; 'mass' is M). The case flags set the fields that are
not swept. Cells on the same track (differing only in M, Q0, C_H) share one
Green's function.

Example (the heatmap of max(Q)/Q0 over the transition length and the speed):
  {PROG} sweep --p 5 --x lt=0.1:10:12 --y v-ratio=0.13:1.1:12 \\
      --metric q_max_ratio --out sweep.nc

Output. .nc: NetCDF3 (xarray.open_dataset(path, engine='scipy')), one
coordinate per axis, one variable per metric (NaN where a cell failed), the
status and message of every cell, the base case as JSON in the attributes.
.csv: one row per cell (axis columns, metrics, status, message). Metrics
(--metric, repeatable; default: the first four): q_max_ratio, q_min_ratio,
contact_loss_duration [s], energy_difference [J], contact_loss_events, speed
[m/s], domain_length [m], elapsed_s [s].

Execution. A local process pool with one worker per CPU (--workers N; 1 runs
the cells in this process), or the workers of a Dask cluster (--scheduler
tcp://HOST:PORT, whose workers must be able to import transzone and should
see the same cache directory). A progress bar (done/total, cells not ok,
ETA) is shown on stderr when it is a terminal; the final summary line goes to
stdout.

{SWEEP_EXIT_CODES_HELP}"""


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "sweep",
        help="run a grid of cases and write the metrics as NetCDF or CSV",
        description=(
            "Run every combination of the axes' values on the base case given by "
            "the case flags, in parallel and through the disk cache, and write a "
            "labelled table of metrics (NetCDF3 or CSV)."
        ),
        epilog=SWEEP_EPILOG,
        formatter_class=HelpFormatter,
    )
    add_case_arguments(p)
    a = p.add_argument_group("axes and output")
    a.add_argument(
        "--x",
        default=None,
        metavar="NAME=START:STOP:N",
        help="horizontal axis: N values from START to STOP",
    )
    a.add_argument(
        "--y",
        default=None,
        metavar="NAME=START:STOP:N",
        help="vertical axis: N values from START to STOP",
    )
    a.add_argument(
        "--axis",
        action="append",
        default=None,
        metavar="NAME=V1,V2,...",
        help="a further axis: a list of values or START:STOP:N (repeatable)",
    )
    a.add_argument(
        "--metric",
        action="append",
        default=None,
        metavar="NAME",
        help="a metric to store (repeatable; default: q_max_ratio, q_min_ratio, "
        "contact_loss_duration, energy_difference)",
    )
    a.add_argument(
        "--out",
        default="sweep.nc",
        metavar="FILE",
        help="output file: .nc (NetCDF3) or .csv (one row per cell)",
    )
    add_cache_arguments(p)
    add_execution_arguments(p)
    add_refine_argument(p, 0, "Per cell; the table gets a 'refinements' column.")
    add_strict_argument(p)
    p.set_defaults(func=cmd_sweep)
    return p


def _parse_range(flag: str, name: str, raw: str, spec: str) -> list[float]:
    parts = spec.split(":")
    example = f"{flag} {raw}=0.1:10:12"
    if len(parts) != 3:
        raise ValueError(
            f"axis {name!r} ({flag} {raw}={spec}): expected START:STOP:N, "
            f"e.g. {example}"
        )
    try:
        start, stop = float(parts[0]), float(parts[1])
    except ValueError:
        raise ValueError(
            f"axis {name!r} ({flag} {raw}={spec}): START and STOP must be numbers"
        ) from None
    try:
        n = int(parts[2])
    except ValueError:
        raise ValueError(
            f"axis {name!r} ({flag} {raw}={spec}): N must be a whole number"
        ) from None
    if not (math.isfinite(start) and math.isfinite(stop)):
        raise ValueError(f"axis {name!r} ({flag} {raw}={spec}): non-finite bound")
    if n < 1 or (n == 1 and start != stop):
        raise ValueError(
            f"axis {name!r} ({flag} {raw}={spec}): N must be >= 2 "
            "(or 1 with START = STOP)"
        )
    if n == 1:
        return [start]
    step = (stop - start) / (n - 1)
    return [start + i * step for i in range(n - 1)] + [stop]


def _parse_axis(flag: str, text: str):
    """(Case field name, values) of an axis option; ValueError naming the axis."""
    from cache.sweep import TEXT_AXES, axis_name

    if "=" not in text:
        raise ValueError(
            f"{flag} {text!r}: expected NAME=START:STOP:N"
            + (" or NAME=V1,V2,..." if flag == "--axis" else "")
        )
    raw, spec = (part.strip() for part in text.split("=", 1))
    name = axis_name(raw)  # SweepError (a ValueError) listing the valid names
    if not spec:
        raise ValueError(f"axis {name!r} ({flag} {text!r}): no values given")
    if name in TEXT_AXES:
        if flag != "--axis":
            raise ValueError(
                f"axis {name!r} ({flag}): use --axis {name}="
                + ",".join(TEXT_AXES[name])
            )
        return name, [v.strip() for v in spec.split(",")]
    if flag != "--axis" or (":" in spec and "," not in spec):
        return name, _parse_range(flag, name, raw, spec)
    values = []
    for item in spec.split(","):
        try:
            values.append(float(item))
        except ValueError:
            raise ValueError(
                f"axis {name!r} ({flag} {text!r}): {item.strip()!r} is not a number"
            ) from None
    return name, values


def _axes_from_args(args, base_case):
    """Ordered, checked axes (--axis ones, then --y, then --x); raises ValueError
    naming the option and the axis as the user typed them."""
    from cache.sweep import SweepError, check_axes

    specs = [("--axis", text) for text in args.axis or []]
    specs += [(flag, getattr(args, flag[2:])) for flag in ("--y", "--x")]
    axes: dict = {}
    typed: dict = {}  # field -> (option, its text, the axis name as typed)
    for flag, text in specs:
        if text is None:
            continue
        name, values = _parse_axis(flag, text)
        if name in axes:
            raise ValueError(f"axis {name!r} is given more than once")
        axes[name] = values
        typed[name] = (flag, text, text.split("=", 1)[0].strip())
    if not axes:
        raise ValueError(
            "no axis given: use --x NAME=START:STOP:N, --y ... or --axis NAME=V1,V2,..."
        )
    try:
        return check_axes(base_case, axes)
    except SweepError as exc:
        if exc.axis not in typed:
            raise
        flag, text, spelled = typed[exc.axis]
        cause = flag_message(exc.cause, {exc.axis: spelled})
        raise ValueError(f"{flag} {text}: value {exc.value!r}: {cause}") from None


def _range_text(ds, metric: str) -> str:
    import numpy as np

    vals = np.asarray(ds[metric].values, dtype=float)
    vals = vals[np.isfinite(vals)]
    if vals.size == 0:
        return f"{metric}=nan"
    return f"{metric}=[{vals.min():.6g}, {vals.max():.6g}]"


def cmd_sweep(args: argparse.Namespace) -> int:

    from cache.sweep import normalize_metrics, status_counts, sweep, sweep_to_file
    from solver.params import ParameterError

    reason = check_output_path(args.out)
    if reason is None and Path(args.out).suffix.lower() not in (".nc", ".csv"):
        reason = f"--out {args.out!r}: the file name must end in .nc or .csv"
    if reason is not None:
        error(reason)
        return EXIT_INVALID
    try:
        base = case_from_args(args)
        axes = _axes_from_args(args, base)
        metrics = normalize_metrics(args.metric or _default_metrics())
        service = service_from_args(args)
        executor, max_workers, client = executor_from_args(args)
    except OSError as exc:
        error(str(exc))
        return EXIT_IO
    except (ParameterError, ValueError) as exc:
        error(flag_message(exc))
        return EXIT_INVALID

    total = math.prod(len(values) for values in axes.values())
    with cell_run(total, "sweep", args.quiet, client) as (cancel, on_row):
        ds = sweep(
            base,
            axes,
            metrics=metrics,
            executor=executor,
            service=service,
            on_result=(lambda i, v, row: on_row(row)) if on_row else None,
            cancel=cancel,
            max_workers=max_workers,
            refine=args.refine,
        )
    try:
        sweep_to_file(ds, args.out)
    except OSError as exc:
        error(f"cannot write {args.out!r}: {exc}")
        return EXIT_IO

    counts = status_counts(ds["status"].values.ravel().tolist())
    parts = [f"{k}={v}" for k, v in counts.items()]
    parts += [_range_text(ds, m) for m in metrics]
    parts += [f"elapsed={ds.attrs['elapsed_s']:.2f} s", f"out={args.out}"]
    bad = counts["cells"] - counts["ok"] - counts["cancelled"]
    if bad:
        first = next(
            str(s) for s in ds["status"].values.ravel() if s not in ("ok", "cancelled")
        )
        warning(f"{bad} of {counts['cells']} cells did not finish 'ok' (e.g. {first})")
    print(" ".join(parts))
    if cancel.is_set():
        return 130
    return status_exit(ds["status"].values.ravel().tolist(), args.strict)


def _default_metrics():
    from cache.sweep import DEFAULT_METRICS

    return DEFAULT_METRICS

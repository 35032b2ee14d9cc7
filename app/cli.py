"""Command-line interface: ``transzone <command> [options]``.

Implemented commands: ``solve`` (one run of the model, written to CSV/JSON).
The parser is built from ``SUBCOMMANDS`` (name -> builder), so further commands
(``sweep``, ``export``, ``serve``, ``cache``) are added by registering a builder.

The solver (and numba) is imported only when a command runs, so ``--help`` is fast
and importing this module pulls in neither the solver nor any GUI library.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from collections.abc import Callable
from dataclasses import asdict
from importlib import metadata
from pathlib import Path

PROG = "transzone"

# Exit codes (a documented, stable interface).
EXIT_OK = 0
EXIT_IO = 1
EXIT_INVALID = 2
EXIT_NOT_OK = 3

# Columns of the CSV written by `solve`, in order (SI units).
CSV_COLUMNS = ("t", "x", "Q", "w", "u", "w_dot", "u_dot", "P", "P_const")
CSV_FORMAT = "%.9e"

EXIT_CODES_HELP = f"""\
exit codes:
  {EXIT_OK}  the run finished with status 'ok' (or 'unstable', without --strict)
  {EXIT_IO}  an output file could not be written
  {EXIT_INVALID}  invalid input (a parameter out of range, a malformed option, an
     output path in a missing directory)
  {EXIT_NOT_OK}  the run's numbers are in doubt: status 'unsettled', 'unresolved'
     or 'diverged' (with --strict: any status but 'ok', 'unstable' included);
     the outputs are still written and the status message is printed as a
     warning on stderr. 'unstable' (the wheel's vibration grows or does not
     die out, e.g. above the critical speed) is a result about the physics: it
     exits 0 with the warning.
"""

SOLVE_EPILOG = f"""\
The defaults are the soft-to-stiff case of Fig. 6 of the paper: p = 5,
v = 0.9 c_ph,min of the soft side, lt = 0.1 m, M = 750 kg, Q0 = 80 kN, transition
centre x_tc = 19 m, computational length chosen automatically.

CSV columns (header row, comma-separated, SI units; w and u positive upward):
  t [s], x = v t [m], Q contact force [N] (>= 0 pushes the beam down),
  w beam displacement under the wheel [m], u wheel displacement [m],
  w_dot, u_dot [m/s], P = -Q dw/dt power input [W], P_const the same for the
  moving constant load Q0 [W]. With --load constant the columns describe the
  moving constant load: Q = Q0, P = P_const, and u, u_dot are nan.

The stdout summary line and the JSON summary always describe the oscillator
run (q_max_ratio = max(Q)/Q0, ...); the JSON adds "inputs" (the parameter
objects used) and "load". Non-finite numbers are written to JSON as null.

{EXIT_CODES_HELP}"""

MAIN_EPILOG = f"""\
Run `{PROG} <command> --help` for the options of a command.

{EXIT_CODES_HELP}"""


class _HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Keep the epilog's layout; show defaults where an option has one."""

    def _get_help_string(self, action):
        text = action.help or ""
        if (
            "%(default)" not in text
            and action.default not in (None, argparse.SUPPRESS, False)
            and action.option_strings
        ):
            text += " (default: %(default)s)"
        return text


def _number(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None


def _number_or_auto(text: str) -> float | None:
    """A float in metres, or 'auto' (None: automatic placement)."""
    if text.strip().lower() == "auto":
        return None
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a number in metres or 'auto', got {text!r}"
        ) from None


def _error(message: str) -> None:
    print(f"{PROG}: error: {message}", file=sys.stderr)


# The flag of each case field, so that an input error names what the user typed
# (the solver's ParameterError names the field in backticks: `M`).
FIELD_FLAGS = {
    "direction": "--direction",
    "p": "--p",
    "v_ratio": "--v-ratio",
    "lt": "--lt",
    "M": "--mass",
    "Q0": "--q0",
    "x_tc": "--x-tc",
    "length": "--length",
    "f_max": "--f-max",
    "dx": "--dx",
}


def flag_message(exc: BaseException, names: dict | None = None) -> str:
    """The message of an input error with each backticked case field written as
    its flag (or as `names` gives it, e.g. a sweep axis as the user spelled it).
    Other errors (already in the user's words) are left as they are."""
    from solver.params import ParameterError

    if not isinstance(exc, ParameterError):
        return str(exc)
    names = FIELD_FLAGS if names is None else {**FIELD_FLAGS, **names}
    return re.sub(
        r"`([A-Za-z_][A-Za-z_0-9]*)`",
        lambda m: f"`{names.get(m[1], m[1])}`",
        str(exc),
    )


def _warning(message: str) -> None:
    print(f"{PROG}: warning: {message}", file=sys.stderr)


def _jsonable(obj):
    """Plain JSON types: numpy scalars/arrays converted, tuples as lists,
    non-finite floats as None (so the file is strict JSON)."""
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if hasattr(obj, "tolist") and not isinstance(obj, (str, bytes)):
        obj = obj.tolist()  # numpy arrays and scalars
        if isinstance(obj, list):
            return _jsonable(obj)
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if obj is None or isinstance(obj, (bool, int, str)):
        return obj
    return str(obj)


class _Progress:
    """One stderr line 'stage NN%', rewritten in place with a carriage return."""

    LABELS = {
        "green": "Green's function",
        "initial": "initial-condition response",
        "march": "contact-force march",
    }

    def __init__(self, stream):
        self.stream = stream
        self.last = None
        self.width = 0

    def __call__(self, stage, fraction) -> None:
        try:
            pct = int(round(100.0 * min(max(float(fraction), 0.0), 1.0)))
        except (TypeError, ValueError):
            return
        if (stage, pct) == self.last:
            return
        self.last = (stage, pct)
        label = self.LABELS.get(stage, str(stage))
        line = f"{PROG}: {label} {pct:3d}%"
        pad = " " * max(self.width - len(line), 0)
        self.stream.write(f"\r{line}{pad}")
        self.stream.flush()
        self.width = len(line)

    def close(self) -> None:
        if self.width:
            self.stream.write("\r" + " " * self.width + "\r")
            self.stream.flush()
            self.width = 0


def _stderr_is_tty() -> bool:
    isatty = getattr(sys.stderr, "isatty", None)
    try:
        return bool(isatty and isatty())
    except (OSError, ValueError):
        return False


def _check_output_path(path: str | None) -> str | None:
    """None if the file can be created, else the reason."""
    if path is None:
        return None
    p = Path(path)
    if p.is_dir():
        return f"cannot write {path!r}: it is a directory"
    if not p.parent.is_dir():
        return f"cannot write {path!r}: directory {str(p.parent)!r} does not exist"
    return None


def write_csv(path, columns: dict) -> None:
    """Write the columns CSV_COLUMNS of `columns` (NaN as 'nan')."""
    import numpy as np

    data = np.column_stack([np.asarray(columns[k], dtype=float) for k in CSV_COLUMNS])
    np.savetxt(
        path,
        data,
        fmt=CSV_FORMAT,
        delimiter=",",
        header=",".join(CSV_COLUMNS),
        comments="",
    )


def write_json(path, document: dict) -> None:
    with open(path, "w", encoding="utf-8") as fh:
        json.dump(_jsonable(document), fh, indent=2, allow_nan=False)
        fh.write("\n")


# --------------------------------------------------------------------- solve


def add_case_arguments(p: argparse.ArgumentParser) -> None:
    """The case and numerics flags shared by `solve`, `sweep` and `export`."""
    g = p.add_argument_group("case")
    g.add_argument(
        "--direction",
        choices=("soft-to-stiff", "stiff-to-soft"),
        default="soft-to-stiff",
        help="direction of travel across the transition",
    )
    g.add_argument(
        "--p",
        type=_number,
        default=5.0,
        metavar="P",
        help="stiffness ratio stiff/soft [-], in [1, 100]",
    )
    g.add_argument(
        "--v-ratio",
        type=_number,
        default=0.9,
        metavar="R",
        help="speed as a fraction of c_ph,min of the soft side [-], in (0, 3]",
    )
    g.add_argument(
        "--lt",
        type=_number,
        default=0.1,
        metavar="M",
        help="length of the sine-squared transition [m], 0 for a jump",
    )
    g.add_argument(
        "--mass",
        type=_number,
        default=750.0,
        metavar="KG",
        help="wheel mass M [kg]",
    )
    g.add_argument(
        "--q0",
        type=_number,
        default=80000.0,
        metavar="N",
        help="dead load Q0 [N] (pushes the beam down)",
    )
    g.add_argument(
        "--x-tc",
        type=_number_or_auto,
        default=19.0,
        metavar="M",
        help="centre of the transition [m], or 'auto' to place it where the "
        "initial eigenfield has decayed",
    )
    n = p.add_argument_group("numerics")
    n.add_argument(
        "--length",
        type=_number_or_auto,
        default=None,
        metavar="M",
        help="computational length L [m] (default: automatic, extended until "
        "the contact force settles; 'auto' is accepted too)",
    )
    n.add_argument(
        "--f-max",
        type=_number,
        default=8000.0,
        metavar="HZ",
        help="truncation frequency [Hz] (time step 1/(2 f_max) per substep)",
    )
    n.add_argument(
        "--dx",
        type=_number,
        default=0.05,
        metavar="M",
        help="grid step [m]",
    )


def _status_exit(statuses, strict: bool) -> int:
    """EXIT_NOT_OK when some run's numbers are in doubt (solver.simulate.trusted)
    or, with --strict, when some run is not 'ok'; EXIT_OK otherwise."""
    from solver.simulate import trusted

    check = (lambda st: str(st) == "ok") if strict else trusted
    return EXIT_OK if all(check(st) for st in statuses) else EXIT_NOT_OK


def add_strict_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--strict",
        action="store_true",
        help="exit 3 unless every run is 'ok' ('unstable' included: by default a "
        "physical verdict, exit 0)",
    )


def add_cache_arguments(p: argparse.ArgumentParser) -> None:
    """--no-cache, --cache-dir, --cache-size (shared by the cached commands)."""
    c = p.add_argument_group("cache")
    c.add_argument(
        "--no-cache",
        action="store_true",
        help="compute without reading or writing the disk cache",
    )
    c.add_argument(
        "--cache-dir",
        default=None,
        metavar="DIR",
        help="cache directory (default: $TRANSZONE_CACHE_DIR or ~/.cache/transzone)",
    )
    c.add_argument(
        "--cache-size",
        type=_number,
        default=None,
        metavar="MIB",
        help="size limit of the track-response layer [MiB] (default: "
        "$TRANSZONE_CACHE_SIZE_MB or 4096)",
    )
    c.add_argument(
        "--cache-results-size",
        type=_number,
        default=None,
        metavar="MIB",
        help="size limit of the finished-results layer [MiB] (default: "
        "$TRANSZONE_CACHE_RESULTS_MB or 1024)",
    )


def service_from_args(args: argparse.Namespace):
    """The cached solver service configured by the cache flags."""
    from cache.service import SolverService

    return SolverService(
        directory=getattr(args, "cache_dir", None),
        responses_mb=getattr(args, "cache_size", None),
        results_mb=getattr(args, "cache_results_size", None),
        enabled=not getattr(args, "no_cache", False),
    )


def case_from_args(args: argparse.Namespace):
    """cache.service.Case from the case flags (raises ParameterError)."""
    from cache.service import Case
    from solver.params import Numerics, Track, Transition, Vehicle

    return Case(
        track=Track(),
        transition=Transition(
            p=args.p, lt=args.lt, direction=args.direction, x_tc=args.x_tc
        ),
        vehicle=Vehicle(v_ratio=args.v_ratio, M=args.mass, Q0=args.q0),
        numerics=Numerics(dx=args.dx, f_max=args.f_max, length=args.length),
    )


def _add_solve(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "solve",
        help="run one case and write its time histories (CSV) and summary (JSON)",
        description=(
            "Run one case: a loaded one-mass oscillator (Hertzian contact) moving "
            "at constant speed over a beam on a Kelvin foundation whose stiffness "
            "changes across a transition zone."
        ),
        epilog=SOLVE_EPILOG,
        formatter_class=_HelpFormatter,
    )
    add_case_arguments(p)
    add_cache_arguments(p)
    o = p.add_argument_group("output")
    o.add_argument(
        "--load",
        choices=("oscillator", "constant"),
        default="oscillator",
        help="which load's histories go into the CSV",
    )
    o.add_argument(
        "--out",
        default="result.csv",
        metavar="FILE",
        help="CSV file of the time histories",
    )
    o.add_argument(
        "--json",
        default=None,
        metavar="FILE",
        help="also write the run's summary as JSON to FILE",
    )
    o.add_argument(
        "--quiet",
        action="store_true",
        help="no progress line on stderr (it is shown only on a terminal anyway)",
    )
    add_strict_argument(p)
    p.set_defaults(func=cmd_solve)
    return p


def _summary_line(summary: dict, out: str, json_path: str | None) -> str:
    def num(key, fmt):
        value = summary.get(key)
        try:
            return format(float(value), fmt)
        except (TypeError, ValueError):
            return "nan"

    parts = [
        f"status={summary.get('status')}",
        f"q_max_ratio={num('q_max_ratio', '.6g')}",
        f"q_min_ratio={num('q_min_ratio', '.6g')}",
        f"contact_loss_events={len(summary.get('contact_loss') or [])}",
        f"energy_difference={num('energy_difference', '.6g')} J",
        f"elapsed={num('elapsed_s', '.2f')} s",
        f"csv={out}",
    ]
    if json_path is not None:
        parts.append(f"json={json_path}")
    return " ".join(parts)


def cmd_solve(args: argparse.Namespace) -> int:
    from solver.params import ParameterError

    for path in (args.out, args.json):
        reason = _check_output_path(path)
        if reason is not None:
            _error(reason)
            return EXIT_INVALID
    if args.json is not None and Path(args.json).resolve() == Path(args.out).resolve():
        _error("--out and --json must be different files")
        return EXIT_INVALID

    progress = None
    if not args.quiet and _stderr_is_tty():
        progress = _Progress(sys.stderr)
    try:
        case = case_from_args(args)
        service = service_from_args(args)
        result = service.solve(case, progress=progress)
    except (ParameterError, ValueError) as exc:
        _error(flag_message(exc))
        return EXIT_INVALID
    finally:
        if progress is not None:
            progress.close()

    summary = dict(result.summary)
    document = dict(summary)
    document["load"] = args.load
    document["inputs"] = {
        "track": asdict(case.track),
        "transition": asdict(case.transition),
        "vehicle": asdict(case.vehicle),
        "numerics": asdict(case.numerics),
    }
    try:
        write_csv(args.out, result.columns(args.load))
        if args.json is not None:
            write_json(args.json, document)
    except OSError as exc:
        _error(f"cannot write the outputs: {exc}")
        return EXIT_IO

    status = summary.get("status", result.status)
    if status != "ok":
        _warning(f"the run finished with status {status!r}: {result.message}")
    print(_summary_line(summary, args.out, args.json))
    return _status_exit([status], args.strict)


def _add_cache(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "cache",
        help="inspect, clear or prewarm the disk cache",
        description=(
            "Inspect (info), empty (clear) or fill (prewarm) the solver's disk cache."
        ),
        formatter_class=_HelpFormatter,
    )
    actions = p.add_subparsers(dest="cache_action", metavar="ACTION", required=True)
    for name, text in (
        ("info", "print the cache directory, entries and sizes as JSON"),
        ("clear", "remove every entry of both layers"),
    ):
        a = actions.add_parser(name, help=text, description=text)
        add_cache_arguments(a)
        a.set_defaults(func=cmd_cache, cache_action=name)
    _add_cache_prewarm(actions)
    return p


def cmd_cache(args: argparse.Namespace) -> int:
    try:
        service = service_from_args(args)
    except ValueError as exc:
        _error(str(exc))
        return EXIT_INVALID
    if args.cache_action == "info":
        print(json.dumps(_jsonable(service.info()), indent=2))
    elif args.cache_action == "clear":
        n = service.clear()
        print(f"removed {n} entries from {service.directory}")
    return EXIT_OK


# --------------------------------------------------------------------- sweep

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
     are 'unstable' (super-critical, say) are data: they exit 0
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
df, sigma, lag_tol, eigenfield_tol, settle_tol, period_factor, substeps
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


def _add_execution_arguments(p: argparse.ArgumentParser) -> None:
    e = p.add_argument_group("execution")
    e.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="run on a Dask cluster: the scheduler's address, e.g. "
        "tcp://127.0.0.1:8786 (default: $TRANSZONE_SCHEDULER if set and --workers "
        "is not given, else a local process pool)",
    )
    e.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="local worker processes (default: the number of CPUs; 1: run in "
        "this process); not with --scheduler",
    )
    e.add_argument(
        "--quiet",
        action="store_true",
        help="no progress bar on stderr (it is shown only on a terminal anyway)",
    )


def _add_sweep(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "sweep",
        help="run a grid of cases and write the metrics as NetCDF or CSV",
        description=(
            "Run every combination of the axes' values on the base case given by "
            "the case flags, in parallel and through the disk cache, and write a "
            "labelled table of metrics (NetCDF3 or CSV)."
        ),
        epilog=SWEEP_EPILOG,
        formatter_class=_HelpFormatter,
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
    _add_execution_arguments(p)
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
    from cache.sweep import axis_name

    if "=" not in text:
        raise ValueError(
            f"{flag} {text!r}: expected NAME=START:STOP:N"
            + (" or NAME=V1,V2,..." if flag == "--axis" else "")
        )
    raw, spec = (part.strip() for part in text.split("=", 1))
    name = axis_name(raw)  # SweepError (a ValueError) listing the valid names
    if not spec:
        raise ValueError(f"axis {name!r} ({flag} {text!r}): no values given")
    if name == "direction":
        if flag != "--axis":
            raise ValueError(
                f"axis 'direction' ({flag}): use --axis direction=soft-to-stiff,"
                "stiff-to-soft"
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


class _SweepProgress(_Progress):
    """'sweep [####------] done/total, not ok, ETA' on one stderr line."""

    BAR = 24

    def __init__(self, stream, total: int, label: str = "sweep"):
        super().__init__(stream)
        import time

        self.clock = time.perf_counter
        self.t0 = self.clock()
        self.total, self.done, self.not_ok, self.label = int(total), 0, 0, label

    def update(self, row: dict) -> None:
        """Count one finished cell (its row's status) and redraw."""
        self.done += 1
        if str(row.get("status")) != "ok":
            self.not_ok += 1
        self.render()

    def render(self) -> None:
        frac = self.done / self.total if self.total else 1.0
        fill = int(round(self.BAR * frac))
        elapsed = self.clock() - self.t0
        if self.done == 0:
            eta_text = "ETA --:--"
        elif self.done < self.total:
            eta = elapsed / self.done * (self.total - self.done)
            eta_text = f"ETA {int(eta // 60):d}:{int(eta % 60):02d}"
        else:
            eta_text = f"done in {elapsed:.1f} s"
        line = (
            f"{PROG}: {self.label} [{'#' * fill}{'-' * (self.BAR - fill)}] "
            f"{self.done}/{self.total}, {self.not_ok} not ok, {eta_text}"
        )
        pad = " " * max(self.width - len(line), 0)
        self.stream.write(f"\r{line}{pad}")
        self.stream.flush()
        self.width = len(line)


def _executor_from_args(args):
    """(executor, max_workers, client_to_close) from --scheduler/--workers.

    Raises ValueError for a bad combination and OSError if the scheduler cannot be
    reached.
    """
    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers {args.workers}: must be >= 1")
    if args.scheduler is None and args.workers is None:
        import os

        args.scheduler = os.environ.get("TRANSZONE_SCHEDULER", "").strip() or None
    if args.scheduler is None:
        if args.workers == 1:
            return "serial", None, None
        return None, args.workers, None
    if args.workers is not None:
        raise ValueError(
            "--workers sets the local process pool; with --scheduler the cluster's "
            "workers are used"
        )
    if "://" not in args.scheduler:
        raise ValueError(
            f"--scheduler {args.scheduler!r}: expected an address such as "
            "tcp://127.0.0.1:8786"
        )
    import distributed

    try:
        client = distributed.Client(args.scheduler, timeout="10s")
    except (OSError, TimeoutError) as exc:
        raise OSError(
            f"cannot reach the scheduler at {args.scheduler}: {exc}"
        ) from None
    return client, None, client


class _Interrupt:
    """The first Ctrl-C sets `event` (the sweep stops and keeps its cells); the
    second raises KeyboardInterrupt. Only installed in the main thread."""

    def __init__(self, event):
        self.event = event
        self.previous = None

    def __enter__(self):
        import signal
        import threading

        if threading.current_thread() is threading.main_thread():
            self.previous = signal.signal(signal.SIGINT, self._handle)
        return self

    def _handle(self, signum, frame):
        if self.event.is_set():
            raise KeyboardInterrupt
        self.event.set()
        print(
            f"\n{PROG}: interrupted: stopping (Ctrl-C again to abort)",
            file=sys.stderr,
        )

    def __exit__(self, *exc):
        import signal

        if self.previous is not None:
            signal.signal(signal.SIGINT, self.previous)
        return False


def _range_text(ds, metric: str) -> str:
    import numpy as np

    vals = np.asarray(ds[metric].values, dtype=float)
    vals = vals[np.isfinite(vals)]
    if vals.size == 0:
        return f"{metric}=nan"
    return f"{metric}=[{vals.min():.6g}, {vals.max():.6g}]"


def cmd_sweep(args: argparse.Namespace) -> int:
    import threading

    from cache.sweep import normalize_metrics, status_counts, sweep, sweep_to_file
    from solver.params import ParameterError

    reason = _check_output_path(args.out)
    if reason is None and Path(args.out).suffix.lower() not in (".nc", ".csv"):
        reason = f"--out {args.out!r}: the file name must end in .nc or .csv"
    if reason is not None:
        _error(reason)
        return EXIT_INVALID
    try:
        base = case_from_args(args)
        axes = _axes_from_args(args, base)
        metrics = normalize_metrics(args.metric or _default_metrics())
        service = service_from_args(args)
        executor, max_workers, client = _executor_from_args(args)
    except OSError as exc:
        _error(str(exc))
        return EXIT_IO
    except (ParameterError, ValueError) as exc:
        _error(flag_message(exc))
        return EXIT_INVALID

    total = 1
    for values in axes.values():
        total *= len(values)
    progress = None
    if not args.quiet and _stderr_is_tty():
        progress = _SweepProgress(sys.stderr, total)
        progress.render()
    cancel = threading.Event()
    try:
        with _Interrupt(cancel):
            ds = sweep(
                base,
                axes,
                metrics=metrics,
                executor=executor,
                service=service,
                on_result=(lambda i, v, row: progress.update(row))
                if progress is not None
                else None,
                cancel=cancel,
                max_workers=max_workers,
            )
    finally:
        if progress is not None:
            progress.close()
        if client is not None:
            client.close()
    try:
        sweep_to_file(ds, args.out)
    except OSError as exc:
        _error(f"cannot write {args.out!r}: {exc}")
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
        _warning(f"{bad} of {counts['cells']} cells did not finish 'ok' (e.g. {first})")
    print(" ".join(parts))
    if cancel.is_set():
        return 130
    return _status_exit(ds["status"].values.ravel().tolist(), args.strict)


def _default_metrics():
    from cache.sweep import DEFAULT_METRICS

    return DEFAULT_METRICS


# ------------------------------------------------------------ cache prewarm


PREWARM_DESCRIPTION = """\
Run the dashboard's slider grid through the cache, so that the dashboard is
served from it: p in 1, 2, 3, 5, 7, 10, 15, 20; v_ratio in 0.1, 0.25, 0.5,
0.75, 0.9, 0.95, 1.0, 1.1, 1.2; lt in 0.1, 1, 2, 5, 10 m; both directions;
M = 750 kg, x_tc = 19 m (720 cases, see cache/prewarm.py). Cases already
cached are skipped."""

PREWARM_EPILOG = f"""\
exit codes:
  {EXIT_OK}  done (runs with a status other than 'ok' are cached too)
  {EXIT_IO}  the scheduler could not be reached
  {EXIT_INVALID}  invalid input (e.g. --no-cache)
  {EXIT_NOT_OK}  some cases raised an error (the others are cached)
  130  interrupted (what finished stays cached)
"""


def _add_cache_prewarm(actions) -> argparse.ArgumentParser:
    text = "run the dashboard's slider grid so that the cache holds it"
    a = actions.add_parser(
        "prewarm",
        help=text,
        description=PREWARM_DESCRIPTION,
        epilog=PREWARM_EPILOG,
        formatter_class=_HelpFormatter,
    )
    a.add_argument(
        "--resolution",
        choices=("dashboard", "paper"),
        default="dashboard",
        help="numerics: dashboard (dx 0.1 m, f_max 2 kHz) or paper (0.05 m, 8 kHz)",
    )
    a.add_argument(
        "--limit",
        type=int,
        default=None,
        metavar="N",
        help="run only the first N cases of the grid",
    )
    add_cache_arguments(a)
    _add_execution_arguments(a)
    a.set_defaults(func=cmd_cache_prewarm, cache_action="prewarm")
    return a


def cmd_cache_prewarm(args: argparse.Namespace) -> int:
    import threading

    from cache.prewarm import dashboard_grid, prewarm

    if args.no_cache:
        _error("prewarm fills the cache: it cannot run with --no-cache")
        return EXIT_INVALID
    if args.limit is not None and args.limit < 0:
        _error(f"--limit {args.limit}: must be >= 0")
        return EXIT_INVALID
    try:
        service = service_from_args(args)
        grid = dashboard_grid(args.resolution)
        executor, max_workers, client = _executor_from_args(args)
    except OSError as exc:
        _error(str(exc))
        return EXIT_IO
    except ValueError as exc:
        _error(str(exc))
        return EXIT_INVALID
    total = grid.size if args.limit is None else min(grid.size, args.limit)
    bar = None
    if not args.quiet and _stderr_is_tty():
        bar = _SweepProgress(sys.stderr, total, label="prewarm")
        bar.render()
    cancel = threading.Event()
    try:
        with _Interrupt(cancel):
            counts = prewarm(
                service,
                grid,
                executor=executor,
                progress=(lambda done, n, row: bar.update(row))
                if bar is not None
                else None,
                limit=args.limit,
                max_workers=max_workers,
                cancel=cancel,
            )
    finally:
        if bar is not None:
            bar.close()
        if client is not None:
            client.close()
    keys = ("computed", "from_response", "cached", "not_ok", "invalid", "error")
    parts = [f"prewarmed {counts['cases']}/{counts['total']} cases"]
    parts += [f"{k}={counts[k]}" for k in (*keys, "cancelled")]
    parts += [
        f"resolution={args.resolution}",
        f"elapsed={counts['elapsed_s']:.2f} s",
        f"cache={service.directory}",
    ]
    print(" ".join(parts))
    if cancel.is_set():
        return 130
    return EXIT_NOT_OK if counts["error"] else EXIT_OK


SERVE_EPILOG = """\
settings from the environment (a flag given wins; the container sets them):
  TRANSZONE_PORT                    --port (default 5006)
  TRANSZONE_ALLOW_WEBSOCKET_ORIGIN  --allow-websocket-origin, a comma-separated list
                                    of HOST[:PORT] or *
  TRANSZONE_NUM_THREADS             --num-threads (default: the event loop)
  TRANSZONE_NUM_PROCS               --num-procs (default 1; 0: one per core)
  TRANSZONE_CACHE_DIR, TRANSZONE_CACHE_SIZE_MB, TRANSZONE_CACHE_RESULTS_MB
                                    the disk cache"""


def _add_serve(subparsers) -> argparse.ArgumentParser:
    from app.serve import add_arguments  # argparse only: no panel import

    p = subparsers.add_parser(
        "serve",
        help="start the interactive dashboard (a Panel server)",
        description=(
            "Serve the dashboard at http://ADDRESS:PORT/ (health check: /liveness). "
            "Solves go through the disk cache ($TRANSZONE_CACHE_DIR or --cache-dir)."
        ),
        epilog=SERVE_EPILOG,
        formatter_class=_HelpFormatter,
    )
    add_arguments(p)
    # None: not given, so taken from the environment (see cmd_serve)
    p.set_defaults(port=None, num_procs=None)
    p.add_argument(
        "--cache-dir",
        default=None,
        metavar="DIR",
        help="cache directory (default: $TRANSZONE_CACHE_DIR or ~/.cache/transzone)",
    )
    p.set_defaults(func=cmd_serve)
    return p


def _serve_settings_from_environment(args: argparse.Namespace) -> None:
    """Fill the serve options not given as flags from TRANSZONE_* (ValueError)."""
    import os

    from app.serve import DEFAULT_PORT

    origins = os.environ.get("TRANSZONE_ALLOW_WEBSOCKET_ORIGIN", "")
    if args.allow_websocket_origin is None and origins.strip():
        args.allow_websocket_origin = origins.replace(",", " ").split()
    for dest, name, default, low, high in (
        ("port", "TRANSZONE_PORT", DEFAULT_PORT, 1, 65535),
        ("num_threads", "TRANSZONE_NUM_THREADS", None, 1, None),
        ("num_procs", "TRANSZONE_NUM_PROCS", 1, 0, None),
    ):
        if getattr(args, dest) is not None:
            continue
        text = os.environ.get(name, "").strip()
        value = default
        if text:
            try:
                value = int(text)
            except ValueError:
                value = None
            if value is None or value < low or (high is not None and value > high):
                bound = f"from {low} to {high}" if high else f">= {low}"
                raise ValueError(f"{name} = {text!r} must be an integer {bound}")
        setattr(args, dest, value)


def cmd_serve(args: argparse.Namespace) -> int:
    import os

    from app.serve import run

    try:
        _serve_settings_from_environment(args)
    except ValueError as exc:
        _error(str(exc))
        return EXIT_INVALID
    if args.cache_dir is not None:
        os.environ["TRANSZONE_CACHE_DIR"] = args.cache_dir
    return run(args)


# -------------------------------------------------------------------- export

EXIT_BROWSER = 4

EXPORT_EPILOG = f"""\
What is written (in --out DIR, created if missing):
  --figure N / --all   figNN.png (the paper's panels side by side), figNN.csv
                       (long table: panel, curve, x_label, y_label, x, y; for
                       Figs. 10-15 one row per sweep cell), figNN.json (the
                       numbers the paper states about the figure, the runs and
                       their statuses) and, for Figs. 10-15, figNN.nc (NetCDF).
  --case               case.csv (the histories, columns as `{PROG} solve`),
                       case.json (summary), case_spectrum.csv (f [Hz], amp [J]),
                       case_field.csv (x [m], w [m] at four wheel positions), and
                       case_force/displacement/velocity/power/spectrum/
                       stiffness/field.png.
  --sweep FILE         <stem>.csv and <stem>.nc (the cells), and per metric
                       <stem>_<metric>_heatmap.png and <stem>_<metric>_lines.png.

Figures: 2, 3, 4, 6, 7, 8, 9 (cases) and 10-15 (sweeps: 10/11 over l_t, 12/13
over v, 14/15 over p, both directions; two figures share one sweep). Fig. 5 is
not reproduced: it compares with the three-mass vehicle of Ang and Dai [19],
whose parameters the paper does not give.

Resolution (--figure, --all; for --case it replaces --dx/--f-max when given):
  draft   dx 0.1 m, f_max 2 kHz, 2-3 points per sweep curve (CI, previews)
  medium  dx 0.05 m, f_max 4 kHz, the full sweep grids
  paper   dx 0.05 m, f_max 8 kHz as in the paper (default), the full grids
Everything goes through the disk cache: a second export is fast.

PNG size: every panel is --width x --height CSS pixels and the PNG is that
times --scale, panels side by side (two per row): e.g. Fig. 6 (2 x 2 panels)
at the defaults is 1120 x 640 px. PNGs need Debian's chromium and
chromium-driver (/usr/bin/chromium, /usr/bin/chromedriver); --no-png writes
the data only.

exit codes:
  {EXIT_OK}  every run behind the figures finished 'ok'
  {EXIT_IO}  an output could not be written
  {EXIT_INVALID}  invalid input (a figure that is not reproduced, a parameter out of
     range, a sweep file that cannot be read, an unknown metric or axis)
  {EXIT_NOT_OK}  some run (or sweep cell) behind the figures has numbers in doubt
     (as for sweep; with --strict: did not finish 'ok'); the outputs are
     still written and a warning names it
  {EXIT_BROWSER}  Chromium or chromedriver is missing (the message names the package)
"""


def _figure_number(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a figure number, got {text!r}"
        ) from None


def _add_export(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "export",
        help="write the paper's figures, one case or a saved sweep as PNG + data",
        description=(
            "Render the paper's figures (or one case, or a saved sweep) headlessly "
            "to PNG with the data behind them as CSV/JSON/NetCDF."
        ),
        epilog=EXPORT_EPILOG,
        formatter_class=_HelpFormatter,
    )
    what = p.add_argument_group("what to export (one of)")
    one = what.add_mutually_exclusive_group(required=True)
    one.add_argument(
        "--figure",
        type=_figure_number,
        action="append",
        metavar="N",
        help="a figure of the paper: 2, 3, 4, 6-15 (repeatable; not 5)",
    )
    one.add_argument("--all", action="store_true", help="all reproduced figures")
    one.add_argument(
        "--case",
        action="store_true",
        help="the case given by the case flags (as for `solve`)",
    )
    one.add_argument(
        "--sweep", metavar="FILE", help="a sweep saved by `sweep` (.nc or .csv)"
    )
    o = p.add_argument_group("output")
    o.add_argument("--out", default="figures", metavar="DIR", help="output directory")
    o.add_argument(
        "--resolution",
        choices=("draft", "medium", "paper"),
        default=None,
        help="numerics of the figures (default: paper; see below)",
    )
    o.add_argument(
        "--width", type=int, default=560, metavar="PX", help="panel width [CSS px]"
    )
    o.add_argument(
        "--height", type=int, default=320, metavar="PX", help="panel height [CSS px]"
    )
    o.add_argument(
        "--scale", type=_number, default=1.0, metavar="S", help="PNG pixels per CSS px"
    )
    o.add_argument("--no-png", action="store_true", help="write the data only")
    o.add_argument(
        "--metric",
        action="append",
        default=None,
        metavar="NAME",
        help="--sweep: a metric to draw (repeatable; default: all in the file)",
    )
    o.add_argument(
        "--x", default=None, metavar="NAME", help="--sweep: horizontal axis (last dim)"
    )
    o.add_argument(
        "--y",
        default=None,
        metavar="NAME",
        help="--sweep: vertical axis of the heatmap, lines of the line plot",
    )
    o.add_argument(
        "--workers",
        type=int,
        default=1,
        metavar="N",
        help="processes for the sweep cells of Figs. 10-15 (1: in this process)",
    )
    o.add_argument(
        "--quiet",
        action="store_true",
        help="no progress on stderr (it is shown only on a terminal anyway)",
    )
    add_case_arguments(p)
    add_cache_arguments(p)
    add_strict_argument(p)
    p.set_defaults(func=cmd_export)
    return p


def _export_figures(args) -> list[int]:
    """The figure numbers asked for; ValueError for one not reproduced."""
    from app.paper_figures import FIGURES, NOT_REPRODUCED

    if args.all:
        return list(FIGURES)
    numbers = []
    for n in args.figure:
        if n in NOT_REPRODUCED:
            raise ValueError(f"--figure {n}: not reproduced: {NOT_REPRODUCED[n]}")
        if n not in FIGURES:
            raise ValueError(
                f"--figure {n}: the reproduced figures are "
                f"{', '.join(map(str, FIGURES))}"
            )
        if n not in numbers:
            numbers.append(n)
    return numbers


def cmd_export(args: argparse.Namespace) -> int:
    from app.export import (
        BrowserMissing,
        ExportError,
        Exporter,
        ensure_dir,
        export_case,
        export_paper_figure,
        export_sweep,
    )
    from solver.params import ParameterError

    try:
        for flag in ("width", "height"):
            if getattr(args, flag) < 16:
                raise ValueError(f"--{flag} {getattr(args, flag)}: must be >= 16 px")
        if not args.scale > 0:
            raise ValueError(f"--scale {args.scale:g}: must be positive")
        if args.workers < 1:
            raise ValueError(f"--workers {args.workers}: must be >= 1")
        numbers = _export_figures(args) if (args.all or args.figure) else []
        if args.case and args.resolution is not None:
            from app.paper_figures import RESOLUTIONS

            res = RESOLUTIONS[args.resolution]
            args.dx, args.f_max = res.dx, res.f_max
        case = case_from_args(args) if args.case else None
        if args.sweep is not None and not Path(args.sweep).is_file():
            raise ValueError(f"--sweep {args.sweep!r}: no such file")
        service = service_from_args(args)
    except (ParameterError, ValueError) as exc:
        _error(flag_message(exc))
        return EXIT_INVALID
    exporter = None if args.no_png else Exporter(scale=args.scale)
    try:
        if exporter is not None:
            exporter.check()
        out = ensure_dir(args.out)
    except BrowserMissing as exc:
        _error(str(exc))
        return EXIT_BROWSER
    except OSError as exc:
        _error(f"cannot create {args.out!r}: {exc}")
        return EXIT_IO

    tty = not args.quiet and _stderr_is_tty()
    resolution = args.resolution or "paper"
    executor = "serial" if args.workers == 1 else None
    done = []
    try:
        if case is not None:
            progress = _Progress(sys.stderr) if tty else None
            try:
                done.append(
                    export_case(
                        case, out, service, exporter, args.width, args.height, progress
                    )
                )
            finally:
                if progress is not None:
                    progress.close()
        elif args.sweep is not None:
            done += export_sweep(
                args.sweep,
                out,
                exporter,
                args.width,
                args.height,
                metrics=args.metric,
                x=args.x,
                y=args.y,
            )
        else:
            from app.paper_figures import SWEEP_FIGURES, sweep_size

            sweeps: dict = {}
            for n in numbers:
                progress = bar = None
                key = SWEEP_FIGURES.get(n, (None,))[0]
                if tty and key is not None and key not in sweeps:
                    bar = _SweepProgress(
                        sys.stderr, sweep_size(n, resolution), label=f"fig{n:02d}"
                    )
                    bar.render()
                elif tty:
                    progress = _Progress(sys.stderr)
                try:
                    done.append(
                        export_paper_figure(
                            n,
                            out,
                            resolution,
                            service,
                            exporter,
                            args.width,
                            args.height,
                            progress=progress,
                            on_result=(lambda i, v, row, b=bar: b.update(row))
                            if bar is not None
                            else None,
                            sweeps=sweeps,
                            executor=executor,
                        )
                    )
                finally:
                    for p in (progress, bar):
                        if p is not None:
                            p.close()
                print(_export_line(done[-1]), flush=True)
    except BrowserMissing as exc:
        _error(str(exc))
        return EXIT_BROWSER
    except ExportError as exc:
        _error(str(exc))
        return EXIT_IO
    except OSError as exc:
        _error(f"cannot write the outputs: {exc}")
        return EXIT_IO
    except (ParameterError, ValueError) as exc:
        _error(flag_message(exc))
        return EXIT_INVALID
    finally:
        if exporter is not None:
            exporter.close()
    if case is not None or args.sweep is not None:
        for item in done:
            print(_export_line(item))
    for item in done:
        for text in item.warnings:
            _warning(f"{item.name}: {text}")
    return _status_exit([st for item in done for st in item.statuses], args.strict)


def _export_line(item) -> str:
    parts = [item.name]
    if item.png_size is not None:
        parts.append(f"png={item.png_size[0]}x{item.png_size[1]}px")
    parts.append(f"files={','.join(item.files)}")
    if item.not_ok:
        parts.append(f"not_ok={item.not_ok}")
    parts.append(f"elapsed={item.elapsed_s:.2f} s")
    return " ".join(parts)


# -------------------------------------------------------------------- parser

# name -> builder(subparsers) registering the command's parser and its `func`.
SUBCOMMANDS: dict[str, Callable[..., argparse.ArgumentParser]] = {
    "solve": _add_solve,
    "sweep": _add_sweep,
    "cache": _add_cache,
    "serve": _add_serve,
    "export": _add_export,
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=PROG,
        description=(
            "Railway track transition zones: a moving Hertzian oscillator on an "
            "infinite beam over an inhomogeneous Kelvin foundation."
        ),
        epilog=MAIN_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    try:
        parser.add_argument(
            "--version",
            action="version",
            version=f"%(prog)s {metadata.version('transzone')}",
        )
    except metadata.PackageNotFoundError:  # not installed: no --version
        pass
    subparsers = parser.add_subparsers(
        dest="command", metavar="COMMAND", title="commands", required=True
    )
    for builder in SUBCOMMANDS.values():
        builder(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the `transzone` console script; returns the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, usage errors (exit 2)
        code = exc.code
        if code is None:
            return EXIT_OK
        return code if isinstance(code, int) else EXIT_INVALID
    try:
        return args.func(args)
    except KeyboardInterrupt:
        print(f"\n{PROG}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())

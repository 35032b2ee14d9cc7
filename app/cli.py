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
  {EXIT_OK}  the run finished with status 'ok'
  {EXIT_IO}  an output file could not be written
  {EXIT_INVALID}  invalid input (a parameter out of range, a malformed option, an
     output path in a missing directory)
  {EXIT_NOT_OK}  the run finished with a non-ok status ('unsettled', 'unstable',
     'unresolved' or 'diverged'); its outputs are still written and the
     status message is printed as a warning on stderr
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
        "$TRANSZONE_CACHE_SIZE_MB or 4096; results: $TRANSZONE_CACHE_RESULTS_MB "
        "or 1024)",
    )


def service_from_args(args: argparse.Namespace):
    """The cached solver service configured by the cache flags."""
    from cache.service import SolverService

    return SolverService(
        directory=getattr(args, "cache_dir", None),
        responses_mb=getattr(args, "cache_size", None),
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
        _error(str(exc))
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
    return EXIT_OK if status == "ok" else EXIT_NOT_OK


def _add_cache(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "cache",
        help="inspect or clear the disk cache",
        description="Inspect (info) or empty (clear) the solver's disk cache.",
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


# -------------------------------------------------------------------- parser

# name -> builder(subparsers) registering the command's parser and its `func`.
# Planned: "sweep", "export", "serve", "cache".
SUBCOMMANDS: dict[str, Callable[..., argparse.ArgumentParser]] = {
    "solve": _add_solve,
    "cache": _add_cache,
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

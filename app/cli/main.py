"""The `transzone` parser and entry point: `main(argv)` returns the exit code.

The parser is built from `SUBCOMMANDS` (name -> the command module's
`add_parser`), one module per command: `solve`, `sweep`, `cache`, `serve`,
`export`. The solver (and numba) is imported only when a command runs, so
``--help`` is fast and importing this package pulls in neither the solver nor any
GUI library.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from importlib import metadata

from . import cache, export, serve, solve, sweep
from .exits import EXIT_CODES_HELP, EXIT_INVALID, EXIT_OK, PROG


MAIN_EPILOG = f"""\
Run `{PROG} <command> --help` for the options of a command.

{EXIT_CODES_HELP}"""


# name -> builder(subparsers) registering the command's parser and its `func`.
SUBCOMMANDS: dict[str, Callable[..., argparse.ArgumentParser]] = {
    "solve": solve.add_parser,
    "sweep": sweep.add_parser,
    "cache": cache.add_parser,
    "serve": serve.add_parser,
    "export": export.add_parser,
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

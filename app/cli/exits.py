"""Exit codes of the `transzone` commands and how a command reports its end.

The codes are a documented, stable interface (`EXIT_CODES_HELP`, the README):
0 done, 1 an output could not be written, 2 invalid input, 3 a run's numbers are in
doubt (`status_exit`), 4 the browser for PNG export is missing, 130 interrupted.
"""

from __future__ import annotations

import argparse
import sys


PROG = "transzone"

# Exit codes (a documented, stable interface).
EXIT_OK = 0
EXIT_IO = 1
EXIT_INVALID = 2
EXIT_NOT_OK = 3
EXIT_BROWSER = 4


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
     die out behind the transition) is a result about the physics: it exits 0
     with the warning.
"""


def error(message: str) -> None:
    print(f"{PROG}: error: {message}", file=sys.stderr)


def warning(message: str) -> None:
    print(f"{PROG}: warning: {message}", file=sys.stderr)


def status_exit(statuses, strict: bool) -> int:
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

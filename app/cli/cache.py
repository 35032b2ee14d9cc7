"""`transzone cache info | clear | prewarm`: inspect, empty or fill the solver's
disk cache (`cache.service`, `cache.prewarm`).
"""

from __future__ import annotations

import argparse
import json

from app.outputs import jsonable

from .execution import add_execution_arguments, cell_run, executor_from_args
from .exits import EXIT_INVALID, EXIT_IO, EXIT_NOT_OK, EXIT_OK, error
from .options import HelpFormatter, add_cache_arguments, service_from_args


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "cache",
        help="inspect, clear or prewarm the disk cache",
        description=(
            "Inspect (info), empty (clear) or fill (prewarm) the solver's disk cache."
        ),
        formatter_class=HelpFormatter,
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
        error(str(exc))
        return EXIT_INVALID
    if args.cache_action == "info":
        print(json.dumps(jsonable(service.info()), indent=2))
    elif args.cache_action == "clear":
        n = service.clear()
        print(f"removed {n} entries from {service.directory}")
    return EXIT_OK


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
        formatter_class=HelpFormatter,
    )
    a.add_argument(
        "--resolution",
        choices=("dashboard", "paper", "draft"),
        default="dashboard",
        help="numerics: dashboard (its default: the paper's, dx 0.05 m, f_max "
        "8 kHz), paper (the same) or draft (0.1 m, 2 kHz)",
    )
    a.add_argument(
        "--limit",
        type=int,
        default=None,
        metavar="N",
        help="run only the first N cases of the grid",
    )
    add_cache_arguments(a)
    add_execution_arguments(a)
    a.set_defaults(func=cmd_cache_prewarm, cache_action="prewarm")
    return a


def cmd_cache_prewarm(args: argparse.Namespace) -> int:

    from cache.prewarm import dashboard_grid, prewarm

    if args.no_cache:
        error("prewarm fills the cache: it cannot run with --no-cache")
        return EXIT_INVALID
    if args.limit is not None and args.limit < 0:
        error(f"--limit {args.limit}: must be >= 0")
        return EXIT_INVALID
    try:
        service = service_from_args(args)
        grid = dashboard_grid(args.resolution)
        executor, max_workers, client = executor_from_args(args)
    except OSError as exc:
        error(str(exc))
        return EXIT_IO
    except ValueError as exc:
        error(str(exc))
        return EXIT_INVALID
    total = grid.size if args.limit is None else min(grid.size, args.limit)
    with cell_run(total, "prewarm", args.quiet, client) as (cancel, on_row):
        counts = prewarm(
            service,
            grid,
            executor=executor,
            progress=(lambda done, n, row: on_row(row)) if on_row else None,
            limit=args.limit,
            max_workers=max_workers,
            cancel=cancel,
        )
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

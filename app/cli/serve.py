"""`transzone serve`: start the dashboard (`app.web.server`), its settings from
flags or TRANSZONE_* environment variables.
"""

from __future__ import annotations

import argparse

from .exits import EXIT_INVALID, error
from .options import HelpFormatter


SERVE_EPILOG = """\
settings from the environment (a flag given wins; the container sets them):
  TRANSZONE_PORT                    --port (default 5006)
  TRANSZONE_ALLOW_WEBSOCKET_ORIGIN  --allow-websocket-origin, a comma-separated list
                                    of HOST[:PORT] or *
  TRANSZONE_NUM_THREADS             --num-threads (default: the event loop)
  TRANSZONE_NUM_PROCS               --num-procs (default 1; 0: one per core)
  TRANSZONE_CACHE_DIR, TRANSZONE_CACHE_SIZE_MB, TRANSZONE_CACHE_RESULTS_MB
                                    the disk cache"""


def add_parser(subparsers) -> argparse.ArgumentParser:
    from app.web.server import add_arguments  # argparse only: no panel import

    p = subparsers.add_parser(
        "serve",
        help="start the interactive dashboard (a Panel server)",
        description=(
            "Serve the dashboard at http://ADDRESS:PORT/ (health check: /liveness). "
            "Solves go through the disk cache ($TRANSZONE_CACHE_DIR or --cache-dir)."
        ),
        epilog=SERVE_EPILOG,
        formatter_class=HelpFormatter,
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

    from app.web.server import DEFAULT_PORT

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

    from app.web.server import run

    try:
        _serve_settings_from_environment(args)
    except ValueError as exc:
        error(str(exc))
        return EXIT_INVALID
    if args.cache_dir is not None:
        os.environ["TRANSZONE_CACHE_DIR"] = args.cache_dir
    return run(args)

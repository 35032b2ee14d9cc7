"""Where the cells of `sweep` and `cache prewarm` run, and their Ctrl-C handling.

`--workers` / `--scheduler` (`executor_from_args`): a local process pool, this
process, or a Dask cluster. `Interrupt`: the first Ctrl-C stops the run and keeps
the cells finished so far, the second aborts. `cell_run` puts a run of cells in
that frame, with its progress bar.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
import threading

from .exits import PROG
from .progress import CellProgress, stderr_is_tty


def add_execution_arguments(p: argparse.ArgumentParser) -> None:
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


def executor_from_args(args):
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


class Interrupt:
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


@contextlib.contextmanager
def cell_run(total: int, label: str, quiet: bool, client=None):
    """The frame of a run of `total` cells: a progress bar on a terminal (unless
    `quiet`), Ctrl-C handling (`Interrupt`) and the Dask client closed at the end.
    Yields (cancel, on_row): the event the first Ctrl-C sets, and the callback
    counting one finished cell's row (None without a bar)."""
    bar = None
    if not quiet and stderr_is_tty():
        bar = CellProgress(sys.stderr, total, label=label)
        bar.render()
    cancel = threading.Event()
    try:
        with Interrupt(cancel):
            yield cancel, (bar.update if bar is not None else None)
    finally:
        if bar is not None:
            bar.close()
        if client is not None:
            client.close()

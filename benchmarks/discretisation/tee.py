"""Command line and output handling shared by the discretisation scripts.

Every script prints its results to stdout. With ``--out DIR`` it also writes them to
``DIR/<name>.out`` (and any intermediate arrays to ``DIR``); DIR is created if needed.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from collections.abc import Callable
from pathlib import Path


class _Tee:
    """A text stream that writes to several streams."""

    def __init__(self, *streams):
        self.streams = streams

    def write(self, text):
        for stream in self.streams:
            stream.write(text)
        return len(text)

    def flush(self):
        for stream in self.streams:
            stream.flush()


def run(script: str, doc: str, main: Callable[[Path | None], None], argv=None):
    """Parse ``--out DIR`` and call ``main(out_dir)``, copying stdout to DIR/<name>.out.

    ``script`` is the caller's ``__file__``; <name> is its stem.
    """
    name = Path(script).stem
    ap = argparse.ArgumentParser(
        description=doc, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument(
        "--out",
        type=Path,
        metavar="DIR",
        help=f"also write the output to DIR/{name}.out (default: stdout only)",
    )
    args = ap.parse_args(argv)
    if args.out is None:
        main(None)
        return
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / f"{name}.out"
    with (
        path.open("w") as fh,
        contextlib.redirect_stdout(_Tee(sys.stdout, fh)),
    ):
        main(args.out)
    print(f"wrote {path}", file=sys.stderr)

"""Progress on stderr for the long commands, drawn by tqdm.

`StageProgress` is the `progress(stage, fraction)` callback of a solve (one bar per
stage: Green's function, initial conditions, march); `CellProgress` counts the
finished cells of a sweep, a prewarm or a figure's sweep (done/total, how many are
not 'ok', rate and ETA). The commands show them only when stderr is a terminal
(`stderr_is_tty`) and not `--quiet`, so logs and pipes get the summary line alone.
"""

from __future__ import annotations

import sys

from tqdm import tqdm

from .exits import PROG

STAGES = {
    "green": "Green's function",
    "initial": "initial-condition response",
    "march": "contact-force march",
    "cache": "cache",
}


def stderr_is_tty() -> bool:
    isatty = getattr(sys.stderr, "isatty", None)
    try:
        return bool(isatty and isatty())
    except (OSError, ValueError):
        return False


class StageProgress:
    """The `progress(stage, fraction)` callback of `SolverService.solve`: a
    percentage bar per stage, replaced when the stage changes, cleared at the end."""

    def __init__(self, stream=None):
        self.stream = sys.stderr if stream is None else stream
        self.bar: tqdm | None = None
        self.stage = None

    def __call__(self, stage, fraction) -> None:
        try:
            pct = round(100.0 * min(max(float(fraction), 0.0), 1.0))
        except (TypeError, ValueError):
            return
        if stage != self.stage:
            self.close()
            self.stage = stage
            self.bar = tqdm(
                total=100,
                desc=f"{PROG}: {STAGES.get(stage, str(stage))}",
                unit="%",
                bar_format="{desc} {percentage:3.0f}%|{bar}| {elapsed}<{remaining}",
                file=self.stream,
                leave=False,
                dynamic_ncols=True,
            )
        if pct != self.bar.n:
            self.bar.update(pct - self.bar.n)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None
            self.stage = None


class CellProgress:
    """'sweep 40%|####      | 2/5 [rate, ETA], 1 not ok' for a run of cells;
    `update(row)` counts one finished cell (its row's status)."""

    def __init__(self, stream=None, total: int = 0, label: str = "sweep"):
        self.not_ok = 0
        self.bar = tqdm(
            total=int(total),
            desc=f"{PROG}: {label}",
            unit="cell",
            file=sys.stderr if stream is None else stream,
            leave=False,
            dynamic_ncols=True,
        )
        self.bar.set_postfix_str("0 not ok", refresh=False)

    def update(self, row) -> None:
        if str(row.get("status")) != "ok":
            self.not_ok += 1
            self.bar.set_postfix_str(f"{self.not_ok} not ok", refresh=False)
        self.bar.update(1)

    def render(self) -> None:
        self.bar.refresh()

    def close(self) -> None:
        self.bar.close()

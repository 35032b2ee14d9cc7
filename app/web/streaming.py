"""Coalescing of streamed chunks between a computing thread and a Bokeh document.

A solve hands its time histories to `stream(n0, cols)` block by block, from the
computing thread and possibly every millisecond; a Bokeh document must be changed
on its own thread, and one callback per block would pile up on the event loop.
`ChunkBuffer` sits in between: the computing thread `put`s chunks (and learns
whether it must schedule a flush: at most one is outstanding), the document thread
asks how long to `wait` (at most one push every `interval` seconds) and `take`s
everything buffered as one chunk. A chunk starting at n0 = 0 (a new run, or the
march re-run after an automatic length extension) discards what was buffered and
makes the next push a replacement instead of an append. Chunks of an older
generation (a superseded request) and of a closed one (its final result is shown)
are dropped. `Coalescer` is the same for any items (the sweep's streamed rows).
No Panel or Bokeh here.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor

import numpy as np

STREAM_INTERVAL_S = 0.1  # at most one push to the browser per this many seconds
# a generation's first push no sooner than this after its first item: a run that
# finishes meanwhile (a new wheel on a known track: milliseconds) sends only its
# result, one redraw of the page instead of two (each ~0.3 s in the browser)
STREAM_FIRST_S = 0.3

_pools: dict[str, ThreadPoolExecutor] = {}
_pools_lock = threading.Lock()


def shared_pool(prefix: str, workers: int) -> ThreadPoolExecutor:
    """The process-wide thread pool named `prefix` (made on first use), shared by
    the sessions of a server; the compiled kernels release the GIL."""
    with _pools_lock:
        if prefix not in _pools:
            _pools[prefix] = ThreadPoolExecutor(
                max_workers=workers, thread_name_prefix=prefix
            )
        return _pools[prefix]


class Coalescer:
    """Thread-safe buffer of items from a computing thread for one session.

    put(gen, item) from the computing thread; wait() and take() -> (gen, restart,
    items) on the document thread. `restart` is True for the first take of a
    generation and after a put with restart=True (what was buffered is dropped).
    first [s]: how long after a generation's first item its first take may come
    (`wait` says so).
    """

    def __init__(
        self,
        interval: float = STREAM_INTERVAL_S,
        clock: Callable[[], float] = time.monotonic,
        first: float = 0.0,
    ):
        self.interval = float(interval)
        self.first = float(first)
        self._clock = clock
        self._born = -math.inf  # clock of the newest generation's first item
        self._lock = threading.Lock()
        self._gen = None  # generation of the items held
        self._closed = None  # newest generation whose final result is shown
        self._items: list = []
        self._restart = False
        self._scheduled = False
        self._last = -math.inf  # clock of the last take
        self.pushes = 0  # takes that returned data (for tests and logs)

    def put(self, gen: int, item, restart: bool = False) -> bool:
        """Computing thread: buffer an item; True when the caller must schedule
        a flush on the document thread (none is outstanding)."""
        with self._lock:
            if self._closed is not None and gen <= self._closed:
                return False
            if self._gen is None or gen > self._gen:
                self._gen, self._items, self._restart = gen, [], True
                self._born = self._clock()
            elif gen < self._gen:
                return False
            if restart:
                self._items, self._restart = [], True
            self._items.append(item)
            if self._scheduled:
                return False
            self._scheduled = True
            return True

    def wait(self) -> float:
        """Document thread: seconds to wait before the next push (0: push now)."""
        with self._lock:
            now = self._clock()
            return max(
                0.0, self._last + self.interval - now, self._born + self.first - now
            )

    def take(self):
        """Document thread: (gen, restart, items) of everything buffered, in
        order, or None if there is nothing."""
        with self._lock:
            self._scheduled = False
            if not self._items:
                return None
            items, self._items = self._items, []
            restart, self._restart = self._restart, False
            self._last = self._clock()
            self.pushes += 1
            return self._gen, restart, items

    def close(self, gen: int) -> None:
        """The final result of `gen` is shown: drop its items (and those of older
        generations) from now on."""
        with self._lock:
            self._closed = gen if self._closed is None else max(self._closed, gen)
            if self._gen is not None and self._gen <= self._closed:
                self._items, self._restart = [], False

    @property
    def scheduled(self) -> bool:
        """A flush is outstanding."""
        with self._lock:
            return self._scheduled


class ChunkBuffer(Coalescer):
    """Chunks of streamed columns (`stream(n0, cols)`): n0 = 0 restarts; take()
    concatenates the buffered chunks into one."""

    def put(self, gen: int, n0: int, cols: dict) -> bool:
        return super().put(gen, cols, restart=n0 == 0)

    def take(self):
        """(gen, restart, cols) with the buffered chunks concatenated, or None."""
        taken = super().take()
        if taken is None:
            return None
        gen, restart, chunks = taken
        if len(chunks) == 1:
            cols = dict(chunks[0])
        else:
            cols = {k: np.concatenate([c[k] for c in chunks]) for k in chunks[0]}
        return gen, restart, cols

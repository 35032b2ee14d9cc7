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
are dropped. No Panel or Bokeh here.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable

import numpy as np

STREAM_INTERVAL_S = 0.1  # at most one push to the browser per this many seconds


class ChunkBuffer:
    """Thread-safe buffer of streamed column chunks for one session."""

    def __init__(
        self,
        interval: float = STREAM_INTERVAL_S,
        clock: Callable[[], float] = time.monotonic,
    ):
        self.interval = float(interval)
        self._clock = clock
        self._lock = threading.Lock()
        self._gen = None  # generation of the chunks held
        self._closed = None  # newest generation whose final result is shown
        self._chunks: list[dict] = []
        self._restart = False
        self._scheduled = False
        self._last = -math.inf  # clock of the last take
        self.pushes = 0  # takes that returned data (for tests and logs)

    def put(self, gen: int, n0: int, cols: dict) -> bool:
        """Computing thread: buffer a chunk of steps n0 ...; True when the caller
        must schedule a flush on the document thread (none is outstanding)."""
        with self._lock:
            if self._closed is not None and gen <= self._closed:
                return False
            if self._gen is None or gen > self._gen:
                self._gen, self._chunks, self._restart = gen, [], True
            elif gen < self._gen:
                return False
            if n0 == 0:
                self._chunks, self._restart = [], True
            self._chunks.append(cols)
            if self._scheduled:
                return False
            self._scheduled = True
            return True

    def wait(self) -> float:
        """Document thread: seconds to wait before the next push (0: push now)."""
        with self._lock:
            return max(0.0, self._last + self.interval - self._clock())

    def take(self):
        """Document thread: (gen, restart, cols) of everything buffered as one
        chunk (columns concatenated in order), or None if there is nothing."""
        with self._lock:
            self._scheduled = False
            if not self._chunks:
                return None
            chunks, self._chunks = self._chunks, []
            restart, self._restart = self._restart, False
            self._last = self._clock()
            self.pushes += 1
            gen = self._gen
        if len(chunks) == 1:
            cols = dict(chunks[0])
        else:
            cols = {k: np.concatenate([c[k] for c in chunks]) for k in chunks[0]}
        return gen, restart, cols

    def close(self, gen: int) -> None:
        """The final result of `gen` replaces the streamed data: drop its chunks
        (and those of older generations) from now on."""
        with self._lock:
            self._closed = gen if self._closed is None else max(self._closed, gen)
            if self._gen is not None and self._gen <= self._closed:
                self._chunks, self._restart = [], False

    @property
    def scheduled(self) -> bool:
        """A flush is outstanding."""
        with self._lock:
            return self._scheduled

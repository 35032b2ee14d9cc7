"""The newest track responses of this process, kept in memory.

A new wheel on a known track costs the march (milliseconds), but reading its track
response from the disk store costs a file read and a checksum: ~0.1 s for a
paper-resolution one-wheel track (55 MB), more than the march. The dashboard's
sessions ask for the same few tracks over and over (a wheel mass typed, a sprung
vehicle chosen), so the service keeps the newest responses in memory, up to a
bound in bytes, least recently used out first. An entry is the immutable response
itself, keyed by its content digest (the disk store's key): it is valid for as long
as the key exists, whatever happens to the disk store meanwhile. Per process: a
pickled service (a process pool's worker) starts with an empty memory.
"""

from __future__ import annotations

import copy
import threading
from collections import OrderedDict

import numpy as np


def array_bytes(obj) -> int:
    """The bytes of the numpy arrays an object holds in its attributes (one level
    deep, and inside tuples, lists and dicts there): what keeping it costs."""
    total = 0
    stack = list(vars(obj).values()) if hasattr(obj, "__dict__") else [obj]
    for value in stack:
        if isinstance(value, np.ndarray):
            total += value.nbytes
        elif isinstance(value, (tuple, list)):
            total += sum(v.nbytes for v in value if isinstance(v, np.ndarray))
        elif isinstance(value, dict):
            total += sum(v.nbytes for v in value.values() if isinstance(v, np.ndarray))
    return total


def detached(obj):
    """A shallow copy of obj sharing its arrays, with an empty `_cache` of its own
    if it has one (a response's operator and initial-condition spectra, filled
    on demand by field snapshots, then belong to the copy's user and are not
    kept in memory unseen)."""
    out = copy.copy(obj)
    if isinstance(getattr(out, "_cache", None), dict):
        out._cache = {}
    return out


class MemoryLRU:
    """A least-recently-used map bounded by its values' `array_bytes`; thread-safe.

    limit_bytes <= 0 keeps nothing; a value larger than the limit is not kept
    (and evicts nothing)."""

    def __init__(self, limit_bytes: int):
        self.limit = int(limit_bytes)
        self._items: OrderedDict[str, tuple[object, int]] = OrderedDict()
        self._bytes = 0
        self._lock = threading.Lock()

    def get(self, key: str):
        """A `detached` copy of the value of key (now the most recently used),
        or None."""
        with self._lock:
            item = self._items.get(key)
            if item is None:
                return None
            self._items.move_to_end(key)
        return detached(item[0])

    def put(self, key: str, value) -> bool:
        """Keep (a `detached` copy of) value under key, evicting the least
        recently used beyond the limit; False if it is larger than the whole
        limit (not kept)."""
        value = detached(value)
        size = array_bytes(value)
        with self._lock:
            if key in self._items:
                self._bytes -= self._items.pop(key)[1]
            if size > self.limit:
                return False
            self._items[key] = (value, size)
            self._bytes += size
            while self._bytes > self.limit:
                _, (_, old) = self._items.popitem(last=False)
                self._bytes -= old
            return True

    def info(self) -> dict:
        with self._lock:
            return {
                "entries": len(self._items),
                "bytes": self._bytes,
                "limit_bytes": self.limit,
            }

    def clear(self) -> int:
        with self._lock:
            n = len(self._items)
            self._items.clear()
            self._bytes = 0
            return n

"""A bounded, checksummed, multi-process-safe disk store on top of diskcache.

Each entry is the object packed by `pack` (pickle protocol 5 with its arrays'
buffers out of band, stored as one bytes value, which diskcache keeps as it is) with
its CRC-32 as the entry's tag (`checksum`: it guards against truncation and bit rot,
not tampering, and costs a third of sha256). A read goes straight from the file into
one writable buffer that the unpickled arrays then share: a 55 MB track response
costs one file read and its checksum, not two unpickling copies. A truncated or
corrupted entry fails the checksum or the unpacking, is deleted and reported as a
miss, so it is recomputed and never served. `get_or_compute` holds a per-key lock
while computing, so several processes (or threads) asking for the same missing
entry compute it once: the others wait and then read it. The lock is the kernel's
(`fcntl.flock` on a small file under ``locks/``), so it dies with its owner: a
process killed mid-compute (SIGKILL, an out-of-memory kill, a stopped container)
never blocks the next one. If the directory cannot be created or written
(read-only, disk full), the store warns once and carries on without caching.
"""

from __future__ import annotations

import fcntl
import hashlib
import io
import logging
import os
import pickle
import struct
import warnings
import zlib
from collections.abc import Callable

import diskcache

log = logging.getLogger(__name__)

LOCKS = "locks"  # sub-directory of the lock files (never removed: see `_lock`)


def checksum(payload) -> str:
    """The entry's tag: 'crc32:' and the CRC-32 of the payload in hex."""
    return f"crc32:{zlib.crc32(payload):08x}"


_MAGIC = b"TZP5"
_ALIGN = 64  # each buffer starts at a multiple of this (aligned arrays for numba)


def _aligned(n: int) -> int:
    return -(-n // _ALIGN) * _ALIGN


def pack(obj) -> bytes:
    """obj as one bytes value: a header (magic, part sizes), the pickle (protocol
    5) and its out-of-band buffers (the arrays' data), each part aligned."""
    buffers: list = []
    head = pickle.dumps(obj, protocol=5, buffer_callback=buffers.append)
    parts = [memoryview(head)] + [b.raw() for b in buffers]
    sizes = [p.nbytes for p in parts]
    index = struct.pack(f"<4sI{len(sizes)}Q", _MAGIC, len(sizes), *sizes)
    chunks, offset = [index], len(index)
    for part in parts:
        pad = _aligned(offset) - offset
        chunks += [bytes(pad), part]
        offset += pad + part.nbytes
    return b"".join(chunks)


def unpack(payload):
    """The object of `pack`'s payload; its arrays share the payload's memory
    (writable if the payload is a bytearray)."""
    magic, n = struct.unpack_from("<4sI", payload, 0)
    if magic != _MAGIC:
        raise ValueError("not a packed entry")
    sizes = struct.unpack_from(f"<{n}Q", payload, 8)
    view = memoryview(payload)
    offset, parts = 8 + 8 * n, []
    for size in sizes:
        offset = _aligned(offset)
        if offset + size > len(payload):
            raise ValueError("truncated entry")
        parts.append(view[offset : offset + size])
        offset += size
    return pickle.loads(parts[0], buffers=parts[1:])


def _lock(path: str) -> int:
    """An open descriptor of the file `path` (created if missing) holding an
    exclusive kernel lock; `os.close` it to release the lock.

    flock locks belong to the open file description: they exclude other
    processes and other threads of this one (each opens the file anew), and the
    kernel releases them when the descriptor is closed, at the latest when the
    holder dies. The file stays: removing it could let two holders lock two
    different files of one name.
    """
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
    except BaseException:
        os.close(fd)
        raise
    return fd


class CacheWarning(UserWarning):
    """The disk cache could not be used; results are computed without caching."""


class WarnOnce:
    """Shared by the layers of one service, so that it warns once in all."""

    def __init__(self):
        self.warned = False


class Store:
    """One cache layer: a diskcache.Cache directory with an LRU size limit [bytes]."""

    def __init__(self, directory: str, size_limit: int, warn_once=None):
        self.directory = str(directory)
        self.size_limit = int(size_limit)
        self._cache = None
        self._warn_once = WarnOnce() if warn_once is None else warn_once
        try:
            self._cache = diskcache.Cache(
                self.directory,
                size_limit=self.size_limit,
                eviction_policy="least-recently-used",
                # no culling inside set/add: diskcache would evict the 10 least
                # recently used entries at once (the new one and locks included);
                # `_evict` removes one at a time instead
                cull_limit=0,
            )
        except Exception as exc:  # unwritable directory, bad path, full disk
            self._disable(exc)

    @property
    def enabled(self) -> bool:
        return self._cache is not None

    def _disable(self, exc: BaseException):
        if not self._warn_once.warned:
            warnings.warn(
                f"transzone cache at {self.directory!r} is unusable ({exc}); "
                "computing without caching",
                CacheWarning,
                stacklevel=3,
            )
            self._warn_once.warned = True
        self._cache = None

    def get(self, key: str):
        """The stored object, or None if missing, unreadable or corrupted."""
        if self._cache is None:
            return None
        try:
            raw, digest = self._cache.get(
                key, default=None, tag=True, read=True, retry=True
            )
            if hasattr(raw, "readinto"):
                with raw:  # a file handle: read it into a buffer of our own
                    buf = bytearray(os.fstat(raw.fileno()).st_size)
                    if raw.readinto(buf) != len(buf):
                        raise OSError("short read")
                raw = buf
        except Exception as exc:
            log.warning("cache read of %s failed (%s): recomputing", key, exc)
            self._discard(key)
            return None
        if raw is None:
            return None
        try:
            payload = raw
            if not isinstance(payload, (bytes, bytearray)):
                raise ValueError(f"not a payload ({type(payload).__name__})")
            if checksum(payload) != digest:
                raise ValueError("checksum mismatch")
            return unpack(payload)
        except Exception as exc:
            log.warning("cache entry %s is corrupted (%s): recomputing", key, exc)
            self._discard(key)
            return None

    def set(self, key: str, obj) -> bool:
        """Store obj; False (and caching disabled with one warning) on a write error."""
        if self._cache is None:
            return False
        payload = pack(obj)
        try:
            # as a file-like value: diskcache then writes it in 4 MiB chunks (a
            # bytes value it iterates as io.BytesIO, line by line: 350 000 writes
            # for a 60 MB track response, 0.2 s)
            self._cache.set(
                key, io.BytesIO(payload), read=True, tag=checksum(payload), retry=True
            )
            self._evict(keep=key)
            return True
        except Exception as exc:
            self._disable(exc)
            return False

    def _evict(self, keep: str):
        """Delete least-recently-used entries until the volume fits the limit,
        never the entry just written (`keep`) nor a held lock."""
        cache = self._cache
        while cache.volume() > self.size_limit:
            rows = cache._sql(  # diskcache has no public "oldest by access"
                "SELECT key FROM Cache WHERE key != ? AND key NOT LIKE 'lock:%'"
                " ORDER BY access_time LIMIT 1",
                (keep,),
            ).fetchall()
            if not rows:
                break
            cache.delete(rows[0][0], retry=True)

    def _discard(self, key):
        try:
            self._cache.delete(key, retry=True)
        except Exception:  # the entry may be gone already
            pass

    def get_or_compute(self, key: str, compute: Callable[[], object], behind=None):
        """(object, hit): read the entry, or compute it once across processes.

        behind: None to store a computed object before returning it; or a
        callable that runs a function later (a thread pool's submit): the
        object is then returned at once, and the entry is written, and the
        lock released, there. Until then another caller of this key waits for
        the lock and then reads the entry."""
        obj = self.get(key)
        if obj is not None:
            return obj, True
        if self._cache is None:
            return compute(), False
        try:
            locks = os.path.join(self.directory, LOCKS)
            os.makedirs(locks, exist_ok=True)
            fd = _lock(os.path.join(locks, hashlib.sha256(key.encode()).hexdigest()))
        except OSError as exc:
            self._disable(exc)
            return compute(), False
        try:
            obj = self.get(key)  # another process may have finished meanwhile
            if obj is not None:
                return obj, True
            obj = compute()
            if behind is None:
                self.set(key, obj)
            else:
                behind(self._set_and_release, key, obj, fd)
                fd = None  # the writer releases the lock
            return obj, False
        finally:
            if fd is not None:
                os.close(fd)  # releases the lock

    def _set_and_release(self, key: str, obj, fd: int) -> None:
        """Store obj under key, then release the lock fd (`get_or_compute`)."""
        try:
            self.set(key, obj)
        finally:
            os.close(fd)

    def info(self) -> dict:
        if self._cache is None:
            return {"directory": self.directory, "enabled": False}
        return {
            "directory": self.directory,
            "enabled": True,
            "entries": sum(
                1 for k in self._cache.iterkeys() if not str(k).startswith("lock:")
            ),
            "size_bytes": int(self._cache.volume()),
            "size_limit_bytes": self.size_limit,
        }

    def clear(self) -> int:
        if self._cache is None:
            return 0
        return int(self._cache.clear(retry=True))

"""Running callables on a served Bokeh document's thread, from any thread.

Bokeh calls `Document.add_next_tick_callback` thread-safe, but it is not while the
document is on hold: the call appends a `SessionCallbackAdded` event to the held
events, and the document's own thread, releasing the hold (`Document.unhold`, or
Panel's `hold`, which every change of a Panel object enters), copies that list and
then empties it. An event appended in between is lost and its callback never
runs. Panel holds the document for nearly every change, so a worker thread that
schedules its result this way now and then loses it; the session then never
shows it (measured: 12 of 40 000 calls lost with two threads against a hold and
unhold loop; in the dashboard's browser tests, about one run in three).

`SessionThread` therefore calls `add_next_tick_callback` (and
`add_timeout_callback`) only on the thread of the server's event loop, which is
the thread that holds and releases the document: from any other thread it goes
through tornado's `IOLoop.add_callback`, which is safe to call from any thread.
Unserved (a notebook, a test without a server) a callable runs at once.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable

from tornado.ioloop import IOLoop

log = logging.getLogger(__name__)


class SessionThread:
    """Schedules callables on the thread of `doc`'s session.

    Make it on that thread (while the session is created): it takes that thread's
    event loop (or `loop`). `soon(fn)` runs fn on the next tick, `later(fn,
    delay_ms)` after delay_ms milliseconds, both with the document locked and as
    Panel's current document, as Bokeh's session callbacks do.
    """

    def __init__(self, doc, loop: IOLoop | None = None):
        self.doc = doc
        self.served = doc is not None and doc.session_context is not None
        self._loop = None
        if self.served:
            self._loop = loop or IOLoop.current(instance=False)
            if self._loop is None:
                raise RuntimeError(
                    "SessionThread must be made on the thread of the server's "
                    "event loop (where the session is created), or given its loop"
                )
        self._ident = threading.get_ident()

    def soon(self, fn: Callable[[], None]) -> None:
        """Run fn on the session's thread at its next tick (now if unserved)."""
        self._schedule(fn, None)

    def later(self, fn: Callable[[], None], delay_ms: int) -> None:
        """Run fn on the session's thread in delay_ms [ms] (now if unserved)."""
        self._schedule(fn, delay_ms)

    def _schedule(self, fn, delay_ms) -> None:
        if not self.served:
            fn()
        elif threading.get_ident() == self._ident:
            self._add(fn, delay_ms)
        else:
            self._loop.add_callback(self._add, fn, delay_ms)

    def _add(self, fn, delay_ms) -> None:
        """Loop thread: hand fn to the document (a closed session drops it)."""
        try:
            if delay_ms is None:
                self.doc.add_next_tick_callback(fn)
            else:
                self.doc.add_timeout_callback(fn, int(delay_ms))
        except Exception as exc:  # the session was destroyed meanwhile
            log.debug("session callback dropped: %s", exc)

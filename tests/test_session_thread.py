"""app.web.session_thread in a real Bokeh server session (Panel's server on a free
loopback port, the session opened by a plain HTTP request).

Worker threads hand callables to the session while the session's own thread keeps
holding and releasing its document, as Panel does for nearly every change. Calling
`Document.add_next_tick_callback` from the worker threads instead loses some of
them (see the module's docstring; `race_lost_callbacks` below measures it). Through
`SessionThread` every callable must run, once, on the session's thread, and the
document must only ever be given a callback on that thread.
"""

import socket
import sys
import threading
import urllib.request

import panel as pn
import pytest
from bokeh.document import Document
from bokeh.document.events import SessionCallbackAdded

from app.web.session_thread import SessionThread

WORKERS, CALLS = 2, 3000


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def race_lost_callbacks(calls: int = 20000) -> int:
    """Callbacks lost when two threads call add_next_tick_callback directly while
    this thread holds and releases the document (Bokeh, no server): the race."""
    doc = Document()
    seen = []
    doc.on_change(lambda e: isinstance(e, SessionCallbackAdded) and seen.append(e))

    def worker():
        for _ in range(calls):
            doc.add_next_tick_callback(lambda: None)

    threads = [threading.Thread(target=worker) for _ in range(WORKERS)]
    interval = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)
    try:
        for t in threads:
            t.start()
        while any(t.is_alive() for t in threads):
            doc.hold("combine")
            doc.unhold()
    finally:
        sys.setswitchinterval(interval)
    return WORKERS * calls - len(seen)


def test_callables_from_worker_threads_all_run_on_the_session_thread():
    found = {}
    finished = threading.Event()

    def app():
        doc = pn.state.curdoc
        session = SessionThread(doc)
        loop_thread = threading.get_ident()
        ran, given = [], []
        add = doc.add_next_tick_callback

        def recording_add(fn):  # on which thread the document gets a callback
            given.append(threading.get_ident())
            return add(fn)

        doc.add_next_tick_callback = recording_add

        def churn():  # the session's thread holds and releases the document
            for _ in range(50):
                doc.hold("combine")
                doc.unhold()

        doc.add_periodic_callback(churn, 1)

        def record():
            ran.append(threading.get_ident())
            if len(ran) == WORKERS * CALLS:
                found.update(ran=list(ran), given=list(given), loop=loop_thread)
                finished.set()

        def worker():
            for _ in range(CALLS):
                session.soon(record)

        for _ in range(WORKERS):
            threading.Thread(target=worker, daemon=True).start()
        return pn.pane.Markdown("session thread test")

    port = free_port()
    server = pn.serve(
        {"/": app}, port=port, address="127.0.0.1", show=False, threaded=True
    )
    try:
        url = f"http://127.0.0.1:{port}/"
        for _ in range(100):
            try:
                urllib.request.urlopen(url, timeout=30).read()
                break
            except OSError:
                finished.wait(0.1)
        # every callable ran (a lost one would leave this waiting)
        assert finished.wait(60), "callables were lost"
    finally:
        server.stop()
    assert set(found["ran"]) == {found["loop"]}
    assert len(found["ran"]) == WORKERS * CALLS
    # the document was only ever given a callback on its own thread
    assert set(found["given"]) == {found["loop"]}
    assert len(found["given"]) == WORKERS * CALLS


def test_unserved_runs_at_once():
    out = []
    session = SessionThread(None)
    assert not session.served
    session.soon(lambda: out.append(1))
    session.later(lambda: out.append(2), 10_000)
    assert out == [1, 2]


def test_made_off_the_event_loop_is_refused():
    """Made on a thread without an event loop, it could never run a callable."""

    class ServedDocument:
        session_context = object()

    with pytest.raises(RuntimeError, match="event loop"):
        SessionThread(ServedDocument())


if __name__ == "__main__":  # the race that SessionThread avoids, measured
    print(f"lost {race_lost_callbacks()} of {WORKERS * 20000} callbacks")

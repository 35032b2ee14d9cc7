"""The served dashboard end to end: headless Chromium (Playwright driving
/usr/bin/chromium) against `python -m app.serve` started here on a free loopback
port, with its own cache directory, so every plotted value is the server's own
solve. The expected values are `SolverService().solve` of the same Case in this
process. Small domains at the dashboard resolution keep each solve near 1 s.
"""

import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from app.figures import FIGURES
from cache.service import Case, SolverService
from solver.params import Numerics, Track, Transition, Vehicle

CHROMIUM = "/usr/bin/chromium"
if not os.path.exists(CHROMIUM):
    pytest.skip(
        f"{CHROMIUM} is missing (apt-get install chromium fonts-liberation)",
        allow_module_level=True,
    )
sync_api = pytest.importorskip(
    "playwright.sync_api", reason="playwright is not installed (pip install playwright)"
)

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM_ARGS = [
    "--no-sandbox",  # root in the container
    "--headless=new",
    "--disable-gpu",
    "--disable-dev-shm-usage",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
SMALL = "x_tc=8&length=20"  # a short domain: each solve takes a fraction of a second
FIRST_TIMEOUT = 120.0  # s: the server's first solve may load (or compile) numba
TIMEOUT = 60.0
Q0 = 80e3
LOGS = []  # the server's log file, shown when a test fails

READY = """() => {
  const doc = window.Bokeh && Bokeh.documents[0];
  const src = doc && doc.get_model_by_name('src_history');
  return Boolean(src && src.data.Q && src.data.Q.length > 0);
}"""
HISTORY = """() => {
  const doc = window.Bokeh && Bokeh.documents[0];
  const src = doc && doc.get_model_by_name('src_history');
  if (!src) return {x: [], Q: []};
  return {x: Array.from(src.data.x), Q: Array.from(src.data.Q)};
}"""


def case(p=5.0, direction="soft-to-stiff", x_tc=8.0, M=750.0, length=20.0, lt=0.1):
    """The dashboard's case built directly from the solver's dataclasses."""
    return Case(
        Track(),
        Transition(p=p, lt=lt, direction=direction, x_tc=x_tc),
        Vehicle(v_ratio=0.9, M=M),
        Numerics(dx=0.1, f_max=2000.0, length=length),
    )


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def server():
    """`python -m app.serve` in its own process group, polled on /liveness.

    Its cache and log live in a directory of their own, outside pytest's
    numbered temporary directories (which a concurrent pytest run on the same
    machine may prune while this server still uses them).
    """
    port = free_port()
    home = Path(tempfile.mkdtemp(prefix="transzone-browser-"))
    env = dict(os.environ)
    env["TRANSZONE_CACHE_DIR"] = str(home / "cache")
    log_path = home / "server.log"
    log = open(log_path, "w")  # closed at teardown
    proc = subprocess.Popen(
        [sys.executable, "-m", "app.serve", "--address", "127.0.0.1"]
        + ["--port", str(port)],
        cwd=ROOT,
        env=env,
        stdout=log,
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )
    url = f"http://127.0.0.1:{port}"
    LOGS.append(log_path)
    try:
        deadline = time.monotonic() + 60.0
        while True:
            if proc.poll() is not None:
                pytest.fail(f"the server exited: {log_path.read_text()}")
            try:
                with urllib.request.urlopen(f"{url}/liveness", timeout=2) as r:
                    if r.status == 200:
                        break
            except (urllib.error.URLError, ConnectionError, TimeoutError):
                pass
            if time.monotonic() > deadline:
                pytest.fail(f"no /liveness after 60 s: {log_path.read_text()}")
            time.sleep(0.2)
        yield url
    finally:
        try:
            os.killpg(proc.pid, signal.SIGTERM)
            proc.wait(10)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(10)
        except ProcessLookupError:
            pass
        log.close()
        shutil.rmtree(home, ignore_errors=True)


@pytest.fixture(scope="module")
def browser():
    with sync_api.sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        yield b
        b.close()


class Session:
    """One browser context on the dashboard, collecting console errors."""

    def __init__(self, browser, url):
        self.context = browser.new_context(viewport={"width": 1500, "height": 1000})
        self.page = self.context.new_page()
        self.errors = []
        self.console = []  # every message, shown when a test fails
        self.page.on("console", self._on_console)
        self.page.on("pageerror", lambda e: self.errors.append(str(e)))
        self.page.on("crash", lambda _: self.errors.append("the page crashed"))
        self.page.on("requestfailed", lambda r: self.errors.append(f"failed: {r.url}"))
        self.page.goto(url)

    def _on_console(self, message):
        self.console.append(f"{message.type}: {message.text}")
        if message.type == "error":
            self.errors.append(message.text)

    def history(self) -> dict:
        return self.page.evaluate(HISTORY)

    def wait_ready(self, timeout=FIRST_TIMEOUT):
        try:
            self.page.wait_for_function(READY, timeout=timeout * 1e3)
        except sync_api.TimeoutError:
            self.fail(f"no plotted data after {timeout:g} s")

    def fail(self, what: str):
        """Fail with what the page and the server said."""
        tail = LOGS[-1].read_text()[-3000:] if LOGS else ""
        pytest.fail(
            f"{what} ({self.query()}); console:\n"
            + "\n".join(self.console[-20:])
            + f"\nserver log:\n{tail}"
        )

    def wait_for(self, expected, timeout=TIMEOUT) -> dict:
        """Poll the plotted contact force until it equals expected.Q."""
        deadline = time.monotonic() + timeout
        data = {}
        while time.monotonic() < deadline:
            data = self.history()
            q = np.asarray(data["Q"])
            if q.shape == expected.Q.shape and np.allclose(
                q, expected.Q, rtol=0, atol=1e-6 * Q0
            ):
                return data
            time.sleep(0.2)
        n = len(data.get("Q", []))
        self.fail(f"the plotted Q ({n} values) never matched the expected solve")

    def query(self) -> str:
        return self.page.evaluate("() => window.location.search")

    def close(self):
        self.context.close()


def test_page_loads_without_console_errors(server, browser):
    s = Session(browser, server + "/")
    try:
        s.wait_ready()
        data = s.wait_for(SolverService().solve(case(x_tc=19.0, length=None)))
        assert data["x"][0] == 0.0
        page = s.page
        for text in ("Paper cases", "Derived quantities", "Key figures"):
            assert page.get_by_text(text).first.is_visible(), text
        figures = page.evaluate(
            "names => names.map(n => Bokeh.documents[0].get_model_by_name(n) !== null)",
            list(FIGURES),
        )
        assert all(figures)
        assert page.locator("canvas").count() >= len(FIGURES)
        assert page.get_by_text("415.2 / 620.9 m/s").is_visible()  # c_ph,min
        assert page.get_by_text("2.665").first.is_visible()  # Q_max / Q0 of Fig. 6
        assert s.errors == []
    finally:
        s.close()


def test_slider_and_typed_value_change_the_contact_force(server, browser):
    service = SolverService()
    s = Session(browser, f"{server}/?{SMALL}")
    try:
        s.wait_ready()
        s.wait_for(service.solve(case()))
        handle = s.page.locator(".tz-p .noUi-handle")
        handle.focus()
        handle.press("ArrowRight")  # one step: p 5.0 -> 5.1, solved on release
        data = s.wait_for(service.solve(case(p=5.1)))
        assert "p=5.1" in s.query()
        box = s.page.locator(".tz-M input")
        box.fill("500")
        box.press("Enter")
        new = s.wait_for(service.solve(case(p=5.1, M=500.0)))
        assert new["Q"] != data["Q"]
        assert "M=500" in s.query()
        assert s.errors == []
    finally:
        s.close()


def test_preset_loads(server, browser):
    s = Session(browser, f"{server}/?{SMALL}")
    try:
        s.wait_ready()
        s.page.get_by_role("button", name="Fig. 6 stiff-to-soft").click()
        expected = SolverService().solve(
            case(direction="stiff-to-soft", x_tc=11.0, length=None)
        )
        s.wait_for(expected)
        query = s.query()
        for part in ("direction=stiff-to-soft", "x_tc=11.0", "length=auto"):
            assert part in query
        if expected.status != "ok":  # the banner names the status
            banner = s.page.get_by_text(f"Status '{expected.status}'")
            banner.wait_for(timeout=TIMEOUT * 1e3)
        assert s.errors == []
    finally:
        s.close()


def test_concurrent_sessions_each_see_their_own_results(server, browser):
    cases = {p: case(p=p) for p in (2.0, 3.0, 4.0, 6.0, 8.0)}
    sessions = {p: Session(browser, f"{server}/?p={p}&{SMALL}") for p in cases}
    try:
        service = SolverService()
        expected = {p: service.solve(c) for p, c in cases.items()}
        peaks = set()
        for p, s in sessions.items():
            data = s.wait_for(expected[p])
            peaks.add(round(max(data["Q"]) / Q0, 6))
            assert f"p={p}" in s.query()
        assert len(peaks) == len(cases)  # five different results
        for s in sessions.values():
            assert s.errors == []
    finally:
        for s in sessions.values():
            s.close()

"""The served dashboard end to end: headless Chromium (Playwright driving
/usr/bin/chromium) against `python -m app.web.server` started here on a free loopback
port, with its own cache directory, so every plotted value is the server's own
solve. The expected values are `SolverService().solve` of the same Case in this
process. Small domains at the dashboard resolution keep each solve near 1 s.
"""

import contextlib
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.parse
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from conftest import CHROMIUM, HAVE_CHROMIUM

from app.figures.run import FIGURES, frame_times
from cache.service import Case, SolverService
from app.web.server import free_port, wait_live
from solver.params import Numerics, Track, Transition, Vehicle

if not HAVE_CHROMIUM:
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
# The dashboard's default is the paper's resolution (dx 0.05 m, 8 kHz); most tests
# ask for a short domain at the draft resolution in their URL, so that each solve
# takes a fraction of a second.
PAPER = {"dx": 0.05, "f_max": 8000.0}
DRAFT = {"dx": 0.1, "f_max": 2000.0}
SMALL = "x_tc=8&length=20&dx=0.1&f_max=2000"
FIRST_TIMEOUT = 120.0  # s: the server's first solve may load (or compile) numba
TIMEOUT = 60.0
Q0 = 80e3
LOGS = []  # the server's log file, shown when a test fails

READY = """() => {
  const doc = window.Bokeh && Bokeh.documents[0];
  const src = doc && doc.get_model_by_name('src_history');
  return Boolean(src && src.data.Q && src.data.Q.length > 0);
}"""
FIGURES_SHOWN = """names => names.every(n => {
  const doc = Bokeh.documents[0];
  const fig = doc.get_model_by_name(n);
  return fig !== null && Bokeh.index.find_one(fig) !== null;
})"""
HISTORY = """() => {
  const doc = window.Bokeh && Bokeh.documents[0];
  const src = doc && doc.get_model_by_name('src_history');
  if (!src) return {x: [], Q: []};
  return {x: Array.from(src.data.x), Q: Array.from(src.data.Q)};
}"""


def case(
    p=5.0,
    direction="soft-to-stiff",
    x_tc=8.0,
    M=750.0,
    length=20.0,
    lt=0.1,
    resolution=DRAFT,
):
    """The dashboard's case built directly from the solver's dataclasses."""
    return Case(
        Track(),
        Transition(p=p, lt=lt, direction=direction, x_tc=x_tc),
        Vehicle(v_ratio=0.9, M=M),
        Numerics(length=length, **resolution),
    )


@contextlib.contextmanager
def running_server(*options, command=("-m", "app.web.server")):
    """`python -m app.web.server` (or `python <command>`) in its own process group on a
    free loopback port, polled on /liveness; yields (url, log path).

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
        [sys.executable, *command, "--address", "127.0.0.1"]
        + ["--port", str(port), *options],
        cwd=ROOT,
        env=env,
        stdout=log,
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )
    url = f"http://127.0.0.1:{port}"
    LOGS.append(log_path)
    try:
        try:
            wait_live(url, proc, 60.0)
        except RuntimeError as exc:
            pytest.fail(f"{exc}: {log_path.read_text()}")
        yield url, log_path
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
        LOGS.remove(log_path)
        shutil.rmtree(home, ignore_errors=True)


@pytest.fixture(scope="module")
def server():
    """The dashboard served with callbacks on the event loop (the default)."""
    with running_server() as (url, _):
        yield url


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
        self.warnings = []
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
        elif message.type == "warning":
            self.warnings.append(message.text)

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

    def wait_js(self, predicate: str, what: str, timeout=TIMEOUT):
        """Wait until the JS predicate holds, else fail with the logs."""
        try:
            self.page.wait_for_function(predicate, timeout=timeout * 1e3)
        except sync_api.TimeoutError:
            self.fail(f"{what} after {timeout:g} s")

    def assert_clean(self, warnings=False):
        """No console errors (and no warnings if asked), else fail with them."""
        if self.errors or (warnings and self.warnings):
            self.fail(f"console errors {self.errors}, warnings {self.warnings}")

    def query(self) -> str:
        return self.page.evaluate("() => window.location.search")

    def close(self):
        self.context.close()


def test_page_loads_without_console_errors(server, browser):
    s = Session(browser, server + "/")
    try:
        s.wait_ready()
        # the default page: Fig. 6 at the paper's resolution
        expected = SolverService().solve(case(x_tc=19.0, length=None, resolution=PAPER))
        data = s.wait_for(expected)
        assert data["x"][0] == 0.0
        page = s.page
        for text in ("Paper cases", "Derived quantities", "Key figures"):
            assert page.get_by_text(text).first.is_visible(), text
        # every figure is drawn once it has data (the track's with the result)
        # (the sprung masses' accelerations only for a sprung vehicle)
        shown = [n for n in FIGURES if n != "fig_vehicle"]
        page.wait_for_function(FIGURES_SHOWN, arg=shown, timeout=TIMEOUT * 1e3)
        assert page.locator("canvas").count() >= len(shown)
        assert page.get_by_text("415.2 / 620.9 m/s").is_visible()  # c_ph,min
        q_max = f"{expected.summary['q_max_ratio']:.3f}"
        # the converged FE peer's Fig. 6 (README, "Performance"): 2.6584, and
        # transzone at the paper's resolution is within 0.2 % of it
        assert float(q_max) == pytest.approx(2.6584, rel=2e-3)
        assert page.get_by_text(q_max).first.is_visible()
        s.assert_clean()
        # no empty figure is drawn: BokehJS would warn about its ranges
        assert s.warnings == []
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
        # a typed value outside the slider is refused, visibly, and not solved
        box = s.page.locator(".tz-p input")
        box.fill("50")
        box.press("Enter")
        refused = s.page.get_by_text("p = 50 is outside the slider's range [1, 20]")
        refused.wait_for(timeout=TIMEOUT * 1e3)
        sync_api.expect(box).to_have_value("5.1", timeout=TIMEOUT * 1e3)
        assert "p=5.1" in s.query()
        s.wait_for(service.solve(case(p=5.1, M=500.0)))
        s.assert_clean()
    finally:
        s.close()


def test_shared_link_loads_exactly_its_case(server, browser):
    """A link with 'auto' values and a bad value: the case it names is solved
    (x_tc placed automatically), the bad value is named and refused alone."""
    link = "p=7.5&x_tc=auto&direction=stiff-to-soft&length=20&M=900&zeta=x"
    s = Session(browser, f"{server}/?{link}")
    try:
        s.wait_ready()
        s.wait_for(
            SolverService().solve(
                case(
                    p=7.5,
                    direction="stiff-to-soft",
                    x_tc=None,
                    M=900.0,
                    resolution=PAPER,
                )
            )
        )
        query = s.query()
        for part in ("p=7.5", "x_tc=auto", "direction=stiff-to-soft", "M=900.0"):
            assert part in query, query
        s.page.get_by_text("= 'x' is not valid; kept 0.25").wait_for(
            timeout=TIMEOUT * 1e3
        )
        s.assert_clean()
    finally:
        s.close()


OFFLINE_SESSIONS = 4  # a class opening the page at once


@pytest.mark.parametrize("options", [(), ("--num-threads", "4")], ids=["loop", "pool"])
def test_every_resource_comes_from_the_server(browser, options):
    """Sessions opened at once (a class), on a fresh server as the container
    runs it (a thread pool) and as the default: every request of every page goes
    to the transzone server itself, none to a CDN (holoviz/panel#7073).

    (Session 13, Panel 1.9.6: with `_serve_resources_locally` taken out, ten
    sessions at once made no foreign request either, so the race it guards
    against does not show on that Panel at any count; four sessions keep the
    check of every page's requests at a third of ten's cost, ~25 s.)"""
    with running_server(*options) as (url, _):
        _class_opens_the_page(browser, url)


def _class_opens_the_page(browser, server):
    host = urllib.parse.urlsplit(server).netloc
    foreign: list[str] = []
    requests: list[str] = []

    def record(request):
        requests.append(request.url)
        parts = urllib.parse.urlsplit(request.url)
        if parts.scheme in ("http", "https", "ws", "wss") and parts.netloc != host:
            foreign.append(request.url)

    contexts = [browser.new_context() for _ in range(OFFLINE_SESSIONS)]
    try:
        pages = []
        for context in contexts:
            page = context.new_page()
            page.on("request", record)
            page.goto(f"{server}/?{SMALL}", wait_until="commit")
            pages.append(page)
        for page in pages:
            page.wait_for_function(READY, timeout=FIRST_TIMEOUT * 1e3)
            page.wait_for_load_state("networkidle")
    finally:
        for context in contexts:
            context.close()
    assert any(url.endswith(".css") or ".css?" in url for url in requests)
    assert foreign == [], f"{len(foreign)} requests off the server: {foreign[:10]}"


def test_preset_loads(server, browser):
    s = Session(browser, f"{server}/?{SMALL}")
    try:
        s.wait_ready()
        s.page.get_by_role("button", name="Fig. 6 stiff-to-soft").click()
        expected = SolverService().solve(
            case(direction="stiff-to-soft", x_tc=11.0, length=None, resolution=PAPER)
        )
        s.wait_for(expected)
        query = s.query()
        for part in ("direction=stiff-to-soft", "x_tc=11.0", "length=auto"):
            assert part in query
        if expected.status != "ok":  # the banner names the status
            banner = s.page.get_by_text(f"Status '{expected.status}'")
            banner.wait_for(timeout=TIMEOUT * 1e3)
        s.assert_clean()
    finally:
        s.close()


def test_concurrent_sessions_each_see_their_own_results(server, browser):
    cases = {p: case(p=p) for p in (2.0, 4.0, 8.0)}
    sessions = {p: Session(browser, f"{server}/?p={p}&{SMALL}") for p in cases}
    try:
        service = SolverService()
        expected = {p: service.solve(c) for p, c in cases.items()}
        peaks = set()
        for p, s in sessions.items():
            data = s.wait_for(expected[p])
            peaks.add(round(max(data["Q"]) / Q0, 6))
            assert f"p={p}" in s.query()
        assert len(peaks) == len(cases)  # three different results
        for s in sessions.values():
            s.assert_clean()
    finally:
        for s in sessions.values():
            s.close()


RECORD = """() => {
  // every change of the plotted histories, in order: replaced or streamed
  const src = Bokeh.documents[0].get_model_by_name('src_history');
  window.__hist = [];
  const note = how => window.__hist.push(
    {how, n: src.data.t.length, Q: Array.from(src.data.Q), ms: performance.now()});
  src.properties.data.change.connect(() => note('data'));
  src.streaming.connect(() => note('stream'));
  window.__t0 = performance.now();
}"""


def test_streamed_histories_arrive_before_the_result(server, browser):
    """A new wheel mass on a known track runs the march only: its histories are
    streamed, and what was streamed is what the result then shows. (The march
    takes milliseconds: when it ends before the session thread draws the first
    block, that one push already holds the whole history and the result, equal
    to it, changes nothing; so one record is allowed, and every record must be a
    prefix of the solver's Q.)"""
    service = SolverService()
    s = Session(browser, f"{server}/?{SMALL}")
    try:
        s.wait_ready()
        s.wait_for(service.solve(case()))
        s.page.evaluate(RECORD)
        box = s.page.locator(".tz-M input")
        box.fill("640")
        box.press("Enter")
        expected = service.solve(case(M=640.0))
        s.wait_for(expected)
        s.page.wait_for_timeout(300)  # the animation's updates come after
        records = s.page.evaluate("() => window.__hist")
        assert len(records) >= 1, records  # streamed push(es), then the result
        tol = 1e-6 * Q0
        for r in records:  # every push is a prefix of the solver's Q
            n = r["n"]
            assert 0 < n <= len(expected.Q)
            np.testing.assert_allclose(r["Q"], expected.Q[:n], rtol=0, atol=tol)
        assert records[-1]["n"] == len(expected.Q)
        # the status line (its text is inside the pane's shadow root)
        stage = s.page.locator(".tz-stage div").last
        sync_api.expect(stage).to_contain_text("done in", timeout=TIMEOUT * 1e3)
        # a new wheel on the known track: the march ran, the track was read
        assert stage.inner_text().endswith("(track from the cache)"), stage.inner_text()
        s.assert_clean()
    finally:
        s.close()


FRAME = """() => {
  const doc = Bokeh.documents[0];
  const field = doc.get_model_by_name('src_frame');
  const wheel = doc.get_model_by_name('src_frame_wheel');
  const fig = doc.get_model_by_name('fig_deflection');
  return {w: Array.from(field.data.w_mm || []), x: Array.from(wheel.data.x || []),
          title: fig.title.text};
}"""
FRAMES_READY = """() => {
  const src = Bokeh.documents[0].get_model_by_name('src_frames');
  return Boolean(src && src.data.w0 && src.data.w0.length > 0);
}"""
ABSCISSA = """() => {
  const fig = Bokeh.documents[0].get_model_by_name('fig_force');
  const line = fig.renderers.find(r => r.glyph.y && r.glyph.y.field === 'Q_ratio');
  return {x: line.glyph.x.field, label: fig.below[0].axis_label,
          end: fig.x_range.end};
}"""


def test_animation_scrubber_and_time_axis(server, browser):
    """The player's scrubber shows the solver's snapshot w(x, t) with the wheel
    at x = v t; play moves it; the history plots switch to time and back."""
    service = SolverService()
    s = Session(browser, f"{server}/?{SMALL}")
    try:
        s.wait_ready()
        page = s.page
        s.wait_js(FRAMES_READY, "no frames of the animation")
        res = service.solve(case())
        times = frame_times(res)
        _, t_used, w = res.field(times)
        w_mm = 1e3 * w
        tol = 1e-6 * np.abs(w_mm).max()  # the same field solve on both sides
        v = res.summary["v"]

        def frame(k):
            """Wait until frame k is shown; its data."""
            deadline = time.monotonic() + TIMEOUT
            while time.monotonic() < deadline:
                got = page.evaluate(FRAME)
                if len(got["w"]) == w.shape[1] and np.allclose(
                    got["w"], w_mm[k], rtol=0, atol=tol
                ):
                    return got
                time.sleep(0.1)
            s.fail(f"frame {k} of the solver's snapshots was never shown")

        start = int(np.argmin(np.abs(v * t_used - 8.0)))  # at the transition
        frame(start)
        slider = page.locator(".tz-player input[type=range]")
        slider.focus()
        for _ in range(3):
            slider.press("ArrowRight")
        got = frame(start + 3)
        assert got["x"] == [pytest.approx(v * t_used[start + 3], rel=1e-12)]
        assert f"{1e3 * t_used[start + 3]:.2f} ms" in got["title"]
        slider.press("Home")
        frame(0)
        page.locator(".tz-player button.play").click()
        page.wait_for_function(
            "() => Bokeh.documents[0].get_model_by_name('src_frame_wheel')"
            ".data.x[0] > 1.0",
            timeout=TIMEOUT * 1e3,
        )
        page.locator(".tz-player button.pause").click()
        page.wait_for_timeout(500)
        paused = page.evaluate(FRAME)
        page.wait_for_timeout(600)  # 4 frame intervals: nothing moves
        assert page.evaluate(FRAME)["x"] == paused["x"]
        k = int(np.argmin(np.abs(v * t_used - paused["x"][0])))
        np.testing.assert_allclose(paused["w"], w_mm[k], rtol=0, atol=tol)

        assert page.evaluate(ABSCISSA)["x"] == "x"
        page.locator(".tz-abscissa").get_by_text("time t [s]").click()
        page.wait_for_function(
            "() => Bokeh.documents[0].get_model_by_name('fig_force')"
            ".below[0].axis_label.startsWith('time')",
            timeout=TIMEOUT * 1e3,
        )
        page.wait_for_timeout(300)
        axis = page.evaluate(ABSCISSA)
        assert axis["x"] == "t" and axis["label"] == "time t = x / v [s]"
        # seconds now: the histories and the stiffness profile (to L), padded 2 %
        span = max(res.t[-1], res.summary["length"] / v)
        assert axis["end"] == pytest.approx(1.02 * span, rel=0.02)
        page.locator(".tz-abscissa").get_by_text("position x [m]").click()
        page.wait_for_function(
            "() => Bokeh.documents[0].get_model_by_name('fig_force')"
            ".below[0].axis_label.startsWith('wheel position')",
            timeout=TIMEOUT * 1e3,
        )
        s.assert_clean(warnings=True)
    finally:
        s.close()


HEATMAP = """() => {
  const src = Bokeh.documents[0].get_model_by_name('src_sweep_heatmap');
  if (!src) return null;
  return {x: Array.from(src.data.x), y: Array.from(src.data.y),
          value: Array.from(src.data.value), status: Array.from(src.data.status),
          patches: window.__patches || 0};
}"""
COUNT_PATCHES = """() => {
  const src = Bokeh.documents[0].get_model_by_name('src_sweep_heatmap');
  window.__patches = 0;
  src.patching.connect(() => { window.__patches += 1; });
}"""
CELL_XY = """([x, y]) => {
  // the page coordinates of the heatmap's point (x, y)
  const fig = Bokeh.documents[0].get_model_by_name('fig_sweep_heatmap');
  const view = Bokeh.index.find_one(fig);
  const box = view.canvas_view.el.getBoundingClientRect();
  return [box.left + view.frame.x_scale.compute(x),
          box.top + view.frame.y_scale.compute(y)];
}"""


def test_small_sweep_fills_its_heatmap_and_a_click_loads_the_case(server, browser):
    service = SolverService()
    s = Session(browser, f"{server}/?{SMALL}")
    try:
        s.wait_ready()
        page = s.page
        page.locator(".bk-tab", has_text="Sweeps").click()

        def enter(cls, value):
            box = page.locator(f".{cls} input")
            box.fill(value)
            box.press("Enter")

        def value_of(cls, expected):
            """Wait until the input shows `expected` (set by the server)."""
            box = page.locator(f".{cls} input")
            deadline = time.monotonic() + TIMEOUT
            while box.input_value() != expected:
                if time.monotonic() > deadline:
                    s.fail(f"{cls} shows {box.input_value()!r}, not {expected!r}")
                time.sleep(0.1)

        # a new axis brings its own range (from the server)
        page.locator(".tz-sweep-x-axis select").select_option(label="wheel mass M [kg]")
        value_of("tz-sweep-x-start", "300")
        page.locator(".tz-sweep-y-axis select").select_option(
            label="stiffness ratio p [-]"
        )
        value_of("tz-sweep-y-start", "2")
        for cls, value in (
            ("tz-sweep-x-start", "500"),
            ("tz-sweep-x-end", "1000"),
            ("tz-sweep-x-n", "2"),
            ("tz-sweep-y-start", "3"),
            ("tz-sweep-y-end", "5"),
            ("tz-sweep-y-n", "2"),
        ):
            enter(cls, value)
            value_of(cls, value)
        page.get_by_role("button", name="Run the sweep").click()
        page.wait_for_function(
            "() => Bokeh.documents[0].get_model_by_name('src_sweep_heatmap') !== null",
            timeout=TIMEOUT * 1e3,
        )
        page.evaluate(COUNT_PATCHES)
        deadline = time.monotonic() + TIMEOUT
        while True:
            heat = page.evaluate(HEATMAP)
            if heat and "pending" not in heat["status"]:
                break
            if time.monotonic() > deadline:
                s.fail(f"the heatmap never filled: {heat}")
            time.sleep(0.2)
        assert heat["patches"] >= 1  # filled by patches, not replaced
        cells = list(zip(heat["y"], heat["x"], strict=True))
        assert cells == [(3.0, 500.0), (3.0, 1000.0), (5.0, 500.0), (5.0, 1000.0)]
        for k, (p, M) in enumerate(cells):
            expected = service.solve(case(p=p, M=M)).summary["q_max_ratio"]
            assert heat["value"][k] == pytest.approx(expected, rel=1e-9)
        assert page.get_by_text("done: 4 / 4 cells").is_visible()
        # a click on the cell p = 3, M = 1000 loads it into the time histories
        px, py = page.evaluate(CELL_XY, [1000.0, 3.0])
        page.mouse.click(px, py)
        s.wait_for(service.solve(case(p=3.0, M=1000.0)))
        query = s.query()  # the URL follows
        assert "p=3.0" in query and "M=1000.0" in query
        assert page.get_by_text("Contact force").first.is_visible()
        s.assert_clean()
    finally:
        s.close()


def test_thread_pool_server(browser):
    """Under --num-threads Panel runs the handlers on a thread pool, where a
    Bokeh model must not be changed: slider, time axis, sweep and its lines."""
    with running_server("--num-threads", "2") as (url, log_path):
        service = SolverService()
        s = Session(browser, f"{url}/?{SMALL}")
        try:
            s.wait_ready()
            page = s.page
            handle = page.locator(".tz-p .noUi-handle")
            handle.focus()
            handle.press("ArrowLeft")  # p 5.0 -> 4.9
            s.wait_for(service.solve(case(p=4.9)))
            page.locator(".tz-abscissa").get_by_text("time t [s]").click()
            page.wait_for_function(
                "() => Bokeh.documents[0].get_model_by_name('fig_force')"
                ".below[0].axis_label.startsWith('time')",
                timeout=TIMEOUT * 1e3,
            )
            page.locator(".bk-tab", has_text="Sweeps").click()
            for cls in ("tz-sweep-x-n", "tz-sweep-y-n"):
                box = page.locator(f".{cls} input")
                box.fill("2")
                box.press("Enter")
            page.wait_for_timeout(500)
            page.get_by_role("button", name="Run the sweep").click()
            page.get_by_text("done: 4 / 4 cells").wait_for(timeout=TIMEOUT * 1e3)
            page.locator(".tz-sweep-view").get_by_text("line plots").click()
            page.wait_for_function(
                "() => { const s = Bokeh.documents[0]"
                ".get_model_by_name('src_sweep_lines'); return s !== null"
                " && s.data.label.length === 2; }",
                timeout=TIMEOUT * 1e3,
            )
            # the lines of Q_max/Q0 against l_t (p 4.9), one per speed
            lines = page.evaluate(
                "() => { const d = Bokeh.documents[0]"
                ".get_model_by_name('src_sweep_lines').data;"
                " const arr = a => Array.from(a);"
                " return {xs: d.xs.map(arr), ys: d.ys.map(arr)}; }"
            )
            for i, v in enumerate((0.5, 1.1)):
                for j, lt in enumerate((0.1, 10.0)):
                    c = case(p=4.9, lt=lt)
                    c = Case(c.track, c.transition, Vehicle(v_ratio=v), c.numerics)
                    expected = service.solve(c).summary["q_max_ratio"]
                    assert lines["xs"][i][j] == pytest.approx(lt)
                    assert lines["ys"][i][j] == pytest.approx(expected, rel=1e-9)
            s.assert_clean()
            text = log_path.read_text()
            assert "Traceback" not in text, text[-3000:]
        finally:
            s.close()


def test_panel_serve_on_the_app_module(browser):
    """`panel serve app/web/dashboard.py` serves the same dashboard at /dashboard."""
    command = ("-m", "panel", "serve", "app/web/dashboard.py", "--liveness")
    with running_server(command=command) as (url, _):
        s = Session(browser, f"{url}/dashboard?p=3.0&{SMALL}")
        try:
            s.wait_ready()
            s.wait_for(SolverService().solve(case(p=3.0)))
            assert "p=3.0" in s.query()
            s.assert_clean()
        finally:
            s.close()


BODY = """() => {
  const doc = Bokeh.documents[0];
  const src = doc.get_model_by_name('src_history');
  const fig = doc.get_model_by_name('fig_vehicle');
  const a = src ? Array.from(src.data.a_body || []) : [];
  return {visible: fig.visible, a_body: a, n: a.filter(Number.isFinite).length};
}"""


def test_vehicle_selector_shows_the_coach_and_its_body(server, browser):
    """Choosing 'coach' in the sidebar solves the preset: the plotted contact
    force is the direct solve's, the sprung masses' figure appears with the car
    body's acceleration of that solve (1e-9 m/s^2), and back to 'one-mass' it
    hides again."""
    from dataclasses import replace

    from solver.presets import PRESETS

    s = Session(browser, f"{server}/?{SMALL}")
    try:
        s.wait_ready()
        assert not s.page.evaluate(BODY)["visible"]
        s.page.locator(".tz-vehicle select").select_option("coach")
        base = case()
        coach = replace(PRESETS["coach"].vehicle, v_ratio=base.vehicle.v_ratio)
        expected = SolverService().solve(replace(base, vehicle=coach))
        s.wait_for(expected)
        s.wait_js(
            "() => { const f = Bokeh.documents[0].get_model_by_name('fig_vehicle');"
            " return f.visible; }",
            "the sprung masses' figure never appeared",
        )
        body = s.page.evaluate(BODY)
        assert body["n"] == len(expected.t)
        assert np.allclose(
            body["a_body"], expected.sprung["body"][1], rtol=0, atol=1e-9
        )
        assert "m_body=6250" in s.query()  # the fields are in the URL
        s.page.locator(".tz-vehicle select").select_option("one-mass")
        s.wait_for(SolverService().solve(base))
        s.wait_js(
            "() => !Bokeh.documents[0].get_model_by_name('fig_vehicle').visible",
            "the sprung masses' figure stayed on for the one-mass oscillator",
        )
        s.assert_clean()
    finally:
        s.close()


def test_a_bogies_animation_carries_both_wheels(server, browser):
    """'coach-bogie' in Chromium: the animation's frames are the solver's field
    under both wheels (the same field solve, 1e-6 of its peak), and stepping
    the player (FRAME_JS in the browser) puts a wheel marker at each wheel,
    the trailing one the wheelbase behind, on the beam at its displacement u
    and on the stiffness profile."""
    from dataclasses import replace

    from solver.presets import PRESETS

    s = Session(browser, f"{server}/?{SMALL}")
    try:
        s.wait_ready()
        s.page.locator(".tz-vehicle select").select_option("coach-bogie")
        base = case()
        bogie = replace(PRESETS["coach-bogie"].vehicle, v_ratio=base.vehicle.v_ratio)
        res = SolverService().solve(replace(base, vehicle=bogie))
        s.wait_for(res)
        times = frame_times(res)
        _, t_used, w = res.field(times)
        w_mm = 1e3 * w
        tol = 1e-6 * np.abs(w_mm).max()
        s.wait_js(
            "() => { const d = Bokeh.documents[0].get_model_by_name("
            "'src_frame_times').data; return d.x_2 !== undefined && "
            f"d.x_2.length === {len(times)}; }}",
            "the bogie's frames never arrived",
        )
        slider = s.page.locator(".tz-player input[type=range]")
        slider.focus()
        slider.press("Home")
        for _ in range(12):
            slider.press("ArrowRight")
        v, k = res.summary["v"], 12
        deadline = time.monotonic() + TIMEOUT
        got = None
        while time.monotonic() < deadline:
            got = s.page.evaluate(WHEELS)
            if len(got["w"]) == w.shape[1] and np.allclose(
                got["w"], w_mm[k], rtol=0, atol=tol
            ):
                break
            time.sleep(0.1)
        else:
            s.fail(f"frame {k} of the bogie's snapshots was never shown: {got}")
        x_lead = v * t_used[k]
        assert got["x"] == [pytest.approx(x_lead), pytest.approx(x_lead - 2.5)]
        u = [res.u, res.wheels[0]["u"]]
        for i in range(2):
            assert got["u"][i] == pytest.approx(1e3 * np.interp(t_used[k], res.t, u[i]))
        assert got["x_k"] == got["x"]
        s.assert_clean()
    finally:
        s.close()


WHEELS = """() => {
  const doc = Bokeh.documents[0];
  const wheel = doc.get_model_by_name('src_frame_wheel').data;
  const on_k = doc.get_model_by_name('src_wheel').data;
  return {w: Array.from(doc.get_model_by_name('src_frame').data.w_mm || []),
          x: Array.from(wheel.x || []), u: Array.from(wheel.u_mm || []),
          x_k: Array.from(on_k.x || [])};
}"""


STIFFNESS = """() => {
  const src = Bokeh.documents[0].get_model_by_name('src_stiffness');
  const tr = Bokeh.documents[0].get_model_by_name('src_transition');
  return {x: Array.from(src.data.x), k: Array.from(src.data.k),
          centres: Array.from(tr.data.x_tc)};
}"""


def test_track_picker_bridge_and_an_uploaded_profile(server, browser, tmp_path):
    """The sidebar's track picker in Chromium: 'bridge' solves the 20 m
    structure (the plotted Q is the direct solve's, both changes drawn); a
    measured profile uploaded through the file input is named and solved (the
    plotted Q and k(x) are the direct solve's of that profile); a bad file is
    named by its row and column and nothing is solved."""
    from dataclasses import replace

    from app.web.state import TRACKS

    s = Session(browser, f"{server}/?x_tc=8&length=40&dx=0.1&f_max=2000")
    try:
        s.wait_ready()
        s.page.locator(".tz-track select").select_option(label=TRACKS["bridge"])
        base = case(length=40.0)
        bridge = replace(
            base, transition=replace(base.transition, structure_length=20.0)
        )
        s.wait_for(SolverService().solve(bridge))
        k = s.page.evaluate(STIFFNESS)
        assert k["centres"] == pytest.approx([8.0, 28.0], abs=1e-9)
        assert "structure_length=20" in s.query()
        s.page.locator(".tz-track select").select_option(label=TRACKS["profile"])
        bad = tmp_path / "bad.csv"
        bad.write_text("x,k\n0,8e7\n1,-3\n")
        s.page.locator(".tz-profile-upload input[type=file]").set_input_files(str(bad))
        # the status pane's text is inside its shadow root
        status = s.page.locator(".tz-profile-status div").last
        sync_api.expect(status).to_contain_text(
            "bad.csv', row 3, column", timeout=TIMEOUT * 1e3
        )
        good = tmp_path / "culvert.csv"
        good.write_text("x,k\n700,8.333e7\n701,3e8\n705,3e8\n706,8.333e7\n")
        s.page.locator(".tz-profile-upload input[type=file]").set_input_files(str(good))
        prof = ((700.0, 701.0, 705.0, 706.0), (8.333e7, 3e8, 3e8, 8.333e7))
        expected = SolverService().solve(
            replace(base, transition=replace(base.transition, profile=prof))
        )
        s.wait_for(expected)
        k = s.page.evaluate(STIFFNESS)
        assert np.interp(11.0, k["x"], k["k"]) == pytest.approx(3e8, rel=1e-12)
        sync_api.expect(status).to_contain_text("culvert.csv: 4 samples")
        s.assert_clean()
    finally:
        s.close()

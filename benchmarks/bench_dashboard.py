"""Dashboard latencies in a real browser: prints figures, asserts nothing.

    python benchmarks/bench_dashboard.py [--repeat N] [--draft]

Starts the dashboard (`python -m app.web.server`, a fresh disk cache of its own),
opens it in headless Chromium (Debian's /usr/bin/chromium, or $TRANSZONE_CHROMIUM)
and measures, in the page's own clock (performance.now()), from the key press that
releases a slider (or the Enter that submits a typed wheel mass):

* a new track (the p slider one step, p 5.0 -> 5.1, ... : nothing cached): the
  first streamed point of the contact force, and the whole result plotted;
* a new wheel on that known track (the wheel mass typed): the result plotted.

The case is the dashboard's default, Fig. 6 soft-to-stiff (x_tc 19 m, automatic
length) at the dashboard's default resolution (the paper's: dx 0.05 m, 8 kHz), or
with --draft at dx 0.1 m, 2 kHz. "Plotted" means the page's history source holds
the full history of the new case (its length and last value stop changing and the
status line says done). The first page load (which may compile numba's kernels) is
not timed.
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from playwright import sync_api

from app.web.server import free_port, wait_live

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = os.environ.get("TRANSZONE_CHROMIUM") or "/usr/bin/chromium"
ARGS = ["--no-sandbox", "--headless=new", "--disable-gpu", "--disable-dev-shm-usage"]

RECORD = """() => {
  const src = Bokeh.documents[0].get_model_by_name('src_history');
  window.__hist = [];
  const note = () => window.__hist.push(
    {n: src.data.t.length, ms: performance.now(),
     last: src.data.Q.length ? src.data.Q[src.data.Q.length - 1] : null});
  src.properties.data.change.connect(note);
  src.streaming.connect(note);
}"""
READY = """() => {
  const doc = window.Bokeh && Bokeh.documents[0];
  const src = doc && doc.get_model_by_name('src_history');
  return Boolean(src && src.data.Q && src.data.Q.length > 0);
}"""


def start_server(home: Path):
    port = free_port()
    env = dict(os.environ, TRANSZONE_CACHE_DIR=str(home / "cache"))
    log = open(home / "server.log", "w")
    proc = subprocess.Popen(
        [sys.executable, "-m", "app.web.server", "--address", "127.0.0.1"]
        + ["--port", str(port)],
        cwd=ROOT,
        env=env,
        stdout=log,
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )
    url = f"http://127.0.0.1:{port}"
    try:
        wait_live(url, proc)
    except RuntimeError as exc:
        raise SystemExit(f"{exc}: {(home / 'server.log').read_text()}") from None
    return proc, url, log


def settle(page, timeout=120.0, changed=False) -> None:
    """Until the history has changed, the status line says the run is done and
    the history stops changing."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        changed = changed or page.evaluate("() => window.__hist.some(h => h.n > 0)")
        if changed and "done" in stage(page):
            n0 = page.evaluate("() => window.__hist.length")
            page.wait_for_timeout(400)
            if page.evaluate("() => window.__hist.length") == n0:
                return
        page.wait_for_timeout(50)
    raise SystemExit(f"the run did not finish in {timeout:g} s: {stage(page)}")


def idle(page, timeout=300.0) -> None:
    """Until the animation's snapshots are computed (its slider is enabled)."""
    page.wait_for_function(
        """() => {
          const fig = Bokeh.documents[0].get_model_by_name('fig_deflection');
          return fig && !fig.title.text.includes('computing');
        }""",
        timeout=timeout * 1e3,
    )


def stage(page) -> str:
    """The status line under the progress bar (in Panel's shadow DOM)."""
    return page.locator(".tz-stage div").last.inner_text().lower()


def measure(page, action) -> dict:
    """Run `action` (a key press) and read the history's changes after it: the
    first one holding points, and the last one (the whole result)."""
    page.evaluate(RECORD)
    t0 = page.evaluate("() => performance.now()")
    action()
    settle(page)
    hist = page.evaluate("() => window.__hist")
    filled = [h for h in hist if h["n"] > 0]
    if not filled:
        raise SystemExit("no history was plotted")
    said = stage(page)  # "done in 3.80 s (computed)": the server's solve time
    return {
        "server_s": float(said.split("done in")[1].split()[0]),
        "first_s": (filled[0]["ms"] - t0) / 1e3,
        "result_s": (filled[-1]["ms"] - t0) / 1e3,
        "updates": len(hist),
        "points": filled[-1]["n"],
    }


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="new tracks (and wheels)")
    ap.add_argument("--draft", action="store_true", help="dx 0.1 m, f_max 2 kHz")
    ap.add_argument(
        "--idle",
        action="store_true",
        help="before each action, wait for the animation's snapshots to finish "
        "(else the next action comes as soon as the histories are shown)",
    )
    ap.add_argument("--log", action="store_true", help="print the server's log")
    args = ap.parse_args(argv)
    home = Path(tempfile.mkdtemp(prefix="transzone-bench-"))
    proc, url, log = start_server(home)
    query = "?dx=0.1&f_max=2000" if args.draft else ""
    tracks, wheels = [], []
    try:
        with sync_api.sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, args=ARGS)
            page = browser.new_context(viewport={"width": 1500, "height": 1000})
            page = page.new_page()
            page.goto(f"{url}/{query}")
            page.wait_for_function(READY, timeout=300e3)
            page.evaluate(RECORD)
            settle(page, 300, changed=True)
            for i in range(args.repeat):
                if args.idle:
                    idle(page)
                handle = page.locator(".tz-p .noUi-handle")
                handle.focus()
                tracks.append(measure(page, lambda h=handle: h.press("ArrowRight")))
                box = page.locator(".tz-M input")
                box.fill(str(700 - 40 * i))
                if args.idle:
                    idle(page)
                wheels.append(measure(page, lambda b=box: b.press("Enter")))
            browser.close()
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(10)
        log.close()
        if args.log:
            print((home / "server.log").read_text())
        shutil.rmtree(home, ignore_errors=True)
    res = "draft (dx 0.1 m, f_max 2 kHz)" if args.draft else "paper (dx 0.05 m, 8 kHz)"
    when = "an idle server" if args.idle else "the previous animation computing"
    print(f"Dashboard, Fig. 6 soft-to-stiff, automatic length, {res} resolution,")
    print(f"each action on {when}")
    print(f"{'':34}{'runs':>6}{'median':>9}{'min':>8}{'max':>8}")
    for label, rows, key in (
        ("new track: the server's solve", tracks, "server_s"),
        ("new track: first streamed point", tracks, "first_s"),
        ("new track: whole result", tracks, "result_s"),
        ("new wheel: the server's solve", wheels, "server_s"),
        ("new wheel: first streamed point", wheels, "first_s"),
        ("new wheel: whole result", wheels, "result_s"),
    ):
        v = [r[key] for r in rows]
        print(
            f"{label:34}{len(v):6d}{statistics.median(v):8.2f}s"
            f"{min(v):7.2f}s{max(v):7.2f}s"
        )


if __name__ == "__main__":
    main()

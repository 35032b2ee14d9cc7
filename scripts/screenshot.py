"""The README's screenshot of the dashboard: `python3 scripts/screenshot.py [OUT]`.

Serves the dashboard (`python -m app.web.server`) on a free loopback port with a cache
directory of its own, opens the default case (the paper's Fig. 6, soft-to-stiff) in
Debian's headless Chromium through Playwright, waits until every figure is drawn
and the animation's snapshots have arrived, and writes a 1400 x 910 px PNG to OUT
(default docs/dashboard.png).
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

from playwright.sync_api import sync_playwright

from app.web.server import free_port, wait_live

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = "/usr/bin/chromium"
ARGS = ["--no-sandbox", "--headless=new", "--disable-gpu", "--disable-dev-shm-usage"]
VIEWPORT = {"width": 1400, "height": 910}
TIMEOUT_MS = 180_000  # a fresh cache: the default case is solved cold
ANIMATION_READY = """() => {
  const doc = window.Bokeh && Bokeh.documents[0];
  const src = doc && doc.get_model_by_name('src_frame');
  return Boolean(src && src.data.x && src.data.x.length > 0);
}"""


def main(out: Path) -> None:
    port = free_port()
    cache = tempfile.mkdtemp(prefix="transzone-screenshot-")
    command = [sys.executable, "-m", "app.web.server", "--address", "127.0.0.1"]
    command += ["--port", str(port)]
    env = {**os.environ, "TRANSZONE_CACHE_DIR": cache}
    proc = subprocess.Popen(command, cwd=ROOT, env=env)
    url = f"http://127.0.0.1:{port}"
    try:
        try:
            wait_live(url, proc)
        except RuntimeError as exc:
            raise SystemExit(str(exc)) from None
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, args=ARGS)
            page = browser.new_page(viewport=VIEWPORT)
            page.goto(url + "/")
            page.wait_for_function(ANIMATION_READY, timeout=TIMEOUT_MS)
            page.wait_for_timeout(1000)  # the last redraws
            page.screenshot(path=str(out))
            browser.close()
    finally:
        proc.terminate()
        proc.wait(10)
    print(f"wrote {out}")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "docs" / "dashboard.png")

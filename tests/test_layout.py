"""The layout is the architecture: imports run downwards only and never in a circle
(scripts/import_graph.py, the README's layout section)."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "import_graph.py"


def _checker():
    spec = importlib.util.spec_from_file_location("import_graph", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_no_circle_and_no_upward_import():
    done = subprocess.run(
        [sys.executable, str(SCRIPT)], capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 0, done.stdout + done.stderr
    assert "no circle, no upward import" in done.stdout


def test_the_checker_sees_lazy_imports_and_names_violations():
    ig = _checker()
    edges = ig.graph()
    # function-level imports count: the serve command starts the web app's server,
    # the figures of the paper run their cases through the cache
    assert "app.web.server" in edges["app.cli.serve"]
    assert "cache.service" in edges["app.figures.paper"]
    # relative imports resolve to modules
    assert "app.cli.exits" in edges["app.cli.solve"]
    # an upward import and a circle are reported
    bad = ig.violations(
        {
            "app.figures.run": {"app.web.state"},
            "app.web.state": set(),
            "solver.a": {"solver.b"},
            "solver.b": {"solver.a"},
        }
    )
    assert any("upward import: app.figures.run" in b for b in bad), bad
    assert any(b.startswith("circle: solver.") for b in bad), bad
    assert ig.violations({"app.web.state": {"app.figures.run", "cache.service"}}) == []

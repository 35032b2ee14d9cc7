#!/usr/bin/env bash
# The quick suite against the lowest versions that pyproject.toml admits
# (.ci/lowest-constraints.txt), in a virtual environment of its own, with the
# browser hidden: it proves the suite passes (or skips, with its reason) on a
# machine without Debian's Chromium too. Called by .ci/run; runs by hand as
#   bash scripts/test-lowest.sh [pytest options]
set -euo pipefail
cd "$(dirname "$0")/.."
venv="${TRANSZONE_LOWEST_VENV:-${TMPDIR:-/tmp}/transzone-lowest}"
python3 -m venv --clear "$venv"
"$venv/bin/python" -m pip install --quiet --upgrade pip
"$venv/bin/python" -m pip install --quiet -c .ci/lowest-constraints.txt -e ".[test]"
"$venv/bin/python" - <<'PY'
import importlib.metadata as md
pins = dict(
    line.split("==")
    for line in open(".ci/lowest-constraints.txt").read().split("\n")
    if line and not line.startswith("#")
)
for name, want in pins.items():
    have = md.version(name)
    assert have == want, f"{name} {have} installed, {want} pinned"
print("lowest versions:", ", ".join(f"{n} {v}" for n, v in pins.items()))
PY
TRANSZONE_CHROMIUM=/nonexistent/chromium TRANSZONE_CHROMEDRIVER=/nonexistent/chromedriver \
  "$venv/bin/python" -m pytest -m "not slow" -p no:cacheprovider "$@"

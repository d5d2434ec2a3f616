#!/usr/bin/env bash
# Create .venv (if missing) with everything vehicle_sim needs, from PyPI, and install the package
# in editable mode so its executables are on .venv/bin. Idempotent: a second run only checks.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
stamp=.venv/.installed-$(cat requirements.txt setup.py | sha256sum | cut -c1-16)
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
if [ ! -e "$stamp" ]; then
  .venv/bin/python -m pip install --quiet --upgrade pip >/dev/null 2>&1 || true
  .venv/bin/python -m pip install --quiet -r requirements.txt 2>&1 | grep -v '^WARNING: Location' || true
  .venv/bin/python -m pip install --quiet --no-deps -e . 2>&1 | grep -v -E "^WARNING: Location|Warning|warn|^ *$|!!|\*\*\*|Please be careful|name as your package|with strategy" || true
  .venv/bin/python -c 'import rclpy, numba, mcap, vehicle_sim' || { echo "bootstrap: install failed" >&2; exit 1; }
  rm -f .venv/.installed-*
  touch "$stamp"
fi

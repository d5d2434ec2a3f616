#!/usr/bin/env bash
# Run the whole test suite (installs .venv and fills numba's cache first if needed) on two
# pytest-xdist workers, a test file per worker at a time (module fixtures start once). Extra
# arguments go to pytest and win: `./test.sh -m "not ros and not slow"` is the quick loop,
# `./test.sh -n 0` runs in one process, `./test.sh -n auto` on every core (docs/testing.md).
set -euo pipefail
cd "$(dirname "$0")"
bash tools/bootstrap.sh
.venv/bin/ruff check --quiet vehicle_sim
.venv/bin/mypy --no-error-summary vehicle_sim
exec .venv/bin/python -m pytest -q -p no:cacheprovider -n 2 --dist loadfile test "$@"

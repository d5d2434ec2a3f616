#!/usr/bin/env bash
# Run the whole test suite (installs .venv first if needed). Extra arguments go to pytest.
set -euo pipefail
cd "$(dirname "$0")"
bash tools/bootstrap.sh
exec .venv/bin/python -m pytest -q -p no:cacheprovider test "$@"

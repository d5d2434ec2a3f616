#!/usr/bin/env bash
# The main job: simulate the default car over ROS 2, drive an 80 km/h step steer, record to bags/,
# print the key results beside the closed forms (installs .venv first if needed).
set -euo pipefail
cd "$(dirname "$0")"
bash tools/bootstrap.sh
exec .venv/bin/python tools/quickstart.py "$@"

#!/usr/bin/env bash
# Regenerate the committed reference runs in bags/ (offline, no ROS graph needed):
#   bags/ref_step_steer_80kmh       ISO 7401 step steer, 30 deg at 80 km/h, simple steering model
#   bags/ref_steady_state_circle    constant steering-wheel angle 45 deg at 60 km/h (ISO 4138),
#                                   complex steering model (friction, boost curve)
#   bags/ref_free_control_release   steady cornering at 80 km/h, wheel let go at 3 s (Fig. 5.17)
# Each is checked with `vehicle_sim_bag check` right away; test/test_reference_bags.py re-checks
# them, so a physics change that alters any result makes that test fail (regenerate on purpose).
#
#   bash tools/make_reference_bags.sh
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/bootstrap.sh
BIN=.venv/bin
make() {
  local name=$1; shift
  rm -rf "bags/$name"
  "$BIN/vehicle_sim_maneuver" "$@" --offline -o "bags/$name" > /dev/null
  "$BIN/vehicle_sim_bag" check "bags/$name" | tail -n 1
}
make ref_step_steer_80kmh step_steer --amplitude-deg 30 --speed-kmh 80 --start-time 1 \
  --duration 5 --params config/default.yaml
make ref_steady_state_circle hold --amplitude-deg 45 --speed-kmh 60 --duration 10 \
  --params config/complex.yaml
make ref_free_control_release release --amplitude-deg 30 --speed-kmh 80 --start-time 1 \
  --release-time 4 --duration 8 --params config/default.yaml
du -sh bags/ref_*

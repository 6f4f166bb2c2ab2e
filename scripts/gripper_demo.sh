#!/usr/bin/env bash
# The gripper demo over ROS topics: the node runs the gripper_lift scene, logging to rerun and
# recording a bag; the driver (a separate ROS node) closes the fingers, lifts the cube and holds it
# while the warm fingers melt their grip and it drops. Output: out/gripper_demo/{gripper.rrd,bag/}.
#   bash scripts/gripper_demo.sh [DEVICE] [DURATION_S]     e.g. cpu 8, or cuda:0 8
# Open the recording with: .venv/bin/rerun out/gripper_demo/gripper.rrd
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
device="${1:-cpu}"
duration="${2:-8.0}"
out=out/gripper_demo
rm -rf "$out" && mkdir -p "$out"
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
# the same settings as launch/gripper_demo.launch.py: config/gripper_demo.yaml (the node starts
# paused; the driver unpauses it once it listens, so that it sees t = 0)
.venv/bin/ice_melt_node --ros-args --params-file config/gripper_demo.yaml -p device:="$device" \
  -p rerun:="save:$out/gripper.rrd" -p record_bag:="$out/bag" &
node=$!
trap 'kill -INT $node 2>/dev/null || true; wait $node 2>/dev/null || true' EXIT
.venv/bin/ice_melt_gripper_driver --ros-args --params-file config/gripper_demo.yaml -p duration_s:="$duration"
echo "gripper demo: $out/gripper.rrd, $out/bag"

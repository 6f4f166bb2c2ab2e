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
.venv/bin/ice_melt_node --ros-args -p scene:=gripper_lift -p device:="$device" -p paused:=true \
  -p rerun:="save:$out/gripper.rrd" -p record_bag:="$out/bag" &
node=$!
trap 'kill -INT $node 2>/dev/null || true; wait $node 2>/dev/null || true' EXIT
.venv/bin/python - <<'PY' &
# wait until the node serves, then let it run (it starts paused so the driver sees t = 0)
import rclpy, time
from std_srvs.srv import SetBool
rclpy.init()
n = rclpy.create_node("gripper_demo_starter")
cli = n.create_client(SetBool, "pause")
assert cli.wait_for_service(timeout_sec=120.0), "the node did not come up"
time.sleep(2.0)  # let the driver's subscriptions match
f = cli.call_async(SetBool.Request(data=False))
rclpy.spin_until_future_complete(n, f, timeout_sec=30.0)
rclpy.shutdown()
PY
.venv/bin/ice_melt_gripper_driver --ros-args -p duration_s:="$duration"
echo "gripper demo: $out/gripper.rrd, $out/bag"

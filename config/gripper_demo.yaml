# The gripper demo's settings, for both its launch file and scripts/gripper_demo.sh.
ice_melt_sim:
  ros__parameters:
    scene: gripper_lift
    paused: true          # the driver unpauses it once it is listening (unpause_node), so it sees t = 0
gripper_driver:
  ros__parameters:
    unpause_node: true
    rate_hz: 20.0

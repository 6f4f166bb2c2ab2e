# Parameters of the ice_melt_sim node (standard ros__parameters layout):
#   ice_melt_node --ros-args --params-file config/params.yaml
# Every "scene.*" parameter is a live scene setting (units in its name); the rest configure the node.
# "/**" matches the node under any namespace or name (-r __ns:=/sim1, -r __node:=...): a file keyed
# by the node's name is silently skipped once the node is namespaced.
/**:
  ros__parameters:
    scene: ice_cube_in_tray          # a scene file, or a built-in scene name (ice-melt-sim scenes)
    device: ""                        # cpu, cuda:0; empty: Warp's default
    frame_id: world
    publish_rate_hz: 0.0              # in simulation time; 0: every step
    publish_rigid_particles: false
    publish_clock: true
    real_time_factor: 0.0             # 0: as fast as possible; 1: paced to wall time
    paused: false
    graph: true                       # replay the substeps from captured graphs (CUDA graphs on a GPU)
    qos_depth: 10
    qos_reliability: reliable         # or best_effort (the particles topic)
    surfaces_rate_hz: 2.0             # ice and water iso-surfaces on `surfaces` (MarkerArray), simulation time; 0: off
    scene.ambient.temperature_k: 293.15
    scene.ambient.heat_transfer_coefficient_w_m2k: 10.0
    scene.thermal_time_scale: 1000.0

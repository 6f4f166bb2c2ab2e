name: pour_on_ice
description: >
  Warm water poured from a nozzle onto an ice block in a tank (in the spirit of paper Fig. 7):
  the jet melts a pit into the block and the water pools around it.
voxel_size_m: 0.005
time_step_s: 0.0166667
duration_s: 4.0
thermal_time_scale: 50.0
ambient:
  temperature_k: 293.15
  heat_transfer_coefficient_w_m2k: 10.0
objects:
  - name: tank
    material: rigid
    shape: {type: open_box, size_m: [0.12, 0.12, 0.08], wall_thickness_m: 0.005}
    pose: {position_m: [0.0, 0.0, 0.04]}
    temperature_k: 293.15
  - name: block
    material: ice
    shape: {type: box, size_m: [0.05, 0.05, 0.03]}
    pose: {position_m: [0.0, 0.0, 0.02]}
    temperature_k: 268.15
emitters:
  - name: nozzle
    position_m: [0.0, 0.0, 0.1]
    direction: [0.0, 0.0, -1.0]
    speed_m_s: 0.6
    flow_rate_kg_s: 0.02
    temperature_k: 323.15
    start_s: 0.0
    stop_s: 2.0

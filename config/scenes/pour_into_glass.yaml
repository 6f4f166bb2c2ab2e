name: pour_into_glass
description: >
  Paper Fig. 7: water poured into a glass holding four ice cubes; the cubes float up and melt.
  Resolution knob: --set voxel_size_m=... (tests run it at 0.01, benchmarks at 0.0025).
voxel_size_m: 0.005
time_step_s: 0.0166667
duration_s: 4.0
thermal_time_scale: 150.0
ambient: {temperature_k: 293.15, heat_transfer_coefficient_w_m2k: 10.0}
objects:
  - name: glass
    material: rigid
    shape: {type: glass, radius_m: 0.045, height_m: 0.12, wall_thickness_m: 0.005}
    pose: {position_m: [0.0, 0.0, 0.06]}
    temperature_k: 293.15
  - {name: cube_a, material: ice, temperature_k: 263.15, shape: {type: box, size_m: [0.025, 0.025, 0.025]}, pose: {position_m: [-0.016, -0.016, 0.0225]}}
  - {name: cube_b, material: ice, temperature_k: 263.15, shape: {type: box, size_m: [0.025, 0.025, 0.025]}, pose: {position_m: [0.016, -0.016, 0.0225]}}
  - {name: cube_c, material: ice, temperature_k: 263.15, shape: {type: box, size_m: [0.025, 0.025, 0.025]}, pose: {position_m: [-0.016, 0.016, 0.0225]}}
  - {name: cube_d, material: ice, temperature_k: 263.15, shape: {type: box, size_m: [0.025, 0.025, 0.025]}, pose: {position_m: [0.016, 0.016, 0.0225]}}
emitters:
  - name: jug
    position_m: [0.0, 0.0, 0.14]
    direction: [0.0, 0.0, -1.0]
    speed_m_s: 0.8
    flow_rate_kg_s: 0.06
    temperature_k: 313.15
    stop_s: 2.5

name: statue_in_hot_water
description: >
  Paper Fig. 9: an ice statue (a body on two thin legs on a pedestal, one body: the parts share a
  group) in hot water deep enough to float it. The thin legs melt first, the statue splits into
  two bodies, and both parts float.
voxel_size_m: 0.005
time_step_s: 0.0166667
duration_s: 6.0
thermal_time_scale: 300.0
ambient: {temperature_k: 293.15, heat_transfer_coefficient_w_m2k: 10.0}
objects:
  - name: tank
    material: rigid
    shape: {type: open_box, size_m: [0.14, 0.14, 0.14], wall_thickness_m: 0.01}
    pose: {position_m: [0.0, 0.0, 0.07]}
    temperature_k: 333.15
  - {name: pedestal, group: statue, material: ice, temperature_k: 268.15,
     shape: {type: box, size_m: [0.05, 0.03, 0.02]}, pose: {position_m: [0.0, 0.0, 0.03]}}
  - {name: leg_left, group: statue, material: ice, temperature_k: 268.15,
     shape: {type: box, size_m: [0.01, 0.01, 0.02]}, pose: {position_m: [-0.015, 0.0, 0.05]}}
  - {name: leg_right, group: statue, material: ice, temperature_k: 268.15,
     shape: {type: box, size_m: [0.01, 0.01, 0.02]}, pose: {position_m: [0.015, 0.0, 0.05]}}
  - {name: body, group: statue, material: ice, temperature_k: 268.15,
     shape: {type: box, size_m: [0.04, 0.03, 0.04]}, pose: {position_m: [0.0, 0.0, 0.08]}}
  # listed after the statue: where they overlap, the earlier object keeps the voxel
  - name: water
    material: water
    shape: {type: box, size_m: [0.12, 0.12, 0.1]}
    pose: {position_m: [0.0, 0.0, 0.06]}
    temperature_k: 333.15

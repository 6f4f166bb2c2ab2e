name: large_melt
description: >
  Paper Fig. 5: a large ice object (~236k ice particles at the default 1.6 mm voxels; a "dragon" of
  a box, a sphere and a cone, one body: group dragon) melting in warm air on a tray. For the GPU; tests run it with
  --set voxel_size_m=0.01.
voxel_size_m: 0.0016
time_step_s: 0.0166667
duration_s: 5.0
thermal_time_scale: 1000.0
ambient: {temperature_k: 298.15, heat_transfer_coefficient_w_m2k: 15.0}
objects:
  - name: tray
    material: rigid
    shape: {type: open_box, size_m: [0.3, 0.2, 0.03], wall_thickness_m: 0.005}
    pose: {position_m: [0.0, 0.0, 0.015]}
    temperature_k: 298.15
  - name: torso
    group: dragon
    material: ice
    shape: {type: box, size_m: [0.16, 0.07, 0.06]}
    pose: {position_m: [0.0, 0.0, 0.035]}
    temperature_k: 263.15
  - name: neck_head
    group: dragon
    material: ice
    shape: {type: sphere, radius_m: 0.04}
    pose: {position_m: [0.09, 0.0, 0.08]}
    temperature_k: 263.15
  - name: tail
    group: dragon
    material: ice
    shape: {type: cone, radius_m: 0.03, height_m: 0.08}
    pose: {position_m: [-0.1, 0.0, 0.035], orientation_xyzw: [0.0, -0.7071068, 0.0, 0.7071068]}
    temperature_k: 263.15

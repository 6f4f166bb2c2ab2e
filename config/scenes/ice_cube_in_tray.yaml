name: ice_cube_in_tray
description: >
  The default scene. A 4 cm ice cube at -10 degC in an aluminium tray, melting in 20 degC air;
  the meltwater pools in the tray. thermal_time_scale 1000 makes it melt in seconds (heat flows x1000 physical).
voxel_size_m: 0.005
time_step_s: 0.0166667
duration_s: 10.0
thermal_time_scale: 1000.0
ambient:
  temperature_k: 293.15
  heat_transfer_coefficient_w_m2k: 10.0
objects:
  - name: tray
    material: rigid
    shape: {type: open_box, size_m: [0.09, 0.09, 0.03], wall_thickness_m: 0.005}
    pose: {position_m: [0.0, 0.0, 0.015]}
    temperature_k: 293.15
  - name: cube
    material: ice
    shape: {type: box, size_m: [0.04, 0.04, 0.04]}
    pose: {position_m: [0.0, 0.0, 0.025]}
    temperature_k: 263.15

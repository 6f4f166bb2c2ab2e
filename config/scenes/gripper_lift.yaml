name: gripper_lift
description: >
  A two-finger gripper (two box colliders, held at 32 degC like warm fingertips) closes on a 4 cm
  ice cube at -5 degC resting on a table, lifts it 4 cm and holds it. The fingers melt the faces
  they squeeze; position-controlled, they lose their grip as the contact layers turn to water, and
  the cube slips out and drops. Drive it with `ice_melt_gripper_driver` (topics) or
  `ice-melt-sim run gripper_lift` (the same plan, headless). thermal_time_scale 15 makes it melt
  in seconds.
voxel_size_m: 0.005
time_step_s: 0.0166667
duration_s: 8.0
thermal_time_scale: 15.0
ambient:
  temperature_k: 293.15
  heat_transfer_coefficient_w_m2k: 10.0
objects:
  - name: table
    material: rigid
    shape: {type: box, size_m: [0.16, 0.16, 0.01]}
    pose: {position_m: [0.0025, 0.0025, -0.005]}
    temperature_k: 293.15
  - name: cube
    material: ice
    shape: {type: box, size_m: [0.04, 0.04, 0.04]}
    pose: {position_m: [0.0025, 0.0025, 0.02]}
    temperature_k: 268.15
colliders:
  # two voxels thick, a centimetre clear of the cube on each side; the driver closes each by
  # 10.75 mm (touching plus 0.15 voxel of squeeze) and lifts both
  - name: left_finger
    shape: {type: box, size_m: [0.01, 0.04, 0.03]}
    pose: {position_m: [-0.0325, 0.0025, 0.02]}
    thermal: {mode: fixed, temperature_k: 305.15}
    friction: 0.6
  - name: right_finger
    shape: {type: box, size_m: [0.01, 0.04, 0.03]}
    pose: {position_m: [0.0375, 0.0025, 0.02]}
    thermal: {mode: fixed, temperature_k: 305.15}
    friction: 0.6

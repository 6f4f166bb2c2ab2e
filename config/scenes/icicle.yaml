name: icicle
description: >
  Paper Fig. 6: an icicle (a cone, tip down) pinned under a roof, melting in warm air; meltwater
  runs down it and drips from the tip. Resolution knob: --set voxel_size_m=...
voxel_size_m: 0.004
time_step_s: 0.0166667
duration_s: 10.0
thermal_time_scale: 500.0
ambient:
  temperature_k: 288.15
  heat_transfer_coefficient_w_m2k: 15.0
# the drops fall 2.6 cm below the tip (z 0.106 m) and leave through the open floor of the domain
# (drains.py); a closed floor there would catch them on an invisible plane, and one 10 cm down
# (the default margin) let them fall to 1.4 m/s, whose CFL limit set the substeps
domain:
  min_m: [-0.13, -0.13, 0.08]
  max_m: [0.13, 0.13, 0.31]
  open_faces: ["-z"]
objects:
  - name: roof
    material: rigid
    shape: {type: box, size_m: [0.06, 0.06, 0.012]}
    pose: {position_m: [0.0, 0.0, 0.2]}
    temperature_k: 273.15
  - name: icicle
    material: ice
    shape: {type: cone, radius_m: 0.012, height_m: 0.09}
    # rotated 180 degrees about x: base up against the roof, tip down
    pose: {position_m: [0.0, 0.0, 0.151], orientation_xyzw: [1.0, 0.0, 0.0, 0.0]}
    temperature_k: 270.15
    pinned: true

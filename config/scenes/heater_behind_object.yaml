name: heater_behind_object
description: >
  Paper Fig. 8: an ice figure (a "bunny" of spheres on a block) melted from behind by an electric
  heater, by thermal photons traced through the voxels; the side facing away stays frozen.
voxel_size_m: 0.004
time_step_s: 0.0166667
duration_s: 6.0
thermal_time_scale: 300.0
ambient: {temperature_k: 283.15, heat_transfer_coefficient_w_m2k: 5.0}
objects:
  - name: plate
    material: rigid
    shape: {type: box, size_m: [0.16, 0.12, 0.008]}
    pose: {position_m: [0.0, 0.0, -0.004]}
    temperature_k: 283.15
  - name: body
    material: ice
    shape: {type: sphere, radius_m: 0.03}
    pose: {position_m: [0.0, 0.0, 0.03]}
    temperature_k: 265.15
    pinned: true
  - name: head
    material: ice
    shape: {type: sphere, radius_m: 0.018}
    pose: {position_m: [0.02, 0.0, 0.072]}
    temperature_k: 265.15
    pinned: true
heat_sources:
  - name: heater
    # behind the figure (-x), its emitting +z face turned onto +x: 90 degrees about +y
    pose: {position_m: [-0.09, 0.0, 0.04], orientation_xyzw: [0.0, 0.7071068, 0.0, 0.7071068]}
    shape: rectangle
    size_m: [0.06, 0.06]
    temperature_k: 900.0
    emissivity: 0.9
    photons_per_step: 100000

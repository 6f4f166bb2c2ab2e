name: ice_spike
description: >
  Paper Fig. 10: an ice spike growing from freezing drops. Water at 0 degC drips onto a very cold
  block of ice; each drop freezes where it lands, so the ice grows upward under the nozzle.
voxel_size_m: 0.005
time_step_s: 0.0166667
duration_s: 6.0
thermal_time_scale: 200.0
ambient: {temperature_k: 253.15, heat_transfer_coefficient_w_m2k: 10.0}
objects:
  - name: base
    material: ice
    shape: {type: box, size_m: [0.06, 0.06, 0.02]}
    pose: {position_m: [0.0, 0.0, 0.01]}
    temperature_k: 233.15
    pinned: true
emitters:
  - name: drip
    position_m: [0.0, 0.0, 0.08]
    direction: [0.0, 0.0, -1.0]
    speed_m_s: 0.3
    flow_rate_kg_s: 0.004
    temperature_k: 273.15

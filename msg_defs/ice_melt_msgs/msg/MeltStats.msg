# Running statistics of the simulation, published every step. SI units; energies cumulative.
std_msgs/Header header
float64 sim_time_s
uint64 step
uint32 n_ice
uint32 n_water
float64 ice_mass_kg
float64 water_mass_kg
float64 melt_rate_kg_s             # ice mass lost per second over the last step (< 0: freezing)
float64 total_energy_j             # enthalpy of the scene, reference: ice at the melting point
float64 energy_in_air_j
float64 energy_in_sources_j
float64 energy_in_fixed_j          # from fixed-temperature rigid objects and colliders
float64 energy_in_emitters_j
uint32 n_bodies
float64 wall_ms_per_step
float64 ambient_temperature_k

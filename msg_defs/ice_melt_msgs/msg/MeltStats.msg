# Running statistics of the simulation, published every step. SI units; energies cumulative.
std_msgs/Header header
float64 sim_time_s
uint64 step
uint32 n_ice                       # particles labelled ice (they move with the ice bodies)
uint32 n_water                     # particles labelled water (they move as SPH fluid)
float64 ice_mass_kg                # by liquid fraction f = clamp(H/(m L), 0, 1): sum of (1 - f) m
float64 water_mass_kg              # by liquid fraction: sum of f m (a half-melted particle counts half)
float64 ice_label_mass_kg          # mass of the particles labelled ice
float64 water_label_mass_kg        # mass of the particles labelled water
float64 melt_rate_kg_s             # ice mass (by liquid fraction) lost per second over the last step (< 0: freezing)
float64 total_energy_j             # enthalpy of the scene, reference: ice at the melting point
float64 energy_in_air_j
float64 energy_in_sources_j
float64 energy_in_fixed_j          # from fixed-temperature rigid objects and colliders
float64 energy_in_emitters_j
float64 energy_in_drains_j         # minus the enthalpy of the water drained through the domain's open faces
uint32 n_drained                   # water particles drained through the domain's open faces, cumulative
float64 drained_mass_kg            # their mass, cumulative
uint32 n_bodies
float64 wall_ms_per_step
float64 ambient_temperature_k

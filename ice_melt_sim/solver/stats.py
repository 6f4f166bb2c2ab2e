"""Running statistics by one device reduction per step (one small copy to the host)."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import warp as wp

from .params import ICE, THERMAL_FIXED, THERMAL_INSULATED, WATER

wp.set_module_options({"enable_backward": False})

N_SLOTS = 11
(S_N_ICE, S_N_WATER, S_N_RIGID, S_M_ICE, S_M_WATER, S_E_TOTAL, S_E_AIR, S_E_FIXED, S_E_SOURCES,
 S_KE_WATER, S_E_EMITTED) = range(N_SLOTS)


@wp.kernel
def reduce_stats(phase: wp.array[wp.int32], mass: wp.array[float], thermal_mode: wp.array[wp.int32],
                 h: wp.array[wp.float64], e_air: wp.array[wp.float64], e_fixed: wp.array[wp.float64],
                 e_sources: wp.array[wp.float64], v: wp.array[wp.vec3], out: wp.array[wp.float64]):
    i = wp.tid()
    ph = phase[i]
    m = wp.float64(mass[i])
    if ph == ICE:
        wp.atomic_add(out, S_N_ICE, wp.float64(1.0))
        wp.atomic_add(out, S_M_ICE, m)
    elif ph == WATER:
        wp.atomic_add(out, S_N_WATER, wp.float64(1.0))
        wp.atomic_add(out, S_M_WATER, m)
        vv = v[i]
        wp.atomic_add(out, S_KE_WATER, wp.float64(0.5) * m * wp.float64(wp.dot(vv, vv)))
    else:
        wp.atomic_add(out, S_N_RIGID, wp.float64(1.0))
    mode = thermal_mode[i]
    if mode != THERMAL_INSULATED and mode != THERMAL_FIXED:
        wp.atomic_add(out, S_E_TOTAL, h[i])
    wp.atomic_add(out, S_E_AIR, e_air[i])
    wp.atomic_add(out, S_E_FIXED, e_fixed[i])
    wp.atomic_add(out, S_E_SOURCES, e_sources[i])


@dataclass
class Stats:
    time_s: float
    step: int
    n_ice: int
    n_water: int
    n_rigid: int
    ice_mass_kg: float
    water_mass_kg: float
    total_energy_j: float  # sum of enthalpies (sensible + latent), reference: ice at T_m
    energy_in_air_j: float  # cumulative since the start
    energy_in_sources_j: float  # radiant heat absorbed, cumulative
    energy_in_fixed_j: float  # from fixed-temperature rigid objects and colliders, cumulative
    energy_in_emitters_j: float  # enthalpy of the water the emitters poured, cumulative
    radiation_emitted_j: float  # by all heat sources, cumulative
    radiation_lost_j: float  # photons that left the scene, cumulative
    radiation_blocked_j: float  # taken by insulated / fixed-temperature rigid objects, cumulative
    kinetic_energy_water_j: float
    n_bodies: int
    melt_rate_kg_s: float  # ice mass lost per second over the last step (negative: freezing)
    wall_ms_per_step: float

    def as_dict(self) -> dict:
        return asdict(self)

    @property
    def energy_in_total_j(self) -> float:
        return self.energy_in_air_j + self.energy_in_sources_j + self.energy_in_fixed_j + self.energy_in_emitters_j


CSV_COLUMNS = ["time_s", "step", "n_ice", "n_water", "ice_mass_kg", "water_mass_kg", "total_energy_j",
               "energy_in_air_j", "energy_in_sources_j", "energy_in_fixed_j", "energy_in_emitters_j",
               "radiation_emitted_j", "radiation_lost_j", "radiation_blocked_j", "n_bodies", "melt_rate_kg_s", "wall_ms_per_step"]

"""Running statistics by one device reduction per step (one small copy to the host)."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import warp as wp

from .params import ICE, THERMAL_FIXED, THERMAL_INSULATED, WATER

wp.set_module_options({"enable_backward": False})

N_SLOTS = 13
(S_N_ICE, S_N_WATER, S_N_RIGID, S_M_ICE, S_M_WATER, S_E_TOTAL, S_E_AIR, S_E_FIXED, S_E_SOURCES,
 S_KE_WATER, S_E_EMITTED, S_M_ICE_LABEL, S_M_WATER_LABEL) = range(N_SLOTS)


@wp.func
def liquid_fraction(h: wp.float64, m: float, latent: float) -> wp.float64:
    """f = clamp(H / (m L), 0, 1): the melted part of an ice or water particle of mass m [kg] with
    enthalpy H [J] (reference: ice at T_m). A particle part-way through its latent heat is part
    ice, part water, whatever its label says (phase_change.py: labels flip only at the ends)."""
    return wp.clamp(h / wp.float64(m * latent), wp.float64(0.0), wp.float64(1.0))


@wp.kernel
def reduce_stats(phase: wp.array[wp.int32], mass: wp.array[float], thermal_mode: wp.array[wp.int32],
                 h: wp.array[wp.float64], e_air: wp.array[wp.float64], e_fixed: wp.array[wp.float64],
                 e_sources: wp.array[wp.float64], v: wp.array[wp.vec3], latent: float, out: wp.array[wp.float64]):
    i = wp.tid()
    ph = phase[i]
    m = wp.float64(mass[i])
    if ph == ICE or ph == WATER:
        f = liquid_fraction(h[i], mass[i], latent)
        wp.atomic_add(out, S_M_ICE, (wp.float64(1.0) - f) * m)
        wp.atomic_add(out, S_M_WATER, f * m)
    if ph == ICE:
        wp.atomic_add(out, S_N_ICE, wp.float64(1.0))
        wp.atomic_add(out, S_M_ICE_LABEL, m)
    elif ph == WATER:
        wp.atomic_add(out, S_N_WATER, wp.float64(1.0))
        wp.atomic_add(out, S_M_WATER_LABEL, m)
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
    n_ice: int  # particles labelled ice (moving with the ice bodies)
    n_water: int  # particles labelled water (moving as SPH fluid)
    n_rigid: int
    ice_mass_kg: float  # by liquid fraction: sum of (1 - f) m over ice and water particles
    water_mass_kg: float  # by liquid fraction: sum of f m (a half-melted ice particle counts half)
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
    melt_rate_kg_s: float  # ice mass (by liquid fraction) lost per second over the last step (< 0: freezing)
    wall_ms_per_step: float
    ice_label_mass_kg: float  # mass of the particles labelled ice
    water_label_mass_kg: float  # mass of the particles labelled water

    def as_dict(self) -> dict:
        return asdict(self)

    @property
    def energy_in_total_j(self) -> float:
        return self.energy_in_air_j + self.energy_in_sources_j + self.energy_in_fixed_j + self.energy_in_emitters_j


CSV_COLUMNS = ["time_s", "step", "n_ice", "n_water", "ice_mass_kg", "water_mass_kg", "total_energy_j",
               "energy_in_air_j", "energy_in_sources_j", "energy_in_fixed_j", "energy_in_emitters_j",
               "radiation_emitted_j", "radiation_lost_j", "radiation_blocked_j", "n_bodies", "melt_rate_kg_s", "wall_ms_per_step",
               "ice_label_mass_kg", "water_label_mass_kg"]

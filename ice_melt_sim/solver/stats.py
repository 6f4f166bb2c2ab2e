"""Running statistics by one device reduction per step (one small copy to the host)."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import warp as wp

from .neighbour_lanes import tiled_blocks
from .params import ICE, THERMAL_FIXED, THERMAL_INSULATED, WATER

wp.set_module_options({"enable_backward": False})

N_SLOTS = 13
(S_N_ICE, S_N_WATER, S_N_RIGID, S_M_ICE, S_M_WATER, S_E_TOTAL, S_E_AIR, S_E_FIXED, S_E_SOURCES,
 S_KE_WATER, S_E_EMITTED, S_M_ICE_LABEL, S_M_WATER_LABEL) = range(N_SLOTS)
# the buffer the host reads: the reduction's slots, then values copied in beside them (not sums over
# particles): the drained water's books (State.drained, drains.py: particles, kg, J), whether the
# step's relabelling in place held, the photons' books
S_DRAINED = N_SLOTS
S_RELABEL_HELD = N_SLOTS + 3  # (whether the step's relabelling in place held: RigidBodies.relabel_in_place)
S_RADIATION = N_SLOTS + 4  # the photons' books (Radiation.acc: lost, blocked [J]), read with the rest
BUFFER_SLOTS = N_SLOTS + 6


@wp.func
def liquid_fraction(h: wp.float64, m: float, latent: float) -> wp.float64:
    """f = clamp(H / (m L), 0, 1): the melted part of an ice or water particle of mass m [kg] with
    enthalpy H [J] (reference: ice at T_m). A particle part-way through its latent heat is part
    ice, part water, whatever its label says (phase_change.py: labels flip only at the ends)."""
    return wp.clamp(h / wp.float64(m * latent), wp.float64(0.0), wp.float64(1.0))


vec_stats = wp.types.vector(length=N_SLOTS, dtype=wp.float64)

# Particles a thread sums in registers, then a block of STATS_BLOCK threads adds its sums
# (wp.tile_sum) and one lane adds them to the 13 slots. One atomic add per particle and slot put
# ~10 adds per particle on the same 13 addresses, serialised in the GPU's cache: 3.2 ms a step at
# 340k particles on an H100 (issue 12). 64 particles a thread, with an add per thread, left so few
# threads that each waited out 64 loads in a row (0.15 ms at Fig. 8's 291k on an H200); on a GPU
# a thread now sums 4. Threads read particle t + k * threads, so that neighbouring threads read
# neighbouring particles. On the CPU a block is one thread and a thread sums 64: the same sums in
# the same order as before the blocks.
PARTICLES_PER_THREAD = 64
PARTICLES_PER_GPU_THREAD = 4
STATS_BLOCK = 256


@wp.func
def particle_stats(i: int, phase: wp.array[wp.int32], mass: wp.array[float], thermal_mode: wp.array[wp.int32],
                   h: wp.array[wp.float64], e_air: wp.array[wp.float64], e_fixed: wp.array[wp.float64],
                   e_sources: wp.array[wp.float64], v: wp.array[wp.vec3], latent: float) -> vec_stats:
    """Particle i's share of every slot."""
    out = vec_stats()
    ph = phase[i]
    m = wp.float64(mass[i])
    if ph == ICE or ph == WATER:
        f = liquid_fraction(h[i], mass[i], latent)
        out[S_M_ICE] = (wp.float64(1.0) - f) * m
        out[S_M_WATER] = f * m
    if ph == ICE:
        out[S_N_ICE] = wp.float64(1.0)
        out[S_M_ICE_LABEL] = m
    elif ph == WATER:
        out[S_N_WATER] = wp.float64(1.0)
        out[S_M_WATER_LABEL] = m
        vv = v[i]
        out[S_KE_WATER] = wp.float64(0.5) * m * wp.float64(wp.dot(vv, vv))
    else:
        out[S_N_RIGID] = wp.float64(1.0)
    mode = thermal_mode[i]
    if mode != THERMAL_INSULATED and mode != THERMAL_FIXED:
        out[S_E_TOTAL] = h[i]
    out[S_E_AIR] = e_air[i]
    out[S_E_FIXED] = e_fixed[i]
    out[S_E_SOURCES] = e_sources[i]
    return out


@wp.kernel
def reduce_stats(n: int, threads: int, phase: wp.array[wp.int32], mass: wp.array[float],
                 thermal_mode: wp.array[wp.int32], h: wp.array[wp.float64], e_air: wp.array[wp.float64],
                 e_fixed: wp.array[wp.float64], e_sources: wp.array[wp.float64], v: wp.array[wp.vec3], latent: float,
                 out: wp.array[wp.float64]):
    """Adds the statistics of particles t, t + threads, t + 2 threads, ... below n to out, for
    thread t of the launch, a block's sums at once."""
    b, lane = wp.tid()
    t = b * wp.block_dim() + lane
    acc = vec_stats()
    if t < threads:
        i = t
        while i < n:
            acc += particle_stats(i, phase, mass, thermal_mode, h, e_air, e_fixed, e_sources, v, latent)
            i += threads
    acc = wp.tile_sum(wp.tile(acc, preserve_type=True))[0]
    if lane == 0:
        for k in range(N_SLOTS):
            if acc[k] != wp.float64(0.0):
                wp.atomic_add(out, k, acc[k])


def eval_reduce_stats(state, model, out: wp.array) -> None:
    """The step's statistics into out (N_SLOTS float64, zeroed by the caller): threads each
    summing PARTICLES_PER_THREAD particles (PARTICLES_PER_GPU_THREAD on a GPU), in blocks that add
    their sums at once."""
    n = state.n
    per = PARTICLES_PER_GPU_THREAD if wp.get_device(model.device).is_cuda else PARTICLES_PER_THREAD
    threads = max(1, -(-n // per))
    wp.launch_tiled(reduce_stats, dim=[tiled_blocks(threads, STATS_BLOCK, model.device)], device=model.device,
                    block_dim=STATS_BLOCK, inputs=[
        n, threads, state.phase, model.mass, model.thermal_mode, state.enthalpy_j, state.e_air, state.e_fixed,
        state.e_sources, state.v, float(model.params.latent), out])


@dataclass
class Stats:
    time_s: float
    step: int
    n_ice: int  # particles labelled ice (moving with the ice bodies)
    n_water: int  # particles labelled water (moving as SPH fluid)
    n_rigid: int  # rigid particles of the scene's objects and colliders (not the drained water's slots)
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
    n_drained: int = 0  # water particles drained through the domain's open faces, cumulative (drains.py)
    drained_mass_kg: float = 0.0  # their mass, cumulative
    energy_in_drains_j: float = 0.0  # minus the enthalpy they took out, cumulative (<= 0 once a warm drop left)

    def as_dict(self) -> dict:
        return asdict(self)

    @property
    def energy_in_total_j(self) -> float:
        """Everything that entered the scene since the start [J]: total_energy_j minus its value at the
        start, exactly (the energy books)."""
        return (self.energy_in_air_j + self.energy_in_sources_j + self.energy_in_fixed_j + self.energy_in_emitters_j
                + self.energy_in_drains_j)


CSV_COLUMNS = ["time_s", "step", "n_ice", "n_water", "ice_mass_kg", "water_mass_kg", "total_energy_j",
               "energy_in_air_j", "energy_in_sources_j", "energy_in_fixed_j", "energy_in_emitters_j",
               "radiation_emitted_j", "radiation_lost_j", "radiation_blocked_j", "n_bodies", "melt_rate_kg_s", "wall_ms_per_step",
               "ice_label_mass_kg", "water_label_mass_kg", "n_drained", "drained_mass_kg", "energy_in_drains_j"]

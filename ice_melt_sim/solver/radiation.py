"""Thermal radiation from heat sources by thermal photons (paper Sec. 4 and Sec. 6).

Every time step each enabled source emits N photons from points uniform on its surface, in
cosine-weighted directions about its normal (a diffuse, Lambertian emitter), each carrying
E_p = eps sigma T_s^4 H dt / N, with dt the step in thermal time (time_step_s x thermal_time_scale).
One device thread per photon walks the voxel lattice with 3D-DDA (Amanatides & Woo 1987) through an
occupancy grid rebuilt from where the particles are now; the first occupied voxel absorbs the photon.

Beyond the paper (Sec. 8 names single-bounce photons as a limitation): with max_bounces = n > 0 a hit
absorbs the fraction `absorptivity` of the photon's energy and re-emits the rest diffusely from the
face it entered, up to n times; the last hit absorbs what is left. Photons leaving the grid are lost.

Books, per step: emitted = absorbed + blocked + lost, where absorbed heats ice, water and conducting
rigid particles (``energy_in_sources_j``), blocked is what insulated or fixed-temperature rigid
objects take (shadowing; they hold no heat of their own) and lost escaped the scene. Without bounces
every addend of a particle's sum is the same E_p, so the sums are identical in any order and the
result is deterministic on the GPU too; a seed fixes the photon streams.
"""

from __future__ import annotations

import math

import numpy as np
import warp as wp

from .neighbour_lanes import tiled_blocks
from .params import ICE, THERMAL_FIXED, THERMAL_INSULATED, WATER

wp.set_module_options({"enable_backward": False})

STEFAN_BOLTZMANN = 5.670374419e-8  # W/(m^2 K^4)
SHAPE_DISC = wp.constant(0)
SHAPE_RECT = wp.constant(1)


@wp.kernel
def mark_occupancy(x: wp.array[wp.vec3], lo: wp.vec3, inv_d: float, dims: wp.vec3i, occ: wp.array[wp.int32]):
    i = wp.tid()
    c = (x[i] - lo) * inv_d
    cx = int(wp.floor(c[0]))
    cy = int(wp.floor(c[1]))
    cz = int(wp.floor(c[2]))
    if cx >= 0 and cy >= 0 and cz >= 0 and cx < dims[0] and cy < dims[1] and cz < dims[2]:
        # the largest index wins where two particles share a voxel: deterministic
        wp.atomic_max(occ, (cz * dims[1] + cy) * dims[0] + cx, i)


@wp.func
def orthonormal_basis(n: wp.vec3) -> wp.mat33:
    """Columns t, b, n with n the given unit vector (Duff et al. 2017)."""
    sign = wp.where(n[2] >= 0.0, 1.0, -1.0)
    a = -1.0 / (sign + n[2])
    b = n[0] * n[1] * a
    t = wp.vec3(1.0 + sign * n[0] * n[0] * a, sign * b, -sign * n[0])
    bb = wp.vec3(b, sign + n[1] * n[1] * a, -n[1])
    return wp.matrix_from_cols(t, bb, n)


@wp.func
def cosine_direction(state: wp.uint32, n: wp.vec3) -> wp.vec3:
    """A direction in the hemisphere about n with pdf cos(theta)/pi (Malley's method)."""
    u1 = wp.randf(state)
    u2 = wp.randf(state)
    r = wp.sqrt(u1)
    phi = 2.0 * wp.pi * u2
    local = wp.vec3(r * wp.cos(phi), r * wp.sin(phi), wp.sqrt(wp.max(0.0, 1.0 - u1)))
    return wp.normalize(orthonormal_basis(n) * local)


@wp.func
def absorptivity(phase: int, a_ice: float, a_water: float, a_rigid: float) -> float:
    if phase == ICE:
        return a_ice
    if phase == WATER:
        return a_water
    return a_rigid


@wp.func
def trace_photon(
    tid: int, seed: int, center: wp.vec3, rot: wp.quat, shape: int, ext: wp.vec2, e_photon: wp.float64,
    lo: wp.vec3, d: float, dims: wp.vec3i, occ: wp.array[wp.int32], phase: wp.array[wp.int32],
    max_bounces: int, a_ice: float, a_water: float, a_rigid: float, absorbed: wp.array[wp.float64],
) -> wp.float64:
    """Photon tid from its birth on the source to its last absorption or its exit: what it leaves
    in the particles it hits goes into absorbed; returns what it carried out of the grid [J]."""
    out = wp.float64(0.0)
    state = wp.rand_init(seed, tid)
    ex = wp.quat_rotate(rot, wp.vec3(1.0, 0.0, 0.0))
    ey = wp.quat_rotate(rot, wp.vec3(0.0, 1.0, 0.0))
    nz = wp.quat_rotate(rot, wp.vec3(0.0, 0.0, 1.0))
    u = wp.randf(state)
    v = wp.randf(state)
    o = center
    if shape == SHAPE_DISC:
        r = ext[0] * wp.sqrt(u)
        phi = 2.0 * wp.pi * v
        o = center + r * wp.cos(phi) * ex + r * wp.sin(phi) * ey
    else:
        o = center + (u - 0.5) * ext[0] * ex + (v - 0.5) * ext[1] * ey
    dirv = cosine_direction(state, nz)
    w = wp.float64(1.0)  # fraction of E_p the photon still carries
    hi = lo + d * wp.vec3(float(dims[0]), float(dims[1]), float(dims[2]))
    bounce = int(0)
    alive = bool(True)
    while alive:
        # clip the ray to the grid box
        t0 = float(0.0)
        t1 = float(1.0e30)
        enter_axis = int(-1)
        for k in range(3):
            if wp.abs(dirv[k]) < 1.0e-12:
                if o[k] < lo[k] or o[k] > hi[k]:
                    t1 = -1.0
            else:
                ta = (lo[k] - o[k]) / dirv[k]
                tb = (hi[k] - o[k]) / dirv[k]
                tn = wp.min(ta, tb)
                tf = wp.max(ta, tb)
                if tn > t0:
                    t0 = tn
                    enter_axis = k
                t1 = wp.min(t1, tf)
        hit = int(-1)
        axis = enter_axis
        t_hit = t0
        if t1 > t0:
            p = o + (t0 + 1.0e-6 * d) * dirv
            cell = wp.vec3i(0, 0, 0)
            step = wp.vec3i(0, 0, 0)
            t_max = wp.vec3(1.0e30)
            t_delta = wp.vec3(1.0e30)
            for k in range(3):
                c = int(wp.floor((p[k] - lo[k]) / d))
                cell[k] = wp.clamp(c, 0, dims[k] - 1)
                if dirv[k] > 0.0:
                    step[k] = 1
                    t_max[k] = (lo[k] + float(cell[k] + 1) * d - o[k]) / dirv[k]
                    t_delta[k] = d / dirv[k]
                elif dirv[k] < 0.0:
                    step[k] = -1
                    t_max[k] = (lo[k] + float(cell[k]) * d - o[k]) / dirv[k]
                    t_delta[k] = -d / dirv[k]
            max_steps = dims[0] + dims[1] + dims[2] + 3
            for _s in range(max_steps):
                j = occ[(cell[2] * dims[1] + cell[1]) * dims[0] + cell[0]]
                if j >= 0:
                    hit = j
                    break
                # advance to the next voxel across the nearest face
                k = int(0)
                if t_max[1] < t_max[k]:
                    k = 1
                if t_max[2] < t_max[k]:
                    k = 2
                t_hit = t_max[k]
                axis = k
                cell[k] = cell[k] + step[k]
                if cell[k] < 0 or cell[k] >= dims[k]:
                    break
                t_max[k] = t_max[k] + t_delta[k]
        if hit < 0:
            out = w * e_photon
            alive = False
        else:
            a = wp.float64(absorptivity(phase[hit], a_ice, a_water, a_rigid))
            if bounce >= max_bounces or axis < 0:
                a = wp.float64(1.0)  # last allowed hit (or born inside a voxel): absorb the rest
            wp.atomic_add(absorbed, hit, a * w * e_photon)
            w = w * (wp.float64(1.0) - a)
            if w <= wp.float64(0.0):
                alive = False
            else:
                # re-emit diffusely from the face the photon entered, pointing back where it came from
                n = wp.vec3(0.0)
                n[axis] = wp.where(dirv[axis] > 0.0, -1.0, 1.0)
                o = o + t_hit * dirv + 1.0e-3 * d * n
                dirv = cosine_direction(state, n)
                bounce += 1
    return out


# The photons' lost energy and the particles' blocked energy are each one float64 slot: a block of
# RADIATION_BLOCK threads adds its sum once (wp.tile_sum), where one add per photon or particle put
# most of them on the same address (Fig. 8's heater loses 63 % of its 100k photons a step). On the
# CPU a block is one thread: the same adds in the same order.
RADIATION_BLOCK = 256


@wp.kernel
def trace_photons(
    n_photons: int, seed: int, center: wp.vec3, rot: wp.quat, shape: int, ext: wp.vec2, e_photon: wp.float64,
    lo: wp.vec3, d: float, dims: wp.vec3i, occ: wp.array[wp.int32], phase: wp.array[wp.int32],
    max_bounces: int, a_ice: float, a_water: float, a_rigid: float,
    absorbed: wp.array[wp.float64], lost: wp.array[wp.float64],
):
    b, lane = wp.tid()
    i = b * wp.block_dim() + lane
    e_lost = wp.float64(0.0)
    if i < n_photons:
        e_lost = trace_photon(i, seed, center, rot, shape, ext, e_photon, lo, d, dims, occ, phase, max_bounces,
                              a_ice, a_water, a_rigid, absorbed)
    tot = wp.tile_sum(wp.tile(e_lost))[0]
    if lane == 0 and tot > wp.float64(0.0):
        wp.atomic_add(lost, 0, tot)


@wp.kernel
def deposit(n: int, absorbed: wp.array[wp.float64], thermal_mode: wp.array[wp.int32], h: wp.array[wp.float64],
            e_sources: wp.array[wp.float64], blocked: wp.array[wp.float64]):
    b, lane = wp.tid()
    i = b * wp.block_dim() + lane
    e_blocked = wp.float64(0.0)
    if i < n:
        e = absorbed[i]
        if e > wp.float64(0.0):
            mode = thermal_mode[i]
            if mode == THERMAL_INSULATED or mode == THERMAL_FIXED:
                e_blocked = e
            else:
                h[i] = h[i] + e
                e_sources[i] = e_sources[i] + e
            absorbed[i] = wp.float64(0.0)
    tot = wp.tile_sum(wp.tile(e_blocked))[0]
    if lane == 0 and tot > wp.float64(0.0):
        wp.atomic_add(blocked, 0, tot)


class Radiation:
    """Occupancy grid over the domain and per-step photon tracing for all enabled sources."""

    def __init__(self, model):
        self.model = model
        dev = model.device
        d = model.scene.voxel_size_m
        # cells coincide with the voxel lattice (centres at (i + 1/2) d): particles on the lattice
        # fall in their own voxel
        self.lo = np.floor(model.domain_lo / d) * d
        hi = np.ceil(model.domain_hi / d) * d
        self.dims = np.maximum(1, np.round((hi - self.lo) / d).astype(int))
        ncell = int(np.prod(self.dims))
        if ncell > 400_000_000:
            raise ValueError(f"radiation grid of {self.dims.tolist()} voxels is too large: shrink domain")
        self.ncell = ncell
        self.occ = None  # allocated when a source first shines (sources may be added at run time)
        self.absorbed = wp.zeros(model.capacity, dtype=wp.float64, device=dev)
        self.acc = wp.zeros(2, dtype=wp.float64, device=dev)  # lost, blocked (cumulative) [J]
        self.emitted_j = 0.0  # cumulative, host (exact: N E_p per source per step)

    def photon_energy_j(self, src, dt_thermal: float) -> float:
        return src.emissivity * STEFAN_BOLTZMANN * src.temperature_k**4 * src.area_m2 * dt_thermal / src.photons_per_step

    def step(self, state, sources, step_index: int) -> None:
        active = [(k, s) for k, s in enumerate(sources) if s.enabled]
        if not active or state.n == 0:
            return
        m = self.model
        sc = m.scene
        dev = m.device
        d = sc.voxel_size_m
        if self.occ is None:
            self.occ = wp.empty(self.ncell, dtype=wp.int32, device=dev)
        self.occ.fill_(-1)
        wp.launch(mark_occupancy, dim=state.n, device=dev,
                  inputs=[state.x, wp.vec3(*self.lo), 1.0 / d, wp.vec3i(*self.dims.tolist()), self.occ])
        rad = sc.radiation
        dt_thermal = sc.time_step_s * m.params.thermal_scale  # the live value (Params), not the scene file
        for k, s in active:
            ep = self.photon_energy_j(s, dt_thermal)
            seed = (sc.seed * 1_000_003 + step_index * 7_919 + k * 104_729 + 12_345) % (2**31 - 1)
            ext = (s.radius_m, 0.0) if s.shape == "disc" else s.size_m
            wp.launch_tiled(trace_photons, dim=[tiled_blocks(s.photons_per_step, RADIATION_BLOCK, dev)], device=dev,
                            block_dim=RADIATION_BLOCK, inputs=[
                int(s.photons_per_step), int(seed), wp.vec3(*s.pose.position_m), wp.quat(*s.pose.orientation_xyzw),
                SHAPE_DISC if s.shape == "disc" else SHAPE_RECT, wp.vec2(*ext), wp.float64(ep),
                wp.vec3(*self.lo), float(d), wp.vec3i(*self.dims.tolist()), self.occ, state.phase,
                int(rad.max_bounces), rad.absorptivity_ice, rad.absorptivity_water, rad.absorptivity_rigid,
                self.absorbed, self.acc[0:1]])
            self.emitted_j += ep * s.photons_per_step
        wp.launch_tiled(deposit, dim=[tiled_blocks(state.n, RADIATION_BLOCK, dev)], device=dev,
                        block_dim=RADIATION_BLOCK, inputs=[
            state.n, self.absorbed, m.thermal_mode, state.enthalpy_j, state.e_sources, self.acc[1:2]])

    def books(self, acc_host=None) -> tuple[float, float, float]:
        """(emitted, lost, blocked) cumulative [J]; acc_host: acc already copied to the host
        (the step's statistics copy it into their buffer: one read a step), else read here."""
        lost, blocked = self.acc.numpy() if acc_host is None else acc_host
        return self.emitted_j, float(lost), float(blocked)


def view_factor_coaxial_discs(r_emitter: float, r_receiver: float, distance: float) -> float:
    """F_1->2 from a disc of radius r1 to a parallel coaxial disc of radius r2 at the given distance."""
    R1, R2 = r_emitter / distance, r_receiver / distance
    X = 1.0 + (1.0 + R2 * R2) / (R1 * R1)
    return 0.5 * (X - math.sqrt(X * X - 4.0 * (R2 / R1) ** 2))

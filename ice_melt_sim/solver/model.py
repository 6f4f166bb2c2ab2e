"""Model (what does not change during a run), State (what does) and Control (inputs), in the shape
of NVIDIA Newton: ``solver.step(state_in, state_out, control, dt)``.

Units: SI throughout. Arrays are sized to the capacity (initial particles plus what the emitters
can pour); only the first ``state.n`` entries are live.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import warp as wp

from ..scene.schema import (INTERFACIAL_K_ICE_REF, INTERFACIAL_K_WATER_REF, INTERFACIAL_REFERENCE_VOXEL_M,
                             Scene)
from . import params as P
from .colliders import ColliderControl
from .contact import contact_substep_limit, rigid_face_normals
from .phase_change import init_enthalpy
from .voxelize import voxelize_colliders, voxelize_scene


@dataclass
class Model:
    device: wp.context.Device
    scene: Scene
    base_dir: Path
    params: P.Params  # host copy of the kernel parameter struct (t_air comes from Control)
    capacity: int
    n_initial: int
    # per particle, static once the particle exists (emission fills the tail)
    mass: wp.array  # [kg]
    thermal_mode: wp.array  # THERMAL_*
    rigid_c: wp.array  # specific heat of rigid particles [J/(kg K)], 0 elsewhere
    rigid_k: wp.array  # conductivity of rigid particles [W/(m K)], 0 elsewhere
    object_id: wp.array  # index into scene.objects; -1 for emitted water
    body_group: wp.array  # initial body grouping: objects of one scene `group` share an index
    pinned: wp.array  # 1 where the object is pinned
    voxel_ijk: wp.array  # initial lattice index (vec3i); voxel centre = (ijk + 1/2) d
    face_normal: wp.array  # rigid particles on a flat face: outward lattice-axis normal; else 0
    object_names: list[str]
    object_counts: list[int]
    # kinematic colliders (colliders.py): their particles are [collider_first, + n_collider_particles)
    collider_of: wp.array  # collider index of each particle, -1 elsewhere
    collider_offset: wp.array  # x_i - p_0 at the initial pose [m], world axes; 0 elsewhere
    collider_first: int
    n_collider_particles: int
    collider_counts: list[int]
    collider_radius_m: list[float]  # farthest particle from each collider's frame origin
    domain_lo: np.ndarray
    domain_hi: np.ndarray
    substep_limits_s: dict[str, float]
    bodies_can_move: bool  # something (fluid, gravity, an initial velocity) can set ice moving

    @property
    def voxel_size_m(self) -> float:
        return self.scene.voxel_size_m


@dataclass
class State:
    n: int  # live particles
    x: wp.array  # position [m]
    v: wp.array  # velocity [m/s]
    h: wp.array  # enthalpy [J] (float64), reference: ice at the melting point
    temperature: wp.array  # [K] (derived from h and phase)
    phase: wp.array  # 0 ice, 1 water, 2 rigid
    body_id: wp.array  # ice body label, -1 where none
    f_fluid: wp.array  # force of the water on boundary (ice, rigid) particles [N]
    e_air: wp.array  # cumulative heat from the air into each particle [J] (float64)
    e_fixed: wp.array  # cumulative heat out of each fixed-temperature particle into the scene [J]
    e_sources: wp.array  # cumulative radiant heat absorbed [J]
    e_emitted: wp.array  # (1,) cumulative enthalpy brought in by emitted water [J] (float64)
    time_s: float = 0.0
    step: int = 0

    def assign(self, other: "State") -> None:
        for name in ("x", "v", "h", "temperature", "phase", "body_id", "f_fluid", "e_air", "e_fixed",
                     "e_sources", "e_emitted"):
            wp.copy(getattr(self, name), getattr(other, name))
        self.n, self.time_s, self.step = other.n, other.time_s, other.step


@dataclass
class Control:
    """Inputs that may change between any two steps."""
    ambient_temperature_k: float
    heat_transfer_coefficient_w_m2k: float
    heat_sources: list = field(default_factory=list)  # scene.schema.HeatSource, validated
    colliders: ColliderControl | None = None  # pose commands of the kinematic colliders


def emitter_capacity(scene: Scene) -> int:
    d = scene.voxel_size_m
    m = scene.materials.water.density_kg_m3 * d**3
    total = 0
    for e in scene.emitters:
        t = max(0.0, min(e.stop_s, scene.duration_s) - e.start_s)
        total += int(math.ceil(e.flow_rate_kg_s * t / m)) + 4 * _disc_count(e, scene) + 16
    return total


def _disc_count(e, scene) -> int:
    return len(disc_offsets(e, scene))


def disc_offsets(e, scene) -> np.ndarray:
    """Lattice points (m) of the nozzle disc, in the plane normal to the jet, around its centre."""
    d = scene.voxel_size_m
    area = e.flow_rate_kg_s / (scene.materials.water.density_kg_m3 * e.speed_m_s)
    radius = math.sqrt(area / math.pi)
    n = int(math.ceil(radius / d)) + 1
    a = np.asarray(e.direction)
    u = np.cross(a, [1.0, 0, 0] if abs(a[0]) < 0.9 else [0, 1.0, 0])
    u /= np.linalg.norm(u)
    w = np.cross(a, u)
    pts = [(i * d, j * d) for i in range(-n, n + 1) for j in range(-n, n + 1)
           if (i * d) ** 2 + (j * d) ** 2 <= radius * radius]
    if not pts:
        pts = [(0.0, 0.0)]
    return np.array([pi * u + pj * w for pi, pj in pts])


def build_model(scene: Scene, base_dir: Path, device=None) -> tuple[Model, State, Control]:
    device = wp.get_device(device)
    d = scene.voxel_size_m
    mat = scene.materials
    voxels = voxelize_scene(scene.objects, d, base_dir, device)
    col_voxels = voxelize_colliders(scene.colliders, voxels, scene.objects, d, base_dir, device)  # may take water
    counts = [len(v) for v in voxels]
    n_obj = sum(counts)
    col_counts = [len(v) for v in col_voxels]
    voxels = voxels + col_voxels
    n0 = n_obj + sum(col_counts)
    capacity = n0 + emitter_capacity(scene)
    if scene.solver.max_particles is not None:
        capacity = max(n0, min(capacity, scene.solver.max_particles)) if scene.emitters else n0

    ijk = np.concatenate(voxels).astype(np.int32)
    pos = (ijk.astype(np.float64) + 0.5) * d
    vel = np.zeros((n0, 3), np.float32)
    phase = np.empty(n0, np.int32)
    mass = np.empty(n0, np.float32)
    temp = np.empty(n0, np.float32)
    mode = np.empty(n0, np.int32)
    rc = np.zeros(n0, np.float32)
    rk = np.zeros(n0, np.float32)
    obj = np.empty(n0, np.int32)
    pin = np.zeros(n0, np.int32)
    col_of = np.full(n0, -1, np.int32)
    col_off = np.zeros((n0, 3), np.float32)
    col_radius = []
    start = n_obj
    for k, (c, cnt) in enumerate(zip(scene.colliders, col_counts)):
        s = slice(start, start + cnt)
        start += cnt
        obj[s] = len(scene.objects) + k
        col_of[s] = k
        off = (ijk[s].astype(np.float64) + 0.5) * d - np.asarray(c.pose.position_m)
        col_off[s] = off
        col_radius.append(float(np.linalg.norm(off, axis=1).max()))
        th = c.thermal
        # kinematic: mass and heat capacity play no part (fixed: H never changes; insulated: no flow)
        phase[s], mass[s], temp[s] = P.RIGID, 7800.0 * d**3, th.temperature_k
        mode[s] = P.THERMAL_FIXED if th.mode == "fixed" else P.THERMAL_INSULATED
        rc[s], rk[s] = 500.0, th.conductivity_w_mk
    start = 0
    for k, (o, cnt) in enumerate(zip(scene.objects, counts)):
        s = slice(start, start + cnt)
        start += cnt
        obj[s] = k
        temp[s] = o.temperature_k
        pin[s] = 1 if o.pinned else 0
        if o.material == "ice":
            phase[s], mass[s], mode[s] = P.ICE, mat.ice.density_kg_m3 * d**3, P.THERMAL_CONDUCTING
            r = (ijk[s].astype(np.float64) + 0.5) * d
            r -= r.mean(axis=0)
            vel[s] = np.asarray(o.velocity_m_s) + np.cross(np.asarray(o.angular_velocity_rad_s), r)
        elif o.material == "water":
            phase[s], mass[s], mode[s] = P.WATER, mat.water.density_kg_m3 * d**3, P.THERMAL_CONDUCTING
            vel[s] = o.velocity_m_s
        else:
            th = o.thermal
            phase[s], mass[s] = P.RIGID, th.density_kg_m3 * d**3
            mode[s] = {"insulated": P.THERMAL_INSULATED, "conducting": P.THERMAL_CONDUCTING,
                       "fixed": P.THERMAL_FIXED}[th.mode]
            rc[s], rk[s] = th.specific_heat_j_kgk, th.conductivity_w_mk

    tm, L = mat.ice.melting_point_k, mat.ice.latent_heat_j_kg

    # domain: what the scene holds, grown by the margin, unless given
    if scene.domain.min_m is not None:
        lo, hi = np.array(scene.domain.min_m), np.array(scene.domain.max_m)
    else:
        pts = [pos]  # colliders included where they start; give domain.min_m/max_m for a robot's reach
        pts += [np.asarray(e.position_m)[None] for e in scene.emitters]
        allp = np.concatenate(pts)
        lo = allp.min(axis=0) - scene.domain.margin_m - d
        hi = allp.max(axis=0) + scene.domain.margin_m + d

    sv = scene.solver
    hsup = sv.smoothing_factor * d
    p = P.Params()
    p.d, p.h, p.r_contact = d, hsup, sv.contact_radius_factor * d
    p.heat_op = P.HEAT_PAPER if sv.heat_operator == "paper" else P.HEAT_BROOKSHAW
    p.t_melt, p.latent = tm, L
    p.c_ice, p.c_water = mat.ice.specific_heat_j_kgk, mat.water.specific_heat_j_kgk
    p.k_ice, p.k_water = mat.ice.conductivity_w_mk, mat.water.conductivity_w_mk
    p.h_air = scene.ambient.heat_transfer_coefficient_w_m2k
    p.thermal_scale = scene.thermal_time_scale
    p.rho0 = mat.water.density_kg_m3
    p.sound_speed = sv.sound_speed_m_s
    if sv.pressure_model == "tait":
        p.eos_gamma = sv.tait_exponent
        p.eos_b = p.rho0 * sv.sound_speed_m_s**2 / sv.tait_exponent
    else:
        p.eos_gamma, p.eos_b = 1.0, p.rho0 * sv.sound_speed_m_s**2
    p.alpha_visc = sv.artificial_viscosity
    p.mu = mat.water.viscosity_pa_s
    p.w_norm = 1.0 / P.poly6_lattice_sum(d, hsup)
    p.grad_norm = 1.0 / P.spiky_gradient_lattice_moment(d, hsup)
    p.k_w, p.k_ice_w = interfacial_coefficients(scene)
    p.r_min = 0.5 * d
    p.gravity = wp.vec3(*scene.gravity_m_s2)
    p.domain_lo, p.domain_hi = wp.vec3(*lo), wp.vec3(*hi)

    limits = substep_limits(scene, p, mode, rk, rc, mass, phase, pin)
    can_move = scene.rigid_bodies_enabled and bodies_can_move(scene)

    body_group = np.full(n0, -1, np.int32)  # colliders: no body
    body_group[:n_obj] = group_index(scene)[obj[:n_obj]]

    def dev(a, dtype, fill=0):
        full = np.full((capacity,) + a.shape[1:], fill, dtype=a.dtype)
        full[:n0] = a
        return wp.array(full, dtype=dtype, device=device)

    model = Model(
        device=device, scene=scene, base_dir=base_dir, params=p, capacity=capacity, n_initial=n0,
        mass=dev(mass, float), thermal_mode=dev(mode, wp.int32), rigid_c=dev(rc, float),
        rigid_k=dev(rk, float), object_id=dev(obj, wp.int32, -1),
        body_group=dev(body_group, wp.int32, -1),
        pinned=dev(pin, wp.int32),
        voxel_ijk=dev(ijk, wp.vec3i), face_normal=dev(rigid_face_normals(ijk, obj, phase == P.RIGID), wp.vec3),
        object_names=[o.name for o in scene.objects], object_counts=counts,
        collider_of=dev(col_of, wp.int32, -1), collider_offset=dev(col_off, wp.vec3), collider_first=n_obj,
        n_collider_particles=n0 - n_obj, collider_counts=col_counts, collider_radius_m=col_radius,
        domain_lo=lo, domain_hi=hi, substep_limits_s=limits, bodies_can_move=can_move)
    zeros64 = np.zeros(n0, np.float64)
    state = State(
        n=n0, x=dev(pos.astype(np.float32), wp.vec3), v=dev(vel, wp.vec3), h=dev(zeros64, wp.float64),
        temperature=dev(temp, float), phase=dev(phase, wp.int32), body_id=dev(np.full(n0, -1, np.int32), wp.int32, -1),
        f_fluid=dev(np.zeros((n0, 3), np.float32), wp.vec3), e_air=dev(zeros64, wp.float64),
        e_fixed=dev(zeros64, wp.float64), e_sources=dev(zeros64, wp.float64),
        e_emitted=wp.zeros(1, dtype=wp.float64, device=device))
    # enthalpy relative to ice at T_m, by the same function the solver inverts
    wp.launch(init_enthalpy, dim=n0, device=device,
              inputs=[p, state.phase, state.temperature, model.mass, model.rigid_c, state.h])
    control = Control(ambient_temperature_k=scene.ambient.temperature_k,
                      heat_transfer_coefficient_w_m2k=scene.ambient.heat_transfer_coefficient_w_m2k,
                      heat_sources=[hs.model_copy() for hs in scene.heat_sources],
                      colliders=ColliderControl.from_scene(scene.colliders, col_radius))
    return model, state, control


def group_index(scene: Scene) -> np.ndarray:
    """Per object, the index of its body group: objects sharing a `group` name share the index of
    the first of them; every other object has its own."""
    first: dict[str, int] = {}
    out = np.arange(len(scene.objects), dtype=np.int32)
    for k, o in enumerate(scene.objects):
        if o.group is not None:
            out[k] = first.setdefault(o.group, k)
    return out


def bodies_can_move(scene: Scene) -> bool:
    return bool(scene.colliders) or scene.fluid_enabled or float(np.linalg.norm(scene.gravity_m_s2)) > 0 or any(
        any(o.velocity_m_s) or any(o.angular_velocity_rad_s) for o in scene.objects)


def interfacial_coefficients(scene: Scene) -> tuple[float, float]:
    """(k_w, k_ice) of Eq. 4 [N m]: the scene's values, or the 5 mm reference values scaled by
    (d / 5 mm)^4. Eq. 4 sums ~1/d per neighbour while a particle's weight goes as d^3, so this
    keeps drops the same size in voxels, and their behaviour the same, at any resolution."""
    w = scene.materials.water
    s = (scene.voxel_size_m / INTERFACIAL_REFERENCE_VOXEL_M) ** 4
    kw = w.interfacial_k_water_n_m if w.interfacial_k_water_n_m is not None else INTERFACIAL_K_WATER_REF * s
    ki = w.interfacial_k_ice_n_m if w.interfacial_k_ice_n_m is not None else INTERFACIAL_K_ICE_REF * s
    return kw, ki


def substep_limits(scene: Scene, p: P.Params, mode, rk, rc, mass, phase, pin=None) -> dict[str, float]:
    """Largest stable substep [s] for each process; the solver takes the smallest."""
    d = scene.voxel_size_m
    mat = scene.materials
    out: dict[str, float] = {}
    # explicit heat: dt * sum_j C_ij / (m c) <= 1/2 with kbar <= 2 k_i, for every material present
    offs = P.lattice_offsets(d, max(p.r_contact, p.h if p.heat_op == P.HEAT_PAPER else 0.0))
    r = np.linalg.norm(offs, axis=1)
    r = r[r > 0]
    if p.heat_op == P.HEAT_PAPER:
        per_k = np.sum(d**6 * np.where(r < p.h, 45.0 / (math.pi * p.h**6) * (p.h - r), 0.0))
    else:
        qd = d / p.r_contact
        s = np.where(r < p.r_contact, (1 - (r / p.r_contact) ** 2) / (1 - qd * qd), 0.0)
        per_k = np.sum(d * s * s)
    cands = []
    has = lambda ph: bool(np.any(phase == ph))  # noqa: E731
    ice_m = mat.ice.density_kg_m3 * d**3
    if has(P.ICE) or has(P.WATER) or scene.emitters:
        cands.append((ice_m * mat.ice.specific_heat_j_kgk, mat.ice.conductivity_w_mk))
        cands.append((ice_m * mat.water.specific_heat_j_kgk, mat.water.conductivity_w_mk))
    cond = (phase == P.RIGID) & (mode == P.THERMAL_CONDUCTING)
    if np.any(cond):
        cands.append((float(np.min(mass[cond] * rc[cond])), float(np.max(rk[cond]))))
    air = p.h_air * 6 * d * d
    heat = min((mc / (2 * k * per_k + air) for mc, k in cands if 2 * k * per_k + air > 0), default=math.inf)
    out["heat"] = 0.5 * heat / p.thermal_scale
    if scene.fluid_enabled and (has(P.WATER) or has(P.ICE) or scene.emitters):
        out["sound"] = scene.solver.cfl_number * p.h / p.sound_speed
        g = float(np.linalg.norm(scene.gravity_m_s2))
        if g > 0:
            out["gravity"] = 0.25 * math.sqrt(p.h / g)
        if p.mu > 0:
            out["viscosity"] = 0.125 * p.h * p.h * p.rho0 / p.mu
        # Eq. 4 on a particle at a flat surface (one-sided lattice sum sum z_j/r_j^2 = 4.33/d)
        # plus one neighbour at the distance floor: the largest tension acceleration in practice
        kmax = max(p.k_w, p.k_ice_w)
        if kmax > 0:
            a_t = kmax * (4.34 / d + 1.0 / p.r_min) / ice_m
            out["interfacial_tension"] = 0.25 * math.sqrt(p.h / a_t)
    # ice bodies in contact: only where something can set them moving
    free_ice = bool(np.any((phase == P.ICE) & (pin == 0))) if pin is not None else has(P.ICE)
    if scene.rigid_bodies_enabled and bodies_can_move(scene) and (free_ice or has(P.WATER) or scene.emitters):
        out["contact"] = contact_substep_limit(scene)
    # a collider point moves at most max_jump_m per step: keep that under 0.2 d per substep, so a
    # contact builds up over several substeps and water is not stepped through
    if scene.colliders:
        v_max = max(c.max_jump_m for c in scene.colliders) / scene.time_step_s
        out["colliders"] = 0.2 * d / v_max
    return out

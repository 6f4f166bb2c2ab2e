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

from ..scene.schema import (DOMAIN_FACES, INTERFACIAL_K_ICE_REF, INTERFACIAL_K_WATER_REF, INTERFACIAL_REFERENCE_VOXEL_M,
                             Scene)
from . import params as P
from .colliders import ColliderControl
from .contact import contact_substep_limit, rigid_face_normals, rigid_open_faces
from .phase_change import init_enthalpy
from .voxelize import shell_mask, voxelize_colliders, voxelize_scene


# Scene fields that may change while a simulation runs (the ROS node's live parameters).
LIVE_FIELDS = ("ambient.temperature_k", "ambient.heat_transfer_coefficient_w_m2k", "thermal_time_scale",
               "gravity_m_s2", "contact.friction")


@dataclass
class Model:
    """What does not change while a scene runs, except through ``update_live`` (which the solver
    is told of by ``Solver.notify_model_changed``). Per-particle arrays have ``capacity`` entries
    (the initial particles, then room for what emitters pour); the first ``State.n`` are live."""
    device: wp.context.Device
    scene: Scene  # the validated scene, live fields as currently in force
    base_dir: Path  # folder the scene's relative mesh paths are relative to
    params: P.Params  # host copy of the kernel parameter struct (ambient inputs come from Control)
    capacity: int  # particles the arrays hold
    n_initial: int  # particles at the start (objects, then colliders)
    mass: wp.array
    """(capacity,) float32 [kg]; static once the particle exists (emission fills the tail)"""
    thermal_mode: wp.array
    """(capacity,) int32, THERMAL_INSULATED / CONDUCTING / FIXED"""
    rigid_c: wp.array
    """(capacity,) float32, specific heat of rigid particles [J/(kg K)], 0 elsewhere"""
    rigid_k: wp.array
    """(capacity,) float32, conductivity of rigid particles [W/(m K)], 0 elsewhere"""
    object_id: wp.array
    """(capacity,) int32, index into scene.objects (colliders follow: len(objects) + k); -1 for emitted water"""
    body_group: wp.array
    """(capacity,) int32, initial body grouping: objects of one scene `group` share an index; -1 colliders"""
    pinned: wp.array
    """(capacity,) int32, 1 where the object is pinned"""
    voxel_ijk: wp.array
    """(capacity,) vec3i, initial lattice index; voxel centre = (ijk + 1/2) d [m]"""
    face_normal: wp.array
    """(capacity,) vec3, rigid particles on a flat face: outward lattice-axis normal (unit); else 0"""
    open_faces: wp.array
    """(capacity,) int32, rigid particles: a bit per open voxel face (contact.rigid_open_faces); else 0"""
    water_friction: wp.array
    """(capacity,) float32, a boundary particle's factor on the water's wall viscosity (its object's
    water_friction; 1 for ice and colliders)"""
    object_names: list[str]
    object_counts: list[int]  # particles per scene object
    collider_of: wp.array
    """(capacity,) int32, collider index of each particle, -1 elsewhere; colliders' particles are
    [collider_first, collider_first + n_collider_particles)"""
    collider_offset: wp.array
    """(capacity,) vec3, x_i - p_0 at the collider's initial pose [m], world axes; 0 elsewhere"""
    collider_first: int
    n_collider_particles: int
    collider_counts: list[int]
    collider_radius_m: list[float]  # farthest particle from each collider's frame origin [m]
    domain_lo: np.ndarray  # (3,) float64 [m], the box water and ice bodies stay in
    domain_hi: np.ndarray  # (3,) float64 [m]
    substep_limits_s: dict[str, float]  # largest stable substep per process [s]
    bodies_can_move: bool  # something (fluid, gravity, an initial velocity) can set ice moving

    @property
    def voxel_size_m(self) -> float:
        return self.scene.voxel_size_m

    def live_limits(self, scene: Scene) -> dict[str, float]:
        """The substep limits under `scene`'s live settings (explicit heat scales with
        1 / thermal_time_scale; nothing else live changes a limit)."""
        limits = dict(self.substep_limits_s)
        if "heat" in limits:
            limits["heat"] *= self.scene.thermal_time_scale / scene.thermal_time_scale
        return limits

    def update_live(self, scene: Scene) -> set[str]:
        """Take `scene`, which differs from the model's in LIVE_FIELDS only (already validated),
        and update the parameters derived from them. Returns the dotted paths that changed; the
        caller tells the solver (notify_model_changed) and the Control (ambient inputs)."""
        changed = {path for path in LIVE_FIELDS if _field(scene, path) != _field(self.scene, path)}
        self.substep_limits_s = self.live_limits(scene)
        self.params.thermal_scale = scene.thermal_time_scale
        self.params.gravity = wp.vec3(*scene.gravity_m_s2)
        self.scene = scene
        return changed


def _field(scene: Scene, path: str):
    v = scene
    for name in path.split("."):
        v = getattr(v, name)
    return v


def live_value(scene: Scene, path: str):
    """A scene field by dotted path, as a parameter holds it (tuples as lists)."""
    v = _field(scene, path)
    return list(v) if isinstance(v, tuple) else v


@dataclass
class State:
    """What changes every substep. Arrays have Model.capacity entries; the first n are live."""
    n: int  # live particles
    x: wp.array
    """(capacity,) vec3, position [m]"""
    v: wp.array
    """(capacity,) vec3, velocity [m/s]"""
    enthalpy_j: wp.array
    """(capacity,) float64, enthalpy [J], reference: ice at the melting point (so 0..m L is
    the latent band of a melting particle)"""
    temperature: wp.array
    """(capacity,) float32 [K], derived from enthalpy_j and phase"""
    phase: wp.array
    """(capacity,) int32, 0 ice, 1 water, 2 rigid"""
    body_id: wp.array
    """(capacity,) int32, ice body label, -1 where none"""
    f_fluid: wp.array
    """(capacity,) vec3, force of the water on boundary (ice, rigid) particles [N]"""
    e_air: wp.array
    """(capacity,) float64, cumulative heat from the air into each particle [J]"""
    e_fixed: wp.array
    """(capacity,) float64, cumulative heat out of each fixed-temperature particle into the scene [J]"""
    e_sources: wp.array
    """(capacity,) float64, cumulative radiant heat absorbed [J]"""
    e_emitted: wp.array
    """(1,) float64, cumulative enthalpy brought in by emitted water [J]"""
    drained: wp.array
    """(3,) float64, the water drained through the domain's open faces (drains.py), cumulative:
    particles, mass [kg], enthalpy [J]"""
    time_s: float = 0.0  # simulation time [s]
    step: int = 0  # whole steps taken
    n_sim: int = -1
    """slots the substeps advance: the n live particles, then slots parked for an emitter to fill
    (emitters.py: insulated rigid particles far outside the domain, in no body or collider), so
    that a captured graph, whose launches are n_sim wide, survives an emission; n until an emitter
    parks slots (-1 at construction means n)"""

    def __post_init__(self):
        if self.n_sim < 0:
            self.n_sim = self.n

    def assign(self, other: "State") -> None:
        for name in ("x", "v", "enthalpy_j", "temperature", "phase", "body_id", "f_fluid", "e_air", "e_fixed",
                     "e_sources", "e_emitted", "drained"):
            wp.copy(getattr(self, name), getattr(other, name))
        self.n, self.n_sim, self.time_s, self.step = other.n, other.n_sim, other.time_s, other.step


@dataclass
class Control:
    """Inputs that may change between any two steps."""
    ambient_temperature_k: float  # air temperature [K]
    heat_transfer_coefficient_w_m2k: float  # air-side Newton cooling coefficient [W/(m^2 K)]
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
    """Lattice points [m] of the nozzle disc, in the plane normal to the jet, around its centre: the
    ceil(A / d^2) points nearest the centre, A = flow / (rho v) the jet's cross-section. Then a
    layer of them carries count d^3 rho, it leaves every count d^3 rho / flow seconds, and
    consecutive layers are count d^2 / A >= 1 voxel apart along the jet: the mass flow is exact and
    no particle is emitted closer than a voxel to the one before it. (Taking the points inside the
    circle of area A instead gave a single point for a jet 2 voxels across, A = 3 d^2, with layers
    a third of a voxel apart: the paper's Fig. 7 pour, as shipped, blew the particles apart and
    through the glass.) A jet thinner than a voxel (A < d^2) is one particle a layer, more than a
    voxel apart: a string of drops with the right flow. The points are shifted to centre the disc on the nozzle."""
    d = scene.voxel_size_m
    area = e.flow_rate_kg_s / (scene.materials.water.density_kg_m3 * e.speed_m_s)
    count = max(1, int(math.ceil(area / (d * d) - 1e-9)))
    n = int(math.ceil(math.sqrt(count / math.pi))) + 2
    a = np.asarray(e.direction)
    u = np.cross(a, [1.0, 0, 0] if abs(a[0]) < 0.9 else [0, 1.0, 0])
    u /= np.linalg.norm(u)
    w = np.cross(a, u)
    ij = np.array([(i, j) for i in range(-n, n + 1) for j in range(-n, n + 1)], dtype=float)
    # nearest first; ties (points on one ring) in a fixed order, so the disc is the same every run
    order = np.lexsort((ij[:, 1], ij[:, 0], np.round(np.hypot(ij[:, 0], ij[:, 1]), 9)))
    pts = ij[order[:count]] * d
    pts -= pts.mean(axis=0)  # the stream centred on the nozzle (3 points: an L, off by d / 3)
    return pts[:, :1] * u + pts[:, 1:] * w


def shell_depth_voxels(scene: Scene) -> int:
    """How deep [voxels] a hollowed rigid object keeps its voxels (solver.hollow_rigid_objects):
    one more than the farthest any process reaches into a solid from a particle outside it, over
    d. The reaches: the SPH kernel (r_e, and the water's table of neighbours 1 % past it), heat's
    and the contacts' radii (r_contact; d plus the kept candidates' skin), the wetted films'
    solids (sqrt((1 + FILM_GAP)^2 + 1/2) = 3.08 d: wetted_contacts.solid_term) and the
    iso-surfaces' smoothing radius. A test only for whether a solid is near (the films' clear
    surface) needs none of it: the nearest voxel of a solid to a point outside it is on its outside."""
    from .wetted_contacts import FILM_GAP

    sv = scene.solver
    reach = max(1.01 * sv.smoothing_factor, sv.contact_radius_factor, 1.25,
                math.sqrt((1.0 + float(FILM_GAP)) ** 2 + 0.5), scene.surfaces.smoothing_radius_voxels)
    return int(math.ceil(reach)) + 1


def hollow_mask(scene: Scene, object_voxels: list[np.ndarray], n: int) -> np.ndarray:
    """(n,) bool over the particles in voxelisation order (the objects', then the colliders'):
    False for the interior of a rigid object that neither conducts heat nor moves (insulated or
    fixed: solver.hollow_rigid_objects), deeper than shell_depth_voxels below its outside. No
    particle outside an object reaches its interior (shell_depth_voxels), so nothing there is ever
    read: the same results with fewer particles (an icicle's 12 mm roof at 0.5 mm voxels keeps
    10 of its 24 layers). A conducting object keeps every voxel: heat flows through its inside."""
    keep = np.ones(n, bool)
    if not scene.solver.hollow_rigid_objects:
        return keep
    depth = shell_depth_voxels(scene)
    start = 0
    for o, ijk in zip(scene.objects, object_voxels):
        if o.material == "rigid" and o.thermal.mode != "conducting":
            keep[start:start + len(ijk)] = shell_mask(ijk, depth)
        start += len(ijk)
    return keep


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
    friction = np.ones(n0, np.float32)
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
            friction[s] = o.water_friction

    # the faces of the rigid voxels from every voxel, then the hollowed objects' interiors dropped
    normals = rigid_face_normals(ijk, obj, phase == P.RIGID)
    open_faces = rigid_open_faces(ijk, obj, phase == P.RIGID)
    keep = hollow_mask(scene, voxels[:len(scene.objects)], n0)
    if not keep.all():
        ijk, pos, vel, phase, mass, temp, mode, rc, rk, obj, pin, friction, col_of, col_off, normals, open_faces = (
            a[keep] for a in (ijk, pos, vel, phase, mass, temp, mode, rc, rk, obj, pin, friction, col_of, col_off,
                              normals, open_faces))
        kept = np.add.reduceat(keep[:n_obj].astype(np.int64), np.cumsum([0] + counts[:-1])) if counts else []
        counts = [int(c) for c in kept]
        n_obj, n0 = sum(counts), int(keep.sum())
    capacity = n0 + emitter_capacity(scene)
    if scene.solver.max_particles is not None:
        capacity = max(n0, min(capacity, scene.solver.max_particles)) if scene.emitters else n0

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
    p.d, p.support_radius_m, p.r_contact = d, hsup, sv.contact_radius_factor * d
    p.heat_op = P.HEAT_PAPER if sv.heat_operator == "paper" else P.HEAT_BROOKSHAW
    p.area_rule = P.AREA_SURFACE_FIT if sv.exposed_area == "surface_fit" else P.AREA_FACE_COUNT
    p.t_melt, p.latent = tm, L
    p.c_ice, p.c_water = mat.ice.specific_heat_j_kgk, mat.water.specific_heat_j_kgk
    p.k_ice, p.k_water = mat.ice.conductivity_w_mk, mat.water.conductivity_w_mk
    p.thermal_scale = scene.thermal_time_scale
    p.rho0 = mat.water.density_kg_m3
    p.sound_speed = sv.sound_speed_m_s
    if sv.pressure_model == "tait":
        p.eos_gamma = sv.tait_exponent
        p.eos_b = p.rho0 * sv.sound_speed_m_s**2 / sv.tait_exponent
    else:
        p.eos_gamma, p.eos_b = 1.0, p.rho0 * sv.sound_speed_m_s**2
    p.alpha_visc = sv.artificial_viscosity
    p.alpha_wall = sv.artificial_viscosity if sv.wall_artificial_viscosity is None else sv.wall_artificial_viscosity
    bp = sv.boundary_pressure or ("akinci" if sv.pressure_model == "dfsph" else "extrapolated")
    p.boundary_mirror = 0.0 if bp == "akinci" else 1.0
    p.boundary_hydrostatic = 1.0 if bp == "extrapolated" else 0.0
    p.mu = mat.water.viscosity_pa_s
    p.density_diffusion, p.density_relaxation = sv.density_diffusion, sv.density_relaxation
    p.w_norm = 1.0 / P.poly6_lattice_sum(d, hsup)
    p.surface_gradient = P.poly6_surface_gradient(d, hsup)
    p.surface_w2_norm = P.plane_poly6_norm(d, hsup)
    p.grad_norm = 1.0 / P.spiky_gradient_lattice_moment(d, hsup)
    p.cubic_norm = 1.0 / P.cubic_lattice_sum(d, hsup)
    p.k_w, p.k_ice_w = interfacial_coefficients(scene)
    p.r_min = 0.5 * d
    # the water's reactions on boundary particles are summed as integers, so that their sum does
    # not depend on the order of a GPU's atomics: 2^-32 of a water voxel's weight (float32 rounds a
    # force of that size at 2^-24)
    p.force_fix = 2.0**32 / (p.rho0 * d**3 * 9.81)
    p.gravity = wp.vec3(*scene.gravity_m_s2)
    p.domain_lo, p.domain_hi = wp.vec3(*lo), wp.vec3(*hi)
    p.open_faces = sum(1 << DOMAIN_FACES.index(f) for f in scene.domain.open_faces)

    limits = substep_limits(scene, p, mode, rk, rc, mass, phase, pin, friction)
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
        voxel_ijk=dev(ijk, wp.vec3i), face_normal=dev(normals, wp.vec3), open_faces=dev(open_faces, wp.int32),
        water_friction=dev(friction, float, 1.0),
        object_names=[o.name for o in scene.objects], object_counts=counts,
        collider_of=dev(col_of, wp.int32, -1), collider_offset=dev(col_off, wp.vec3), collider_first=n_obj,
        n_collider_particles=n0 - n_obj, collider_counts=col_counts, collider_radius_m=col_radius,
        domain_lo=lo, domain_hi=hi, substep_limits_s=limits, bodies_can_move=can_move)
    zeros64 = np.zeros(n0, np.float64)
    state = State(
        n=n0, x=dev(pos.astype(np.float32), wp.vec3), v=dev(vel, wp.vec3), enthalpy_j=dev(zeros64, wp.float64),
        temperature=dev(temp, float), phase=dev(phase, wp.int32), body_id=dev(np.full(n0, -1, np.int32), wp.int32, -1),
        f_fluid=dev(np.zeros((n0, 3), np.float32), wp.vec3), e_air=dev(zeros64, wp.float64),
        e_fixed=dev(zeros64, wp.float64), e_sources=dev(zeros64, wp.float64),
        e_emitted=wp.zeros(1, dtype=wp.float64, device=device), drained=wp.zeros(3, dtype=wp.float64, device=device))
    # enthalpy relative to ice at T_m, by the same function the solver inverts
    wp.launch(init_enthalpy, dim=n0, device=device,
              inputs=[p, state.phase, state.temperature, model.mass, model.rigid_c, state.enthalpy_j])
    control = Control(ambient_temperature_k=scene.ambient.temperature_k,
                      heat_transfer_coefficient_w_m2k=scene.ambient.heat_transfer_coefficient_w_m2k,
                      heat_sources=[hs.model_copy() for hs in scene.heat_sources],
                      colliders=ColliderControl.from_scene(scene.colliders, col_radius, d))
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
    (d / 5 mm)^e, e = materials.water.interfacial_scaling_exponent. Eq. 4 sums ~1/d per
    neighbour while a particle's weight goes as d^3, so e = 4 (the default) keeps drops the same
    size in voxels, and their behaviour the same, at any resolution; a flat surface's skin then
    pulls a body below it with ~4.3 k_w / d per face particle, (L/d)^2 of them: a force growing
    as d. e = 2 keeps that force the same at any d."""
    w = scene.materials.water
    s = (scene.voxel_size_m / INTERFACIAL_REFERENCE_VOXEL_M) ** w.interfacial_scaling_exponent
    kw = w.interfacial_k_water_n_m if w.interfacial_k_water_n_m is not None else INTERFACIAL_K_WATER_REF * s
    ki = w.interfacial_k_ice_n_m if w.interfacial_k_ice_n_m is not None else INTERFACIAL_K_ICE_REF * s
    return kw, ki


def fastest_water_m_s(scene: Scene, p: P.Params) -> float:
    """The speed [m/s] water may reach in the scene, for the CFL limit of an incompressible solver:
    a free fall across the domain box, an emitter's jet, an object's initial speed (at least 0.5)."""
    g = np.asarray(scene.gravity_m_s2, dtype=np.float64)
    gn = float(np.linalg.norm(g))
    ext = np.array(list(p.domain_hi), dtype=np.float64) - np.array(list(p.domain_lo), dtype=np.float64)
    fall = math.sqrt(2.0 * gn * float(np.abs(ext @ (g / gn)))) if gn > 0 else 0.0
    speeds = [fall, 0.5]
    speeds += [e.speed_m_s + fall for e in scene.emitters]
    speeds += [float(np.linalg.norm(o.velocity_m_s)) + fall for o in scene.objects if o.material != "rigid"]
    return max(speeds)


def artificial_viscosity_rate(p: P.Params, alpha: float) -> float:
    """An upper bound on the rate [1/s] at which Monaghan's artificial viscosity
    (sph.artificial_viscosity, this alpha) takes away a water particle's speed toward still
    neighbours at rest density: every voxel-lattice neighbour within the support radius
    approached along one axis. Pair j takes the speed along the line between them at
    m_b nu gn K (h - r)^2 r / (r^2 + 0.01 h^2), nu = alpha h c / rho0, K (h - r)^2 the spiky
    gradient's size and gn its lattice calibration, times the squared cosine to the axis.
    Explicit Euler under a rate overshoots (reverses the particle) for dt > 1 / rate and grows
    without bound beyond 2 / rate. What a particle sees (h = 2 d; test_adaptive_cfl.py checks
    both against sph.pair_acceleration): 0.90 of the bound 0.75 d above a flat wall (the closest
    the no-penetration lets it come), 0.5 in a one-voxel hole (only the neighbours ahead are
    approached). Water against water counts a pair twice (both move), and the pressure resists
    that mode."""
    d, h = p.d, p.support_radius_m
    offs = P.lattice_offsets(d, h)
    r = np.linalg.norm(offs, axis=1)
    keep = r > 0
    r, cos = r[keep], offs[keep, 2] / r[keep]
    nu = alpha * h * p.sound_speed / p.rho0
    pair = -p.rho0 * d**3 * nu * p.grad_norm * P.spiky_slope_np(r, h) * r / (r * r + 0.01 * h * h)
    return float(np.sum(pair * cos * cos))


def substep_limits(scene: Scene, p: P.Params, mode, rk, rc, mass, phase, pin, friction) -> dict[str, float]:
    """Largest stable substep [s] for each process; the solver takes the smallest."""
    d = scene.voxel_size_m
    mat = scene.materials
    out: dict[str, float] = {}
    # explicit heat: dt * sum_j C_ij / (m c) <= 1/2 with kbar <= 2 k_i, for every material present
    offs = P.lattice_offsets(d, max(p.r_contact, p.support_radius_m if p.heat_op == P.HEAT_PAPER else 0.0))
    r = np.linalg.norm(offs, axis=1)
    r = r[r > 0]
    if p.heat_op == P.HEAT_PAPER:
        r_e = p.support_radius_m
        per_k = np.sum(d**6 * np.where(r < r_e, 45.0 / (math.pi * r_e**6) * (r_e - r), 0.0))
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
    air = scene.ambient.heat_transfer_coefficient_w_m2k * 6 * d * d
    heat = min((mc / (2 * k * per_k + air) for mc, k in cands if 2 * k * per_k + air > 0), default=math.inf)
    out["heat"] = 0.5 * heat / p.thermal_scale
    if scene.fluid_enabled and (has(P.WATER) or has(P.ICE) or scene.emitters):
        if scene.solver.pressure_model == "dfsph":
            # incompressible: no sound to resolve, only the fastest water (CFL): what falls the
            # height of the domain, an emitter's jet or an initial velocity
            out["cfl"] = scene.solver.cfl_number * p.support_radius_m / fastest_water_m_s(scene, p)
        else:
            out["sound"] = scene.solver.cfl_number * p.support_radius_m / p.sound_speed
        g = float(np.linalg.norm(scene.gravity_m_s2))
        if g > 0:
            out["gravity"] = 0.25 * math.sqrt(p.support_radius_m / g)
        if p.mu > 0:
            out["viscosity"] = 0.125 * p.support_radius_m * p.support_radius_m * p.rho0 / p.mu
        # Monaghan's artificial viscosity is explicit, at a rate set by the numerical sound speed:
        # Tait's sound limit resolves it (by 8x or more for alpha <= 0.1), dfsph's CFL limit on the
        # water's speed need not, and an adaptive plan's long substeps (solver.adaptive_cfl) made it
        # overshoot: water melting against the heater's bunny at 1.5 mm voxels, 5 substeps of
        # 3.3 ms, was flung off at 45 m/s. One substep at most reverses no particle
        walls = float(np.max(friction[phase == P.RIGID], initial=0.0))  # (rigid objects' water_friction)
        alpha = max(p.alpha_visc, p.alpha_wall * max(walls, 1.0 if has(P.ICE) else 0.0))
        if alpha > 0:
            out["artificial_viscosity"] = 1.0 / artificial_viscosity_rate(p, alpha)
        # Eq. 4 on a particle at a flat surface (one-sided lattice sum sum z_j/r_j^2 = 4.33/d)
        # plus one neighbour at the distance floor: the largest tension acceleration in practice
        kmax = max(p.k_w, p.k_ice_w)
        if kmax > 0:
            a_t = kmax * (4.34 / d + 1.0 / p.r_min) / ice_m
            out["interfacial_tension"] = 0.25 * math.sqrt(p.support_radius_m / a_t)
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

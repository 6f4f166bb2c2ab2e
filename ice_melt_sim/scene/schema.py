"""The one schema of a scene: types, SI units, ranges and defaults.

Every field names its unit in its name (``temperature_k``, ``voxel_size_m``) or, where a name
would get too long, in its ``description``. The same schema validates YAML scene files, builds the
``--set`` overrides of the CLI and (later) the ROS parameter descriptors, so a range or a unit is
stated exactly once, here.

Coordinates: right-handed, z up (the ROS convention); quaternions are (x, y, z, w).
"""

from __future__ import annotations

import math
from typing import Annotated, Literal, Union

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

# Eq. 4 reference coefficients at 5 mm voxels, tuned in test_sph.py (drops on ice): on a flat
# ice face a water particle feels k_ice * 4.33/d ~ 0.8 of its weight (more in the hollows of a
# voxel staircase), so a drop runs down a 60 degree face, a film and a hanging drop stay at the
# tip and the rest drips; k_w < k_ice so water wets ice.
INTERFACIAL_REFERENCE_VOXEL_M = 0.005
INTERFACIAL_K_ICE_REF = 1.0e-6
INTERFACIAL_K_WATER_REF = 0.6e-6

# Every vector component that reaches the device is float32 there. |v| <= 1e4 (m, m/s, m/s^2)
# keeps it far from float32's overflow (a pose at 1e308, finite as a double, would turn into inf
# and then NaN everywhere) and, for positions, at a resolution of ~1 mm or better.
MAX_ABS_COMPONENT = 1.0e4
# A lattice position (i + 1/2) d stored in float32 keeps 1/1000 of a voxel only within 2^13 voxels
# of the origin (float32 has 24 bits; 2^-10 of d is left at |x| = 2^13 d): further out voxel
# centres round onto each other (an object at 1e6 m got twice its particles).
MAX_POSITION_VOXELS = 8192

Component = Annotated[float, Field(ge=-MAX_ABS_COMPONENT, le=MAX_ABS_COMPONENT)]
Vec3 = tuple[Component, Component, Component]
Quat = tuple[float, float, float, float]  # bounded by the unit-length check where it is used


def position_error(position_m, voxel_size_m: float) -> str | None:
    """Why a position cannot be simulated at this voxel size (float32 precision), or None."""
    r = max(abs(float(v)) for v in position_m)
    limit = MAX_POSITION_VOXELS * voxel_size_m
    if not r <= limit:  # (NaN fails too)
        return (f"{r:.6g} m from the origin is more than {MAX_POSITION_VOXELS} voxels ({limit:.4g} m at "
                f"voxel_size_m={voxel_size_m:g}): float32 positions would lose the lattice; place the scene "
                "nearer the origin")
    return None


class _Strict(BaseModel):
    # extra="forbid": a misspelt field is an error, not silently ignored; allow_inf_nan=False:
    # NaN and infinities are rejected in every float, tuples included.
    model_config = ConfigDict(extra="forbid", validate_assignment=True, allow_inf_nan=False)


# --------------------------------------------------------------------------------------------
# Materials (SI defaults for ice Ih and water near 0 degC)
# --------------------------------------------------------------------------------------------
class IceMaterial(_Strict):
    density_kg_m3: float = Field(917.0, gt=1.0, le=1.0e5, description="ice density [kg/m^3]")
    specific_heat_j_kgk: float = Field(2050.0, gt=0.0, le=1.0e5, description="specific heat of ice [J/(kg K)]")
    conductivity_w_mk: float = Field(2.22, ge=0.0, le=1.0e5, description="thermal conductivity of ice [W/(m K)]")
    latent_heat_j_kg: float = Field(333.55e3, gt=0.0, le=1.0e8, description="latent heat of fusion [J/kg]")
    melting_point_k: float = Field(273.15, gt=0.0, le=2000.0, description="melting / freezing point [K]")


class WaterMaterial(_Strict):
    density_kg_m3: float = Field(1000.0, gt=1.0, le=1.0e5, description="rest density of water [kg/m^3]")
    specific_heat_j_kgk: float = Field(4186.0, gt=0.0, le=1.0e5, description="specific heat of water [J/(kg K)]")
    conductivity_w_mk: float = Field(0.561, ge=0.0, le=1.0e5, description="thermal conductivity of water [W/(m K)]")
    viscosity_pa_s: float = Field(1.79e-3, ge=0.0, le=1.0e3, description="dynamic viscosity at 0 degC [Pa s]")
    # Eq. 4 coefficients. The paper gives no SI values. Left unset, they are the 5 mm reference
    # values below scaled by (d / 5 mm)^interfacial_scaling_exponent (solver/model.py:
    # interfacial_coefficients).
    interfacial_k_water_n_m: float | None = Field(
        None, ge=0.0, le=1.0, description="Eq. 4 water-water coefficient k_w [N m]; unset: "
        f"{INTERFACIAL_K_WATER_REF:g} at 5 mm voxels, scaled by (d/5mm)^interfacial_scaling_exponent")
    interfacial_k_ice_n_m: float | None = Field(
        None, ge=0.0, le=1.0, description="Eq. 4 water-ice coefficient k_ice [N m]; unset: "
        f"{INTERFACIAL_K_ICE_REF:g} at 5 mm voxels, scaled by (d/5mm)^interfacial_scaling_exponent")
    interfacial_scaling_exponent: float = Field(
        4.0, ge=0.0, le=6.0, description="how the unset Eq. 4 coefficients scale with the voxel size. 4 "
        "(default): Eq. 4's pull over a particle's weight is the same at every d, so drops keep their "
        "size in voxels (the paper's figures), but the pull of a flat surface's skin on a body below "
        "it grows as d: at 1 cm voxels it holds a released 4 cm ice cube ~2 cm under the surface. 2: "
        "the skin's force on a body is the same at every d (an interfacial tension fixed in N/m), "
        "so that cube rises as with Eq. 4 off; finer voxels than 5 mm then pull harder, relative "
        "to weight, than the default (untried at the paper-scale presets). See README, Eq. 4")


class Materials(_Strict):
    ice: IceMaterial = IceMaterial()
    water: WaterMaterial = WaterMaterial()


# --------------------------------------------------------------------------------------------
# Shapes
# --------------------------------------------------------------------------------------------
class Box(_Strict):
    type: Literal["box"]
    size_m: Vec3 = Field(description="full extents along local x, y, z [m]")

    @field_validator("size_m")
    @classmethod
    def _pos(cls, v):
        if min(v) <= 0:
            raise ValueError("every extent must be > 0")
        return v


class Sphere(_Strict):
    type: Literal["sphere"]
    radius_m: float = Field(gt=0.0, le=100.0)


class Cylinder(_Strict):
    """Axis along local z, centred on the origin."""
    type: Literal["cylinder"]
    radius_m: float = Field(gt=0.0, le=100.0)
    height_m: float = Field(gt=0.0, le=100.0)


class Capsule(_Strict):
    """A cylinder with hemispherical ends, axis along local z: `height_m` is the cylindrical part, so
    the capsule is height_m + 2 radius_m long (a finger tip, a tool shaft)."""
    type: Literal["capsule"]
    radius_m: float = Field(gt=0.0, le=100.0)
    height_m: float = Field(ge=0.0, le=100.0)


class Cone(_Strict):
    """Axis along local z, base at z = -height/2, apex at z = +height/2."""
    type: Literal["cone"]
    radius_m: float = Field(gt=0.0, le=100.0)
    height_m: float = Field(gt=0.0, le=100.0)


class OpenBox(_Strict):
    """A tray or tank: walls and floor of the given thickness, open at the top (+z). Outer size."""
    type: Literal["open_box"]
    size_m: Vec3
    wall_thickness_m: float = Field(gt=0.0, le=10.0)

    @model_validator(mode="after")
    def _walls_fit(self):
        if min(self.size_m) <= 2 * self.wall_thickness_m:
            raise ValueError("size_m must exceed twice wall_thickness_m on every axis")
        return self


class Glass(_Strict):
    """A cylindrical glass along local z: side wall and bottom, open at the top. Outer size."""
    type: Literal["glass"]
    radius_m: float = Field(gt=0.0, le=100.0)
    height_m: float = Field(gt=0.0, le=100.0)
    wall_thickness_m: float = Field(gt=0.0, le=10.0)

    @model_validator(mode="after")
    def _walls_fit(self):
        if self.radius_m <= self.wall_thickness_m or self.height_m <= self.wall_thickness_m:
            raise ValueError("radius_m and height_m must exceed wall_thickness_m")
        return self


class MeshShape(_Strict):
    """A closed triangle mesh (OBJ, STL, PLY, ... anything trimesh reads). Path relative to the scene."""
    type: Literal["mesh"]
    path: str = Field(min_length=1)
    scale: float | Vec3 = Field(1.0, description="scale applied to the mesh vertices before the pose")
    center: bool = Field(True, description="move the mesh's bounding-box centre to the object origin")


Shape = Annotated[Union[Box, Sphere, Cylinder, Capsule, Cone, OpenBox, Glass, MeshShape], Field(discriminator="type")]


class Pose(_Strict):
    position_m: Vec3 = (0.0, 0.0, 0.0)
    orientation_xyzw: Quat = (0.0, 0.0, 0.0, 1.0)


    @field_validator("orientation_xyzw")
    @classmethod
    def _unit(cls, v):
        n = math.sqrt(sum(x * x for x in v))
        if abs(n - 1.0) > 1e-3:
            raise ValueError(f"quaternion must be unit length (norm is {n:.6g})")
        return tuple(x / n for x in v)


class RigidThermal(_Strict):
    """How a rigid object takes part in heat transfer."""
    mode: Literal["insulated", "conducting", "fixed"] = Field(
        "insulated", description="insulated: no heat exchange; conducting: Eq. 1 with its own "
        "material; fixed: held at temperature_k (a hot plate), an unlimited heat source/sink")
    density_kg_m3: float = Field(2700.0, gt=0.0, le=1.0e5, description="[kg/m^3] (default: aluminium)")
    specific_heat_j_kgk: float = Field(900.0, gt=0.0, le=1.0e5, description="[J/(kg K)]")
    conductivity_w_mk: float = Field(237.0, ge=0.0, le=1.0e5, description="[W/(m K)]")


class SceneObject(_Strict):
    name: str = Field(min_length=1, max_length=64, pattern=r"^[A-Za-z_][A-Za-z0-9_]*$")
    material: Literal["ice", "water", "rigid"]
    shape: Shape
    pose: Pose = Pose()
    temperature_k: float = Field(gt=0.0, le=5000.0, description="initial temperature [K]")
    velocity_m_s: Vec3 = Field((0.0, 0.0, 0.0), description="initial velocity of water or ice [m/s]")
    angular_velocity_rad_s: Vec3 = Field(
        (0.0, 0.0, 0.0), description="initial spin of ice about its centre of mass [rad/s]")
    pinned: bool = Field(False, description="ice: held in place (an icicle under a roof); it still melts")
    group: str | None = Field(
        None, min_length=1, max_length=64, description="ice objects with the same group start as one body "
        "where they touch (a statue of several primitives); by default each object is its own body")
    thermal: RigidThermal = RigidThermal()
    water_friction: float = Field(
        1.0, ge=0.0, le=10.0, description="rigid: the water's friction along this object, times "
        "solver.wall_artificial_viscosity (0: free-slip: a symmetry plane that cuts a slice out of a "
        "wider flow, a hydrophobic coating)")



class ColliderThermal(_Strict):
    mode: Literal["insulated", "fixed"] = Field(
        "insulated", description="insulated: no heat exchange; fixed: held at temperature_k (a heated "
        "tool, a warm finger), booked as heat from the collider")
    temperature_k: float = Field(293.15, gt=0.0, le=5000.0, description="held temperature in mode fixed [K]")
    conductivity_w_mk: float = Field(
        16.0, gt=0.0, le=1.0e5, description="conductivity in Eq. 1 against ice and water [W/(m K)] "
        "(default: stainless steel)")


class Collider(_Strict):
    """A kinematic shape of boundary particles that only commands move (a gripper finger, a spatula,
    a hot wire). Water, ice and ice bodies feel it; the force and torque they exert on it, and the
    heat it gives, are measured."""
    name: str = Field(min_length=1, max_length=64, pattern=r"^[A-Za-z_][A-Za-z0-9_]*$")
    shape: Shape
    pose: Pose = Field(Pose(), description="initial pose of the collider frame in parent_frame")
    parent_frame: str = Field(
        "world", min_length=1, max_length=256, description="frame of the pose commands; the simulation's "
        "frame, or any TF frame where tf2_ros is installed")
    follow_tf_frame: str | None = Field(
        None, min_length=1, max_length=256, description="follow this TF frame instead of pose commands "
        "(needs tf2_ros: a normal Jazzy install)")
    thermal: ColliderThermal = ColliderThermal()
    friction: float = Field(0.6, ge=0.0, le=5.0, description="Coulomb coefficient mu against ice")
    restitution: float = Field(
        0.2, ge=0.0, le=1.0, description="normal restitution of an ice particle bouncing off it (sets the "
        "contact damping)")
    max_jump_m: float = Field(
        0.02, gt=0.0, le=10.0, description="largest distance a point of the collider may move in one "
        "time_step_s; a command that needs more is refused [m]")
    max_interpolation_s: float = Field(
        0.25, gt=0.0, le=100.0, description="longest time over which the move to a new command is spread; "
        "it is otherwise the time between the stamps of the last two commands [s]")
    wrench_frame: Literal["collider", "world"] = Field(
        "collider", description="axes of the published wrench (always about the collider frame origin)")


class Emitter(_Strict):
    """A nozzle pouring water: a disc of area flow/(rho v) facing `direction`."""
    name: str = Field(min_length=1, max_length=64, pattern=r"^[A-Za-z_][A-Za-z0-9_]*$")
    position_m: Vec3
    direction: Vec3 = Field((0.0, 0.0, -1.0), description="jet direction (normalised at load)")
    speed_m_s: float = Field(gt=0.0, le=100.0)
    flow_rate_kg_s: float = Field(gt=0.0, le=1.0e3)
    temperature_k: float = Field(gt=0.0, le=5000.0)
    start_s: float = Field(0.0, ge=0.0)
    stop_s: float = Field(1.0e9, gt=0.0)


    @field_validator("direction")
    @classmethod
    def _dir(cls, v):
        n = math.sqrt(sum(x * x for x in v))
        if n < 1e-9:
            raise ValueError("direction must be non-zero")
        return tuple(x / n for x in v)

    @model_validator(mode="after")
    def _times(self):
        if self.stop_s <= self.start_s:
            raise ValueError("stop_s must be after start_s")
        return self


class HeatSource(_Strict):
    """An external heat source (an electric heater, a lamp): a disc or rectangle at `pose`, emitting
    from its local +z face thermal photons that carry eps sigma T^4 H dt / N each (paper Sec. 4).
    A disc is `radius_m` (its size_m is not used: any values in [0, 100] m, zeros included); a
    rectangle is `size_m` (both extents > 0; its radius_m is not used, but must be in (0, 100])."""
    name: str = Field(min_length=1, max_length=64, pattern=r"^[A-Za-z_][A-Za-z0-9_]*$")
    pose: Pose = Pose()
    shape: Literal["disc", "rectangle"] = "disc"
    radius_m: float = Field(0.05, gt=0.0, le=100.0, description="disc radius [m] (shape disc)")
    size_m: tuple[float, float] = Field((0.1, 0.1), description="rectangle extents along local x, y [m] (shape "
                                        "rectangle; not used by a disc)")
    temperature_k: float = Field(800.0, gt=0.0, le=1.0e4, description="emitter temperature T_s [K]")
    emissivity: float = Field(0.9, gt=0.0, le=1.0, description="epsilon")
    photons_per_step: int = Field(100_000, ge=1, le=100_000_000, description="N photons per time step")
    enabled: bool = True

    @field_validator("size_m")
    @classmethod
    def _size(cls, v):
        if min(v) < 0 or max(v) > 100.0:
            raise ValueError("extents must be in [0, 100] m")
        return v

    @model_validator(mode="after")
    def _rectangle_has_extents(self):
        if self.shape == "rectangle" and min(self.size_m) <= 0:
            raise ValueError("size_m: a rectangle's extents must be > 0")
        return self

    @property
    def area_m2(self) -> float:
        return math.pi * self.radius_m**2 if self.shape == "disc" else self.size_m[0] * self.size_m[1]


class Radiation(_Strict):
    """Beyond the paper (Sec. 8 names single-bounce photons as a limitation)."""
    max_bounces: int = Field(
        0, ge=0, le=16, description="0: the first voxel hit absorbs the photon (paper). n > 0: at each "
        "hit a fraction `absorptivity` is absorbed and the rest re-emitted diffusely from the hit face, "
        "up to n times; the last hit absorbs what is left")
    absorptivity_ice: float = Field(0.95, ge=0.0, le=1.0)
    absorptivity_water: float = Field(0.95, ge=0.0, le=1.0)
    absorptivity_rigid: float = Field(0.5, ge=0.0, le=1.0)


class Contact(_Strict):
    """Discrete-element contact between ice particles of different bodies, and between ice and rigid
    particles or the domain box (spring-dashpot normal force, Coulomb-capped viscous friction, after
    the DEM the paper cites [TSK07]). One contact per pair of particles closer than d."""
    stiffness_n_m: float | None = Field(
        None, gt=0.0, le=1.0e9, description="normal spring per particle pair [N/m] (before stiffness_scaling); "
        "unset: from sag_fraction. The substep resolves a contact oscillation, 2 pi sqrt(m / k), in 20 substeps")
    sag_fraction: float = Field(
        0.005, ge=1.0e-4, le=0.2, description="static overlap of a contact under one particle's weight, as a "
        "fraction of the voxel size: sets k = m g / (sag_fraction d) unless stiffness_n_m is given. With "
        "stiffness_scaling: body every body rests with this overlap under its own weight; the contact substep "
        "limit grows as sqrt(sag_fraction) (0.02: twice as long as at 0.005)")
    stiffness_scaling: Literal["particle", "body"] = Field(
        "particle", description="particle: every pair has k, as in the paper's DEM, so a body N voxels tall on "
        "its face sags N times sag_fraction and rings sqrt(N) slower, damped sqrt(N) less, than the one particle "
        "the contact substep limit is set for; body: a body's n contacts (not those with colliders) share N k "
        "(k N / n each, damping likewise; contact.py), so every body rests with one particle's sag and rings "
        "and is damped as one particle: with sag_fraction 0.02, twice the contact limit for every body "
        "(README, Contact springs per body). Costs a counting pass over the bodies' neighbours each substep")
    damping_ratio: float = Field(0.3, ge=0.0, le=2.0, description="normal damping over critical (sets restitution)")
    friction: float = Field(0.4, ge=0.0, le=5.0, description="Coulomb coefficient mu")
    tangential_damping_ratio: float = Field(
        1.0, ge=0.0, le=10.0, description="viscous tangential force over critical damping, capped at mu f_n")
    wetted_contacts: bool = Field(
        True, description="the water's pressure acts on an ice face resting on a solid (floor, wall, another "
        "body, a collider) where water reaches the contact's edge, at the depth of the face "
        "(solver/wetted_contacts.py): a slab lying on a submerged floor floats up; false: only water "
        "particles push (no water fits under a face lying flat)")


class Ambient(_Strict):
    temperature_k: float = Field(293.15, gt=0.0, le=5000.0, description="air temperature T_air [K]")
    heat_transfer_coefficient_w_m2k: float = Field(
        10.0, ge=0.0, le=1.0e5, description="Newton cooling coefficient h [W/(m^2 K)]; 0 turns the air off")


DOMAIN_FACES = ("-x", "+x", "-y", "+y", "-z", "+z")


class Domain(_Strict):
    """An axis-aligned box: its faces stop ice and water, except the faces listed in `open_faces`,
    which water leaves through (drains.py). Default: the scene's bounding box grown by `margin_m`."""
    min_m: Vec3 | None = None
    max_m: Vec3 | None = None
    margin_m: float = Field(0.1, ge=0.0, le=100.0)
    open_faces: list[Literal["-x", "+x", "-y", "+y", "-z", "+z"]] = Field(
        default_factory=list, max_length=6, description="faces of the box that water leaves through (a drain, "
        "the edge of a table): a water particle past one is taken out of the simulation, its mass and "
        "enthalpy booked as drained (stats drained_mass_kg, energy_in_drains_j); ice is held at every face")

    @model_validator(mode="after")
    def _order(self):
        if (self.min_m is None) != (self.max_m is None):
            raise ValueError("give both min_m and max_m, or neither")
        if self.min_m is not None and any(a >= b for a, b in zip(self.min_m, self.max_m)):
            raise ValueError("min_m must be below max_m on every axis")
        if len(set(self.open_faces)) != len(self.open_faces):
            raise ValueError(f"open_faces: each face once (got {self.open_faces})")
        return self


class SolverSettings(_Strict):
    smoothing_factor: float = Field(
        2.0, ge=1.0, le=4.0, description="c in r_e = c d: SPH support radius over voxel size (paper Sec. 3)")
    contact_radius_factor: float = Field(
        1.4, ge=1.01, le=1.41, description="radius (over d) that counts a neighbour as touching: heat "
        "conduction (Eq. 1), exposed area dA, connected components. Below sqrt(2) so that on the voxel "
        "lattice only the six face neighbours touch")
    heat_operator: Literal["brookshaw", "paper"] = Field(
        "brookshaw", description="brookshaw: consistent, conservative Laplacian (default); "
        "paper: Eq. 1 with the viscosity-kernel Laplacian (misestimates diffusion; see README)")
    heat_stepping: Literal["cycles", "rkl1"] = Field(
        "cycles", description="how heat covers a substep longer than its explicit limit (brookshaw only): "
        "cycles: as many explicit steps as the limit needs (monotone); rkl1: Runge-Kutta-Legendre "
        "super-time-stepping (Meyer et al. 2014), s stages for s (s + 1) / 2 cycles, where s is at most half "
        "the cycles (stable, first order, not monotone: the sharpest modes change sign)")
    heat_interval: Literal["substep", "cfl", "contacts"] = Field(
        "substep", description="how often heat (Eq. 1, Newton cooling) and the phase change run: substep: "
        "every substep; cfl: once per whole number of substeps that fits in the water's CFL limit "
        "(dfsph; with adaptive_cfl from the fastest ice or water at the step's start), over that interval, "
        "where contact springs set a shorter substep: nothing moves more than the CFL's 0.4 r_e between "
        "two heat evaluations, as where the CFL sets the substep itself; contacts (adaptive_cfl): over the "
        "longest interval in which no pair heat conducts through moves apart or together by more than "
        "0.4 r_e (its relative speed at the step's start, x 1.25, plus g), up to the whole step: a drop "
        "falling through the air, whose own pairs move together, no longer sets it. See README, Heat interval")
    exposed_area: Literal["surface_fit", "face_count"] = Field(
        "surface_fit", description="area of an ice particle in the air (Newton cooling): surface_fit: its "
        "exposed voxel faces, each weighted by the slope of the surface fitted through the exposed faces "
        "of the same direction around it (a sphere's true area to 2 %); face_count: the paper's "
        "dA = (6 - n)/6 * 6 d^2 (a sphere's area x1.5: staircase faces)")
    pressure_model: Literal["dfsph", "tait", "muller"] = Field(
        "tait", description="dfsph: incompressible, divergence-free SPH (Bender & Koschier 2015); "
        "tait: weakly compressible Tait EOS (Becker & Teschner 2007); "
        "muller: p = k (rho - rho0) as in Mueller et al. 2003")
    pressure_max_iterations: int = Field(
        100, ge=1, le=1000, description="dfsph: most Jacobi iterations per solve (each substep: one "
        "divergence solve, one density solve)")
    density_tolerance: float = Field(
        1.0e-4, gt=0.0, le=0.1, description="dfsph: mean density error (over rho0) the density solve stops at")
    divergence_tolerance: float = Field(
        0.001, gt=0.0, le=0.1, description="dfsph: mean density change per substep (over rho0) the "
        "divergence solve stops at")
    divergence_solve: bool = Field(True, description="dfsph: make the velocity field divergence-free each substep")
    pressure_warm_start: bool = Field(
        False, description="dfsph: start each density solve from half the previous substep's pressure inside "
        "the water (far fewer iterations in deep water; in --fast). Not the default: the 10 cm square test "
        "tank meets issue 11's bars with it, but its noise after 2 s is 0.43 % of sqrt(g H) (cold 0.33 %), and "
        "with extrapolated walls a tall slab rolls more slowly and a cube rocks to 14 degrees")
    pressure_warm_start_from_iterations: int = Field(
        10, ge=0, le=1000, description="dfsph with pressure_warm_start: a density solve starts warm once the "
        "last one took at least this many iterations, and stays warm while they are at least 2 (deep water; "
        "shallow water's few iterations need none, and its films ran faster warm); 0: always")
    pressure_chebyshev_rho: float = Field(
        0.0, ge=0.0, lt=1.0, description="dfsph: 0 for plain Jacobi iterations; above 0, Chebyshev's "
        "semi-iteration over them (dfsph.chebyshev_step) with this estimate of the iteration's spectral radius")
    pressure_chebyshev_start_iteration: int = Field(
        4, ge=0, le=1000, description="dfsph with pressure_chebyshev_rho: Chebyshev's weights count from this "
        "iteration of a solve on (plain Jacobi before it), so a solve that needs only a few (shallow water) "
        "stays plain Jacobi; starting at once, the 10 cm test tank never came to rest (RMS 3 % of sqrt(g H) "
        "after 1 s at rho 0.9)")
    sound_speed_m_s: float = Field(
        8.0, gt=0.0, le=1.0e3, description="numerical speed of sound [m/s] (tait, muller; with dfsph it "
        "only scales the artificial viscosity)")
    tait_exponent: float = Field(7.0, ge=1.0, le=10.0)
    density: Literal["summation", "continuity"] = Field(
        "summation", description="tait, muller: how a water particle's density is found "
        "(sph.density_pressure). summation: rho_i = sum_j m_j W_ij each substep; it reads the part of "
        "the kernel in the air as expansion, so the top 2-3 layers of a body of water carry no "
        "pressure (the still test tank's RMS speed 1.24 % of sqrt(g H) at 1 s; a floating block "
        "0.873 of its height under water, Archimedes 0.917), while drops and films, pressureless, "
        "cling to ice as the paper's figures show. continuity: carried from substep to substep by "
        "the continuity equation and relaxed toward the summed density inside the water, so the top "
        "layers carry the head above them (the tank 0.17 % at 1 s, the block 0.907), but drops on "
        "ice carry pressure: they drip more, and drops landing on an ice spike bounce off before "
        "they freeze. See README, Pressure")
    density_diffusion: float = Field(
        0.1, ge=0.0, le=1.0, description="continuity: delta of the density diffusion term (delta-SPH, "
        "Molteni & Colagrossi 2009, less its hydrostatic part; the term is delta h c with h = r_e / 2): "
        "damps density noise")
    density_relaxation: float = Field(
        0.05, ge=0.0, le=1.0, description="continuity: fraction per substep by which a water particle "
        "inside the water (summed density >= 0.97 rho0) moves toward its summed density: ties the "
        "carried density to where the particles are (without it, water pressed against a moving "
        "body keeps whatever density it had, and a released ice cube hangs in the water)")
    artificial_viscosity: float = Field(
        0.1, ge=0.0, le=1.0, description="Monaghan alpha (dimensionless); damps particle noise")
    wall_artificial_viscosity: float | None = Field(
        None, ge=0.0, le=1.0, description="Monaghan alpha between water and ice or rigid particles: the "
        "walls' friction (default: artificial_viscosity; 0: free-slip walls, which with dfsph sink a "
        "4-voxel ice block: the term is one-sided and holds ice up, see bench/RESULTS.md)")
    boundary_pressure: Literal["akinci", "mirrored", "extrapolated"] | None = Field(
        None, description="how a boundary (ice, rigid) particle pushes the water (sph.boundary_pressure): "
        "extrapolated (tait's and muller's default): p_b = p_i + rho0 g . (x_b - x_i), the water's pressure "
        "mirrored plus the hydrostatic step (Adami et al. 2012; Band et al. 2018): a submerged 4-voxel box "
        "feels 1.02 rho g V with tait and with dfsph, and floating ice stays upright; akinci (dfsph's "
        "default): with the water particle's pressure once (Akinci et al. 2012: a submerged box feels "
        "0.62-0.82 rho g V); mirrored: p_b = p_i alone (tait's default before 2026-12-18: a box feels "
        "1.4 rho g V and a floating cube tips over). See README, Boundaries")
    cfl_number: float = Field(0.4, gt=0.0, le=1.0)
    adaptive_cfl: bool = Field(
        False, description="dfsph only: each step, set the CFL limit from the fastest ice or water there is "
        "(one device read a step: 1.25 x that speed plus what gravity adds over the step, at least 0.1 m/s) "
        "instead of the fastest the scene may reach (a fall through the domain's height), so slow water "
        "takes fewer, longer substeps; never more than without it")
    cfl_speed: Literal["absolute", "meeting"] = Field(
        "absolute", description="with adaptive_cfl, the speed its CFL limit counts (solver/cfl.py): absolute, the "
        "fastest ice or water particle; meeting, the largest speed of a particle relative to what can come within "
        "reach of it within the step (its path over 1.25 steps against a coarse grid of every particle's position "
        "and velocity; a closed face of the domain counts as a wall), so a drop falling free past nothing sets no "
        "one's substep; never above absolute")
    contact_limit: Literal["always", "when_near"] = Field(
        "always", description="with adaptive_cfl, where the contact springs' limit (model.substep_limits_s['contact']) "
        "bounds a step's substeps: always (wherever a free body or water is there), or when_near: only in a step "
        "in which some free ice body can come within contact of something (another body, loose ice, a rigid "
        "object, a face of the domain) at the speeds and with the gravity of the step's start (contact.contact_threat; "
        "scenes with colliders always). Elsewhere a free body in water is bounded by the body_coupling limit "
        "instead (half the artificial viscosity's 1 / rate: both ends of a water-body pair move)")
    coupling_relaxation: float = Field(
        1.0, gt=0.0, le=1.0, description="fraction by which the water's force on an ice body's particle moves, each "
        "substep, from what the body felt the substep before toward what the water gives now (rigid_bodies."
        "relaxed_water_force). 1: as given (explicit coupling); below 1 a first-order filter over substeps, which "
        "damps the substep-to-substep oscillation of a light body against the water (its added mass); the steady "
        "force, buoyancy, is the same")
    max_substeps: int = Field(4000, ge=1, le=1_000_000, description="cap on substeps per time step")
    hollow_rigid_objects: bool = Field(
        True, description="rigid objects that do not conduct heat (thermal.mode insulated or fixed) keep only "
        "their voxels within reach of their outside (5 voxels deep by default: model.shell_depth_voxels); no "
        "process reads deeper into a solid, so results are the same with fewer particles. Off: every voxel")
    max_particles: int | None = Field(
        None, ge=1, le=100_000_000, description="capacity for emitted water (default: what the emitters "
        "pour over duration_s)")

    @model_validator(mode="after")
    def _adaptive_cfl_needs_dfsph(self):
        if self.adaptive_cfl and self.pressure_model != "dfsph":
            raise ValueError("adaptive_cfl: only with pressure_model dfsph (tait and muller are bound by the "
                             "sound speed, not the water's)")
        return self


class SurfaceSettings(_Strict):
    """Iso-surfaces of ice and water (paper Sec. 7), built on request for viewing: a smoothed
    indicator of each phase on a grid, cut at `iso_level` by marching cubes (solver/surfaces.py)."""
    iso_level: float = Field(
        0.5, gt=0.0, lt=1.0, description="level of the cut, as a fraction of the field inside a full "
        "block (0.5: the surface halfway between the outer particle centres and empty space)")
    cell_size_voxels: float = Field(
        0.5, ge=0.1, le=4.0, description="grid spacing of the field over the voxel size d")
    smoothing_radius_voxels: float = Field(
        2.0, ge=1.0, le=4.0, description="support radius of the smoothing kernel over d; larger rounds "
        "edges more and hides single particles")
    max_cells: int = Field(
        16_000_000, ge=1000, le=512_000_000, description="most grid nodes; above it the grid is coarsened "
        "to fit (4 bytes a node a phase)")


class Scene(_Strict):
    name: str = Field(min_length=1, max_length=64)
    description: str = ""
    seed: int = Field(0, ge=0, le=2**31 - 1)
    voxel_size_m: float = Field(0.005, gt=1.0e-5, le=1.0, description="voxel width d [m]")
    time_step_s: float = Field(
        1.0 / 60.0, gt=0.0, le=10.0, description="one step() = one publish; substepped internally for stability [s]")
    duration_s: float = Field(10.0, gt=0.0, le=1.0e7, description="length of a headless run [s]")
    thermal_time_scale: float = Field(
        1.0, gt=0.0, le=1.0e6, description="multiplies every heat flow (1 = physical); >1 melts faster "
        "than the water moves, for demos")
    gravity_m_s2: Vec3 = (0.0, 0.0, -9.81)
    fluid_enabled: bool = Field(True, description="false: water does not move (heat conduction alone)")
    rigid_bodies_enabled: bool = Field(True, description="false: ice bodies stay where they are")
    contact: Contact = Contact()
    ambient: Ambient = Ambient()
    domain: Domain = Domain()
    materials: Materials = Materials()
    solver: SolverSettings = SolverSettings()
    objects: list[SceneObject] = Field(min_length=1)
    emitters: list[Emitter] = []
    heat_sources: list[HeatSource] = []
    colliders: list[Collider] = []
    radiation: Radiation = Radiation()
    surfaces: SurfaceSettings = SurfaceSettings()

    @field_validator("gravity_m_s2")
    @classmethod
    def _g(cls, v):
        if math.sqrt(sum(x * x for x in v)) > 1000.0:
            raise ValueError("gravity above 1000 m/s^2")
        return v

    @model_validator(mode="after")
    def _consistent(self):
        names = [o.name for o in self.objects] + [e.name for e in self.emitters] + [
            h.name for h in self.heat_sources] + [c.name for c in self.colliders]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise ValueError(f"object/emitter/heat source/collider names must be unique: {sorted(dup)}")
        tm = self.materials.ice.melting_point_k
        for i, o in enumerate(self.objects):
            if o.material == "ice" and o.temperature_k > tm:
                raise ValueError(f"objects.{i}.temperature_k: ice above the melting point ({tm} K)")
            if o.material == "water" and o.temperature_k < tm:
                raise ValueError(f"objects.{i}.temperature_k: water below the melting point ({tm} K)")
            if o.material != "rigid" and o.shape.type in ("open_box", "glass"):
                raise ValueError(f"objects.{i}.shape: {o.shape.type} is for rigid containers")
        for i, e in enumerate(self.emitters):
            if e.temperature_k < tm:
                raise ValueError(f"emitters.{i}.temperature_k: water below the melting point ({tm} K)")
        d = self.voxel_size_m
        places = [(f"objects.{i}.pose.position_m", o.pose.position_m) for i, o in enumerate(self.objects)]
        places += [(f"colliders.{i}.pose.position_m", c.pose.position_m) for i, c in enumerate(self.colliders)]
        places += [(f"heat_sources.{i}.pose.position_m", h.pose.position_m) for i, h in enumerate(self.heat_sources)]
        places += [(f"emitters.{i}.position_m", e.position_m) for i, e in enumerate(self.emitters)]
        if self.domain.min_m is not None:
            places += [("domain.min_m", self.domain.min_m), ("domain.max_m", self.domain.max_m)]
        for where, pos in places:
            why = position_error(pos, d)
            if why:
                raise ValueError(f"{where}: {why}")
        return self


def field_info(path: str):
    """The pydantic FieldInfo of a dotted scene path (ambient.temperature_k)."""
    model = Scene
    *parents, last = path.split(".")
    for name in parents:
        model = model.model_fields[name].annotation
    return model.model_fields[last]


def field_adapter(path: str):
    """A pydantic TypeAdapter validating one scene field (dotted path) by its type and bounds
    alone (no cross-field checks): a cheap first check of a value from a topic."""
    from pydantic import TypeAdapter

    info = field_info(path)
    return TypeAdapter(Annotated[info.annotation, info], config=ConfigDict(allow_inf_nan=False))

"""One step's outputs on the host: a ``Frame``, built by ``Simulation.frame()``.

A frame is what every consumer downstream reads (the ROS publisher, the bag, rerun, CSV and NPZ
files): the particles, the ice bodies, the colliders, the heat sources, the statistics and the
time of one step. Its particle arrays are filled by exactly one device-to-host copy into buffers
the frame owns, so a frame stays valid for as long as anyone holds it (rerun keeps references to
what it is given; a later step never changes an earlier frame).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .stats import Stats

# the particle arrays of a frame and of Simulation.particles(): name -> (dtype, components, unit)
PARTICLE_FIELDS = {
    "position": (np.float32, 3, "m"),
    "velocity": (np.float32, 3, "m/s"),
    "temperature_k": (np.float32, 1, "K"),
    "phase": (np.int32, 1, "0 ice, 1 water, 2 rigid"),
    "body_id": (np.int32, 1, "ice body id, -1 where none"),
    "mass_kg": (np.float32, 1, "kg"),
}

# Frame.roles: what a viewer colours a particle as besides its phase (viz/colors.py)
ROLE_PLAIN = 0
ROLE_HEATER = 1  # held at a temperature above the air's: a hot plate, a heated collider


@dataclass(frozen=True)
class BodyState:
    """One ice body (a connected component of ice moving as a rigid body), world frame."""
    id: int  # stable across steps while the body exists (rigid_bodies.py)
    mass_kg: float
    center_of_mass_m: np.ndarray  # (3,)
    orientation_xyzw: np.ndarray  # (4,) unit quaternion, body axes -> world
    linear_velocity_m_s: np.ndarray  # (3,) of the centre of mass
    angular_velocity_rad_s: np.ndarray  # (3,) world axes
    angular_momentum_kg_m2_s: np.ndarray  # (3,) about the centre of mass, world axes
    particle_count: int
    pinned: bool


@dataclass(frozen=True)
class ColliderReadout:
    """One kinematic collider: where it is and what the scene did to it over the last step."""
    name: str
    position_m: np.ndarray  # (3,) frame origin, world
    orientation_xyzw: np.ndarray  # (4,)
    linear_velocity_m_s: np.ndarray  # (3,)
    angular_velocity_rad_s: np.ndarray  # (3,)
    force_n: np.ndarray  # (3,) on the collider, mean over the last step, world axes
    torque_nm: np.ndarray  # (3,) about its frame origin, world axes
    heat_j: float  # cumulative heat it gave the scene (< 0: it took heat)
    heat_flow_w: float  # over the last step
    n_contacts: int  # ice-particle contacts in the last substep
    insulated: bool
    temperature_k: float  # NaN unless thermal mode is fixed
    commands: int  # pose commands accepted
    refused: int  # pose commands refused
    wrench_frame: str = "collider"  # how its wrench is published: collider (its own axes) or world


@dataclass
class Frame:
    """One step's outputs. ``particles`` is None when the frame was built without them."""
    time_s: float  # simulation time [s]
    step: int
    stats: Stats
    bodies: list[BodyState] = field(default_factory=list)
    colliders: list[ColliderReadout] = field(default_factory=list)
    heat_sources: list = field(default_factory=list)  # scene.schema.HeatSource (validated, immutable copies)
    particles: dict[str, np.ndarray] | None = None  # PARTICLE_FIELDS; owned by this frame
    ambient_temperature_k: float = math.nan
    surfaces: dict | None = None  # phase name -> solver.surfaces.Mesh, when asked for
    roles: np.ndarray | None = None  # (n,) uint8 ROLE_*, read-only and shared between frames; None: unknown
    melting_point_k: float = 273.15

    @property
    def n_particles(self) -> int:
        return 0 if self.particles is None else len(self.particles["position"])


def empty_particles(n: int) -> dict[str, np.ndarray]:
    """Host buffers for n particles, one per PARTICLE_FIELDS entry."""
    return {k: np.empty((n, c) if c > 1 else n, dtype=dt) for k, (dt, c, _) in PARTICLE_FIELDS.items()}

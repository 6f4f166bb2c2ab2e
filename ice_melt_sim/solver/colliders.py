"""Kinematic colliders: robot geometry (fingers, a spatula, a hot wire) made of boundary particles
that only commands move, and what the scene does back to them.

A collider is voxelised once, at its initial pose, on the objects' lattice; its particles are
rigid-phase boundary particles (SPH boundary, Eq. 1 partner, photon blocker, DEM contact partner),
and every substep they are placed at x_i = p(t) + R(t) R_0^T (x_i0 - p_0) with the velocity the
move implies, v_i = (x_i(t + dt) - x_i(t)) / dt, so water and ice feel a moving wall.

Commands (``command``): a new target pose is reached by moving from where the collider is when the
command is applied, linearly in position and by slerp in orientation, over the time between the
stamps of the last two commands (a 10 Hz driver gives 0.1 s), clamped to [time_step_s,
max_interpolation_s]. So between commands the motion is smooth at any step rate, one command period
behind the driver. A command stamped before the last accepted one is stale and ignored; one that
would move some point of the collider more than ``max_jump_m`` in one time step is refused.

Measured back (summed on the device every substep, reported as the mean over a step):
force and torque about the collider frame origin from the ice particles' contacts (including every
ice body) and from the water (pressure, viscosity: ``state.f_fluid`` on its particles); the heat a
fixed-temperature collider gives (``state.e_fixed`` of its particles, also in the scene's books as
``energy_in_fixed_j``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import warp as wp

from ..scene.loader import first_error
from ..scene.schema import Collider, Pose, position_error
from .frame import ColliderReadout
from .transforms import axis_angle_quat, qinv, qmul, rotation_between

wp.set_module_options({"enable_backward": False})


class ColliderCommandError(ValueError):
    """A refused command; the collider keeps its motion."""


class StaleCommand(ColliderCommandError):
    """A command stamped before the last accepted one."""


@wp.struct
class Segment:
    p0: wp.vec3
    q0: wp.quat
    p1: wp.vec3
    q1: wp.quat
    t0: wp.float64  # [s] simulation time (float64: float32 loses milliseconds after ~2 h)
    t1: wp.float64


@wp.func
def segment_position(sg: Segment, t: wp.float64) -> wp.vec3:
    f = segment_fraction(sg, t)
    return sg.p0 + f * (sg.p1 - sg.p0)


@wp.func
def segment_fraction(sg: Segment, t: wp.float64) -> float:
    span = sg.t1 - sg.t0
    if span <= wp.float64(0.0):
        return 1.0
    return float(wp.clamp((t - sg.t0) / span, wp.float64(0.0), wp.float64(1.0)))


@wp.func
def segment_orientation(sg: Segment, t: wp.float64) -> wp.quat:
    """Slerp from q0 to q1 along the shortest arc, as the world-frame rotation q1 q0^-1 scaled."""
    f = segment_fraction(sg, t)
    qr = sg.q1 * wp.quat_inverse(sg.q0)
    if qr[3] < 0.0:
        qr = -qr
    u = wp.vec3(qr[0], qr[1], qr[2])
    sn = wp.length(u)
    angle = 2.0 * wp.atan2(sn, qr[3])
    if angle < 1.0e-9:
        return sg.q1
    axis = u / sn
    return wp.normalize(wp.quat_from_axis_angle(axis, f * angle) * sg.q0)


@wp.kernel
def collider_poses(seg: wp.array[Segment], t_now: wp.array[wp.float64], dt: float, q_init_inv: wp.array[wp.quat],
                   pos: wp.array[wp.vec3], rot: wp.array[wp.quat], rot_rel: wp.array[wp.quat]):
    """Each collider's frame at t_now + dt (the end of this substep); rot_rel = R(t) R_0^-1 turns
    the voxelisation's offsets. The time is read on the device so that a captured substep loop
    (CUDA graph) replays at the right times."""
    c = wp.tid()
    t = t_now[0] + wp.float64(dt)
    sg = seg[c]
    q = segment_orientation(sg, t)
    pos[c] = segment_position(sg, t)
    rot[c] = q
    rot_rel[c] = wp.normalize(q * q_init_inv[c])


@wp.kernel
def place_collider_particles(first: int, collider_of: wp.array[wp.int32], offset: wp.array[wp.vec3],
                             pos: wp.array[wp.vec3], rot_rel: wp.array[wp.quat], inv_dt: float,
                             x: wp.array[wp.vec3], v: wp.array[wp.vec3]):
    i = first + wp.tid()
    c = collider_of[i]
    xn = pos[c] + wp.quat_rotate(rot_rel[c], offset[i])
    v[i] = (xn - x[i]) * inv_dt  # the velocity the move implies over this substep
    x[i] = xn


@wp.kernel
def advance_time(t_now: wp.array[wp.float64], dt: float):
    t_now[0] = t_now[0] + wp.float64(dt)


@wp.kernel
def fluid_wrench(first: int, collider_of: wp.array[wp.int32], x: wp.array[wp.vec3], f_fluid: wp.array[wp.vec3],
                 pos: wp.array[wp.vec3], force: wp.array[wp.vec3d], torque: wp.array[wp.vec3d]):
    """Force of the water on each collider and its torque about the collider frame origin."""
    i = first + wp.tid()
    c = collider_of[i]
    f = f_fluid[i]
    wp.atomic_add(force, c, wp.vec3d(f))
    wp.atomic_add(torque, c, wp.vec3d(wp.cross(x[i] - pos[c], f)))


@wp.kernel
def collider_heat(first: int, collider_of: wp.array[wp.int32], e_fixed: wp.array[wp.float64],
                  heat: wp.array[wp.float64]):
    i = first + wp.tid()
    wp.atomic_add(heat, collider_of[i], e_fixed[i])


# --- host side: commands and their interpolation --------------------------------------------------
@dataclass
class Track:
    """The motion of one collider: from (p0, q0) at t0 to (p1, q1) at t1, held after t1."""
    p0: np.ndarray
    q0: np.ndarray
    p1: np.ndarray
    q1: np.ndarray
    t0: float = 0.0
    t1: float = 0.0
    last_stamp_s: float | None = None
    commands: int = 0
    refused: int = 0

    def fraction(self, t: float) -> float:
        span = self.t1 - self.t0
        return 1.0 if span <= 0 else min(1.0, max(0.0, (t - self.t0) / span))

    def pose_at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        f = self.fraction(t)
        p = self.p0 + f * (self.p1 - self.p0)
        axis, angle = rotation_between(self.q0, self.q1)
        if angle < 1e-9:
            return p, self.q1.copy()
        q = qmul(axis_angle_quat(axis, f * angle), self.q0)
        return p, q / np.linalg.norm(q)

    def velocity_at(self, t: float, over_s: float) -> tuple[np.ndarray, np.ndarray]:
        """(linear velocity of the frame origin, angular velocity), world frame: the mean over
        (t - over_s, t], as the particles carry it."""
        p_a, q_a = self.pose_at(t - over_s)
        p_b, q_b = self.pose_at(t)
        axis, angle = rotation_between(q_a, q_b)
        return (p_b - p_a) / over_s, axis * (angle / over_s)


@dataclass
class ColliderControl:
    """The colliders' inputs (part of solver Control): one Track each, and a version the solver
    compares to know when to upload them."""
    specs: list[Collider]
    tracks: list[Track]
    radius_m: list[float]  # largest distance of a collider particle from its frame origin
    version: int = 0
    names: dict[str, int] = field(default_factory=dict)
    voxel_size_m: float = 0.0  # for the float32 precision bound on commanded positions (0: none)

    @classmethod
    def from_scene(cls, colliders: list[Collider], radius_m: list[float], voxel_size_m: float = 0.0) -> "ColliderControl":
        tracks = []
        for c in colliders:
            p = np.asarray(c.pose.position_m, float)
            q = np.asarray(c.pose.orientation_xyzw, float)
            tracks.append(Track(p0=p.copy(), q0=q.copy(), p1=p.copy(), q1=q.copy()))
        return cls(specs=list(colliders), tracks=tracks, radius_m=list(radius_m),
                   names={c.name: k for k, c in enumerate(colliders)}, voxel_size_m=voxel_size_m)

    def index(self, name: str) -> int:
        k = self.names.get(name)
        if k is None:
            known = ", ".join(self.names) or "none"
            raise ColliderCommandError(f"unknown collider {name!r} (colliders: {known})")
        return k

    def teleport(self, name: str, position_m, orientation_xyzw, now_s: float) -> Track:
        """Hold the collider at a pose from now on, with no move to it (no jump check). All or
        nothing like command()."""
        k = self.index(name)
        tr = self.tracks[k]
        if orientation_xyzw is None:
            orientation_xyzw = tr.q1.tolist()
        pose = self._pose(name, tr, position_m, orientation_xyzw)
        p1 = np.asarray(pose.position_m, float)
        q1 = np.asarray(pose.orientation_xyzw, float)
        tr.p0, tr.q0, tr.p1, tr.q1 = p1.copy(), q1.copy(), p1, q1
        tr.t0 = tr.t1 = now_s
        tr.commands += 1
        self.version += 1
        return tr

    def _pose(self, name, tr, position_m, orientation_xyzw) -> Pose:
        try:
            pose = Pose.model_validate({"position_m": list(position_m), "orientation_xyzw": list(orientation_xyzw)})
        except ValueError as e:
            tr.refused += 1
            raise ColliderCommandError(f"collider {name}: bad pose ({first_error(e)})") from None
        why = position_error(pose.position_m, self.voxel_size_m) if self.voxel_size_m > 0 else None
        if why:
            tr.refused += 1
            raise ColliderCommandError(f"collider {name}: bad pose (position_m: {why})")
        return pose

    def command(self, name: str, position_m, orientation_xyzw, now_s: float, time_step_s: float,
                stamp_s: float | None = None) -> Track:
        """Validate a pose command and start the move to it. All or nothing: on any error the
        collider keeps its motion and ColliderCommandError says why."""
        k = self.index(name)
        spec, tr = self.specs[k], self.tracks[k]
        if orientation_xyzw is None:
            orientation_xyzw = tr.q1.tolist()
        pose = self._pose(name, tr, position_m, orientation_xyzw)
        stamp = now_s if stamp_s is None else float(stamp_s)
        if not math.isfinite(stamp):
            tr.refused += 1
            raise ColliderCommandError(f"collider {name}: stamp is not finite")
        if tr.last_stamp_s is not None and stamp < tr.last_stamp_s:
            tr.refused += 1
            raise StaleCommand(f"collider {name}: command stamped {stamp:.6f} s is older than the last "
                               f"({tr.last_stamp_s:.6f} s); ignored")
        span = time_step_s if tr.last_stamp_s is None else stamp - tr.last_stamp_s
        span = min(max(span, time_step_s), spec.max_interpolation_s)
        p_now, q_now = tr.pose_at(now_s)
        p1 = np.asarray(pose.position_m, float)
        q1 = np.asarray(pose.orientation_xyzw, float)
        _, angle = rotation_between(q_now, q1)
        # the farthest any particle moves: the origin's travel plus the arc at the largest radius
        per_step = (float(np.linalg.norm(p1 - p_now)) + angle * self.radius_m[k]) * time_step_s / span
        if per_step > spec.max_jump_m * (1 + 1e-9):
            tr.refused += 1
            raise ColliderCommandError(
                f"collider {name}: command would move it {per_step:.4g} m in one step of {time_step_s:g} s "
                f"(max_jump_m = {spec.max_jump_m:g}); refused")
        tr.p0, tr.q0, tr.p1, tr.q1 = p_now, q_now, p1, q1
        tr.t0, tr.t1 = now_s, now_s + span
        tr.last_stamp_s = stamp
        tr.commands += 1
        self.version += 1
        return tr


class ColliderRuntime:
    """The colliders' device arrays and the launches the solver makes for them."""

    def __init__(self, model, critical_damping_n_s_m: float):
        """critical_damping_n_s_m: 2 sqrt(m k) of one particle contact, which the colliders'
        restitutions scale into their normal damping."""
        self.model = model
        dev = model.device
        self.count = k = len(model.scene.colliders)
        self.first = model.collider_first
        self.n_particles = model.n_collider_particles
        kk = max(k, 1)
        self.segments = wp.zeros(kk, dtype=Segment, device=dev)
        q0 = [c.pose.orientation_xyzw for c in model.scene.colliders] or [(0.0, 0.0, 0.0, 1.0)]
        self.q_init_inv = wp.array([qinv(np.asarray(q)) for q in q0], dtype=wp.quat, device=dev)
        p0 = [c.pose.position_m for c in model.scene.colliders] or [(0.0, 0.0, 0.0)]
        self.pos = wp.array(np.asarray(p0, np.float32), dtype=wp.vec3, device=dev)
        self.rot = wp.array(np.asarray(q0, np.float32), dtype=wp.quat, device=dev)
        self.rot_rel = wp.array([wp.quat_identity()] * kk, dtype=wp.quat, device=dev)
        self.force = wp.zeros(kk, dtype=wp.vec3d, device=dev)  # summed over the substeps of a step
        self.torque = wp.zeros(kk, dtype=wp.vec3d, device=dev)
        self.contacts = wp.zeros(kk, dtype=wp.int32, device=dev)  # ice-particle contacts, last substep
        self.heat = wp.zeros(kk, dtype=wp.float64, device=dev)  # cumulative heat given [J]
        self.heat_prev = wp.zeros(kk, dtype=wp.float64, device=dev)
        sc = model.scene
        self.mu = wp.array([c.friction for c in sc.colliders] or [0.0], dtype=float, device=dev)
        self.eta = wp.array([restitution_damping_ratio(c.restitution) * critical_damping_n_s_m for c in sc.colliders]
                            or [0.0], dtype=float, device=dev)
        self._version = -1
        self.substeps_summed = 1  # substeps the force and torque sums of the last step ran over
        self.t_now = wp.zeros(1, dtype=wp.float64, device=dev)  # simulation time at the substep's start

    def upload(self, control: ColliderControl) -> None:
        if control.version == self._version or self.count == 0:
            return
        segs = []
        for tr in control.tracks:
            s = Segment()
            s.p0, s.p1 = wp.vec3(*tr.p0), wp.vec3(*tr.p1)
            s.q0, s.q1 = wp.quat(*tr.q0), wp.quat(*tr.q1)
            s.t0, s.t1 = wp.float64(tr.t0), wp.float64(tr.t1)
            segs.append(s)
        # into the same array: a captured substep loop keeps reading it
        wp.copy(self.segments, wp.array(segs, dtype=Segment, device=self.model.device))
        self._version = control.version

    def begin_step(self, control: ColliderControl, t_start: float, substeps: int) -> None:
        if self.count:
            self.upload(control)
            self.force.zero_()
            self.torque.zero_()
            self.substeps_summed = substeps
            self.t_now.fill_(t_start)

    def begin_substep(self) -> None:
        if self.count:
            self.contacts.zero_()

    def add_fluid_wrench(self, state) -> None:
        wp.launch(fluid_wrench, dim=self.n_particles, device=self.model.device, inputs=[
            self.first, self.model.collider_of, state.x, state.f_fluid, self.pos, self.force, self.torque])

    def move(self, state, dt: float) -> None:
        """Place the collider particles at the end of this substep of dt, and advance the time."""
        dev = self.model.device
        wp.launch(collider_poses, dim=self.count, device=dev, inputs=[
            self.segments, self.t_now, dt, self.q_init_inv, self.pos, self.rot, self.rot_rel])
        wp.launch(place_collider_particles, dim=self.n_particles, device=dev, inputs=[
            self.first, self.model.collider_of, self.model.collider_offset, self.pos, self.rot_rel, 1.0 / dt,
            state.x, state.v])
        wp.launch(advance_time, dim=1, device=dev, inputs=[self.t_now, dt])

    def place_at_rest(self, control: ColliderControl, state, t_s: float) -> None:
        """Put the particles where the tracks say they are at t_s, with zero velocity (teleport)."""
        dev = self.model.device
        self.upload(control)
        self.t_now.fill_(t_s)
        wp.launch(collider_poses, dim=self.count, device=dev, inputs=[
            self.segments, self.t_now, 0.0, self.q_init_inv, self.pos, self.rot, self.rot_rel])
        wp.launch(place_collider_particles, dim=self.n_particles, device=dev, inputs=[
            self.first, self.model.collider_of, self.model.collider_offset, self.pos, self.rot_rel, 0.0,
            state.x, state.v])

    def end_step(self, state) -> None:
        if self.count:
            wp.copy(self.heat_prev, self.heat)
            self.heat.zero_()
            wp.launch(collider_heat, dim=self.n_particles, device=self.model.device, inputs=[
                self.first, self.model.collider_of, state.e_fixed, self.heat])

    def readout(self, control: ColliderControl, time_s: float, time_step_s: float) -> list[ColliderReadout]:
        """Per collider (small copies): pose, twist, mean force/torque over the last step (world
        axes, about the frame origin), heat given."""
        if self.count == 0:
            return []
        f = self.force.numpy() / self.substeps_summed
        tq = self.torque.numpy() / self.substeps_summed
        heat = self.heat.numpy()
        heat_prev = self.heat_prev.numpy()
        contacts = self.contacts.numpy()
        out = []
        for k, (spec, tr) in enumerate(zip(control.specs, control.tracks)):
            p, q = tr.pose_at(time_s)
            v, w = tr.velocity_at(time_s, time_step_s)
            out.append(ColliderReadout(
                name=spec.name, position_m=p, orientation_xyzw=q, linear_velocity_m_s=v, angular_velocity_rad_s=w,
                force_n=f[k].astype(float), torque_nm=tq[k].astype(float), heat_j=float(heat[k]),
                heat_flow_w=float(heat[k] - heat_prev[k]) / time_step_s, n_contacts=int(contacts[k]),
                insulated=spec.thermal.mode == "insulated",
                temperature_k=spec.thermal.temperature_k if spec.thermal.mode == "fixed" else math.nan,
                commands=tr.commands, refused=tr.refused, wrench_frame=spec.wrench_frame))
        return out


def restitution_damping_ratio(e: float) -> float:
    """Damping ratio zeta of a linear spring-dashpot that rebounds with restitution e:
    e = exp(-zeta pi / sqrt(1 - zeta^2)), so zeta = -ln e / sqrt(pi^2 + ln^2 e); e = 0: critical."""
    if e <= 0.0:
        return 1.0
    ln = math.log(e)
    return -ln / math.sqrt(math.pi**2 + ln * ln)

"""Every conversion between the solver's data and ROS messages, in one place."""

from __future__ import annotations

import math

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Pose, PoseArray, Twist, Vector3, Wrench, WrenchStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import PointCloud2, PointField
from std_msgs.msg import Header

from ice_melt_msgs.msg import HeatSource as HeatSourceMsg
from ice_melt_msgs.msg import ColliderState, ColliderStateArray, HeatSourceArray, IceBody, IceBodyArray, MeltStats

from ..solver.frame import BodyState, ColliderReadout, Frame
from ..solver.stats import Stats
from ..solver.transforms import quat_rotate_inv

# PointCloud2 layout: x, y, z, temperature (FLOAT32 at 0, 4, 8, 12), body_id (INT32 at 16),
# phase (UINT8 at 20; 0 ice, 1 water, 2 rigid), 3 bytes padding: 24 bytes a point, little-endian.
POINT_DTYPE = np.dtype({"names": ["x", "y", "z", "temperature", "body_id", "phase"],
                        "formats": ["<f4", "<f4", "<f4", "<f4", "<i4", "u1"],
                        "offsets": [0, 4, 8, 12, 16, 20], "itemsize": 24})
POINT_FIELDS = [
    PointField(name="x", offset=0, datatype=PointField.FLOAT32, count=1),
    PointField(name="y", offset=4, datatype=PointField.FLOAT32, count=1),
    PointField(name="z", offset=8, datatype=PointField.FLOAT32, count=1),
    PointField(name="temperature", offset=12, datatype=PointField.FLOAT32, count=1),
    PointField(name="body_id", offset=16, datatype=PointField.INT32, count=1),
    PointField(name="phase", offset=20, datatype=PointField.UINT8, count=1),
]


def stamp(sim_time_s: float) -> Time:
    sec = int(math.floor(sim_time_s))
    return Time(sec=sec, nanosec=int(round((sim_time_s - sec) * 1e9)) % 1_000_000_000)


def header(sim_time_s: float, frame_id: str) -> Header:
    return Header(stamp=stamp(sim_time_s), frame_id=frame_id)


class CloudPacker:
    """Packs particle arrays into PointCloud2 without per-point Python, reusing its buffer."""

    def __init__(self):
        self._buf = np.zeros(0, dtype=POINT_DTYPE)

    def pack(self, parts: dict, sim_time_s: float, frame_id: str, include_rigid: bool) -> PointCloud2:
        phase = parts["phase"]
        keep = slice(None) if include_rigid else (phase != 2)
        pos = parts["position"][keep]
        n = len(pos)
        if len(self._buf) < n:
            self._buf = np.zeros(max(n, 2 * len(self._buf)), dtype=POINT_DTYPE)
        b = self._buf[:n]
        b["x"], b["y"], b["z"] = pos[:, 0], pos[:, 1], pos[:, 2]
        b["temperature"] = parts["temperature_k"][keep]
        b["body_id"] = parts["body_id"][keep]
        b["phase"] = phase[keep]
        msg = PointCloud2(header=header(sim_time_s, frame_id), height=1, width=n, fields=POINT_FIELDS,
                          is_bigendian=False, point_step=POINT_DTYPE.itemsize,
                          row_step=POINT_DTYPE.itemsize * n, is_dense=True)
        msg.data = b.tobytes()  # bytes: the setter takes them in one copy (an array goes element by element)
        return msg


def cloud_to_numpy(msg: PointCloud2) -> np.ndarray:
    """The inverse of CloudPacker.pack (tests and tools)."""
    return np.frombuffer(bytes(msg.data), dtype=POINT_DTYPE, count=msg.width * msg.height)


def _pose(position, q_xyzw) -> Pose:
    p = Pose()
    p.position.x, p.position.y, p.position.z = (float(v) for v in position)
    p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w = (float(v) for v in q_xyzw)
    return p


def bodies_msgs(bodies: list[BodyState], sim_time_s: float, frame_id: str) -> tuple[IceBodyArray, PoseArray]:
    h = header(sim_time_s, frame_id)
    arr = IceBodyArray(header=h)
    poses = PoseArray(header=h)
    for b in bodies:
        pose = _pose(b.center_of_mass_m, b.orientation_xyzw)
        tw = Twist(linear=_vec(b.linear_velocity_m_s), angular=_vec(b.angular_velocity_rad_s))
        arr.bodies.append(IceBody(id=b.id, pose=pose, twist=tw, mass_kg=b.mass_kg,
                                  particle_count=b.particle_count, pinned=b.pinned))
        poses.poses.append(pose)
    return arr, poses


def bodies_from_msg(msg: IceBodyArray) -> list[BodyState]:
    """The inverse of bodies_msgs (replay); angular momentum is not published (NaN)."""
    out = []
    for b in msg.bodies:
        p, q, tw = b.pose.position, b.pose.orientation, b.twist
        out.append(BodyState(id=b.id, mass_kg=b.mass_kg, center_of_mass_m=np.array([p.x, p.y, p.z]),
                             orientation_xyzw=np.array([q.x, q.y, q.z, q.w]),
                             linear_velocity_m_s=np.array([tw.linear.x, tw.linear.y, tw.linear.z]),
                             angular_velocity_rad_s=np.array([tw.angular.x, tw.angular.y, tw.angular.z]),
                             angular_momentum_kg_m2_s=np.full(3, np.nan), particle_count=b.particle_count,
                             pinned=b.pinned))
    return out


def stats_msg(s: Stats, sim_time_s: float, frame_id: str, ambient_k: float) -> MeltStats:
    return MeltStats(header=header(sim_time_s, frame_id), sim_time_s=s.time_s, step=s.step, n_ice=s.n_ice,
                     n_water=s.n_water, ice_mass_kg=s.ice_mass_kg, water_mass_kg=s.water_mass_kg,
                     ice_label_mass_kg=s.ice_label_mass_kg, water_label_mass_kg=s.water_label_mass_kg,
                     melt_rate_kg_s=s.melt_rate_kg_s, total_energy_j=s.total_energy_j,
                     energy_in_air_j=s.energy_in_air_j, energy_in_sources_j=s.energy_in_sources_j,
                     energy_in_fixed_j=s.energy_in_fixed_j, energy_in_emitters_j=s.energy_in_emitters_j,
                     energy_in_drains_j=s.energy_in_drains_j, n_drained=s.n_drained, drained_mass_kg=s.drained_mass_kg,
                     n_bodies=s.n_bodies, wall_ms_per_step=s.wall_ms_per_step, ambient_temperature_k=ambient_k)


def source_to_msg(src) -> HeatSourceMsg:
    return HeatSourceMsg(name=src.name, pose=_pose(src.pose.position_m, src.pose.orientation_xyzw), shape=src.shape,
                         radius_m=src.radius_m, size_m=[float(v) for v in src.size_m],
                         temperature_k=src.temperature_k, emissivity=src.emissivity,
                         photons_per_step=src.photons_per_step, enabled=src.enabled)


def sources_msg(sources, sim_time_s: float, frame_id: str) -> HeatSourceArray:
    return HeatSourceArray(header=header(sim_time_s, frame_id), sources=[source_to_msg(s) for s in sources])


def pose_fields(p: Pose) -> dict:
    """Pose -> the schema's fields (validated there: finite, unit quaternion)."""
    return {"position_m": [p.position.x, p.position.y, p.position.z],
            "orientation_xyzw": [p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w]}


def pose_finite(fields: dict) -> bool:
    """Whether every number of pose_fields() is finite (the node's first check of a pose message)."""
    return all(math.isfinite(v) for v in fields["position_m"] + fields["orientation_xyzw"])


def source_from_msg(msg: HeatSourceMsg) -> dict:
    """HeatSource command -> a dict for the scene schema's HeatSource (which validates it)."""
    return {"name": msg.name, "pose": pose_fields(msg.pose), "shape": msg.shape, "radius_m": msg.radius_m,
            "size_m": [float(msg.size_m[0]), float(msg.size_m[1])], "temperature_k": msg.temperature_k,
            "emissivity": msg.emissivity, "photons_per_step": int(msg.photons_per_step), "enabled": msg.enabled}


def time_s(stamp_msg) -> float:
    """builtin_interfaces/Time -> seconds."""
    return stamp_msg.sec + 1e-9 * stamp_msg.nanosec


def _vec(v) -> Vector3:
    return Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def collider_frame(name: str) -> str:
    return f"collider_{name}"


def collider_msgs(colliders: list[ColliderReadout], sim_time_s: float, frame_id: str) -> list[tuple[str, object]]:
    """colliders/state (every collider) and colliders/<name>/wrench (WrenchStamped: in the collider's
    own axes, frame_id collider_<name> (on /tf too), as a wrist force-torque sensor reads it, or in the simulation
    frame when its wrench_frame is world; about the collider frame origin either way)."""
    h = header(sim_time_s, frame_id)
    arr = ColliderStateArray(header=h)
    out = []
    for c in colliders:
        tw = Twist(linear=_vec(c.linear_velocity_m_s), angular=_vec(c.angular_velocity_rad_s))
        arr.colliders.append(ColliderState(
            name=c.name, pose=_pose(c.position_m, c.orientation_xyzw), twist=tw,
            wrench=Wrench(force=_vec(c.force_n), torque=_vec(c.torque_nm)), n_contacts=c.n_contacts,
            insulated=c.insulated, temperature_k=float(c.temperature_k), heat_flow_w=c.heat_flow_w,
            heat_j=c.heat_j, commands_accepted=c.commands, commands_refused=c.refused))
        f, t = c.force_n, c.torque_nm
        if c.wrench_frame == "collider":
            q = c.orientation_xyzw
            f, t = quat_rotate_inv(q, f), quat_rotate_inv(q, t)
            wh = header(sim_time_s, collider_frame(c.name))
        else:
            wh = h
        wrench = WrenchStamped(header=wh, wrench=Wrench(force=_vec(f), torque=_vec(t)))
        out.append((f"colliders/{c.name}/wrench", wrench))
    return [("colliders/state", arr)] + out


def colliders_from_msg(msg: ColliderStateArray) -> list[ColliderReadout]:
    """The inverse of collider_msgs' colliders/state (replay; world-axes wrench)."""
    out = []
    for c in msg.colliders:
        p, q, tw, w = c.pose.position, c.pose.orientation, c.twist, c.wrench
        out.append(ColliderReadout(
            name=c.name, position_m=np.array([p.x, p.y, p.z]), orientation_xyzw=np.array([q.x, q.y, q.z, q.w]),
            linear_velocity_m_s=np.array([tw.linear.x, tw.linear.y, tw.linear.z]),
            angular_velocity_rad_s=np.array([tw.angular.x, tw.angular.y, tw.angular.z]),
            force_n=np.array([w.force.x, w.force.y, w.force.z]), torque_nm=np.array([w.torque.x, w.torque.y, w.torque.z]),
            heat_j=c.heat_j, heat_flow_w=c.heat_flow_w, n_contacts=c.n_contacts, insulated=c.insulated,
            temperature_k=c.temperature_k, commands=c.commands_accepted, refused=c.commands_refused))
    return out


def clock_msg(sim_time_s: float) -> Clock:
    return Clock(clock=stamp(sim_time_s))


def tf_msg(bodies: list[BodyState], sim_time_s: float, frame_id: str, colliders: list[ColliderReadout] = (),
           sources=()):
    """tf2_msgs/TFMessage with one transform per body (ice_body_<id>), per collider
    (collider_<name>) and per heat source (heat_source_<name>), or None where tf2_msgs is not
    installed (every ROS install has it; scripts/build_msgs.sh builds it into the venv here)."""
    frames = [(f"ice_body_{b.id}", b.center_of_mass_m, b.orientation_xyzw) for b in bodies]
    frames += [(collider_frame(c.name), c.position_m, c.orientation_xyzw) for c in colliders]
    frames += [(f"heat_source_{s.name}", s.pose.position_m, s.pose.orientation_xyzw) for s in sources]
    return _tf(frames, sim_time_s, frame_id)


def static_tf_msg(scene, frame_id: str):
    """/tf_static: a frame object_<name> at the pose of every rigid object of the scene (they never
    move), or None without tf2_msgs."""
    frames = [(f"object_{o.name}", o.pose.position_m, o.pose.orientation_xyzw) for o in scene.objects
              if o.material == "rigid"]
    return _tf(frames, 0.0, frame_id)


def _tf(frames, sim_time_s: float, frame_id: str):
    try:
        from geometry_msgs.msg import TransformStamped
        from tf2_msgs.msg import TFMessage
    except ImportError:
        return None
    out = TFMessage()
    h = header(sim_time_s, frame_id)
    for child, pos, q in frames:
        t = TransformStamped(header=h, child_frame_id=child)
        t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = (float(v) for v in pos)
        t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z, t.transform.rotation.w = (
            float(v) for v in q)
        out.transforms.append(t)
    return out


def frame_messages(frame: Frame, frame_id: str, include_rigid: bool, packer: CloudPacker, clock: bool = True,
                   tf: bool = True, surfaces: bool = False) -> list[tuple[str, object]]:
    """Everything published for one frame, as (topic, message): the node publishes these and the
    recorder (node or headless run) writes the same. No device access: the frame has it all.
    surfaces: add the frame's iso-surfaces (if it carries them) on ``surfaces``."""
    t = frame.time_s
    out = []
    if frame.particles is not None:
        out.append(("particles", packer.pack(frame.particles, t, frame_id, include_rigid)))
    arr, poses = bodies_msgs(frame.bodies, t, frame_id)
    out += [("ice_bodies", arr), ("ice_body_poses", poses),
            ("melt_stats", stats_msg(frame.stats, t, frame_id, frame.ambient_temperature_k)),
            ("heat_sources/state", sources_msg(frame.heat_sources, t, frame_id))]
    if frame.colliders:
        out += collider_msgs(frame.colliders, t, frame_id)
    if clock:
        out.append(("/clock", clock_msg(t)))
    if tf and (frame.bodies or frame.colliders or frame.heat_sources):
        m = tf_msg(frame.bodies, t, frame_id, frame.colliders, frame.heat_sources)
        if m is not None:
            out.append(("/tf", m))
    if surfaces and frame.surfaces is not None:
        out.append(("surfaces", surfaces_msg(frame.surfaces, t, frame_id)))
    return out


def stats_from_msg(m: MeltStats) -> Stats:
    """A melt_stats message back to the solver's Stats (replay). What the message does not carry
    (rigid count, radiation books, kinetic energy) is NaN, or 0 for counts."""
    nan = math.nan
    return Stats(time_s=m.sim_time_s, step=m.step, n_ice=m.n_ice, n_water=m.n_water, n_rigid=0,
                 ice_mass_kg=m.ice_mass_kg, water_mass_kg=m.water_mass_kg, total_energy_j=m.total_energy_j,
                 energy_in_air_j=m.energy_in_air_j, energy_in_sources_j=m.energy_in_sources_j,
                 energy_in_fixed_j=m.energy_in_fixed_j, energy_in_emitters_j=m.energy_in_emitters_j,
                 radiation_emitted_j=nan, radiation_lost_j=nan, radiation_blocked_j=nan, kinetic_energy_water_j=nan,
                 n_bodies=m.n_bodies, melt_rate_kg_s=m.melt_rate_kg_s, wall_ms_per_step=m.wall_ms_per_step,
                 ice_label_mass_kg=m.ice_label_mass_kg, water_label_mass_kg=m.water_label_mass_kg,
                 n_drained=m.n_drained, drained_mass_kg=m.drained_mass_kg, energy_in_drains_j=m.energy_in_drains_j)


def stamp_ns(sim_time_s: float) -> int:
    return int(round(sim_time_s * 1e9))


# Marker colours (RGBA): fixed objects neutral grey, heat sources orange, colliders steel blue
# (red when held at a temperature: a heated finger)
MARKER_RGBA = {"object": (0.6, 0.6, 0.6, 0.5), "source_on": (1.0, 0.5, 0.0, 0.9), "source_off": (0.4, 0.4, 0.4, 0.6),
               "collider": (0.45, 0.55, 0.7, 0.7), "collider_fixed": (0.85, 0.3, 0.2, 0.7)}


def _shape_marker(shape, m) -> bool:
    """Marker type and scale for a scene shape (outer extents); False for a mesh (not drawn)."""
    from visualization_msgs.msg import Marker

    t = shape.type
    if t in ("box", "open_box"):
        m.type = Marker.CUBE
        m.scale.x, m.scale.y, m.scale.z = (float(v) for v in shape.size_m)
    elif t == "sphere":
        m.type = Marker.SPHERE
        m.scale.x = m.scale.y = m.scale.z = 2 * shape.radius_m
    elif t in ("cylinder", "cone", "glass", "capsule"):
        m.type = Marker.CYLINDER
        m.scale.x = m.scale.y = 2 * shape.radius_m
        m.scale.z = shape.height_m + (2 * shape.radius_m if t == "capsule" else 0.0)
    else:
        return False
    return True


def scene_msg(scene):
    """std_msgs/String: the validated scene in force, as JSON (latched on ``scene``, and the first
    message of a bag), so that a recording says what it recorded and replay can rebuild the
    surfaces with the same voxel size and settings."""
    from std_msgs.msg import String

    return String(data=scene.model_dump_json())


def scene_from_msg(msg):
    from ..scene.schema import Scene

    return Scene.model_validate_json(msg.data)


SURFACE_IDS = {"ice": 0, "water": 1, "rigid": 2}


class Serialized:
    """A message already serialised (CDR bytes) with its type: what the publisher publishes raw
    and the recorder writes as is. For messages too large to build point by point in Python."""

    def __init__(self, data: bytes, msg_type):
        self.data = data
        self.msg_type = msg_type

    def deserialize(self):
        from rclpy.serialization import deserialize_message

        return deserialize_message(self.data, self.msg_type)


def surfaces_marker_array(surfaces: dict, sim_time_s: float, frame_id: str, corners=None):
    """visualization_msgs/MarkerArray of the iso-surfaces (solver.surfaces.Mesh per phase): one
    TRIANGLE_LIST marker a phase in namespace ``surfaces`` (id 0 ice, 1 water), three points a
    triangle, counter-clockwise seen from outside, coloured as viz/colors.py's SURFACE_RGBA; a
    phase with no surface (the ice has melted) is a DELETE of its marker. corners: phase -> the
    points to put in instead of the mesh's (surfaces_msg's one-point templates)."""
    from geometry_msgs.msg import Point
    from visualization_msgs.msg import Marker, MarkerArray

    from ..viz.colors import SURFACE_RGBA

    h = header(sim_time_s, frame_id)
    out = MarkerArray()
    for name, mesh in surfaces.items():
        m = Marker(header=h, ns="surfaces", id=SURFACE_IDS.get(name, 9), type=Marker.TRIANGLE_LIST)
        if mesh.n_triangles == 0:
            m.action = Marker.DELETE
            out.markers.append(m)
            continue
        m.action = Marker.ADD
        m.pose.orientation.w = 1.0
        m.scale.x = m.scale.y = m.scale.z = 1.0
        r, g, b, a = SURFACE_RGBA.get(name, (200, 200, 200, 255))
        m.color.r, m.color.g, m.color.b, m.color.a = r / 255.0, g / 255.0, b / 255.0, a / 255.0
        pts = corners[name] if corners is not None else mesh.corners()
        m.points = [Point(x=float(x), y=float(y), z=float(z)) for x, y, z in np.asarray(pts).tolist()]
        out.markers.append(m)
    return out


def surfaces_msg(surfaces: dict, sim_time_s: float, frame_id: str) -> Serialized:
    """surfaces_marker_array, serialised without a Python object per point (254k triangles: 42 ms
    instead of 1.6 s on a 2-core CPU): the array is serialised with one sentinel point a marker, and each
    sentinel is replaced by the marker's corners as little-endian float64 (a Point is three
    float64, so the sequence's bytes are the corners' array; what follows it needs 4-byte
    alignment at most, which an insertion of 24 bytes a point keeps)."""
    import struct

    from rclpy.serialization import serialize_message
    from visualization_msgs.msg import MarkerArray

    live = [k for k, m in surfaces.items() if m.n_triangles]
    sentinels = {k: np.array([[1.0e-300 * (i + 1), -2.0e-300 * (i + 1), 3.0e-300 * (i + 1)]]) for i, k in enumerate(live)}
    raw = serialize_message(surfaces_marker_array(surfaces, sim_time_s, frame_id, corners=sentinels))
    parts, pos = [], 0
    for k in live:
        pattern = sentinels[k].astype("<f8").tobytes()
        at = raw.index(pattern, pos)
        count_at = at - 4 if raw[at - 4:at] == struct.pack("<I", 1) else at - 8  # (4 bytes of padding to 8)
        assert raw[count_at:count_at + 4] == struct.pack("<I", 1)
        corners = np.ascontiguousarray(surfaces[k].corners(), dtype="<f8")
        parts += [raw[pos:count_at], struct.pack("<I", len(corners)), raw[count_at + 4:at], corners.tobytes()]
        pos = at + len(pattern)
    parts.append(raw[pos:])
    return Serialized(b"".join(parts), MarkerArray)


def surfaces_from_msg(msg) -> dict:
    """MarkerArray of surfaces_msg (or its Serialized) -> {phase: corners (3T, 3) float64}."""
    if isinstance(msg, Serialized):
        msg = msg.deserialize()
    names = {v: k for k, v in SURFACE_IDS.items()}
    out = {}
    for m in msg.markers:
        if m.ns != "surfaces":
            continue
        out[names.get(m.id, str(m.id))] = np.array([[p.x, p.y, p.z] for p in m.points], np.float64).reshape(-1, 3)
    return out


def markers_msg(frame: Frame, scene, frame_id: str):
    """visualization_msgs/MarkerArray of what the cloud does not show well: the scene's fixed
    objects, its heat sources (a disc or rectangle, on or off) and its colliders where they are now."""
    from visualization_msgs.msg import Marker, MarkerArray

    h = header(frame.time_s, frame_id)
    out = MarkerArray()

    def add(ns, k, pos, q, colour, shape=None, text=""):
        m = Marker(header=h, ns=ns, id=k, action=Marker.ADD, pose=_pose(pos, q), text=text)
        m.frame_locked = False
        if shape is not None and not _shape_marker(shape, m):
            return
        m.color.r, m.color.g, m.color.b, m.color.a = MARKER_RGBA[colour]
        out.markers.append(m)
        return m
    out.markers.append(Marker(header=h, action=Marker.DELETEALL))  # (what a previous scene had goes)
    for k, o in enumerate(scene.objects):
        if o.material == "rigid":
            add("objects", k, o.pose.position_m, o.pose.orientation_xyzw, "object", o.shape, o.name)
    for k, s in enumerate(frame.heat_sources):
        m = add("heat_sources", k, s.pose.position_m, s.pose.orientation_xyzw, "source_on" if s.enabled else "source_off")
        if s.shape == "disc":
            m.type, m.scale.x, m.scale.y = Marker.CYLINDER, 2 * s.radius_m, 2 * s.radius_m
        else:
            m.type, (m.scale.x, m.scale.y) = Marker.CUBE, (float(v) for v in s.size_m)
        m.scale.z = 0.002
        m.text = f"{s.name} {s.temperature_k:.0f} K"
    specs = {c.name: c for c in scene.colliders}
    for k, c in enumerate(frame.colliders):
        spec = specs.get(c.name)
        if spec is not None:
            add("colliders", k, c.position_m, c.orientation_xyzw,
                "collider_fixed" if spec.thermal.mode == "fixed" else "collider", spec.shape, c.name)
    return out

"""Replay a recorded bag: bag -> Frames (solver/frame.py), then into a rerun recording (the same
view as live logging, through the same sink) or as a melt curve."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from ..solver.frame import Frame

# the recorded topics a frame is rebuilt from (matched by their last name parts: any namespace)
FRAME_TOPICS = ("particles", "ice_bodies", "melt_stats", "heat_sources/state", "colliders/state", "scene")


def _key(topic: str) -> str | None:
    return next((k for k in FRAME_TOPICS if topic == "/" + k or topic.endswith("/" + k)), None)


def read_frames(bag: str | Path, surfaces: bool = False):
    """Yield one Frame per recorded particles message, with the bodies, sources, stats and
    collider states recorded with it (the latest at or before its stamp). surfaces: each frame
    also carries the ice and water iso-surfaces, rebuilt from its cloud with the recorded scene's
    voxel size and surface settings (solver/surfaces.py; the same surfaces as live, since the
    cloud holds every ice and water particle at the precision the solver had)."""
    from rclpy.serialization import deserialize_message
    from rosbags.rosbag2 import Reader
    from sensor_msgs.msg import PointCloud2

    from std_msgs.msg import String

    from ice_melt_msgs.msg import ColliderStateArray, HeatSourceArray, IceBodyArray, MeltStats

    types = {"particles": PointCloud2, "ice_bodies": IceBodyArray, "heat_sources/state": HeatSourceArray,
             "melt_stats": MeltStats, "colliders/state": ColliderStateArray, "scene": String}
    latest: dict = {}
    pending = None
    builders = _SurfaceBuilders() if surfaces else None
    with Reader(bag) as r:
        conns = [c for c in r.connections if _key(c.topic) is not None]
        for conn, t_ns, raw in r.messages(connections=conns):
            key = _key(conn.topic)
            msg = deserialize_message(bytes(raw), types[key])
            if key == "scene":  # (parsed once here, not per frame)
                from . import conversions as cv

                msg = cv.scene_from_msg(msg)
            if pending is not None and t_ns != pending[0]:
                yield _frame(pending, latest, builders)
                pending = None
            latest[key] = msg
            if key == "particles":
                pending = (t_ns, msg)
        if pending is not None:
            yield _frame(pending, latest, builders)


class _SurfaceBuilders:
    """A surface builder for the scene recorded on `scene` (made again when another is recorded);
    without one (an older bag), the voxel size is guessed from the particle spacing and the
    default surface settings are used."""

    def __init__(self):
        self._scene = None
        self._builder = None

    def build(self, scene, particles) -> dict:
        from ..scene.schema import SurfaceSettings
        from ..solver.surfaces import SurfaceBuilder

        if scene is not None:
            if scene is not self._scene:
                self._builder = SurfaceBuilder(scene.surfaces, scene.voxel_size_m, "cpu")
                self._scene = scene
        elif self._builder is None:
            self._builder = SurfaceBuilder(SurfaceSettings(), _voxel(particles["position"][:, 0]), "cpu")
        return self._builder.build_from_host(particles["position"], particles["phase"])


def _frame(pending, latest, builders=None) -> Frame:
    from ..scene.schema import HeatSource
    from . import conversions as cv

    t_ns, cloud = pending
    pts = cv.cloud_to_numpy(cloud)
    n = len(pts)
    particles = {"position": np.stack([pts["x"], pts["y"], pts["z"]], axis=1),
                 "velocity": np.full((n, 3), np.nan, np.float32),  # not in the cloud
                 "temperature_k": pts["temperature"].copy(), "phase": pts["phase"].astype(np.int32),
                 "body_id": pts["body_id"].copy(), "mass_kg": np.full(n, np.nan, np.float32)}
    sources = []
    for s in getattr(latest.get("heat_sources/state"), "sources", []):
        try:
            sources.append(HeatSource.model_validate(cv.source_from_msg(s)))
        except ValueError:
            pass  # a source the schema refuses cannot have been published; skip, do not fail
    stats_msg = latest.get("melt_stats")
    stats = cv.stats_from_msg(stats_msg) if stats_msg is not None else None
    bodies = cv.bodies_from_msg(latest["ice_bodies"]) if "ice_bodies" in latest else []
    colliders = cv.colliders_from_msg(latest["colliders/state"]) if "colliders/state" in latest else []
    scene = latest.get("scene")  # (a Scene: read_frames parses it)
    tm = scene.materials.ice.melting_point_k if scene is not None else 273.15
    surfaces = builders.build(scene, particles) if builders is not None else None
    return Frame(time_s=t_ns * 1e-9, step=stats.step if stats is not None else -1, stats=stats, bodies=bodies,
                 colliders=colliders, heat_sources=sources, particles=particles,
                 ambient_temperature_k=stats_msg.ambient_temperature_k if stats_msg is not None else np.nan,
                 surfaces=surfaces, melting_point_k=tm)


def to_rerun(bag, out, color_by="phase_temperature", rate_hz=0.0, surfaces=False) -> int:
    """The bag as a rerun recording; surfaces: with the iso-surfaces rebuilt from each cloud."""
    from ..viz.rerun_log import RerunLogger

    logger = None
    for frame in read_frames(bag, surfaces=surfaces):
        if logger is None:
            logger = RerunLogger(save=str(out), rate_hz=rate_hz, color_by=color_by,
                                 voxel_size_m=_voxel(frame.particles["position"][:, 0]))
        logger.write(frame)
    if logger is None:
        print(f"{bag}: no particles recorded", file=sys.stderr)
        return 1
    logger.close()
    print(f"{out}: {logger.frames} frames", file=sys.stderr)
    return 0


def _voxel(x) -> float:
    # the particle spacing, for the point radius: the smallest non-zero gap along x
    x = np.unique(np.round(x, 6))
    gaps = np.diff(x)
    gaps = gaps[gaps > 1e-6]
    return float(np.median(gaps)) if len(gaps) else 0.005


def melt_curve(bag) -> int:
    from rclpy.serialization import deserialize_message
    from rosbags.rosbag2 import Reader

    from ice_melt_msgs.msg import MeltStats

    rows = 0
    print("time_s,ice_mass_kg,water_mass_kg,melt_rate_kg_s,n_bodies,energy_in_air_j,energy_in_sources_j")
    with Reader(bag) as r:
        conns = [c for c in r.connections if c.topic.endswith("melt_stats")]
        for _, _, raw in r.messages(connections=conns):
            s = deserialize_message(bytes(raw), MeltStats)
            print(f"{s.sim_time_s:.6f},{s.ice_mass_kg:.9g},{s.water_mass_kg:.9g},{s.melt_rate_kg_s:.9g},"
                  f"{s.n_bodies},{s.energy_in_air_j:.9g},{s.energy_in_sources_j:.9g}")
            rows += 1
    if rows == 0:
        print(f"{bag}: no melt_stats recorded", file=sys.stderr)
        return 1
    return 0

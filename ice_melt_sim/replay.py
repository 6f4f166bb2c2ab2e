"""Replay a recorded bag: into a rerun recording (the same view as live logging) or as a melt curve."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np


def read_frames(bag: str | Path):
    """Yield (sim_time_s, points, bodies, sources, stats, colliders) per recorded /particles message,
    with the bodies, sources, stats and collider states recorded at the same stamp."""
    from rclpy.serialization import deserialize_message
    from rosbags.rosbag2 import Reader
    from sensor_msgs.msg import PointCloud2

    from ice_melt_msgs.msg import ColliderStateArray, HeatSourceArray, IceBodyArray, MeltStats

    types = {"particles": PointCloud2, "ice_bodies": IceBodyArray, "heat_sources/state": HeatSourceArray,
             "melt_stats": MeltStats, "colliders/state": ColliderStateArray}
    latest: dict = {}
    pending = None
    with Reader(bag) as r:
        conns = [c for c in r.connections if c.topic.rsplit("/", 1)[-1] in ("particles", "ice_bodies", "melt_stats")
                 or c.topic.endswith("heat_sources/state") or c.topic.endswith("colliders/state")]
        for conn, t_ns, raw in r.messages(connections=conns):
            key = next((k for k in ("heat_sources/state", "colliders/state") if conn.topic.endswith(k)),
                       conn.topic.rsplit("/", 1)[-1])
            msg = deserialize_message(bytes(raw), types[key])
            if pending is not None and t_ns != pending[0]:
                yield _frame(pending, latest)
                pending = None
            latest[key] = msg
            if key == "particles":
                pending = (t_ns, msg)
        if pending is not None:
            yield _frame(pending, latest)


def _frame(pending, latest):
    from .ros.conversions import cloud_to_numpy, source_from_msg
    from .scene.schema import HeatSource

    t_ns, cloud = pending
    pts = cloud_to_numpy(cloud)
    bodies = [{"id": b.id, "center_of_mass_m": [b.pose.position.x, b.pose.position.y, b.pose.position.z],
               "orientation_xyzw": [b.pose.orientation.x, b.pose.orientation.y, b.pose.orientation.z,
                                    b.pose.orientation.w]} for b in getattr(latest.get("ice_bodies"), "bodies", [])]
    sources = []
    for s in getattr(latest.get("heat_sources/state"), "sources", []):
        try:
            sources.append(HeatSource.model_validate(source_from_msg(s)))
        except ValueError:
            pass  # a source the schema refuses cannot have been published; skip, do not fail
    colliders = []
    for c in getattr(latest.get("colliders/state"), "colliders", []):
        f, p, q = c.wrench.force, c.pose.position, c.pose.orientation
        colliders.append({"name": c.name, "position_m": [p.x, p.y, p.z], "orientation_xyzw": [q.x, q.y, q.z, q.w],
                          "force_n": [f.x, f.y, f.z], "heat_flow_w": c.heat_flow_w})
    return t_ns * 1e-9, pts, bodies, sources, latest.get("melt_stats"), colliders


def to_rerun(bag, out, color_by="temperature", rate_hz=0.0) -> int:
    from .viz.rerun_log import RerunLogger

    logger = None
    for t, pts, bodies, sources, stats, colliders in read_frames(bag):
        if logger is None:
            logger = RerunLogger(save=str(out), rate_hz=rate_hz, color_by=color_by, voxel_size_m=_voxel(pts))
        pos = np.stack([pts["x"], pts["y"], pts["z"]], axis=1)
        logger.log(t, pos, pts["temperature"], pts["phase"], bodies, sources, stats, colliders)
    if logger is None:
        print(f"{bag}: no particles recorded", file=sys.stderr)
        return 1
    logger.close()
    print(f"{out}: {logger.frames} frames", file=sys.stderr)
    return 0


def _voxel(pts) -> float:
    # the particle spacing, for the point radius: the smallest non-zero gap along x
    x = np.unique(np.round(pts["x"], 6))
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

"""Surfaces over ROS: the node publishes them on `surfaces` (MarkerArray, TRIANGLE_LIST per phase)
at surfaces_rate_hz, records them and the scene, and bag replay rebuilds the same surfaces from
the recorded cloud."""

import time

import numpy as np
import pytest
import yaml

rclpy = pytest.importorskip("rclpy")
from rclpy.parameter import Parameter  # noqa: E402

from conftest import node_scene  # noqa: E402
from ice_melt_sim import runtime as rt  # noqa: E402


def test_node_publishes_records_and_replay_rebuilds_the_surfaces(ros, tmp_path):
    from rclpy.serialization import deserialize_message
    from rosbags.rosbag2 import Reader
    from std_msgs.msg import String
    from visualization_msgs.msg import Marker, MarkerArray

    from ice_melt_sim.ros import conversions as cv
    from ice_melt_sim.ros.node import IceMeltNode
    from ice_melt_sim.ros.replay import read_frames

    scene = tmp_path / "scene.yaml"
    scene.write_text(yaml.safe_dump(node_scene()))
    bag = tmp_path / "bag"
    node = IceMeltNode(parameter_overrides=[
        Parameter("scene", value=str(scene)), Parameter("device", value="cpu"), Parameter("paused", value=True),
        Parameter("record_bag", value=str(bag)), Parameter("surfaces_rate_hz", value=25.0)])  # every 2nd step
    got = []
    sub = node.create_subscription(MarkerArray, "surfaces", got.append, 10)
    try:
        end = time.time() + 30
        while node.runner.frames_published < 1 and time.time() < end:
            time.sleep(0.01)
        assert node.runner.commands.submit(rt.Step(6)).result(timeout=120).ok
        # a bad rate is refused and the old one kept
        res = node.set_parameters([Parameter("surfaces_rate_hz", value=-1.0)])[0]
        assert not res.successful and node.get_parameter("surfaces_rate_hz").value == 25.0
    finally:
        node.destroy_subscription(sub)
        node.shutdown()
        node.destroy_node()
    recorded, scenes = {}, []
    with Reader(bag) as r:
        for c, t_ns, raw in r.messages():
            if c.topic == "/surfaces":
                recorded[t_ns] = deserialize_message(bytes(raw), MarkerArray)
            elif c.topic == "/scene":
                scenes.append(cv.scene_from_msg(deserialize_message(bytes(raw), String)))
    assert len(scenes) == 1 and scenes[0].voxel_size_m == node_scene()["voxel_size_m"]
    # frames at 0, 0.02, ..., 0.12 s; surfaces every 0.04 s of them
    assert sorted(recorded) == [0, 40_000_000, 80_000_000, 120_000_000]
    for msg in recorded.values():
        ice = [m for m in msg.markers if m.ns == "surfaces" and m.id == 0]
        assert len(ice) == 1 and ice[0].type == Marker.TRIANGLE_LIST and ice[0].action == Marker.ADD
        assert len(ice[0].points) % 3 == 0 and len(ice[0].points) > 100 and ice[0].color.a < 1.0
        pts = np.array([[p.x, p.y, p.z] for p in ice[0].points])
        for x in (-0.08, 0.08):  # both blocks, where they are (3 x 3 x 2 cm at x = -8, 8 cm)
            near = pts[np.abs(pts[:, 0] - x) < 0.03]
            assert len(near) and np.abs(near[:, 0] - x).max() < 0.015 + 0.01
    rebuilt = {round(f.time_s * 1e9): f for f in read_frames(bag, surfaces=True)}
    for t_ns, msg in recorded.items():
        live = cv.surfaces_from_msg(msg)
        again = rebuilt[t_ns].surfaces
        for name, mesh in again.items():
            corners = mesh.vertices[mesh.triangles.reshape(-1)].astype(np.float64)
            if mesh.n_triangles == 0:
                assert len(live.get(name, [])) == 0
                continue
            assert corners.shape == live[name].shape
            assert np.abs(corners - live[name]).max() < 1e-6  # the same surfaces, from the cloud


def test_serialised_surfaces_are_the_marker_array_point_for_point():
    from ice_melt_sim.ros import conversions as cv
    from ice_melt_sim.solver.surfaces import Mesh

    rng = np.random.default_rng(1)

    def mesh(name, n_tri):
        v = rng.normal(size=(n_tri + 2, 3)).astype(np.float32)
        t = rng.integers(0, len(v), size=(n_tri, 3)).astype(np.int32)
        return Mesh(name, v, t, np.zeros_like(v))
    from rclpy.serialization import deserialize_message, serialize_message
    from visualization_msgs.msg import MarkerArray

    for ice_n, water_n in ((50, 7), (1, 0), (0, 3), (0, 0)):
        surfaces = {"ice": mesh("ice", ice_n), "water": mesh("water", water_n)}
        fast = cv.surfaces_msg(surfaces, 1.25, "world")
        slow = cv.surfaces_marker_array(surfaces, 1.25, "world")
        # every field, every point (through the serialiser both: colours are float32 on the wire,
        # and its padding bytes are not initialised, so the bytes themselves may differ)
        assert fast.deserialize() == deserialize_message(serialize_message(slow), MarkerArray)
        back = cv.surfaces_from_msg(fast)
        if ice_n:
            assert np.array_equal(back["ice"], surfaces["ice"].vertices[surfaces["ice"].triangles.reshape(-1)])

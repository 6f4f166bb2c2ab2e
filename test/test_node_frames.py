"""The node's publishing path in this process (no DDS peer needed): every published frame copies
the particles from the device once, however many outputs (topics, bag, rerun) read it."""

import pytest
import yaml

rclpy = pytest.importorskip("rclpy")
pytest.importorskip("rerun")
from rclpy.parameter import Parameter  # noqa: E402

from conftest import node_scene  # noqa: E402
from ice_melt_sim import runtime as rt  # noqa: E402


def test_each_published_frame_copies_the_particles_once(ros, tmp_path, monkeypatch):
    monkeypatch.setenv("HOME", str(tmp_path))  # the rerun SDK writes config under HOME
    monkeypatch.setenv("RERUN_ANALYTICS", "false")
    from ice_melt_sim.ros.node import IceMeltNode

    scene = tmp_path / "scene.yaml"
    scene.write_text(yaml.safe_dump(node_scene()))
    node = IceMeltNode(parameter_overrides=[
        Parameter("scene", value=str(scene)), Parameter("device", value="cpu"), Parameter("paused", value=True),
        Parameter("record_bag", value=str(tmp_path / "bag")), Parameter("rerun", value=f"save:{tmp_path / 'r.rrd'}"),
        Parameter("rerun_rate_hz", value=0.0)])
    try:
        import time

        end = time.time() + 30
        while node.runner.frames_published < 1 and time.time() < end:  # the start-up frame
            time.sleep(0.01)
        assert node.runner.frames_published == 1
        calls = []
        view = node.sim.particles_view
        monkeypatch.setattr(node.sim, "particles_view", lambda *a, **k: calls.append(1) or view(*a, **k))
        assert node.runner.commands.submit(rt.Step(5)).result(timeout=60).ok
        assert node.runner.frames_published == 6 and len(calls) == 5
    finally:
        node.shutdown()
        node.destroy_node()
    from rosbags.rosbag2 import Reader

    with Reader(tmp_path / "bag") as r:
        n_clouds = sum(1 for c, _, _ in r.messages() if c.topic == "/particles")
    assert n_clouds == 6  # and each of those frames reached the bag (and rerun, rate 0: every frame)

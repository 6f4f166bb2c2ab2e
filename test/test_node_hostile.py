"""A careless or hostile client on the node's own ROS domain (loopback only): parameters tell the
truth, service calls are bounded, bombs are answered, the node stops on SIGINT whatever is
queued, and values the device cannot hold are refused."""

import signal
import time

import pytest
import yaml

rclpy = pytest.importorskip("rclpy")
from geometry_msgs.msg import Pose  # noqa: E402
from rcl_interfaces.srv import GetParameters, SetParameters  # noqa: E402
from rclpy.parameter import Parameter as RclParameter  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402
from std_srvs.srv import SetBool  # noqa: E402

from conftest import Client, node_scene, start_node, stop_node  # noqa: E402
from ice_melt_msgs.srv import LoadScene, Step, TeleportCollider  # noqa: E402
from test_hostile import billion_laughs  # noqa: E402


def hostile_scene():
    s = node_scene()
    s["name"] = "node_hostile"
    s["fluid_enabled"] = False  # cheap steps
    s["colliders"] = [{"name": "probe", "shape": {"type": "box", "size_m": [0.01, 0.01, 0.01]},
                       "pose": {"position_m": [0.0, 0.0, 0.1]}}]
    return s


@pytest.fixture(scope="module")
def hnode(ros, tmp_path_factory):
    d = tmp_path_factory.mktemp("hostile")
    scene = d / "hostile.yaml"
    scene.write_text(yaml.safe_dump(hostile_scene()))
    proc = start_node(scene, "-p", "paused:=true", "-p", "service_timeout_s:=2.0", "-r", "__ns:=/hostile")
    c = Client("hostile_client", namespace="/hostile")
    try:
        c.ready("/hostile")
        yield proc, c
    finally:
        stop_node(proc, c)


def get_param(c, name):
    got = c.call(GetParameters, "/hostile/ice_melt_sim/get_parameters", GetParameters.Request(names=[name]))
    return got.values[0].double_value


def test_parameters_tell_the_truth(hnode):
    _, c = hnode
    before = get_param(c, "scene.thermal_time_scale")
    req = SetParameters.Request(parameters=[RclParameter("scene.thermal_time_scale", value=1.0e6).to_parameter_msg()])
    res = c.call(SetParameters, "/hostile/ice_melt_sim/set_parameters", req)
    # the schema allows 1e6, the solver cannot take it (substeps): the parameter service says so
    assert not res.results[0].successful and "max_substeps" in res.results[0].reason
    assert get_param(c, "scene.thermal_time_scale") == before
    # a value that comes in by topic is the parameter's value too, once in use
    pub = c.publisher(Float64, "/hostile/ambient_temperature")
    pub.publish(Float64(data=284.5))
    assert c.wait_for(lambda: get_param(c, "scene.ambient.temperature_k") == pytest.approx(284.5), 10.0)


def test_step_requests_are_capped_and_bounded_in_time(hnode):
    _, c = hnode
    r = c.call(Step, "/hostile/step", Step.Request(steps=1_000_000))
    assert not r.success and "max_steps_per_request" in r.message
    t0 = time.time()
    r = c.call(Step, "/hostile/step", Step.Request(steps=100_000))  # hours on a CPU
    took = time.time() - t0
    # answered after service_timeout_s (2 s), the rest cancelled, saying how far it got
    assert not r.success and "timed out after 2 s" in r.message and "of 100000 steps" in r.message, r.message
    assert took < 15.0
    # and the node is not stuck: a pause call and a small step are answered at once
    assert c.call(SetBool, "/hostile/pause", SetBool.Request(data=True)).success
    assert c.call(Step, "/hostile/step", Step.Request(steps=2)).success


def test_bombs_and_huge_scenes_are_answered_and_the_scene_goes_on(hnode):
    _, c = hnode
    t0 = time.time()
    for text, why in (("[" * 3000, "nested deeper"), (billion_laughs(9), "aliases"),
                      (yaml.safe_dump({**hostile_scene(), "voxel_size_m": 0.002,
                                       "objects": [{"name": "big", "material": "ice", "temperature_k": 260.0,
                                                    "shape": {"type": "box", "size_m": [1.0, 1.0, 1.0]}}]}),
                       "max_particles")):
        r = c.call(LoadScene, "/hostile/load_scene", LoadScene.Request(scene_yaml=text))
        assert not r.success and why in r.message and len(r.message) < 400, r.message
    assert time.time() - t0 < 20.0
    r = c.call(LoadScene, "/hostile/load_scene", LoadScene.Request(scene_path="/etc/passwd"))
    assert not r.success and "scene_paths" in r.message and "root" not in r.message
    assert c.call(Step, "/hostile/step", Step.Request(steps=1)).success  # the running scene went on


def test_poses_the_device_cannot_hold_are_refused(hnode):
    _, c = hnode
    p = Pose()
    p.position.x, p.orientation.w = 1e308, 1.0
    r = c.call(TeleportCollider, "/hostile/colliders/teleport", TeleportCollider.Request(name="probe", pose=p))
    assert not r.success and "10000" in r.message
    assert c.call(Step, "/hostile/step", Step.Request(steps=2)).success
    stats = c.latest("melt_stats")
    assert stats is not None and stats.total_energy_j == stats.total_energy_j  # finite, not NaN


def test_sigint_stops_the_node_within_a_step_whatever_is_queued(ros, tmp_path):
    scene = tmp_path / "s.yaml"
    scene.write_text(yaml.safe_dump(hostile_scene()))
    proc = start_node(scene, "-p", "paused:=true", "-p", "service_timeout_s:=30.0", "-p",
                      f"record_bag:={tmp_path / 'bag'}", "-r", "__ns:=/sigint")
    c = Client("sigint_client", namespace="/sigint")
    try:
        c.ready("/sigint")
        cli = c.node.create_client(Step, "/sigint/step")
        futs = [cli.call_async(Step.Request(steps=100_000)) for _ in range(4)]  # more than the executor's threads
        c.spin(2.0)
        t0 = time.time()
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=20)
        assert time.time() - t0 < 10.0 and proc.returncode == 0, out[-3000:]
        assert "Traceback" not in out, out[-3000:]
        del futs
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
        c.node.destroy_node()
    from rosbags.rosbag2 import Reader

    with Reader(tmp_path / "bag") as r:  # closed cleanly
        assert any(conn.topic == "/sigint/melt_stats" for conn in r.connections)



def test_discovered_names_cost_at_most_max_discovered_topics(hnode):
    from geometry_msgs.msg import PoseStamped

    _, c = hnode
    pubs = [c.node.create_publisher(PoseStamped, f"/hostile/colliders/ghost{k}/pose", 10) for k in range(80)]
    c.spin(4.0)  # discovery runs every 0.5 s
    subscribed = sum(1 for p in pubs if p.get_subscription_count() > 0)
    assert subscribed == 64  # the cap (max_discovered_topics), not one subscription per name
    for p in pubs:
        c.node.destroy_publisher(p)

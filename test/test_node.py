"""The ROS 2 node, in its own process, driven from this one over real rclpy and Fast DDS."""

import math
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml

rclpy = pytest.importorskip("rclpy")
from geometry_msgs.msg import PoseStamped  # noqa: E402
from rcl_interfaces.srv import GetParameters, SetParameters  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.parameter import Parameter as RclParameter  # noqa: E402
from sensor_msgs.msg import PointField  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402
from std_srvs.srv import SetBool, Trigger  # noqa: E402

from ice_melt_msgs.msg import HeatSource, MeltStats  # noqa: E402
from ice_melt_msgs.srv import LoadScene, Step  # noqa: E402
from conftest import Client, node_scene, start_node, stop_node  # noqa: E402
from ice_melt_sim.ros.conversions import cloud_to_numpy  # noqa: E402


@pytest.fixture(scope="module")
def scene_file(tmp_path_factory):
    p = tmp_path_factory.mktemp("node") / "node_test.yaml"
    p.write_text(yaml.safe_dump(node_scene()))
    return p


@pytest.fixture(scope="module")
def node(ros, scene_file, tmp_path_factory):
    # started from a params file in the standard layout, as a user would
    params = tmp_path_factory.mktemp("params") / "params.yaml"
    params.write_text(yaml.safe_dump({"ice_melt_sim": {"ros__parameters": {
        "paused": True, "frame_id": "world", "scene.ambient.temperature_k": 281.0,
        "scene_paths": [str(scene_file.parent)]}}}))  # load_scene reads files only from there
    proc = start_node(scene_file, "--params-file", str(params))
    c = Client()
    try:
        c.ready()
        assert c.wait_for(lambda: c.msgs["melt_stats"], 30.0), "the node never published"
        yield proc, c
    finally:
        stop_node(proc, c)


def step(c, n):
    r = c.call(Step, "step", Step.Request(steps=n))
    assert r.success, r.message
    return r


def settle(c, key="melt_stats"):
    c.spin(0.5)
    return c.latest(key)


def test_cloud_layout_and_values_match_the_solver(node):
    proc, c = node
    c.call(Trigger, "reset", Trigger.Request())
    step(c, 3)
    settle(c)
    cloud = c.latest("particles")
    names = {f.name: (f.offset, f.datatype) for f in cloud.fields}
    assert names["x"] == (0, PointField.FLOAT32) and names["y"] == (4, PointField.FLOAT32)
    assert names["z"] == (8, PointField.FLOAT32) and names["temperature"][1] == PointField.FLOAT32
    assert names["phase"][1] == PointField.UINT8 and names["body_id"][1] == PointField.INT32
    assert not cloud.is_bigendian and cloud.height == 1 and cloud.header.frame_id == "world"
    stats = c.latest("melt_stats")
    assert stats.ambient_temperature_k == pytest.approx(281.0)  # from the params file
    assert cloud.header.stamp.sec + cloud.header.stamp.nanosec * 1e-9 == pytest.approx(stats.sim_time_s, abs=1e-6)
    assert stats.sim_time_s == pytest.approx(3 * 0.02)
    # the same scene stepped here on the CPU is the same simulation, bit for bit (rigid off by default)
    from ice_melt_sim.solver import Simulation

    sim = Simulation(node_scene(), overrides=["ambient.temperature_k=281.0"], device="cpu")
    sim.step(3)
    p = sim.particles(include_rigid=False)
    pts = cloud_to_numpy(cloud)
    assert cloud.width == len(p["phase"]) == len(pts)
    assert np.array_equal(pts["x"], p["position"][:, 0]) and np.array_equal(pts["z"], p["position"][:, 2])
    assert np.array_equal(pts["temperature"], p["temperature_k"])
    assert np.array_equal(pts["phase"], p["phase"]) and np.array_equal(pts["body_id"], p["body_id"])
    bodies = c.latest("ice_bodies")
    assert sorted(b.id for b in bodies.bodies) == sorted(b.id for b in sim.bodies())


def melted(c):
    """Water particles over the left and the right block."""
    pts = cloud_to_numpy(c.latest("particles"))
    water = pts["phase"] == 1
    return int(np.sum(water & (pts["x"] < 0))), int(np.sum(water & (pts["x"] > 0)))


def heater_command(**kw):
    m = HeatSource(name="heater", shape="disc", radius_m=0.015, size_m=[0.1, 0.1], temperature_k=1500.0,
                   emissivity=0.9, photons_per_step=5000, enabled=True)
    m.pose.position.x, m.pose.position.z = -0.08, 0.05
    m.pose.orientation.x, m.pose.orientation.w = 1.0, 0.0
    for k, v in kw.items():
        setattr(m, k, v)
    return m


def test_moving_a_heat_source_by_topic_moves_where_the_ice_melts(node):
    proc, c = node
    c.call(Trigger, "reset", Trigger.Request())
    c.publisher(Float64, "ambient_temperature").publish(Float64(data=273.15))  # radiation alone
    c.spin(0.5)
    step(c, 8)
    settle(c, "particles")
    left1, right1 = melted(c)
    assert left1 > 0 and right1 == 0  # under the heater the left block melts, the right one not yet
    pub = c.publisher(PoseStamped, "heat_sources/heater/pose")
    msg = PoseStamped()
    msg.header.frame_id = "world"
    msg.pose.position.x, msg.pose.position.z = 0.08, 0.05
    msg.pose.orientation.x, msg.pose.orientation.w = 1.0, 0.0
    pub.publish(msg)
    c.spin(0.5)  # the command is applied before the next step
    step(c, 8)
    settle(c, "particles")
    left2, right2 = melted(c)
    assert c.latest("heat_sources/state").sources[0].pose.position.x == pytest.approx(0.08)
    assert right2 > 0  # now the right block melts


def test_ambient_topic_changes_the_melt_rate_and_live_parameters(node):
    proc, c = node
    c.call(Trigger, "reset", Trigger.Request())
    c.publisher(HeatSource, "heat_sources/heater/command").publish(heater_command(enabled=False))  # air alone
    c.spin(0.5)
    pub = c.publisher(Float64, "ambient_temperature")
    pub.publish(Float64(data=340.0))
    c.spin(0.5)
    s1 = settle(c)
    # the blocks first take latent heat throughout (ice conducts well), then melt: 40 steps
    step(c, 40)
    s2 = settle(c)
    assert s2.ambient_temperature_k == pytest.approx(340.0)
    melt_warm = s1.ice_mass_kg - s2.ice_mass_kg
    # parameters: a good value takes effect, a bad one is refused with a reason
    req = SetParameters.Request(parameters=[
        RclParameter("scene.ambient.temperature_k", value=250.0).to_parameter_msg()])
    res = c.call(SetParameters, "ice_melt_sim/set_parameters", req)
    assert res.results[0].successful
    step(c, 10)
    s3 = settle(c)
    step(c, 10)
    s4 = settle(c)
    assert s4.ambient_temperature_k == pytest.approx(250.0)
    melt_cold = s3.ice_mass_kg - s4.ice_mass_kg
    assert melt_warm > 0 and melt_cold <= 0  # warm air melts the ice; cold air does not (it refreezes)
    bad = SetParameters.Request(parameters=[
        RclParameter("scene.ambient.temperature_k", value=-5.0).to_parameter_msg()])
    res = c.call(SetParameters, "ice_melt_sim/set_parameters", bad)
    assert not res.results[0].successful and "temperature_k" in res.results[0].reason
    got = c.call(GetParameters, "ice_melt_sim/get_parameters",
                 GetParameters.Request(names=["scene.ambient.temperature_k"]))
    assert got.values[0].double_value == pytest.approx(250.0)
    c.publisher(HeatSource, "heat_sources/heater/command").publish(heater_command())
    c.spin(0.5)


def test_pause_step_reset_and_load_scene(node, scene_file, tmp_path):
    proc, c = node
    c.call(SetBool, "pause", SetBool.Request(data=True))
    c.call(Trigger, "reset", Trigger.Request())
    t0 = settle(c).sim_time_s
    assert t0 == 0.0
    c.spin(0.5)
    assert settle(c).sim_time_s == t0  # paused: time stands still
    step(c, 4)
    assert settle(c).sim_time_s == pytest.approx(0.08)
    c.call(SetBool, "pause", SetBool.Request(data=False))
    r = c.call(Step, "step", Step.Request(steps=1))
    assert not r.success and "paused" in r.message  # step only while paused
    assert c.wait_for(lambda: c.latest("melt_stats").sim_time_s > 0.2, 30.0)  # running
    c.call(SetBool, "pause", SetBool.Request(data=True))
    r = c.call(Trigger, "reset", Trigger.Request())
    assert r.success and settle(c).sim_time_s == 0.0
    bad = c.call(LoadScene, "load_scene", LoadScene.Request(scene_yaml="name: x\nobjects: []\n"))
    assert not bad.success and "objects" in bad.message
    step(c, 1)
    assert settle(c).sim_time_s == pytest.approx(0.02)  # the running scene went on
    other = node_scene()
    other["name"] = "other"
    other["objects"] = other["objects"][:2]
    ok = c.call(LoadScene, "load_scene", LoadScene.Request(scene_yaml=yaml.safe_dump(other)))
    assert ok.success, ok.message
    step(c, 1)
    assert len(c.latest("ice_bodies").bodies) == 1 and settle(c).sim_time_s == pytest.approx(0.02)
    ok = c.call(LoadScene, "load_scene", LoadScene.Request(scene_path=str(scene_file)))
    assert ok.success, ok.message


def test_clock_and_a_sim_time_client(node):
    proc, c = node
    c.call(Trigger, "reset", Trigger.Request())
    follower = Node("follower", parameter_overrides=[RclParameter("use_sim_time", value=True)])
    step(c, 7)
    end = time.time() + 5
    while time.time() < end:
        rclpy.spin_once(c.node, timeout_sec=0.02)
        rclpy.spin_once(follower, timeout_sec=0.02)
    clk = c.latest("clock").clock
    assert clk.sec + clk.nanosec * 1e-9 == pytest.approx(0.14, abs=1e-6)
    assert follower.get_clock().now().nanoseconds * 1e-9 == pytest.approx(0.14, abs=1e-6)
    follower.destroy_node()


def test_fuzzed_and_malformed_messages_change_nothing(node):
    proc, c = node
    c.call(Trigger, "reset", Trigger.Request())
    step(c, 1)
    before_src = settle(c, "heat_sources/state").sources
    before_ambient = c.latest("melt_stats").ambient_temperature_k
    pose_pub = c.publisher(PoseStamped, "heat_sources/heater/pose")
    cmd_pub = c.publisher(HeatSource, "heat_sources/heater/command")
    amb_pub = c.publisher(Float64, "ambient_temperature")
    rng = np.random.default_rng(0)
    bad_values = [float("nan"), float("inf"), -float("inf"), -1.0e308, 1.0e308, -5.0, 0.0]
    for _k in range(60):
        m = PoseStamped()
        m.header.frame_id = rng.choice(["world", "map", "", "base_link"])
        v = [float(rng.choice(bad_values)) if rng.random() < 0.5 else float(rng.normal()) for _ in range(7)]
        m.pose.position.x, m.pose.position.y, m.pose.position.z = v[:3]
        m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z, m.pose.orientation.w = v[3:]
        if all(math.isfinite(x) for x in v) and m.header.frame_id in ("world", ""):
            m.pose.orientation.w = 5.0  # never a valid (unit) quaternion
        pose_pub.publish(m)
        h = HeatSource(name=str(rng.choice(["heater", "other", ""])), shape=str(rng.choice(["disc", "hexagon", ""])),
                       radius_m=float(rng.choice(bad_values)), temperature_k=float(rng.choice(bad_values)),
                       emissivity=float(rng.choice([2.0, -1.0, float("nan")])), photons_per_step=0, enabled=True)
        cmd_pub.publish(h)
        amb_pub.publish(Float64(data=float(rng.choice(bad_values))))
    c.spin(1.0)
    assert proc.poll() is None  # alive
    step(c, 1)
    after = settle(c, "heat_sources/state").sources
    assert [(s.name, s.pose, s.temperature_k, s.radius_m, s.emissivity) for s in after] == \
           [(s.name, s.pose, s.temperature_k, s.radius_m, s.emissivity) for s in before_src]
    assert c.latest("melt_stats").ambient_temperature_k == before_ambient
    # and the node still does its job
    r = c.call(Step, "step", Step.Request(steps=2))
    assert r.success


def test_a_command_on_a_new_name_adds_a_source(node):
    proc, c = node
    c.call(Trigger, "reset", Trigger.Request())
    pub = c.node.create_publisher(HeatSource, "heat_sources/lamp/command", 10)
    ok = c.wait_for(lambda: pub.get_subscription_count() > 0, 20.0)  # the node discovers the topic
    assert ok
    lamp = HeatSource(name="lamp", shape="rectangle", size_m=[0.02, 0.03], radius_m=0.01, temperature_k=900.0,
                      emissivity=0.8, photons_per_step=1000, enabled=True)
    lamp.pose.position.z = 0.2
    lamp.pose.orientation.x, lamp.pose.orientation.w = 1.0, 0.0
    pub.publish(lamp)
    c.spin(0.5)
    step(c, 1)
    names = [s.name for s in settle(c, "heat_sources/state").sources]
    assert names == ["heater", "lamp"]


def test_real_time_factor_paces_the_simulation(node):
    proc, c = node
    c.call(SetBool, "pause", SetBool.Request(data=True))
    c.call(Trigger, "reset", Trigger.Request())
    req = SetParameters.Request(parameters=[RclParameter("real_time_factor", value=0.25).to_parameter_msg()])
    assert c.call(SetParameters, "ice_melt_sim/set_parameters", req).results[0].successful
    t0 = settle(c).sim_time_s
    c.call(SetBool, "pause", SetBool.Request(data=False))
    w0 = time.time()
    c.spin(2.0)
    c.call(SetBool, "pause", SetBool.Request(data=True))
    wall = time.time() - w0
    advanced = settle(c).sim_time_s - t0
    # paced: never ahead of 0.25 x wall time (plus one 0.02 s step); the CPU keeps up with ~0.25
    assert advanced <= 0.25 * wall + 0.02 + 1e-9
    assert advanced > 0.5 * 0.25 * wall
    req = SetParameters.Request(parameters=[RclParameter("real_time_factor", value=0.0).to_parameter_msg()])
    c.call(SetParameters, "ice_melt_sim/set_parameters", req)


def test_cli_node_runs_under_a_namespace(ros, scene_file):
    # `ice-melt-sim node SCENE --ros-args ...`, remapped into a namespace: every name follows
    proc = subprocess.Popen([sys.executable, "-m", "ice_melt_sim.cli", "node", str(scene_file), "--device", "cpu",
                             "--ros-args", "-r", "__ns:=/lab/cell1", "-p", "paused:=true"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    c = Client("ns_client")
    try:
        got = []
        c.node.create_subscription(MeltStats, "/lab/cell1/melt_stats", got.append, 10)
        c.ready("/lab/cell1")
        assert c.wait_for(lambda: got, 30.0)
        r = c.call(Step, "/lab/cell1/step", Step.Request(steps=2))
        assert r.success
        want = {"/lab/cell1/particles", "/lab/cell1/heat_sources/heater/pose", "/lab/cell1/ice_bodies"}
        # the graph fills in as discovery proceeds: wait for the names rather than read it once
        assert c.wait_for(lambda: want <= set(dict(c.node.get_topic_names_and_types())), 20.0), \
            sorted(dict(c.node.get_topic_names_and_types()))
    finally:
        proc.terminate()
        proc.communicate(timeout=20)
        c.node.destroy_node()


def test_shipped_params_file_applies_under_a_namespace(ros):
    # config/params.yaml is keyed "/**": a namespaced node reads it (a file keyed by the node's
    # name would be skipped silently)
    from pathlib import Path

    params = Path(__file__).resolve().parents[1] / "config" / "params.yaml"
    want = yaml.safe_load(params.read_text())["/**"]["ros__parameters"]["scene.thermal_time_scale"]
    proc = subprocess.Popen([sys.executable, "-m", "ice_melt_sim.ros.node", "--ros-args", "--params-file", str(params),
                             "-p", "paused:=true", "-p", "device:=cpu", "-r", "__ns:=/sim1"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    c = Client("params_client")
    try:
        c.ready("/sim1")
        got = c.call(GetParameters, "/sim1/ice_melt_sim/get_parameters",
                     GetParameters.Request(names=["scene.thermal_time_scale", "scene"]))
        assert got.values[0].double_value == pytest.approx(want) and want != 1.0
        assert got.values[1].string_value == "ice_cube_in_tray"
    finally:
        stop_node(proc, c)

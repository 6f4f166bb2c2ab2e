"""Colliders through the ROS node: pose commands in, wrench and collider state out, bad commands
refused; and the gripper demo's driver lifting the cube over topics."""

import math
import subprocess
import sys
import time

import pytest
import yaml

rclpy = pytest.importorskip("rclpy")
from geometry_msgs.msg import PoseStamped, WrenchStamped  # noqa: E402
from rcl_interfaces.msg import Log  # noqa: E402

from ice_melt_msgs.msg import ColliderStateArray  # noqa: E402
from ice_melt_msgs.srv import Step  # noqa: E402
from std_srvs.srv import SetBool  # noqa: E402
from conftest import Client, start_node, stop_node  # noqa: E402


def collider_scene():
    # a pinned block and a warm spatula a voxel above it; no fluid, so that steps are cheap
    return {"name": "node_colliders", "voxel_size_m": 0.01, "time_step_s": 0.02, "fluid_enabled": False,
            "thermal_time_scale": 100.0, "ambient": {"heat_transfer_coefficient_w_m2k": 0.0},
            "objects": [{"name": "block", "material": "ice", "temperature_k": 273.15, "pinned": True,
                         "shape": {"type": "box", "size_m": [0.04, 0.04, 0.02]}, "pose": {"position_m": [0.005, 0.005, 0.01]}}],
            "colliders": [{"name": "spatula", "shape": {"type": "box", "size_m": [0.04, 0.04, 0.01]},
                           "pose": {"position_m": [0.005, 0.005, 0.035]}, "max_jump_m": 0.02,
                           "thermal": {"mode": "fixed", "temperature_k": 320.0}}]}


@pytest.fixture(scope="module")
def cnode(ros, tmp_path_factory):
    p = tmp_path_factory.mktemp("colliders") / "colliders.yaml"
    p.write_text(yaml.safe_dump(collider_scene()))
    proc = start_node(p, "-p", "paused:=true")
    c = Client("collider_client")
    c.msgs.update({"colliders/state": [], "wrench": [], "rosout": []})
    c.node.create_subscription(ColliderStateArray, "colliders/state", lambda m: c.msgs["colliders/state"].append(m), 50)
    c.node.create_subscription(WrenchStamped, "colliders/spatula/wrench", lambda m: c.msgs["wrench"].append(m), 50)
    c.node.create_subscription(Log, "/rosout", lambda m: c.msgs["rosout"].append(m), 100)
    try:
        c.ready()
        assert c.wait_for(lambda: c.msgs["colliders/state"], 30.0), "no colliders/state"
        yield proc, c
    finally:
        stop_node(proc, c)


@pytest.fixture(scope="module")
def spatula_pub(cnode):
    _, c = cnode
    pub = c.publisher(PoseStamped, "colliders/spatula/pose")
    time.sleep(1.0)  # matched on our side; give the node's side the time to match us too
    return pub


def pose_msg(x, y, z, frame="world", stamp_s=None, q=(0.0, 0.0, 0.0, 1.0)):
    m = PoseStamped()
    m.header.frame_id = frame
    if stamp_s is not None:
        m.header.stamp.sec = int(math.floor(stamp_s))
        m.header.stamp.nanosec = int(round((stamp_s - math.floor(stamp_s)) * 1e9))
    m.pose.position.x, m.pose.position.y, m.pose.position.z = x, y, z
    m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z, m.pose.orientation.w = q
    return m


def spatula(c):
    return c.msgs["colliders/state"][-1].colliders[0]


def step(c, n):
    before = len(c.msgs["colliders/state"])
    assert c.call(Step, "step", Step.Request(steps=n)).success
    assert c.wait_for(lambda: len(c.msgs["colliders/state"]) >= before + n, 30.0)


def test_pose_command_moves_the_collider_and_wrench_and_heat_come_back(cnode, spatula_pub):
    _, c = cnode
    pub = spatula_pub
    s0 = spatula(c)
    assert s0.name == "spatula" and s0.pose.position.z == pytest.approx(0.035, abs=1e-6)
    # press it 1 mm into contact with the block: one voxel down (to touching) plus 1 mm
    t = c.msgs["colliders/state"][-1].header.stamp
    pub.publish(pose_msg(0.005, 0.005, 0.024, stamp_s=t.sec + 1e-9 * t.nanosec))
    time.sleep(0.5)  # the command is queued; it is applied before the next step
    step(c, 10)
    s = spatula(c)
    assert s.pose.position.z == pytest.approx(0.024, abs=1e-6)
    assert s.commands_accepted == 1
    # the block (pinned) pushes the spatula up; the wrench is in the spatula's own frame
    assert s.wrench.force.z > 0 and s.n_contacts > 0
    w = c.msgs["wrench"][-1]
    assert w.header.frame_id == "collider_spatula" and w.wrench.force.z == pytest.approx(s.wrench.force.z, rel=1e-6)
    # a 320 K spatula on 0 degC ice: heat flows out of it, and is counted
    assert s.heat_flow_w > 0 and s.heat_j > 0 and not s.insulated and s.temperature_k == pytest.approx(320.0)


def test_bad_collider_commands_are_refused_and_change_nothing(cnode, spatula_pub):
    _, c = cnode
    pub = spatula_pub
    ghost = c.node.create_publisher(PoseStamped, "colliders/ghost/pose", 10)
    # a good command first (where it is, stamped now > 0), so that "stale" has something to be older than
    step(c, 1)
    t = c.msgs["colliders/state"][-1].header.stamp
    p = spatula(c).pose.position
    pub.publish(pose_msg(p.x, p.y, p.z, stamp_s=t.sec + 1e-9 * t.nanosec))
    time.sleep(0.5)
    step(c, 1)
    before = spatula(c)
    z0, refused0 = before.pose.position.z, before.commands_refused
    t = c.msgs["colliders/state"][-1].header.stamp
    now = t.sec + 1e-9 * t.nanosec
    c.msgs["rosout"].clear()
    # (pose commands to one collider queued within one pass of the loop are coalesced, the last
    # wins: so each of these waits until the one before was refused)
    for msg, why in ((pose_msg(math.nan, 0.005, 0.03, stamp_s=now), "non-finite"),                 # NaN
                     (pose_msg(0.005, 0.005, 0.03, frame="base_link", stamp_s=now), "parent_frame"),  # wrong frame
                     (pose_msg(0.005, 0.005, 0.03, stamp_s=now, q=(0, 0, 0, 3.0)), "unit length"),  # not unit
                     (pose_msg(0.5, 0.005, 0.03, stamp_s=now), "max_jump_m"),                      # 0.5 m in one step
                     (pose_msg(0.005, 0.005, 0.03, stamp_s=now - 1.0), "older than")):            # stale
        pub.publish(msg)
        assert c.wait_for(lambda w=why: any(w in m.msg for m in c.msgs["rosout"]), 10.0), why
    # the node finds the unknown collider's topic by discovery (every 0.5 s) and refuses it
    assert c.wait_for(lambda: ghost.get_subscription_count() > 0, 10.0)
    ghost.publish(pose_msg(0.0, 0.0, 0.1, stamp_s=now))
    # paused, the node applies commands as they come: all six are refused (and logged) before any step
    assert c.wait_for(lambda: sum("rejected" in m.msg for m in c.msgs["rosout"]) >= 6, 10.0), \
        [m.msg for m in c.msgs["rosout"]]
    step(c, 3)
    after = spatula(c)
    assert after.pose.position.z == pytest.approx(z0, abs=1e-9)
    assert after.commands_accepted == before.commands_accepted
    # three reach the solver and are refused there (quaternion, jump, stale); NaN and the frame
    # are refused by the node before
    assert after.commands_refused == refused0 + 3
    # each kind of refusal has its own line (repeats of one kind are throttled, not different kinds)
    text = " | ".join(m.msg for m in c.msgs["rosout"])
    for why in ("non-finite", "is not the collider's parent_frame", "unit length", "max_jump_m", "older than",
                "unknown collider 'ghost'"):
        assert why in text, (why, text)
    # and the simulation went on
    assert c.msgs["colliders/state"][-1].header.stamp.sec * 1e9 + c.msgs["colliders/state"][-1].header.stamp.nanosec > \
        t.sec * 1e9 + t.nanosec


def test_teleport_service_places_a_collider_far_away_and_refuses_bad_requests(cnode):
    from geometry_msgs.msg import Pose

    from ice_melt_msgs.srv import TeleportCollider

    _, c = cnode
    far = Pose()
    far.position.x, far.position.y, far.position.z = 0.3, 0.005, 0.2  # far past max_jump_m
    r = c.call(TeleportCollider, "colliders/teleport", TeleportCollider.Request(name="spatula", pose=far))
    assert r.success, r.message
    step(c, 1)
    p = spatula(c).pose.position
    assert (p.x, p.y, p.z) == pytest.approx((0.3, 0.005, 0.2), abs=1e-6)
    assert spatula(c).twist.linear.x == 0.0  # held there, at rest
    r = c.call(TeleportCollider, "colliders/teleport", TeleportCollider.Request(name="ghost", pose=far))
    assert not r.success and "unknown collider" in r.message
    bad = Pose()
    bad.position.x = math.inf
    r = c.call(TeleportCollider, "colliders/teleport", TeleportCollider.Request(name="spatula", pose=bad))
    assert not r.success and "non-finite" in r.message


def test_load_scene_brings_its_colliders_and_refuses_what_needs_tf(cnode):
    from ice_melt_msgs.srv import LoadScene

    _, c = cnode
    sc = collider_scene()
    sc["colliders"][0]["follow_tf_frame"] = "tool0"
    r = c.call(LoadScene, "load_scene", LoadScene.Request(scene_yaml=yaml.safe_dump(sc)))
    try:
        import tf2_ros  # noqa: F401
    except ImportError:  # the PyPI wheels: a scene that needs TF is refused, naming the field
        assert not r.success and "colliders.0.follow_tf_frame" in r.message and "tf2_ros" in r.message
    sc = collider_scene()
    sc["colliders"][0]["name"] = "scoop"
    n = len(c.msgs["colliders/state"])
    r = c.call(LoadScene, "load_scene", LoadScene.Request(scene_yaml=yaml.safe_dump(sc)))
    assert r.success, r.message
    assert c.wait_for(lambda: len(c.msgs["colliders/state"]) > n and
                      [x.name for x in c.msgs["colliders/state"][-1].colliders] == ["scoop"], 20.0)
    # the new collider takes commands on its own topic
    pub = c.publisher(PoseStamped, "colliders/scoop/pose")
    time.sleep(1.0)  # let the node's side match this new publisher too
    pub.publish(pose_msg(0.005, 0.005, 0.04))
    time.sleep(0.5)
    step(c, 2)
    assert c.msgs["colliders/state"][-1].colliders[0].pose.position.z == pytest.approx(0.04, abs=1e-6)


def test_gripper_demo_driver_lifts_the_cube_over_topics(ros, tmp_path):
    # the demo scene itself (5 mm voxels), with the fluid off to keep it quick on the CPU; the
    # driver runs in its own process and talks to the node only through topics
    from ice_melt_sim.scene.loader import load_scene

    scene, _ = load_scene("gripper_lift", ["fluid_enabled=false"])
    p = tmp_path / "gripper.yaml"
    p.write_text(yaml.safe_dump(scene.model_dump(mode="json")))
    # a namespace of its own: the module's other node is still up on this domain
    node = start_node(p, "-p", "paused:=true", "-r", "__ns:=/gripper")
    c = Client("gripper_client", namespace="/gripper")
    c.msgs["ice_bodies"] = []
    drv = None
    try:
        c.ready()
        drv = subprocess.Popen([sys.executable, "-m", "ice_melt_sim.demos.gripper_driver", "--ros-args",
                                "-p", "duration_s:=2.3", "-r", "__ns:=/gripper"],
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        assert c.wait_for(lambda: c.node.count_subscribers("colliders/left_finger/pose") > 0 and
                          c.node.count_publishers("colliders/left_finger/pose") > 0, 30.0)
        z0 = c.latest("ice_bodies").bodies[0].pose.position.z
        assert c.call(SetBool, "pause", SetBool.Request(data=False)).success
        assert c.wait_for(lambda: drv.poll() is not None, 240.0), "the driver did not finish"
        out = drv.stdout.read()
        assert drv.returncode == 0, out
        assert c.wait_for(lambda: c.latest("ice_bodies").header.stamp.sec >= 2, 30.0)
        b = c.latest("ice_bodies").bodies[0]
        # lifted 4 cm by the fingers (the grip lags by a few mm under static friction)
        assert b.pose.position.z - z0 == pytest.approx(0.04, abs=0.006), (b.pose.position.z - z0, out)
        assert "carrying" in out
    finally:
        if drv is not None and drv.poll() is None:
            drv.kill()
        stop_node(node, c)

"""Shared test set-up: Warp on the CPU, quiet, kernel cache reused between runs; and what the
ROS tests share (DDS settings, rclpy, a client node, starting and stopping the node process)."""

import os
import random
import subprocess
import sys
import time

import pytest

os.environ.setdefault("FASTDDS_BUILTIN_TRANSPORTS", "DEFAULT?sockets_size=64MB")
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
# a domain of our own, so a concurrent run on the machine cannot cross-talk. Under pytest-xdist
# (scripts/test.sh runs two workers) the workers inherit the controller's environment, so the
# controller picks one base and each worker gw<k> takes base + k: the workers' ROS tests use the same
# topic names and must not hear each other's node
os.environ.setdefault("ICE_MELT_TEST_DOMAIN_BASE", str(random.Random(os.getpid()).randint(20, 89)))
_worker = os.environ.get("PYTEST_XDIST_WORKER", "")
if _worker.startswith("gw"):
    os.environ["ROS_DOMAIN_ID"] = str(int(os.environ["ICE_MELT_TEST_DOMAIN_BASE"]) + int(_worker[2:]))
else:
    os.environ.setdefault("ROS_DOMAIN_ID", os.environ["ICE_MELT_TEST_DOMAIN_BASE"])

# The suite runs on Warp's CPU backend (CI has no GPU); ICE_MELT_TEST_DEVICE=cuda:0 runs the same
# tests on a GPU (done through the device tool, see bench/RESULTS.md).
DEVICE = os.environ.get("ICE_MELT_TEST_DEVICE", "cpu")


def pytest_configure(config):
    from ice_melt_sim.solver.warp_init import init_warp

    init_warp()


@pytest.fixture(scope="session")
def device():
    return DEVICE


def assert_same_runs(a, b, device):
    """Two runs that must agree: bit for bit on the CPU (Warp's CPU backend runs threads in order,
    so float sums have one order); on a GPU the bodies' float atomic sums take any order, so two
    identical runs differ in the last bits and their trajectories by a little more: there, to
    1e-4 relative (any real difference, a pair missed or a cycle skipped, is far larger)."""
    import numpy as np

    for x, y in zip(a, b, strict=True):
        if str(device).startswith("cpu"):
            np.testing.assert_array_equal(x, y)
        else:
            np.testing.assert_allclose(x, y, rtol=1e-4, atol=1e-4 * float(np.max(np.abs(y))) if np.size(y) else 0.0)


# --- ROS tests (test_node*, test_recording): the node in its own process, a client in this one ---
try:
    import rclpy
    from rclpy.node import Node
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import PointCloud2
    from std_srvs.srv import Trigger

    from ice_melt_msgs.msg import HeatSourceArray, IceBodyArray, MeltStats
except ImportError:  # a solver-only environment (the GPU machine): the ROS tests skip themselves
    rclpy = None


@pytest.fixture(scope="module")
def ros():
    rclpy.init()
    yield
    rclpy.shutdown()


from scenes import DOWN  # noqa: E402  (a heat source facing -z; re-exported for the ROS tests)


def node_scene():
    # two small ice blocks far apart, a heater over the left one, warm air; fluid on (tiny)
    def block(name, x):
        return {"name": name, "material": "ice", "temperature_k": 272.0, "pinned": True,
                "shape": {"type": "box", "size_m": [0.03, 0.03, 0.02]}, "pose": {"position_m": [x, 0, 0.01]}}
    return {"name": "node_test", "voxel_size_m": 0.01, "time_step_s": 0.02, "thermal_time_scale": 500.0,
            "ambient": {"temperature_k": 280.0, "heat_transfer_coefficient_w_m2k": 50.0},
            "objects": [{"name": "floor", "material": "rigid", "temperature_k": 273.15,
                         "shape": {"type": "box", "size_m": [0.3, 0.06, 0.01]}, "pose": {"position_m": [0, 0, -0.005]}},
                        block("left", -0.08), block("right", 0.08)],
            "heat_sources": [{"name": "heater", "pose": {"position_m": [-0.08, 0, 0.05], "orientation_xyzw": DOWN},
                              "radius_m": 0.015, "temperature_k": 1500.0, "photons_per_step": 5000}]}


class Client:
    def __init__(self, name="test_client", **kw):
        self.node = Node(name, **kw)
        self.msgs = {k: [] for k in ("particles", "ice_bodies", "melt_stats", "heat_sources/state", "clock")}
        for topic, typ in (("particles", PointCloud2), ("ice_bodies", IceBodyArray), ("melt_stats", MeltStats),
                           ("heat_sources/state", HeatSourceArray), ("/clock", Clock)):
            key = topic.strip("/")
            self.node.create_subscription(typ, topic, lambda m, k=key: self.msgs[k].append(m), 50)

    def spin(self, seconds):
        end = time.time() + seconds
        while time.time() < end:
            rclpy.spin_once(self.node, timeout_sec=0.02)

    def wait_for(self, pred, timeout=30.0):
        end = time.time() + timeout
        while time.time() < end:
            rclpy.spin_once(self.node, timeout_sec=0.05)
            if pred():
                return True
        return False

    def call(self, typ, name, req, timeout=60.0):
        cli = self.node.create_client(typ, name)
        assert cli.wait_for_service(timeout_sec=30.0), f"service {name} not available"
        fut = cli.call_async(req)
        end = time.time() + timeout
        while not fut.done() and time.time() < end:
            rclpy.spin_once(self.node, timeout_sec=0.05)
        assert fut.done(), f"{name} timed out"
        return fut.result()

    def publisher(self, typ, topic):
        pub = self.node.create_publisher(typ, topic, 10)
        assert self.wait_for(lambda: pub.get_subscription_count() > 0, 20.0), f"nobody subscribes to {topic}"
        return pub

    def ready(self, ns="", timeout=60.0):
        """Wait until the node's outputs are matched, then make it publish a frame (reset) and wait
        until that frame arrives: the first frame it publishes at start can go out before discovery
        has matched us. Returns how many resets it made (each starts an episode)."""
        topic = f"{ns}/melt_stats" if ns else "melt_stats"
        assert self.wait_for(lambda: self.node.count_publishers(topic) > 0, timeout), f"no publisher of {topic}"
        # Two discovery races, each seen under load in CI: (1) the first call on a new client can
        # lose its response (the client sees the service before the server has matched the
        # client's response reader); (2) we see the node's publisher before its writer has matched
        # our reader, so the frame the reset publishes never reaches us. A reset is idempotent:
        # ask again until a frame arrives rather than wait a whole timeout for one that was dropped.
        seen = []
        sub = self.node.create_subscription(MeltStats, topic, seen.append, 10)
        name = f"{ns}/reset" if ns else "reset"
        try:
            for k in range(1, 5):
                cli = self.node.create_client(Trigger, name)
                assert cli.wait_for_service(timeout_sec=30.0), f"service {name} not available"
                fut = cli.call_async(Trigger.Request())
                end = time.time() + 20.0
                while not fut.done() and time.time() < end:
                    rclpy.spin_once(self.node, timeout_sec=0.05)
                self.node.destroy_client(cli)
                if fut.done():
                    assert fut.result().success
                    if self.wait_for(lambda: seen, 10.0):
                        return k
            raise AssertionError(f"{name}: no frame on {topic} after four resets")
        finally:
            self.node.destroy_subscription(sub)

    def latest(self, key):
        return self.msgs[key][-1] if self.msgs[key] else None


def start_node(scene_file, *extra):
    env = dict(os.environ)
    cmd = [sys.executable, "-m", "ice_melt_sim.ros.node", "--ros-args", "-p", f"scene:={scene_file}",
           "-p", "device:=cpu", *extra]
    return subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def stop_node(proc, client=None):
    """Terminate the node (SIGTERM, then SIGKILL after 20 s), destroy the client, print its log tail."""
    proc.terminate()
    try:
        out, _ = proc.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
    if client is not None:
        client.node.destroy_node()
    print((out or "")[-4000:])

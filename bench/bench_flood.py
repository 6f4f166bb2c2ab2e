"""Step rate of the node under a command flood (issue: a cheap denial of service, in-range values).

    .venv/bin/python bench/bench_flood.py [--messages 5000] [--seconds 10] [--device cpu]

Starts the node on a small scene (running, as fast as it can), measures its step rate from
melt_stats for --seconds, then again while this process publishes --messages in-range commands
over the same time: ambient temperatures (each a new value), heat-source poses and collider poses,
one third each, spread evenly. Prints both rates and their ratio. Loopback only.
"""

from __future__ import annotations

import argparse
import os
import random
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

os.environ.setdefault("FASTDDS_BUILTIN_TRANSPORTS", "DEFAULT?sockets_size=64MB")
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_DOMAIN_ID", str(random.Random(os.getpid()).randint(20, 99)))

SCENE = {
    "name": "flood", "voxel_size_m": 0.01, "time_step_s": 0.02, "thermal_time_scale": 100.0,
    "objects": [{"name": "floor", "material": "rigid", "temperature_k": 273.15,
                 "shape": {"type": "box", "size_m": [0.3, 0.1, 0.01]}, "pose": {"position_m": [0, 0, -0.005]}},
                {"name": "cube", "material": "ice", "temperature_k": 265.0, "pinned": True,
                 "shape": {"type": "box", "size_m": [0.04, 0.04, 0.04]}, "pose": {"position_m": [0, 0, 0.02]}}],
    "heat_sources": [{"name": "lamp", "pose": {"position_m": [0, 0, 0.1], "orientation_xyzw": [1, 0, 0, 0]},
                      "radius_m": 0.02, "photons_per_step": 2000}],
    "colliders": [{"name": "probe", "shape": {"type": "box", "size_m": [0.01, 0.01, 0.01]},
                   "pose": {"position_m": [0.1, 0.0, 0.05]}}],
}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--messages", type=int, default=5000)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--fluid", action="store_true", help="a tank of water beside the cube: ~37 ms a step on this CPU")
    ap.add_argument("--scene", default=None, help="a scene file instead (it needs a heat source 'lamp' and a "
                                                    "collider 'probe' for the pose commands to land)")
    args = ap.parse_args(argv)
    import rclpy
    from geometry_msgs.msg import PoseStamped
    from std_msgs.msg import Float64

    from ice_melt_msgs.msg import MeltStats

    tmp = Path(tempfile.mkdtemp())
    scene = dict(SCENE)
    if args.fluid:
        scene["objects"] = SCENE["objects"] + [
            {"name": "tank", "material": "rigid", "temperature_k": 293.15, "pose": {"position_m": [0.1, 0, 0.03]},
             "shape": {"type": "open_box", "size_m": [0.08, 0.08, 0.06], "wall_thickness_m": 0.01}},
            {"name": "water", "material": "water", "temperature_k": 290.0, "pose": {"position_m": [0.1, 0, 0.03]},
             "shape": {"type": "box", "size_m": [0.06, 0.06, 0.04]}}]
        scene["colliders"] = [dict(SCENE["colliders"][0], pose={"position_m": [-0.1, 0.0, 0.05]})]
    if args.scene:
        scene = yaml.safe_load(Path(args.scene).read_text())
    (tmp / "flood.yaml").write_text(yaml.safe_dump(scene))
    node = subprocess.Popen([sys.executable, "-m", "ice_melt_sim.ros.node", "--ros-args", "-p",
                             f"scene:={tmp / 'flood.yaml'}", "-p", f"device:={args.device}"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
    rclpy.init()
    n = rclpy.create_node("flood_client")
    stats = []
    n.create_subscription(MeltStats, "melt_stats", lambda m: stats.append((time.perf_counter(), m.step)), 100)
    amb = n.create_publisher(Float64, "ambient_temperature", 100)
    src = n.create_publisher(PoseStamped, "heat_sources/lamp/pose", 100)
    col = n.create_publisher(PoseStamped, "colliders/probe/pose", 100)
    done = None
    try:
        end = time.time() + 120
        while time.time() < end and not (stats and amb.get_subscription_count() and src.get_subscription_count()
                                          and col.get_subscription_count()):
            rclpy.spin_once(n, timeout_sec=0.1)

        import threading

        done = threading.Event()  # noqa: F841 (read in finally)

        def spin():  # stats arrive on their own thread; the main thread only publishes, and sleeps between
            while not done.is_set():
                rclpy.spin_once(n, timeout_sec=0.05)

        spinner = threading.Thread(target=spin, daemon=True)
        spinner.start()

        def rate(seconds, flood=0):
            t0 = time.perf_counter()
            first = stats[-1]
            sent = 0
            while time.perf_counter() - t0 < seconds:
                due = int(flood * (time.perf_counter() - t0) / seconds)
                while sent < due:
                    k = sent % 3
                    if k == 0:
                        amb.publish(Float64(data=280.0 + (sent % 1000) * 1e-3))
                    else:
                        m = PoseStamped()
                        m.header.frame_id = "world"
                        m.pose.orientation.w = 1.0
                        if k == 1:
                            m.pose.position.z = 0.1 + (sent % 100) * 1e-5
                            m.pose.orientation.x, m.pose.orientation.w = 1.0, 0.0
                            src.publish(m)
                        else:
                            m.pose.position.x = scene["colliders"][0]["pose"]["position_m"][0]
                            m.pose.position.z = 0.05 + (sent % 2) * 1e-4
                            col.publish(m)
                    sent += 1
                time.sleep(seconds / max(flood, 1) if flood else 0.01)
            last = stats[-1]
            return (last[1] - first[1]) / (last[0] - first[0]), sent

        calm, _ = rate(args.seconds)
        flooded, sent = rate(args.seconds, args.messages)
        print("| messages | seconds | steps/s calm | steps/s flooded | ratio |")
        print("|---|---|---|---|---|")
        print(f"| {sent} | {args.seconds:g} | {calm:.1f} | {flooded:.1f} | {flooded / calm:.2f} |")
    finally:
        if done is not None:
            done.set()
            spinner.join(timeout=5)
        n.destroy_node()
        rclpy.shutdown()
        node.terminate()
        node.wait(timeout=30)
    return 0


if __name__ == "__main__":
    sys.exit(main())

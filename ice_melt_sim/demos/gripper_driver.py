"""The gripper demo's driver: closes two finger colliders on a cube, lifts it and holds it.

Over ROS (``ice_melt_gripper_driver``): it reads the fingers' poses from ``colliders/state`` and
publishes ``colliders/<finger>/pose`` at ``rate_hz`` of simulation time, stamped with it, so it
works whatever pace the simulation runs at; it prints what the fingers feel. Headless,
``ice-melt-sim run gripper_lift --drive gripper`` applies the same plan through the Python API.

    ice_melt_node --ros-args -p scene:=gripper_lift -p rerun:=save:gripper.rrd &
    ice_melt_gripper_driver --ros-args -p duration_s:=8.0
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass

import numpy as np


def _ramp(u: float) -> float:
    """0 -> 1 with zero velocity at both ends (cosine), clamped."""
    u = min(max(u, 0.0), 1.0)
    return 0.5 - 0.5 * math.cos(math.pi * u)


@dataclass
class GripperPlan:
    close_m: float = 0.01075  # each finger's travel: 1 cm to touching plus 0.15 voxel of squeeze [m]
    lift_m: float = 0.04  # [m]
    close_start_s: float = 0.2
    close_s: float = 0.5
    lift_start_s: float = 1.0
    lift_s: float = 1.0

    def targets(self, t: float, left0, right0) -> tuple[np.ndarray, np.ndarray]:
        """Finger positions at plan time t from their start positions: inward along the
        horizontal line between them, then up."""
        left0, right0 = np.asarray(left0, float), np.asarray(right0, float)
        inward = right0 - left0
        inward[2] = 0.0
        inward /= max(np.linalg.norm(inward), 1e-12)
        c = self.close_m * _ramp((t - self.close_start_s) / self.close_s)
        up = np.array([0.0, 0.0, self.lift_m * _ramp((t - self.lift_start_s) / self.lift_s)])
        return left0 + c * inward + up, right0 - c * inward + up


def drive_headless(sim, plan: GripperPlan | None = None, rate_hz: float = 20.0, fingers=None):
    """A function to call before each sim.step() (the CLI's --drive does): it sends the plan's
    targets at rate_hz of simulation time, stamped with it."""
    plan = plan or GripperPlan()
    names = fingers or sim.collider_names[:2]
    if len(names) != 2:
        raise ValueError(f"the gripper driver needs two colliders, the scene has {sim.collider_names}")
    start = {c.name: c.position_m.copy() for c in sim.colliders()}
    left0, right0 = start[names[0]], start[names[1]]
    state = {"next": sim.time_s}

    def before_step():
        if sim.time_s + 1e-9 >= state["next"]:
            left, right = plan.targets(sim.time_s, left0, right0)
            sim.set_collider_pose(names[0], left, stamp_s=sim.time_s)
            sim.set_collider_pose(names[1], right, stamp_s=sim.time_s)
            state["next"] += 1.0 / rate_hz

    return before_step


def main(argv=None) -> int:
    import rclpy
    from geometry_msgs.msg import PoseStamped
    from rcl_interfaces.msg import ParameterDescriptor
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from ice_melt_msgs.msg import ColliderStateArray

    from ..ros.conversions import stamp, time_s

    class Driver(Node):
        def __init__(self):
            super().__init__("gripper_driver")
            self.left = self.declare_parameter("left", "left_finger").value
            self.right = self.declare_parameter("right", "right_finger").value
            self.frame_id = self.declare_parameter("frame_id", "world").value
            # numbers: 8 and 8.0 both accepted (a launch line rarely says which)
            num = ParameterDescriptor(dynamic_typing=True)
            self.rate_hz = float(self.declare_parameter("rate_hz", 20.0, num).value)
            self.duration_s = float(self.declare_parameter("duration_s", 0.0, num).value)  # 0: until stopped
            defaults = GripperPlan()
            self.plan = GripperPlan(**{k: float(self.declare_parameter(k, v, num).value) for k, v in vars(defaults).items()})
            qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
            self.pubs = {n: self.create_publisher(PoseStamped, f"colliders/{n}/pose", qos) for n in (self.left, self.right)}
            self.create_subscription(ColliderStateArray, "colliders/state", self.on_state, qos)
            # unpause_node: call the node's pause service (data false) once both pose topics are
            # matched, so that a node started paused runs from t = 0 with the driver listening
            self.unpause = bool(self.declare_parameter("unpause_node", False).value)
            self._unpause_client = None
            if self.unpause:
                from std_srvs.srv import SetBool

                self._unpause_client = self.create_client(SetBool, "pause")
                self.create_timer(0.2, self._try_unpause)
            self.start = None  # (plan time 0 in simulation time, left0, right0)
            self.next_cmd = 0.0
            self.next_print = 0.0
            self.done = False

        def _try_unpause(self):
            if not self.unpause or not all(p.get_subscription_count() for p in self.pubs.values()):
                return
            if not self._unpause_client.service_is_ready():
                return
            from std_srvs.srv import SetBool

            self._unpause_client.call_async(SetBool.Request(data=False))
            self.unpause = False
            self.get_logger().info("node unpaused: driving the gripper")

        def on_state(self, msg):
            t = time_s(msg.header.stamp)
            cols = {c.name: c for c in msg.colliders}
            if self.left not in cols or self.right not in cols:
                self.get_logger().error(f"no colliders {self.left} and {self.right} in {sorted(cols)}",
                                        throttle_duration_sec=5.0)
                return
            if self.start is None:
                p = {n: np.array([cols[n].pose.position.x, cols[n].pose.position.y, cols[n].pose.position.z])
                     for n in (self.left, self.right)}
                self.start = (t, p[self.left], p[self.right])
                self.next_cmd = t
            t0, l0, r0 = self.start
            if t + 1e-9 >= self.next_cmd:
                for name, pos in zip((self.left, self.right), self.plan.targets(t - t0, l0, r0)):
                    m = PoseStamped()
                    m.header.stamp, m.header.frame_id = stamp(t), self.frame_id
                    m.pose.position.x, m.pose.position.y, m.pose.position.z = (float(v) for v in pos)
                    m.pose.orientation.w = 1.0
                    self.pubs[name].publish(m)
                self.next_cmd += 1.0 / self.rate_hz
            if t >= self.next_print:
                fl, fr = cols[self.left].wrench.force, cols[self.right].wrench.force
                heat_w = cols[self.left].heat_flow_w + cols[self.right].heat_flow_w
                self.get_logger().info(f"t={t:5.2f} s  squeeze {0.5 * (fr.x - fl.x):6.2f} N  "
                                       f"carrying {-(fl.z + fr.z):6.3f} N  heat {heat_w:6.1f} W")
                self.next_print = t + 0.5
            if self.duration_s > 0 and t - t0 >= self.duration_s:
                self.done = True

    rclpy.init(args=argv if argv is not None else sys.argv)
    node = Driver()
    try:
        while rclpy.ok() and not node.done:
            rclpy.spin_once(node, timeout_sec=0.1)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The node's frame sink: a frame's messages on the node's topics, and in the bag."""

from __future__ import annotations

from geometry_msgs.msg import PoseArray, WrenchStamped
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

from ice_melt_msgs.msg import ColliderStateArray, HeatSourceArray, IceBodyArray, MeltStats

from ..runtime.sinks import RateGate
from . import conversions as cv

# latched (transient local), as tf2's static broadcaster does: a subscriber started later gets it
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


class RosPublisher:
    """Frame sink: publishes a frame's messages (conversions.frame_messages) on the node's topics
    and writes the same messages to the bag, if one is recorded."""

    needs_particles = True

    def __init__(self, node, qos_cloud, qos_state, recorder=None):
        self.node = node
        self.recorder = recorder
        self.qos_state = qos_state
        self._packer = cv.CloudPacker()
        self.static_tf = None
        pub, q = node.create_publisher, qos_state
        self.pubs = {"particles": pub(PointCloud2, "particles", qos_cloud), "ice_bodies": pub(IceBodyArray, "ice_bodies", q),
                     "ice_body_poses": pub(PoseArray, "ice_body_poses", q), "melt_stats": pub(MeltStats, "melt_stats", q),
                     "heat_sources/state": pub(HeatSourceArray, "heat_sources/state", q),
                     "colliders/state": pub(ColliderStateArray, "colliders/state", q),
                     "markers": pub(MarkerArray, "markers", LATCHED),  # the scene for RViz (rviz/ice_melt.rviz)
                     "surfaces": pub(MarkerArray, "surfaces", q),  # ice and water iso-surfaces, at surfaces_rate_hz
                     "scene": pub(String, "scene", LATCHED)}  # the scene in force, JSON
        self._surfaces = RateGate()
        if node.get_parameter("publish_clock").value:
            self.pubs["/clock"] = pub(Clock, "/clock", QoSProfile(depth=10))
        self._tf_static = None
        try:
            from tf2_msgs.msg import TFMessage
        except ImportError:  # every ROS install has it (scripts/build_msgs.sh builds it here)
            return
        self.pubs["/tf"] = pub(TFMessage, "/tf", QoSProfile(depth=100))
        self._tf_static = pub(TFMessage, "/tf_static", LATCHED)  # what never moves

    def publisher_for(self, topic: str):
        """The publisher of an output topic; colliders/<name>/wrench made on first use."""
        p = self.pubs.get(topic)
        if p is None:
            p = self.pubs[topic] = self.node.create_publisher(WrenchStamped, topic, self.qos_state)
        return p

    def publish_static(self, sim) -> None:
        """The scene (JSON, latched) and /tf_static for a scene (at start and after load_scene),
        also into the bag."""
        self.scene_msg = cv.scene_msg(sim.scene)
        self.pubs["scene"].publish(self.scene_msg)
        if self.recorder is not None:
            self.recorder.write(self.node.resolve_topic_name("scene"), self.scene_msg, 0)
        msg = cv.static_tf_msg(sim.scene, self.node.frame_id) if self._tf_static is not None else None
        self.static_tf = msg
        if msg is not None:
            self._tf_static.publish(msg)
            if self.recorder is not None:
                self.recorder.write("/tf_static", msg, 0)

    def wants_surfaces(self, time_s: float) -> bool:
        """Whether this frame should carry the iso-surfaces: surfaces_rate_hz, in simulation time."""
        return self._surfaces.due(time_s, self.node.get_parameter("surfaces_rate_hz").value)

    def write(self, frame) -> None:
        node = self.node
        # (a frame may carry surfaces another sink asked for: they go out at this topic's own rate)
        surfaces = frame.surfaces is not None and self._surfaces.take(
            frame.time_s, node.get_parameter("surfaces_rate_hz").value)
        outs = cv.frame_messages(frame, node.frame_id, node.get_parameter("publish_rigid_particles").value,
                                 self._packer, clock="/clock" in self.pubs, tf="/tf" in self.pubs, surfaces=surfaces)
        t_ns = cv.stamp_ns(frame.time_s)
        outs.append(("markers", cv.markers_msg(frame, node.sim.scene, node.frame_id)))
        for topic, msg in outs:
            self.publisher_for(topic).publish(msg.data if isinstance(msg, cv.Serialized) else msg)
            if self.recorder is not None:
                self.recorder.write(node.resolve_topic_name(topic), msg, t_ns)

    def new_episode(self, episode: int) -> None:
        """After a reset or a scene load: close this bag and record the next episode to its own
        (PATH.<k>), each a complete bag whose stamps start at 0 and never repeat."""
        self._surfaces.reset()
        old = self.recorder
        if old is None:
            return
        self.recorder = old.reopen(f"{old.base_path}.{episode}")
        old.close()
        # every episode's bag is complete on its own: its scene and static frames too
        self.recorder.write(self.node.resolve_topic_name("scene"), self.scene_msg, 0)
        if self.static_tf is not None:
            self.recorder.write("/tf_static", self.static_tf, 0)

    def close(self) -> None:
        if self.recorder is not None:
            self.recorder.close()

"""The node's frame sink: a frame's messages on the node's topics, and in the bag."""

from __future__ import annotations

from . import conversions as cv


class RosPublisher:
    """Frame sink: publishes a frame's messages (conversions.frame_messages) on the node's topics
    and writes the same messages to the bag, if one is recorded."""

    needs_particles = True

    def __init__(self, node, recorder=None):
        self.node = node
        self.recorder = recorder
        self._packer = cv.CloudPacker()

    def write(self, frame) -> None:
        node = self.node
        outs = cv.frame_messages(frame, node.frame_id, node.get_parameter("publish_rigid_particles").value,
                                 self._packer, clock="/clock" in node.pubs, tf="/tf" in node.pubs)
        t_ns = cv.stamp_ns(frame.time_s)
        outs.append(("markers", cv.markers_msg(frame, node.sim.scene, node.frame_id)))
        for topic, msg in outs:
            node.publisher_for(topic).publish(msg)
            if self.recorder is not None:
                self.recorder.write(node.resolve_topic_name(topic), msg, t_ns)

    def new_episode(self, episode: int) -> None:
        """After a reset or a scene load: close this bag and record the next episode to its own
        (PATH.<k>), each a complete bag whose stamps start at 0 and never repeat."""
        old = self.recorder
        if old is None:
            return
        self.recorder = old.reopen(f"{old.base_path}.{episode}")
        old.close()
        static = getattr(self.node, "static_tf", None)
        if static is not None:  # every episode's bag is complete on its own: its static frames too
            self.recorder.write("/tf_static", static, 0)

    def close(self) -> None:
        if self.recorder is not None:
            self.recorder.close()

"""The node's command topics: heat-source poses and commands, collider poses, the ambient
temperature. Each message is checked as far as it can be here (finite, frame, schema) and queued
as a typed command (runtime/commands.py); the solver refuses the rest. Refusals are logged,
throttled per kind of message, and nothing changes."""

from __future__ import annotations

import re

from geometry_msgs.msg import PoseStamped
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from std_msgs.msg import Float64

from ice_melt_msgs.msg import HeatSource as HeatSourceMsg

from .. import runtime as rt
from ..scene.loader import first_error
from ..scene.schema import HeatSource, field_adapter
from . import conversions as cv

NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


class CommandInputs:
    def __init__(self, node, qos):
        self.node = node
        self.qos = qos
        self._source_subs: dict[str, list] = {}
        self._collider_subs: dict[str, object] = {}
        self.discovered = 0  # names subscribed to by discovery (not the scene's)
        # the ambient topic's value checked by its field alone (cheap: a flood costs little here);
        # the solver validates it in full when it applies it, once per step
        self._ambient_check = field_adapter("ambient.temperature_k")
        node.create_subscription(Float64, "ambient_temperature", self._on_ambient, qos)
        # a command on heat_sources/<new name>/command adds a source: look for such topics
        node.create_timer(0.5, self._discover, callback_group=MutuallyExclusiveCallbackGroup())

    def subscribe_scene(self, sim):
        for src in sim.heat_sources:
            self._subscribe_source(src.name, scene=True)
        for name in sim.collider_names:
            self._subscribe_collider(name, scene=True)

    def _budget(self, what: str, name: str, scene: bool) -> bool:
        """Whether one more name found by discovery may cost a subscription (max_discovered_topics)."""
        if scene:
            return True
        cap = self.node.runner.limits.max_discovered_topics
        if self.discovered < cap:
            self.discovered += 1
            return True
        self.node.warn(f"ignored {what}/{name}: the node listens to at most {cap} discovered names "
                       "(max_discovered_topics)")
        return False

    def _subscribe_source(self, name: str, scene: bool = False):
        if name in self._source_subs or not NAME_RE.match(name) or not self._budget("heat_sources", name, scene):
            return
        self._source_subs[name] = [
            self.node.create_subscription(PoseStamped, f"heat_sources/{name}/pose",
                                          lambda m, n=name: self._on_source_pose(n, m), self.qos),
            self.node.create_subscription(HeatSourceMsg, f"heat_sources/{name}/command",
                                          lambda m, n=name: self._on_source_command(n, m), self.qos)]

    def _subscribe_collider(self, name: str, scene: bool = False):
        if name in self._collider_subs or not NAME_RE.match(name) or not self._budget("colliders", name, scene):
            return
        self._collider_subs[name] = self.node.create_subscription(
            PoseStamped, f"colliders/{name}/pose", lambda m, n=name: self._on_collider_pose(n, m), self.qos)

    def _discover(self):
        """A command on heat_sources/<new name>/command adds a source: find such topics. Pose
        commands for a collider the scene does not have are listened to as well, so that they are
        refused with a warning rather than silently lost."""
        watch = ((self.node.resolve_topic_name("heat_sources") + "/", "/command", "ice_melt_msgs/msg/HeatSource",
                  self._subscribe_source),
                 (self.node.resolve_topic_name("colliders") + "/", "/pose", "geometry_msgs/msg/PoseStamped",
                  self._subscribe_collider))
        for topic, types in self.node.get_topic_names_and_types():
            for prefix, suffix, typ, subscribe in watch:
                name = topic[len(prefix):-len(suffix)] if topic.startswith(prefix) and topic.endswith(suffix) else ""
                if name and "/" not in name and typ in types:
                    subscribe(name)

    def _pose_in(self, topic: str, msg: PoseStamped, frame_ok) -> dict | None:
        """The message's pose fields if finite and in an accepted frame; else warn, None."""
        self.node.record_in(topic, msg)
        fields = cv.pose_fields(msg.pose)
        if not cv.pose_finite(fields):
            self.node.warn(f"rejected {topic}: non-finite values")
            return None
        why = frame_ok(msg.header.frame_id)
        if why:
            self.node.warn(f"rejected {topic}: {why}")
            return None
        return fields

    def _on_collider_pose(self, name: str, msg: PoseStamped):
        topic = f"colliders/{name}/pose"
        spec = next((c for c in self.node.sim.scene.colliders if c.name == name), None)
        if spec is None:
            self.node.record_in(topic, msg)
            return self.node.warn(f"rejected {topic}: unknown collider {name!r} (colliders: "
                                  f"{', '.join(self.node.sim.collider_names) or 'none'})")
        if spec.follow_tf_frame:
            self.node.record_in(topic, msg)
            return self.node.warn(f"rejected {topic}: collider {name} follows TF frame {spec.follow_tf_frame!r}")
        fields = self._pose_in(topic, msg, lambda f: "" if f in ("", spec.parent_frame) else
                               f"frame {f!r} is not the collider's parent_frame {spec.parent_frame!r}")
        if fields is None:
            return
        frame = msg.header.frame_id or spec.parent_frame
        st = msg.header.stamp
        stamp = cv.time_s(st) if (st.sec, st.nanosec) != (0, 0) else None  # unstamped: now
        if frame != self.node.frame_id:
            try:
                fields = self.node.tf.to_sim_frame(frame, fields, st)
            except Exception as e:  # noqa: BLE001 - tf2 raises several lookup errors
                return self.node.warn(f"rejected {topic}: no transform {self.node.frame_id} <- {frame}: {e}")
        self.node.runner.commands.put(rt.ColliderPose(name, fields["position_m"], fields["orientation_xyzw"], stamp))

    def _on_source_pose(self, name: str, msg: PoseStamped):
        fields = self._pose_in(f"heat_sources/{name}/pose", msg, lambda f: "" if f in ("", self.node.frame_id) else
                               f"frame {f!r} is not {self.node.frame_id!r}")
        if fields is not None:
            self.node.runner.commands.put(rt.SetSourcePose(name, fields["position_m"], fields["orientation_xyzw"]))

    def _on_source_command(self, name: str, msg: HeatSourceMsg):
        self.node.record_in(f"heat_sources/{name}/command", msg)
        if msg.name not in ("", name):
            return self.node.warn(f"rejected heat_sources/{name}/command: it names source {msg.name!r}")
        spec = dict(cv.source_from_msg(msg), name=name)
        try:
            HeatSource.model_validate(spec)
        except ValueError as e:
            return self.node.warn(f"rejected heat_sources/{name}/command: {first_error(e)}")
        self.node.runner.commands.put(rt.UpsertSource(spec))

    def _on_ambient(self, msg: Float64):
        self.node.record_in("ambient_temperature", msg)
        try:
            self._ambient_check.validate_python(msg.data)
        except ValueError as e:
            return self.node.warn(f"rejected ambient_temperature {msg.data!r}: ambient.temperature_k: "
                                  f"{e.errors()[0]['msg'] if hasattr(e, 'errors') else e}")
        self.node.runner.commands.put(rt.SetLive("ambient.temperature_k", float(msg.data)))

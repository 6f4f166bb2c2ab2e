"""TF for the node: colliders commanded in another frame, colliders that follow a TF frame.

Needs tf2_ros (every normal Jazzy install has it; the PyPI wheels do not): a scene that needs it
where it is missing is refused at start or by load_scene, naming the collider and field.
"""

from __future__ import annotations

from . import conversions as cv
from ..solver.transforms import compose


class TfBridge:
    def __init__(self, node, frame_id: str, warn):
        self.node = node
        self.frame_id = frame_id
        self.warn = warn
        self.buffer = None
        self._listener = None

    def check_scene(self, scene) -> None:
        """Raise ValueError if the scene needs TF and tf2_ros is missing; else listen where needed."""
        needs = [(k, c, "follow_tf_frame") for k, c in enumerate(scene.colliders) if c.follow_tf_frame]
        needs += [(k, c, "parent_frame") for k, c in enumerate(scene.colliders) if c.parent_frame != self.frame_id]
        if not needs:
            return
        try:
            import tf2_ros
        except ImportError:
            k, c, f = needs[0]
            raise ValueError(f"colliders.{k}.{f} ({c.name}): needs TF, and tf2_ros is not installed") from None
        if self.buffer is None:
            self.buffer = tf2_ros.Buffer()
            self._listener = tf2_ros.TransformListener(self.buffer, self.node)

    def to_sim_frame(self, frame: str, fields: dict, stamp) -> dict:
        """A pose (pose_fields) in `frame` -> the simulation frame."""
        from rclpy.time import Time

        tf = self.buffer.lookup_transform(self.frame_id, frame, Time.from_msg(stamp))
        tr, ro = tf.transform.translation, tf.transform.rotation
        p, q = compose((tr.x, tr.y, tr.z), (ro.x, ro.y, ro.z, ro.w), fields["position_m"], fields["orientation_xyzw"])
        return {"position_m": p.tolist(), "orientation_xyzw": q.tolist()}

    def follow(self, sim) -> None:
        """Before a step: colliders with follow_tf_frame take the latest transform of that frame
        (the first one found teleports them there: the robot is where it is)."""
        if self.buffer is None:
            return
        from rclpy.time import Time

        for k, c in enumerate(sim.scene.colliders):
            if not c.follow_tf_frame:
                continue
            try:
                tf = self.buffer.lookup_transform(self.frame_id, c.follow_tf_frame, Time())
            except Exception as e:  # noqa: BLE001 - tf2 raises several lookup errors
                self.warn(f"collider {c.name}: no transform {self.frame_id} <- {c.follow_tf_frame}: {e}")
                continue
            tr, ro = tf.transform.translation, tf.transform.rotation
            p, q = (tr.x, tr.y, tr.z), (ro.x, ro.y, ro.z, ro.w)
            stamp = cv.time_s(tf.header.stamp)
            try:
                if sim.control.colliders.tracks[k].commands == 0:
                    sim.teleport_collider(c.name, p, q)
                else:
                    sim.set_collider_pose(c.name, p, q, stamp_s=stamp if stamp > 0 else None)
            except ValueError as e:
                self.warn(f"collider {c.name} (TF {c.follow_tf_frame}): {e}")

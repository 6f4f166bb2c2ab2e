"""The ice_melt_sim ROS 2 node: heat sources and parameters in, particles and ice bodies out.

ROS wiring only. The step loop is runtime.Runner, in the node's solver thread; ROS callbacks
validate what they can, turn messages into typed commands (runtime/commands.py) and queue them,
and the loop applies them between two steps, so neither stalls the other. Frames go to the
RosPublisher sink below (topics + bag) and to rerun. Every topic name is relative (namespace and
remap freely); stamps are simulation time.

Run: ``ice_melt_node --ros-args -p scene:=ice_cube_in_tray`` or ``ice-melt-sim node SCENE``.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import re
import sys
import threading
import time

# Fast DDS's defaults drop most large clouds (a 512 KiB shared-memory segment); set a transport
# with big buffers unless the user chose one (shared/notes: lossless 240k-point clouds with it).
DEFAULT_FASTDDS_TRANSPORTS = "DEFAULT?sockets_size=64MB"


def configure_transport() -> None:
    if not any(k in os.environ for k in ("FASTDDS_BUILTIN_TRANSPORTS", "FASTRTPS_DEFAULT_PROFILES_FILE",
                                          "FASTDDS_DEFAULT_PROFILES_FILE")):
        os.environ["FASTDDS_BUILTIN_TRANSPORTS"] = DEFAULT_FASTDDS_TRANSPORTS


configure_transport()

import rclpy  # noqa: E402
from geometry_msgs.msg import PoseArray, PoseStamped, WrenchStamped  # noqa: E402
from rcl_interfaces.msg import SetParametersResult  # noqa: E402
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup  # noqa: E402
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import PointCloud2  # noqa: E402
from std_msgs.msg import Float64, String  # noqa: E402
from std_srvs.srv import SetBool, Trigger  # noqa: E402

from ice_melt_msgs.msg import HeatSource as HeatSourceMsg  # noqa: E402
from ice_melt_msgs.msg import ColliderStateArray, HeatSourceArray, IceBodyArray, MeltStats  # noqa: E402
from ice_melt_msgs.srv import LoadScene, Step, TeleportCollider  # noqa: E402

from .. import runtime as rt  # noqa: E402
from ..scene.loader import SceneError, first_error  # noqa: E402
from . import conversions as cv  # noqa: E402
from .params import NON_NEGATIVE, SCENE_PREFIX, declare_node_parameters, scene_descriptor, scene_value  # noqa: E402
from .sim_interfaces import make_simulation_interfaces  # noqa: E402
from .tf import TfBridge  # noqa: E402

NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
WARN_PERIOD_S = 2.0


class IceMeltNode(Node):
    def __init__(self, **kw):
        super().__init__("ice_melt_sim", **kw)
        declare_node_parameters(self)
        prm = lambda name: self.get_parameter(name).value  # noqa: E731
        import warp as wp

        wp.config.log_level = 40
        wp.init()
        from ..solver import Simulation

        self.frame_id = prm("frame_id")
        self._warned: dict[str, float] = {}
        self.tf = TfBridge(self, self.frame_id, self._warn)
        try:
            sim = Simulation(prm("scene"), device=prm("device") or None, graph=bool(prm("graph")))
            self.tf.check_scene(sim.scene)
        except (SceneError, ValueError) as e:
            raise SystemExit(f"ice_melt_sim: cannot load scene {prm('scene')!r}: {e}") from None
        self._declare_scene_parameters(sim)
        self._make_qos()
        self._make_publishers()
        sinks = [RosPublisher(self, self._make_recorder())]
        if prm("rerun"):
            sinks.append(self._make_rerun(sim))
        self.runner = rt.Runner(sim, sinks, publish_rate_hz=prm("publish_rate_hz"),
                                real_time_factor=prm("real_time_factor"), paused=bool(prm("paused")),
                                before_step=[lambda: self.tf.follow(self.runner.sim)], warn=self._warn,
                                check_scene=self.tf.check_scene, graph=bool(prm("graph")))
        self.runner.scene_listeners.append(self._subscribe_scene)
        g = ReentrantCallbackGroup()
        self.create_service(Trigger, "reset", lambda q, r: self._reply(r, rt.Reset()), callback_group=g)
        self.create_service(SetBool, "pause", lambda q, r: self._reply(r, rt.Pause(bool(q.data))), callback_group=g)
        self.create_service(Step, "step", lambda q, r: self._reply(r, rt.Step(int(q.steps))), callback_group=g)
        self.create_service(LoadScene, "load_scene",
                            lambda q, r: self._reply(r, rt.LoadScene(q.scene_path, q.scene_yaml)), callback_group=g)
        self.create_service(TeleportCollider, "colliders/teleport", self._srv_teleport, callback_group=g)
        make_simulation_interfaces(self, g)
        self._source_subs: dict[str, list] = {}
        self._collider_subs: dict[str, object] = {}
        self.create_subscription(Float64, "ambient_temperature", self._on_ambient, self._qos_cmd)
        self.create_timer(0.5, self._discover, callback_group=MutuallyExclusiveCallbackGroup())
        self._subscribe_scene(sim)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="ice_melt_solver", daemon=True)
        self._thread.start()
        self.get_logger().info(f"scene {sim.scene.name}: {sim.state.n} particles on {sim.device}, "
                               f"{sim.substeps} substeps per step of {sim.scene.time_step_s:g} s")

    @property
    def sim(self):
        return self.runner.sim

    # --- set-up --------------------------------------------------------------------------------
    def _declare_scene_parameters(self, sim):
        for path in sim.LIVE_FIELDS:
            value = self.declare_parameter(SCENE_PREFIX + path, scene_value(sim.scene, path),
                                           scene_descriptor(path)).value
            if value != scene_value(sim.scene, path):  # set by a params file or -p
                try:
                    sim.set_live(path, value)
                except SceneError as e:
                    raise SystemExit(f"ice_melt_sim: parameter {SCENE_PREFIX + path}: {e.reason}") from None

    def _make_recorder(self):
        bag = self.get_parameter("record_bag").value
        if not bag:
            return None
        from .recorder import BagRecorder, RecorderError

        try:
            return BagRecorder(bag, log=lambda t: self.get_logger().error(t))
        except RecorderError as e:
            raise SystemExit(f"ice_melt_sim: {e}") from None

    def _make_rerun(self, sim):
        from ..viz.rerun_log import RerunLogger

        sinks = [x.strip() for x in self.get_parameter("rerun").value.split(",") if x.strip()]
        save = next((x[5:] for x in sinks if x.startswith("save:")), None)
        bad = [x for x in sinks if not (x.startswith("save:") or x in ("spawn", "serve"))]
        if bad:
            raise SystemExit(f"ice_melt_sim: rerun sinks must be save:PATH, spawn or serve, got {bad}")
        try:
            logger = RerunLogger(save=save, spawn="spawn" in sinks, serve="serve" in sinks,
                                 rate_hz=self.get_parameter("rerun_rate_hz").value,
                                 color_by=self.get_parameter("rerun_color_by").value, voxel_size_m=sim.scene.voxel_size_m)
        except (ValueError, OSError, RuntimeError) as e:
            raise SystemExit(f"ice_melt_sim: rerun: {e}") from None
        if logger.url:
            self.get_logger().info(f"rerun: a viewer can connect to {logger.url}")
        return logger

    def _make_qos(self):
        depth = max(1, int(self.get_parameter("qos_depth").value))
        rel = self.get_parameter("qos_reliability").value
        if rel not in ("reliable", "best_effort"):
            raise SystemExit(f"ice_melt_sim: qos_reliability must be reliable or best_effort, got {rel!r}")
        self._qos_cloud = QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE if rel == "reliable"
                                     else ReliabilityPolicy.BEST_EFFORT)
        self._qos_state = QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE)
        self._qos_cmd = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)

    def _make_publishers(self):
        pub, q = self.create_publisher, self._qos_state
        self.pubs = {"particles": pub(PointCloud2, "particles", self._qos_cloud),
                     "ice_bodies": pub(IceBodyArray, "ice_bodies", q), "ice_body_poses": pub(PoseArray, "ice_body_poses", q),
                     "melt_stats": pub(MeltStats, "melt_stats", q), "heat_sources/state": pub(HeatSourceArray,
                                                                                            "heat_sources/state", q),
                     "colliders/state": pub(ColliderStateArray, "colliders/state", q)}
        if self.get_parameter("publish_clock").value:
            self.pubs["/clock"] = pub(Clock, "/clock", QoSProfile(depth=10))
        try:
            from tf2_msgs.msg import TFMessage

            self.pubs["/tf"] = pub(TFMessage, "/tf", QoSProfile(depth=100))
        except ImportError:
            pass  # the PyPI wheels have no tf2_msgs; a normal Jazzy install does

    def publisher_for(self, topic: str):
        """The publisher of an output topic; colliders/<name>/wrench made on first use."""
        p = self.pubs.get(topic)
        if p is None:
            p = self.pubs[topic] = self.create_publisher(WrenchStamped, topic, self._qos_state)
        return p

    # --- parameters ----------------------------------------------------------------------------
    def _on_set_parameters(self, params) -> SetParametersResult:
        changes = []
        for p in params:
            if p.name.startswith(SCENE_PREFIX):
                path = p.name[len(SCENE_PREFIX):]
                try:  # the solver's own check, without touching the running simulation
                    self.sim.check_live(path, p.value)
                except SceneError as e:
                    return SetParametersResult(successful=False, reason=e.reason)
                changes.append(rt.SetLive(path, p.value))
            elif p.name in NON_NEGATIVE and not (math.isfinite(p.value) and p.value >= 0):
                return SetParametersResult(successful=False, reason=f"{p.name} must be >= 0")
        for p in params:
            if p.name in NON_NEGATIVE:
                setattr(self.runner, p.name, float(p.value))
        for cmd in changes:
            self._record_event(parameter=SCENE_PREFIX + cmd.path, value=cmd.value)
            self.runner.commands.put(cmd)
        return SetParametersResult(successful=True)

    # --- inputs ----------------------------------------------------------------------------------
    def _warn(self, text: str) -> None:
        """A warning, at most once per WARN_PERIOD_S for each kind of message (the text with its
        numbers blanked): a flood of one bad command is one line, different problems each get one."""
        key = re.sub(r"[-+0-9.eE]+", "#", text)[:120]
        now = time.monotonic()
        last = self._warned.get(key)
        if last is not None and now - last < WARN_PERIOD_S:
            return
        self._warned[key] = now
        self.get_logger().warning(text)

    def _subscribe_scene(self, sim):
        for src in sim.heat_sources:
            self._subscribe_source(src.name)
        for name in sim.collider_names:
            self._subscribe_collider(name)

    def _subscribe_source(self, name: str):
        if name in self._source_subs or not NAME_RE.match(name):
            return
        self._source_subs[name] = [
            self.create_subscription(PoseStamped, f"heat_sources/{name}/pose",
                                     lambda m, n=name: self._on_source_pose(n, m), self._qos_cmd),
            self.create_subscription(HeatSourceMsg, f"heat_sources/{name}/command",
                                     lambda m, n=name: self._on_source_command(n, m), self._qos_cmd)]

    def _subscribe_collider(self, name: str):
        if name in self._collider_subs or not NAME_RE.match(name):
            return
        self._collider_subs[name] = self.create_subscription(
            PoseStamped, f"colliders/{name}/pose", lambda m, n=name: self._on_collider_pose(n, m), self._qos_cmd)

    def _discover(self):
        """A command on heat_sources/<new name>/command adds a source: find such topics. Pose
        commands for a collider the scene does not have are listened to as well, so that they are
        refused with a warning rather than silently lost."""
        watch = ((self.resolve_topic_name("heat_sources") + "/", "/command", "ice_melt_msgs/msg/HeatSource",
                  self._subscribe_source),
                 (self.resolve_topic_name("colliders") + "/", "/pose", "geometry_msgs/msg/PoseStamped",
                  self._subscribe_collider))
        for topic, types in self.get_topic_names_and_types():
            for prefix, suffix, typ, subscribe in watch:
                name = topic[len(prefix):-len(suffix)] if topic.startswith(prefix) and topic.endswith(suffix) else ""
                if name and "/" not in name and typ in types:
                    subscribe(name)

    def _pose_in(self, topic: str, msg: PoseStamped, frame_ok) -> dict | None:
        """The message's pose fields if finite and in an accepted frame; else warn, None."""
        self._record_in(topic, msg)
        fields = cv.pose_fields(msg.pose)
        if not cv.pose_finite(fields):
            self._warn(f"rejected {topic}: non-finite values")
            return None
        why = frame_ok(msg.header.frame_id)
        if why:
            self._warn(f"rejected {topic}: {why}")
            return None
        return fields

    def _on_collider_pose(self, name: str, msg: PoseStamped):
        topic = f"colliders/{name}/pose"
        spec = next((c for c in self.sim.scene.colliders if c.name == name), None)
        if spec is None:
            self._record_in(topic, msg)
            return self._warn(f"rejected {topic}: unknown collider {name!r} (colliders: "
                              f"{', '.join(self.sim.collider_names) or 'none'})")
        if spec.follow_tf_frame:
            self._record_in(topic, msg)
            return self._warn(f"rejected {topic}: collider {name} follows TF frame {spec.follow_tf_frame!r}")
        fields = self._pose_in(topic, msg, lambda f: "" if f in ("", spec.parent_frame) else
                               f"frame {f!r} is not the collider's parent_frame {spec.parent_frame!r}")
        if fields is None:
            return
        frame = msg.header.frame_id or spec.parent_frame
        st = msg.header.stamp
        stamp = cv.time_s(st) if (st.sec, st.nanosec) != (0, 0) else None  # unstamped: now
        if frame != self.frame_id:
            try:
                fields = self.tf.to_sim_frame(frame, fields, st)
            except Exception as e:  # noqa: BLE001 - tf2 raises several lookup errors
                return self._warn(f"rejected {topic}: no transform {self.frame_id} <- {frame}: {e}")
        self.runner.commands.put(rt.ColliderPose(name, fields["position_m"], fields["orientation_xyzw"], stamp))

    def _on_source_pose(self, name: str, msg: PoseStamped):
        fields = self._pose_in(f"heat_sources/{name}/pose", msg, lambda f: "" if f in ("", self.frame_id) else
                               f"frame {f!r} is not {self.frame_id!r}")
        if fields is not None:
            self.runner.commands.put(rt.SetSourcePose(name, fields["position_m"], fields["orientation_xyzw"]))

    def _on_source_command(self, name: str, msg: HeatSourceMsg):
        self._record_in(f"heat_sources/{name}/command", msg)
        if msg.name not in ("", name):
            return self._warn(f"rejected heat_sources/{name}/command: it names source {msg.name!r}")
        spec = dict(cv.source_from_msg(msg), name=name)
        from ..scene.schema import HeatSource

        try:
            HeatSource.model_validate(spec)
        except ValueError as e:
            return self._warn(f"rejected heat_sources/{name}/command: {first_error(e)}")
        self.runner.commands.put(rt.UpsertSource(spec))

    def _on_ambient(self, msg: Float64):
        self._record_in("ambient_temperature", msg)
        try:
            self.sim.check_live("ambient.temperature_k", msg.data)
        except SceneError as e:
            return self._warn(f"rejected ambient_temperature {msg.data!r}: {e.reason}")
        self.runner.commands.put(rt.SetLive("ambient.temperature_k", float(msg.data)))

    def _record_in(self, topic: str, msg) -> None:
        rec = self.runner.sinks[0].recorder if hasattr(self, "runner") else None
        if rec is not None:
            rec.write(self.resolve_topic_name(topic), msg, cv.stamp_ns(self.sim.time_s))

    def _record_event(self, **event) -> None:
        """Service calls and parameter changes, as JSON on <node>/commands (std_msgs/String)."""
        rec = self.runner.sinks[0].recorder
        if rec is not None:
            event["sim_time_s"] = self.sim.time_s
            rec.write(self.get_fully_qualified_name() + "/commands", String(data=json.dumps(event, default=list)),
                      cv.stamp_ns(self.sim.time_s))

    # --- services ----------------------------------------------------------------------------------
    def call(self, cmd: rt.Command, timeout: float = 600.0) -> rt.Result:
        """Run a command in the step loop and wait for its result (service callbacks)."""
        args = [v for v in dataclasses.astuple(cmd) if v not in (None, "")]
        self._record_event(service=cmd.kind, args=args)
        return self.runner.commands.submit(cmd).result(timeout=timeout)

    def _reply(self, res, cmd: rt.Command):
        res.success, res.message = self.call(cmd)
        return res

    def _srv_teleport(self, req, res):
        fields = cv.pose_fields(req.pose)
        if not cv.pose_finite(fields):
            res.success, res.message = False, "non-finite pose"
            return res
        return self._reply(res, rt.Teleport(req.name, fields["position_m"], fields["orientation_xyzw"]))

    # --- the solver thread ---------------------------------------------------------------------------
    def _run(self):
        try:
            self.runner.run(self._stop)
        except Exception as e:  # noqa: BLE001 - the thread must not die silently
            if rclpy.ok() and not self._stop.is_set():
                self.get_logger().fatal(f"solver thread stopped: {e!r}")
            # else: the context went away under us (SIGINT/SIGTERM): a normal end

    def shutdown(self):
        self._stop.set()
        self._thread.join(timeout=10.0)
        self.runner.close()  # after the solver thread: every published message is in the bag


class RosPublisher:
    """Frame sink: publishes a frame's messages (conversions.frame_messages) on the node's topics
    and writes the same messages to the bag, if one is recorded."""

    needs_particles = True

    def __init__(self, node: IceMeltNode, recorder=None):
        self.node = node
        self.recorder = recorder
        self._packer = cv.CloudPacker()

    def write(self, frame) -> None:
        node = self.node
        outs = cv.frame_messages(frame, node.frame_id, node.get_parameter("publish_rigid_particles").value,
                                 self._packer, clock="/clock" in node.pubs, tf="/tf" in node.pubs)
        t_ns = cv.stamp_ns(frame.time_s)
        for topic, msg in outs:
            node.publisher_for(topic).publish(msg)
            if self.recorder is not None:
                self.recorder.write(node.resolve_topic_name(topic), msg, t_ns)

    def close(self) -> None:
        if self.recorder is not None:
            self.recorder.close()


def main(argv=None) -> int:
    rclpy.init(args=argv if argv is not None else sys.argv)
    node = None
    try:
        node = IceMeltNode()
        executor = MultiThreadedExecutor(num_threads=4)
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except SystemExit as e:
        print(e, file=sys.stderr)
        return 2
    finally:
        if node is not None:
            node.shutdown()
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())

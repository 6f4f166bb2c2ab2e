"""The ice_melt_sim ROS 2 node: heat sources and parameters in, particles and ice bodies out.

The solver steps in its own thread; ROS callbacks only validate and queue commands, which the
solver thread applies between two steps, so neither stalls the other. Every topic name is relative
(namespace and remap freely); stamps are simulation time.

Run: ``ice_melt_node --ros-args -p scene:=ice_cube_in_tray`` or ``ice-melt-sim node SCENE``.
"""

from __future__ import annotations

import math
import os
import queue
import re
import sys
import threading
import time
from concurrent.futures import Future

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
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult  # noqa: E402
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup  # noqa: E402
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import PointCloud2  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402
from std_srvs.srv import SetBool, Trigger  # noqa: E402

from ice_melt_msgs.msg import HeatSource as HeatSourceMsg  # noqa: E402
from ice_melt_msgs.msg import ColliderStateArray, HeatSourceArray, IceBodyArray, MeltStats  # noqa: E402
from ice_melt_msgs.srv import LoadScene, Step, TeleportCollider  # noqa: E402

from ..scene.loader import SceneError, first_error, load_scene, load_scene_text  # noqa: E402
from . import conversions as cv  # noqa: E402
from .params import SCENE_PREFIX, scene_descriptor, scene_value  # noqa: E402

NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
WARN_PERIOD_S = 2.0


class IceMeltNode(Node):
    def __init__(self, **kw):
        super().__init__("ice_melt_sim", **kw)
        self._declare_node_parameters()
        import warp as wp

        wp.config.log_level = 40
        wp.init()
        from ..solver import Simulation

        self._Simulation = Simulation
        scene = self.get_parameter("scene").value
        device = self.get_parameter("device").value or None
        self._graph = bool(self.get_parameter("graph").value)
        try:
            self.sim = Simulation(scene, device=device, graph=self._graph)
        except (SceneError, ValueError) as e:
            raise SystemExit(f"ice_melt_sim: cannot load scene {scene!r}: {e}") from None
        self._declare_scene_parameters()
        self.recorder = None
        bag = self.get_parameter("record_bag").value
        if bag:
            from .recorder import BagRecorder, RecorderError

            try:
                self.recorder = BagRecorder(bag, log=lambda t: self.get_logger().error(t))
            except RecorderError as e:
                raise SystemExit(f"ice_melt_sim: {e}") from None
        self.rerun = None
        sinks = [x.strip() for x in self.get_parameter("rerun").value.split(",") if x.strip()]
        if sinks:
            from ..viz.rerun_log import RerunLogger

            save = next((x[5:] for x in sinks if x.startswith("save:")), None)
            bad = [x for x in sinks if not (x.startswith("save:") or x in ("spawn", "serve"))]
            if bad:
                raise SystemExit(f"ice_melt_sim: rerun sinks must be save:PATH, spawn or serve, got {bad}")
            try:
                self.rerun = RerunLogger(save=save, spawn="spawn" in sinks, serve="serve" in sinks,
                                         rate_hz=self.get_parameter("rerun_rate_hz").value,
                                         color_by=self.get_parameter("rerun_color_by").value,
                                         voxel_size_m=self.sim.scene.voxel_size_m)
            except (ValueError, OSError, RuntimeError) as e:
                raise SystemExit(f"ice_melt_sim: rerun: {e}") from None
            if self.rerun.url:
                self.get_logger().info(f"rerun: a viewer can connect to {self.rerun.url}")
        self.frame_id = self.get_parameter("frame_id").value
        self.paused = bool(self.get_parameter("paused").value)
        self._commands: queue.Queue = queue.Queue()
        self._packer = cv.CloudPacker()
        self._next_publish = 0.0
        self._source_subs: dict[str, list] = {}
        self._warned: dict[str, float] = {}
        self._collider_subs: dict[str, object] = {}
        self._wrench_pubs: dict[str, object] = {}
        self.tf_buffer = None
        try:
            self._check_tf_needs(self.sim.scene)
        except ValueError as e:
            raise SystemExit(f"ice_melt_sim: {e}") from None
        self._make_qos()
        self._make_publishers()
        self._make_services()
        self.create_subscription(Float64, "ambient_temperature", self._on_ambient, self._qos_cmd)
        self._discovery = self.create_timer(0.5, self._discover_sources,
                                            callback_group=MutuallyExclusiveCallbackGroup())
        self._sync_source_subscriptions()
        self._sync_colliders()
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="ice_melt_solver", daemon=True)
        self._thread.start()
        self.get_logger().info(f"scene {self.sim.scene.name}: {self.sim.state.n} particles on {self.sim.device}, "
                               f"{self.sim.substeps} substeps per step of {self.sim.scene.time_step_s:g} s")

    # --- parameters --------------------------------------------------------------------------
    def _declare_node_parameters(self):
        d = self.declare_parameter
        d("scene", "ice_cube_in_tray", ParameterDescriptor(description="scene file or built-in scene name", read_only=True))
        d("device", "", ParameterDescriptor(description="Warp device: cpu, cuda:0; empty: Warp's default", read_only=True))
        d("graph", True, ParameterDescriptor(description="replay each step's substeps as one captured graph (CUDA "
                                                         "graph on a GPU); false: launch kernel by kernel", read_only=True))
        d("frame_id", "world", ParameterDescriptor(description="frame of every published pose and cloud", read_only=True))
        d("publish_rate_hz", 0.0, ParameterDescriptor(description="publish rate in simulation time [Hz]; 0: every step"))
        d("publish_rigid_particles", False, ParameterDescriptor(description="include rigid particles in the cloud"))
        d("publish_clock", True, ParameterDescriptor(description="publish /clock (simulation time)", read_only=True))
        d("real_time_factor", 0.0, ParameterDescriptor(description="pace simulation time to this multiple of wall "
                                                                    "time; 0: as fast as possible"))
        d("paused", False, ParameterDescriptor(description="start paused (use the pause and step services)",
                                               read_only=True))
        d("qos_depth", 10, ParameterDescriptor(description="history depth of the particles and bodies topics",
                                               read_only=True))
        d("qos_reliability", "reliable", ParameterDescriptor(description="reliable or best_effort (particles topic)",
                                                             read_only=True))
        d("rerun", "", ParameterDescriptor(description="rerun sinks, comma-separated: save:PATH.rrd, spawn, serve; "
                                                       "empty: off", read_only=True))
        d("rerun_rate_hz", 20.0, ParameterDescriptor(description="rerun frames per second of simulation time",
                                                     read_only=True))
        d("rerun_color_by", "temperature", ParameterDescriptor(description="temperature or phase", read_only=True))
        d("record_bag", "", ParameterDescriptor(description="record every published topic and received command to "
                                                            "this new rosbag2 (MCAP) folder; empty: off", read_only=True))

    def _declare_scene_parameters(self):
        for path in self.sim.LIVE_FIELDS:
            value = self.declare_parameter(SCENE_PREFIX + path, scene_value(self.sim.scene, path),
                                           scene_descriptor(path)).value
            if value != scene_value(self.sim.scene, path):  # set by a params file or -p
                try:
                    self.sim.set_live(path, value)
                except ValueError as e:
                    raise SystemExit(f"ice_melt_sim: parameter {SCENE_PREFIX + path}: {e}") from None

    def _on_set_parameters(self, params) -> SetParametersResult:
        changes = []
        for prm in params:
            name = prm.name
            if name.startswith(SCENE_PREFIX):
                path = name[len(SCENE_PREFIX):]
                value = prm.value
                try:
                    # validate now, against the schema, without touching the running simulation
                    load_scene(self.sim.scene.model_dump(mode="json"), {path: value})
                except SceneError as e:
                    return SetParametersResult(successful=False, reason=str(e).split("\n", 1)[-1].strip())
                changes.append((path, value))
            elif name == "publish_rate_hz" and not (math.isfinite(prm.value) and prm.value >= 0):
                return SetParametersResult(successful=False, reason="publish_rate_hz must be >= 0")
            elif name == "real_time_factor" and not (math.isfinite(prm.value) and prm.value >= 0):
                return SetParametersResult(successful=False, reason="real_time_factor must be >= 0")
        for path, value in changes:
            self._record_event(parameter=SCENE_PREFIX + path, value=value)
            self._commands.put(("live", path, value, None))
        return SetParametersResult(successful=True)

    # --- interfaces --------------------------------------------------------------------------
    def _make_qos(self):
        depth = int(self.get_parameter("qos_depth").value)
        rel = self.get_parameter("qos_reliability").value
        if rel not in ("reliable", "best_effort"):
            raise SystemExit(f"ice_melt_sim: qos_reliability must be reliable or best_effort, got {rel!r}")
        self._qos_cloud = QoSProfile(depth=max(1, depth), reliability=ReliabilityPolicy.RELIABLE if rel == "reliable"
                                     else ReliabilityPolicy.BEST_EFFORT)
        self._qos_state = QoSProfile(depth=max(1, depth), reliability=ReliabilityPolicy.RELIABLE)
        self._qos_cmd = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)

    def _make_publishers(self):
        self.pub_cloud = self.create_publisher(PointCloud2, "particles", self._qos_cloud)
        self.pub_bodies = self.create_publisher(IceBodyArray, "ice_bodies", self._qos_state)
        self.pub_poses = self.create_publisher(PoseArray, "ice_body_poses", self._qos_state)
        self.pub_stats = self.create_publisher(MeltStats, "melt_stats", self._qos_state)
        self.pub_sources = self.create_publisher(HeatSourceArray, "heat_sources/state", self._qos_state)
        self.pub_colliders = self.create_publisher(ColliderStateArray, "colliders/state", self._qos_state)
        self.pub_clock = (self.create_publisher(Clock, "/clock", QoSProfile(depth=10))
                          if self.get_parameter("publish_clock").value else None)
        self.pub_tf = None
        try:
            from tf2_msgs.msg import TFMessage

            self.pub_tf = self.create_publisher(TFMessage, "/tf", QoSProfile(depth=100))
        except ImportError:
            pass  # the PyPI wheels have no tf2_msgs; a normal Jazzy install does

    def _make_services(self):
        g = ReentrantCallbackGroup()
        self.create_service(Trigger, "reset", self._srv_reset, callback_group=g)
        self.create_service(SetBool, "pause", self._srv_pause, callback_group=g)
        self.create_service(Step, "step", self._srv_step, callback_group=g)
        self.create_service(LoadScene, "load_scene", self._srv_load_scene, callback_group=g)
        self.create_service(TeleportCollider, "colliders/teleport", self._srv_teleport, callback_group=g)
        self._make_simulation_interfaces(g)

    def _make_simulation_interfaces(self, g):
        """The standard simulation_interfaces services (what tools written for Gazebo or Isaac Sim
        call), where that package is installed: every normal Jazzy install can have it; the PyPI
        wheels do not, so this path is not exercised by the tests here."""
        try:
            from simulation_interfaces.srv import GetSimulationState, ResetSimulation, StepSimulation
        except ImportError:
            return
        self.create_service(ResetSimulation, "reset_simulation",
                            lambda q, r: _sim_result(r, *self._call("reset", None, None)), callback_group=g)
        self.create_service(StepSimulation, "step_simulation",
                            lambda q, r: _sim_result(r, *self._call("step", int(q.steps), None)), callback_group=g)

        def get_state(q, r):
            from simulation_interfaces.msg import SimulationState

            r.state.state = SimulationState.PAUSED if self.paused else SimulationState.PLAYING
            return _sim_result(r, True, "")

        self.create_service(GetSimulationState, "get_simulation_state", get_state, callback_group=g)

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

    # --- heat sources ------------------------------------------------------------------------
    def _sync_source_subscriptions(self):
        for src in self.sim.heat_sources:
            self._subscribe_source(src.name)

    def _subscribe_source(self, name: str):
        if name in self._source_subs or not NAME_RE.match(name):
            return
        self._source_subs[name] = [
            self.create_subscription(PoseStamped, f"heat_sources/{name}/pose",
                                     lambda m, n=name: self._on_source_pose(n, m), self._qos_cmd),
            self.create_subscription(HeatSourceMsg, f"heat_sources/{name}/command",
                                     lambda m, n=name: self._on_source_command(n, m), self._qos_cmd),
        ]

    def _discover_sources(self):
        """A command on heat_sources/<new name>/command adds a source: find such topics. Pose
        commands for a collider the scene does not have are listened to as well, so that they are
        refused with a warning rather than silently lost."""
        prefix = self.resolve_topic_name("heat_sources") + "/"
        cprefix = self.resolve_topic_name("colliders") + "/"
        for topic, types in self.get_topic_names_and_types():
            if topic.startswith(prefix) and topic.endswith("/command") and "ice_melt_msgs/msg/HeatSource" in types:
                name = topic[len(prefix):-len("/command")]
                if "/" not in name:
                    self._subscribe_source(name)
            elif topic.startswith(cprefix) and topic.endswith("/pose") and "geometry_msgs/msg/PoseStamped" in types:
                name = topic[len(cprefix):-len("/pose")]
                if "/" not in name:
                    self._subscribe_collider(name)

    # --- colliders ----------------------------------------------------------------------------
    def _check_tf_needs(self, scene) -> None:
        """Colliders that follow a TF frame, or take commands in a frame other than ours, need
        tf2_ros (every normal Jazzy install has it; the PyPI wheels do not): refuse such a scene
        where it is missing, naming the collider and field, instead of ignoring the setting."""
        needs = [(k, c, "follow_tf_frame") for k, c in enumerate(scene.colliders) if c.follow_tf_frame]
        needs += [(k, c, "parent_frame") for k, c in enumerate(scene.colliders) if c.parent_frame != self.frame_id]
        if not needs:
            return
        try:
            import tf2_ros  # noqa: F401
        except ImportError:
            k, c, f = needs[0]
            raise ValueError(f"colliders.{k}.{f} ({c.name}): needs TF, and tf2_ros is not installed") from None
        if self.tf_buffer is None:
            import tf2_ros

            self.tf_buffer = tf2_ros.Buffer()
            self._tf_listener = tf2_ros.TransformListener(self.tf_buffer, self)

    def _sync_colliders(self):
        for name in self.sim.collider_names:
            self._subscribe_collider(name)

    def _subscribe_collider(self, name: str):
        if name in self._collider_subs or not NAME_RE.match(name):
            return
        self._collider_subs[name] = self.create_subscription(
            PoseStamped, f"colliders/{name}/pose", lambda m, n=name: self._on_collider_pose(n, m), self._qos_cmd)

    def _collider_spec(self, name: str):
        return next((c for c in self.sim.scene.colliders if c.name == name), None)

    def _on_collider_pose(self, name: str, msg: PoseStamped):
        topic = f"colliders/{name}/pose"
        self._record_in(topic, msg)
        spec = self._collider_spec(name)
        if spec is None:
            self._warn(f"rejected {topic}: unknown collider {name!r} (colliders: "
                       f"{', '.join(self.sim.collider_names) or 'none'})")
            return
        if spec.follow_tf_frame:
            self._warn(f"rejected {topic}: collider {name} follows TF frame {spec.follow_tf_frame!r}")
            return
        fields = cv.pose_fields(msg.pose)
        if not cv.pose_finite(fields):
            self._warn(f"rejected {topic}: non-finite values")
            return
        frame = msg.header.frame_id or spec.parent_frame
        if frame != spec.parent_frame:
            self._warn(f"rejected {topic}: frame {msg.header.frame_id!r} is not the collider's parent_frame "
                       f"{spec.parent_frame!r}")
            return
        st = msg.header.stamp
        stamp = cv.time_s(st) if (st.sec, st.nanosec) != (0, 0) else None  # unstamped: now
        if frame != self.frame_id:
            try:
                fields = self._to_sim_frame(frame, fields, msg.header.stamp)
            except Exception as e:  # noqa: BLE001 - tf2 raises several lookup errors
                self._warn(f"rejected {topic}: no transform {self.frame_id} <- {frame}: {e}")
                return
        self._commands.put(("collider_pose", name, (fields, stamp), None))

    def _to_sim_frame(self, frame: str, fields: dict, stamp) -> dict:
        """A pose in `frame` -> the simulation frame, through TF (tf2_ros installs only)."""
        from rclpy.time import Time

        from ..solver.colliders import compose

        tf = self.tf_buffer.lookup_transform(self.frame_id, frame, Time.from_msg(stamp))
        tr, ro = tf.transform.translation, tf.transform.rotation
        p, q = compose((tr.x, tr.y, tr.z), (ro.x, ro.y, ro.z, ro.w), fields["position_m"], fields["orientation_xyzw"])
        return {"position_m": p.tolist(), "orientation_xyzw": q.tolist()}

    def _follow_tf(self):
        """Colliders with follow_tf_frame take the latest transform of that frame each step."""
        if self.tf_buffer is None:
            return
        from rclpy.time import Time

        for c in self.sim.scene.colliders:
            if not c.follow_tf_frame:
                continue
            try:
                tf = self.tf_buffer.lookup_transform(self.frame_id, c.follow_tf_frame, Time())
            except Exception as e:  # noqa: BLE001
                self._warn(f"collider {c.name}: no transform {self.frame_id} <- {c.follow_tf_frame}: {e}")
                continue
            tr, ro = tf.transform.translation, tf.transform.rotation
            stamp = cv.time_s(tf.header.stamp)
            try:
                if self.sim.control.colliders.tracks[self.sim.collider_names.index(c.name)].commands == 0:
                    # the first pose found: go there at once (the robot is where it is)
                    self.sim.teleport_collider(c.name, (tr.x, tr.y, tr.z), (ro.x, ro.y, ro.z, ro.w))
                    continue
                self.sim.set_collider_pose(c.name, (tr.x, tr.y, tr.z), (ro.x, ro.y, ro.z, ro.w),
                                           stamp_s=stamp if stamp > 0 else None)
            except ValueError as e:
                self._warn(f"collider {c.name} (TF {c.follow_tf_frame}): {e}")

    def _frame_ok(self, frame: str, what: str) -> bool:
        if frame not in ("", self.frame_id):
            self._warn(f"rejected {what}: frame {frame!r} is not {self.frame_id!r}")
            return False
        return True

    def _record_in(self, topic: str, msg) -> None:
        if self.recorder is not None:
            self.recorder.write(self.resolve_topic_name(topic), msg, cv.stamp_ns(self.sim.time_s))

    def _record_event(self, **event) -> None:
        """Service calls and parameter changes, as JSON on <node>/commands (std_msgs/String)."""
        if self.recorder is not None:
            import json

            from std_msgs.msg import String

            event["sim_time_s"] = self.sim.time_s
            self.recorder.write(self.get_fully_qualified_name() + "/commands", String(data=json.dumps(event)),
                                cv.stamp_ns(self.sim.time_s))

    def _on_source_pose(self, name: str, msg: PoseStamped):
        self._record_in(f"heat_sources/{name}/pose", msg)
        if not self._frame_ok(msg.header.frame_id, f"heat_sources/{name}/pose"):
            return
        fields = cv.pose_fields(msg.pose)
        if not cv.pose_finite(fields):
            self._warn(f"rejected heat_sources/{name}/pose: non-finite values")
            return
        self._commands.put(("source_pose", name, fields, None))

    def _on_source_command(self, name: str, msg: HeatSourceMsg):
        self._record_in(f"heat_sources/{name}/command", msg)
        if msg.name not in ("", name):
            self._warn(f"rejected heat_sources/{name}/command: it names source {msg.name!r}")
            return
        spec = cv.source_from_msg(msg)
        spec["name"] = name
        from ..scene.schema import HeatSource

        try:
            HeatSource.model_validate(spec)
        except ValueError as e:
            self._warn(f"rejected heat_sources/{name}/command: {first_error(e)}")
            return
        self._commands.put(("source", name, spec, None))

    def _on_ambient(self, msg: Float64):
        from ..scene.schema import Ambient

        self._record_in("ambient_temperature", msg)
        try:
            Ambient.model_validate({"temperature_k": msg.data})
        except ValueError as e:
            self._warn(f"rejected ambient_temperature {msg.data!r}: {first_error(e)}")
            return
        self._commands.put(("live", "ambient.temperature_k", float(msg.data), None))

    # --- services ----------------------------------------------------------------------------
    def _call(self, kind, *args, timeout=600.0):
        self._record_event(service=kind, args=[a for a in args if a is not None])
        fut: Future = Future()
        self._commands.put((kind, *args, fut))
        return fut.result(timeout=timeout)

    def _srv_reset(self, req, res):
        res.success, res.message = self._call("reset", None, None)
        return res

    def _srv_pause(self, req, res):
        res.success, res.message = self._call("pause", bool(req.data), None)
        return res

    def _srv_step(self, req, res):
        res.success, res.message = self._call("step", int(req.steps), None)
        return res

    def _srv_teleport(self, req, res):
        fields = cv.pose_fields(req.pose)
        if not cv.pose_finite(fields):
            res.success, res.message = False, "non-finite pose"
            return res
        res.success, res.message = self._call("collider_teleport", req.name, fields)
        return res

    def _srv_load_scene(self, req, res):
        res.success, res.message = self._call("load_scene", req.scene_path, req.scene_yaml)
        return res

    # --- the solver thread -------------------------------------------------------------------
    def _run(self):
        try:
            self._loop()
        except Exception as e:  # noqa: BLE001 - the thread must not die silently
            if rclpy.ok() and not self._stop.is_set():
                self.get_logger().fatal(f"solver thread stopped: {e!r}")
            # else: the context went away under us (SIGINT/SIGTERM): a normal end

    def _loop(self):
        wall0, sim0 = time.perf_counter(), self.sim.time_s
        self._publish()
        while not self._stop.is_set():
            stepped = self._apply_commands()
            if self.paused:
                if not stepped:
                    time.sleep(0.005)
                wall0, sim0 = time.perf_counter(), self.sim.time_s
                continue
            self._step_once()
            rtf = self.get_parameter("real_time_factor").value
            if rtf > 0:
                ahead = (self.sim.time_s - sim0) / rtf - (time.perf_counter() - wall0)
                if ahead > 0:
                    self._stop.wait(ahead)

    def _step_once(self):
        self._follow_tf()
        self.sim.step()
        for w in self.sim.warnings:
            self.get_logger().warning(w)
        self.sim.warnings.clear()
        rate = self.get_parameter("publish_rate_hz").value
        if rate <= 0 or self.sim.time_s + 1e-9 >= self._next_publish:
            self._publish()
            if rate > 0:
                self._next_publish = self.sim.time_s + 1.0 / rate

    def _apply_commands(self) -> bool:
        """Apply queued commands between steps. Returns whether a step service ran steps."""
        stepped = False
        while True:
            try:
                kind, a, b, fut = self._commands.get_nowait()
            except queue.Empty:
                return stepped
            result = (True, "")
            try:
                if kind == "live":
                    self.sim.set_live(a, b)
                elif kind == "source_pose":
                    if a in {s.name for s in self.sim.heat_sources}:
                        self.sim.set_heat_source(a, **b)
                    else:
                        self._warn(f"rejected heat_sources/{a}/pose: no such source")
                elif kind == "source":
                    if a in {s.name for s in self.sim.heat_sources}:
                        self.sim.set_heat_source(a, **{k: v for k, v in b.items() if k not in ("name", "pose")},
                                                 **b["pose"])
                    else:
                        self.sim.add_heat_source(b)
                elif kind == "collider_teleport":
                    self.sim.teleport_collider(a, b["position_m"], b["orientation_xyzw"])
                    result = (True, f"collider {a} at {b['position_m']}")
                elif kind == "collider_pose":
                    fields, stamp = b
                    self.sim.set_collider_pose(a, fields["position_m"], fields["orientation_xyzw"], stamp_s=stamp)
                elif kind == "pause":
                    self.paused = a
                    result = (True, "paused" if a else "running")
                elif kind == "step":
                    if not self.paused:
                        result = (False, "step works only while paused (call pause with data: true)")
                    elif a <= 0 or a > 1_000_000:
                        result = (False, f"steps must be in 1..1000000, got {a}")
                    else:
                        for _ in range(a):
                            self._step_once()
                        stepped = True
                        result = (True, f"stepped {a}; t = {self.sim.time_s:.6f} s")
                elif kind == "reset":
                    self.sim.reset()
                    self._next_publish = 0.0
                    self._publish()
                    result = (True, "reset to the scene's initial state")
                elif kind == "load_scene":
                    result = self._load_scene(a, b)
            except (ValueError, KeyError) as e:
                result = (False, str(e))
                self._warn(f"rejected {kind}: {e}")
            if fut is not None:
                fut.set_result(result)

    def _load_scene(self, path: str, text: str):
        if bool(path) == bool(text):
            return False, "give exactly one of scene_path and scene_yaml"
        try:
            scene, base = load_scene(path) if path else load_scene_text(text)
            self._check_tf_needs(scene)
            sim = self._Simulation(scene, device=str(self.sim.device), base_dir=base, graph=self._graph)
        except (SceneError, ValueError) as e:
            return False, f"scene refused, the running one goes on: {e}"
        self.sim = sim
        self._next_publish = 0.0
        self._sync_source_subscriptions()
        self._sync_colliders()
        self._publish()
        return True, f"loaded {scene.name}: {sim.state.n} particles"

    def _publish(self):
        outs = cv.frame_outputs(self.sim, self.frame_id, self.get_parameter("publish_rigid_particles").value,
                                self._packer, clock=self.pub_clock is not None, tf=self.pub_tf is not None)
        pubs = {"particles": self.pub_cloud, "ice_bodies": self.pub_bodies, "ice_body_poses": self.pub_poses,
                "melt_stats": self.pub_stats, "heat_sources/state": self.pub_sources, "/clock": self.pub_clock,
                "/tf": self.pub_tf, "colliders/state": self.pub_colliders}
        t_ns = cv.stamp_ns(self.sim.time_s)
        for topic, msg in outs:
            pub = pubs.get(topic)
            if pub is None:  # colliders/<name>/wrench, made on first use (scenes change colliders)
                pub = self._wrench_pubs.get(topic)
                if pub is None:
                    pub = self._wrench_pubs[topic] = self.create_publisher(WrenchStamped, topic, self._qos_state)
            pub.publish(msg)
            if self.recorder is not None:
                self.recorder.write(self.resolve_topic_name(topic), msg, t_ns)
        if self.rerun is not None:
            self.rerun.log_simulation(self.sim)

    def shutdown(self):
        self._stop.set()
        self._thread.join(timeout=10.0)
        if self.recorder is not None:
            self.recorder.close()  # after the solver thread: every published message is in the bag
        if self.rerun is not None:
            self.rerun.close()


def _sim_result(res, ok: bool, message: str):
    """Fill a simulation_interfaces response: a Result field (result, error_message) in current
    releases, success/status_message in early ones."""
    if hasattr(res, "result"):
        from simulation_interfaces.msg import Result

        res.result.result = Result.OK if ok else Result.OPERATION_FAILED
        res.result.error_message = "" if ok else message
    else:
        res.success, res.status_message = ok, message
    return res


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

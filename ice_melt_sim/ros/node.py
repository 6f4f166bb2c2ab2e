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
from pathlib import Path

from .transport import configure_transport

configure_transport()  # before rclpy is imported

import rclpy  # noqa: E402
from rcl_interfaces.msg import SetParametersResult  # noqa: E402
from rclpy.callback_groups import ReentrantCallbackGroup  # noqa: E402
import rclpy.task  # noqa: E402
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from std_msgs.msg import String  # noqa: E402
from std_srvs.srv import SetBool, Trigger  # noqa: E402

from ice_melt_msgs.srv import LoadScene, Step, TeleportCollider  # noqa: E402

from .. import runtime as rt  # noqa: E402
from ..scene.loader import SceneError  # noqa: E402
from ..solver.model import live_value  # noqa: E402
from . import conversions as cv  # noqa: E402
from .inputs import CommandInputs  # noqa: E402
from .publisher import RosPublisher  # noqa: E402
from .params import (NON_NEGATIVE, SCENE_PREFIX, declare_node_parameters, node_limits, scene_descriptor,  # noqa: E402
                     usage, wants_help)
from .sim_interfaces import make_simulation_interfaces  # noqa: E402
from .tf import TfBridge  # noqa: E402

WARN_PERIOD_S = 2.0


class IceMeltNode(Node):
    def __init__(self, **kw):
        super().__init__("ice_melt_sim", **kw)
        declare_node_parameters(self)
        prm = self._param
        self._syncing = False  # set while the node itself reports a live value in use (_sync_parameter)
        from ..solver.warp_init import init_warp

        init_warp()
        from ..solver import Simulation

        self.frame_id = prm("frame_id")
        self._warned: dict[str, float] = {}
        self.tf = TfBridge(self, self.frame_id, self.warn)
        try:
            limits = node_limits(self)
        except ValueError as e:
            raise SystemExit(f"ice_melt_sim: {e}") from None
        try:
            overrides = [o for o in prm("scene_overrides") if o.strip()]
            if prm("fast"):
                from ..scene.fast import fast_overrides

                overrides = fast_overrides() + overrides
            if prm("paper_scale"):
                from ..scene.paper_scale import paper_overrides

                overrides = paper_overrides(Path(prm("scene")).stem) + overrides
            sim = Simulation(prm("scene"), overrides=overrides,
                             device=prm("device") or None, graph=bool(prm("graph")), max_particles=limits.max_particles)
            self.tf.check_scene(sim.scene)
        except (SceneError, ValueError) as e:
            raise SystemExit(f"ice_melt_sim: cannot load scene {prm('scene')!r}: {e}") from None
        self._declare_scene_parameters(sim)
        self._make_qos()
        self.publisher = RosPublisher(self, self._qos_cloud, self._qos_state, self._make_recorder())
        sinks = [self.publisher]
        if prm("rerun"):
            sinks.append(self._make_rerun(sim))
        self.runner = rt.Runner(sim, sinks, publish_rate_hz=prm("publish_rate_hz"),
                                real_time_factor=prm("real_time_factor"), paused=bool(prm("paused")),
                                before_step=[lambda: self.tf.follow(self.runner.sim)], warn=self.warn,
                                check_scene=self.tf.check_scene, graph=bool(prm("graph")), limits=limits,
                                scene_paths=[p or os.getcwd() for p in prm("scene_paths")])
        self.runner.live_listeners.append(self._sync_parameter)
        g = ReentrantCallbackGroup()
        self._service(Trigger, "reset", lambda q: rt.Reset(), g)
        self._service(SetBool, "pause", lambda q: rt.Pause(bool(q.data)), g)
        self._service(Step, "step", lambda q: self.step_command(q.steps), g)
        self._service(LoadScene, "load_scene", lambda q: rt.LoadScene(q.scene_path, q.scene_yaml), g)
        self.create_service(TeleportCollider, "colliders/teleport", self._srv_teleport, callback_group=g)
        make_simulation_interfaces(self, g)
        self.inputs = CommandInputs(self, self._qos_cmd)
        self.inputs.subscribe_scene(sim)
        self.runner.scene_listeners.append(self.inputs.subscribe_scene)
        self.runner.scene_listeners.append(self.publisher.publish_static)
        self.publisher.publish_static(sim)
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
    def _param(self, name: str):
        return self.get_parameter(name).value

    def _declare_scene_parameters(self, sim):
        for path in sim.LIVE_FIELDS:
            value = self.declare_parameter(SCENE_PREFIX + path, live_value(sim.scene, path),
                                           scene_descriptor(path)).value
            if value != live_value(sim.scene, path):  # set by a params file or -p
                try:
                    sim.set_live(path, value)
                except SceneError as e:
                    raise SystemExit(f"ice_melt_sim: parameter {SCENE_PREFIX + path}: {e.reason}") from None

    def _make_recorder(self):
        prm = self._param
        bag = prm("record_bag")
        if not bag:
            return None
        from .recorder import BagRecorder, RecorderError

        try:
            return BagRecorder(bag, log=lambda t: self.get_logger().error(t),
                               topics=[t for t in prm("record_topics") if t.strip()] or ["*"],
                               compression=prm("record_compression"))
        except RecorderError as e:
            raise SystemExit(f"ice_melt_sim: {e}") from None

    def _make_rerun(self, sim):
        from ..viz.rerun_log import RerunLogger

        prm = self._param
        try:
            logger = RerunLogger.from_spec(prm("rerun"), rate_hz=prm("rerun_rate_hz"), color_by=prm("rerun_color_by"),
                                           voxel_size_m=sim.scene.voxel_size_m, bind=prm("rerun_bind"),
                                           surfaces=prm("rerun_surfaces"))
        except (ValueError, OSError, RuntimeError) as e:
            raise SystemExit(f"ice_melt_sim: rerun: {e}") from None
        if logger.url:
            self.get_logger().info(f"rerun: a viewer can connect to {logger.url}")
        return logger

    def _make_qos(self):
        depth = max(1, int(self._param("qos_depth")))
        rel = self._param("qos_reliability")
        if rel not in ("reliable", "best_effort"):
            raise SystemExit(f"ice_melt_sim: qos_reliability must be reliable or best_effort, got {rel!r}")
        self._qos_cloud = QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE if rel == "reliable"
                                     else ReliabilityPolicy.BEST_EFFORT)
        self._qos_state = QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE)
        self._qos_cmd = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)

    # --- parameters ----------------------------------------------------------------------------
    def _sync_parameter(self, path: str, value) -> None:
        """A live value now in use (a topic, a loaded scene): the parameter says so too."""
        from rclpy.parameter import Parameter

        name = SCENE_PREFIX + path
        if self.has_parameter(name) and self.get_parameter(name).value != value:
            self._syncing = True
            try:
                self.set_parameters([Parameter(name, value=value)])
            finally:
                self._syncing = False

    def _on_set_parameters(self, params) -> SetParametersResult:
        if self._syncing:  # the node reporting a value in use: nothing to apply
            return SetParametersResult(successful=True)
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
    def warn(self, text: str) -> None:
        """A warning, at most once per WARN_PERIOD_S for each kind of message (the text with its
        numbers blanked): a flood of one bad command is one line, different problems each get one."""
        key = re.sub(r"[-+0-9.eE]+", "#", text)[:120]
        now = time.monotonic()
        last = self._warned.get(key)
        if last is not None and now - last < WARN_PERIOD_S:
            return
        self._warned[key] = now
        self.get_logger().warning(text)

    def record_in(self, topic: str, msg) -> None:
        rec = self.publisher.recorder
        if rec is not None:
            rec.write(self.resolve_topic_name(topic), msg, cv.stamp_ns(self.sim.time_s))

    def _record_event(self, **event) -> None:
        """Service calls and parameter changes, as JSON on <node>/commands (std_msgs/String)."""
        rec = self.publisher.recorder
        if rec is not None:
            event["sim_time_s"] = self.sim.time_s
            rec.write(self.get_fully_qualified_name() + "/commands", String(data=json.dumps(event, default=list)),
                      cv.stamp_ns(self.sim.time_s))

    # --- services ----------------------------------------------------------------------------------
    def step_command(self, steps) -> rt.Step:
        """A step request that the loop cancels after service_timeout_s (saying how far it got)."""
        return rt.Step(int(steps), timeout_s=self.runner.limits.service_timeout_s)

    def call(self, cmd: rt.Command) -> rclpy.task.Future:
        """Queue a command for the step loop; an rclpy Future (awaitable in a service callback, so
        the executor thread never blocks) resolves to its Result, or to a refusal after
        service_timeout_s (+10 s for a step request, which the loop itself ends by then)."""
        # the request as the client made it (the node's own time bound is not part of it)
        args = [getattr(cmd, f.name) for f in dataclasses.fields(cmd) if f.name != "timeout_s"]
        args = [v for v in args if v not in (None, "")]
        self._record_event(service=cmd.kind, args=args)
        out = rclpy.task.Future()
        lock = threading.Lock()
        timeout = self.runner.limits.service_timeout_s + (10.0 if isinstance(cmd, rt.Step) else 0.0)

        def finish(result):
            with lock:
                if out.done():
                    return
                out.set_result(result)
            if self.executor is not None:
                self.executor.wake()  # the result comes from the solver thread

        def on_timeout():
            finish(rt.Result(False, f"{cmd.kind}: no answer within {timeout:g} s (service_timeout_s); it may "
                                    "still take effect"))

        out.timer = self.create_timer(timeout, on_timeout)
        self.runner.commands.submit(cmd).add_done_callback(lambda f: finish(f.result()))
        return out

    async def request(self, cmd: rt.Command) -> rt.Result:
        """Await a command's Result in a service callback (see call)."""
        fut = self.call(cmd)
        try:
            return await fut
        finally:
            self.destroy_timer(fut.timer)  # (here, in the executor's thread)

    async def _reply(self, res, cmd: rt.Command):
        res.success, res.message = await self.request(cmd)
        return res

    def _service(self, srv_type, name: str, command, group):
        """A service answering with the Result of command(request) (success, message)."""
        async def callback(req, res):  # a coroutine function: the executor awaits it, never blocks
            return await self._reply(res, command(req))
        self.create_service(srv_type, name, callback, callback_group=group)

    async def _srv_teleport(self, req, res):
        fields = cv.pose_fields(req.pose)
        if not cv.pose_finite(fields):
            res.success, res.message = False, "non-finite pose"
            return res
        return await self._reply(res, rt.Teleport(req.name, fields["position_m"], fields["orientation_xyzw"]))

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


def main(argv=None) -> int:
    # The solver thread and the executor share the GIL. Python hands it over every 5 ms by default,
    # so under a flood of messages each of the solver thread's many GIL re-acquisitions in a step
    # can wait that long (measured: 27 -> 5 steps/s under 500 messages/s); at 0.5 ms it keeps 96 %
    # (bench/bench_flood.py).
    sys.setswitchinterval(0.0005)
    argv = list(argv if argv is not None else sys.argv)
    if wants_help(argv):
        print(usage())
        return 0
    try:
        rclpy.init(args=argv)
    except Exception as e:  # noqa: BLE001 - rcl's argument errors: say what is wrong, not a traceback
        print(f"ice_melt_node: {e}\n\n{usage()}", file=sys.stderr)
        return 2
    node = None
    try:
        node = IceMeltNode()
        # one thread: every callback is quick or awaits (services), and a multi-threaded executor's
        # hand-offs between its threads cost the solver thread the GIL (bench_flood: 0.18 -> 0.96)
        executor = SingleThreadedExecutor()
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
            try:
                node.destroy_node()
            except Exception:  # noqa: BLE001 - the context may already be gone after a signal
                pass
        try:
            if rclpy.ok():
                rclpy.shutdown()
        except Exception:  # noqa: BLE001 - (an RCLError when a signal shut it down meanwhile)
            pass
    return 0


if __name__ == "__main__":
    sys.exit(main())

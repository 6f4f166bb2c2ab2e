"""The ROS 2 simulation interfaces standard (simulation_interfaces 1.5, the Jazzy release): what
tools written for Gazebo, Isaac Sim or O3DE call to drive a simulator.

Provided (and announced by GetSimulatorFeatures): ResetSimulation (whole scene), StepSimulation
and the SimulateSteps action (while paused; feedback and cancel), GetSimulationState and
SetSimulationState (playing, paused, stopped = reset and paused), GetEntities / GetEntityState /
GetEntitiesStates for ice bodies, colliders and heat sources, SetEntityState for colliders (a
teleport) and heat sources (their pose), SpawnEntity / DeleteEntity / GetSpawnables for heat
sources (at any time), and for scene objects (ice, water, rigid: any primitive or mesh of the
scene schema) and colliders while the simulation is stopped (SetSimulationState STOPPED): those
rebuild the scene, which starts again at t = 0, so they are refused while it runs rather than
silently losing its state. A built-in scene can be spawned (while stopped) to replace the world.

Entities are named as their TF frames: ``ice_body_<id>``, ``collider_<name>``,
``heat_source_<name>``, ``object_<name>`` (a scene object's definition, at its scene pose; the ice
it becomes moves as ice_body_<id>); states are in the node's frame_id, stamped with simulation
time.
"""

from __future__ import annotations

import copy
import functools
import re

import numpy as np

from .. import runtime as rt
from ..solver.frame import Frame
from . import conversions as cv

SPAWN_FORMATS = ["ice_melt_sim/heat_source_yaml", "ice_melt_sim/object_yaml", "ice_melt_sim/collider_yaml"]
DEFAULT_SOURCE_URI = "ice_melt_sim://heat_sources/default"
URI = "ice_melt_sim://"


@functools.lru_cache(maxsize=1)
def builtin_spawnables() -> dict[str, tuple[str, dict | None]]:
    """uri -> (kind, scene-schema fields): the default heat source, every object and collider of
    every built-in scene, and the built-in scenes themselves (kind "scene", fields None). Read
    once (the built-in scene files do not change while the node runs); callers copy the fields."""
    from ..scene.loader import builtin_scenes, load_scene

    out = {DEFAULT_SOURCE_URI: ("heat_source", {})}
    for name in builtin_scenes():
        try:
            scene, _ = load_scene(name)
        except Exception:  # noqa: BLE001 - a broken built-in is not offered
            continue
        out[f"{URI}scenes/{name}"] = ("scene", None)
        for o in scene.objects:
            out[f"{URI}objects/{name}/{o.name}"] = ("object", o.model_dump(mode="json"))
        for c in scene.colliders:
            out[f"{URI}colliders/{name}/{c.name}"] = ("collider", c.model_dump(mode="json"))
    return out


def make_simulation_interfaces(node, group) -> bool:
    """Create the services and the action on `node` (an IceMeltNode); False where the
    simulation_interfaces package is not installed (scripts/build_msgs.sh builds it here)."""
    try:
        import simulation_interfaces.srv as srv  # noqa: F401
    except ImportError:
        return False
    SimInterfaces(node, group)
    return True


def _result(ok: bool, message: str = "", code: int | None = None):
    from simulation_interfaces.msg import Result

    r = Result()
    r.result = code if code is not None else (Result.RESULT_OK if ok else Result.RESULT_OPERATION_FAILED)
    r.error_message = "" if ok and code is None else message
    return r


class SimInterfaces:
    def __init__(self, node, group):
        import simulation_interfaces.srv as S
        from rclpy.action import ActionServer, CancelResponse
        from simulation_interfaces.action import SimulateSteps

        self.node = node
        self.stopped = False  # STATE_STOPPED: reset and paused, until played or stepped
        svc = lambda typ, name, cb: node.create_service(typ, name, cb, callback_group=group)  # noqa: E731
        svc(S.GetSimulatorFeatures, "get_simulator_features", self.get_features)
        svc(S.ResetSimulation, "reset_simulation", self.reset)
        svc(S.StepSimulation, "step_simulation", self.step)
        svc(S.GetSimulationState, "get_simulation_state", self.get_state)
        svc(S.SetSimulationState, "set_simulation_state", self.set_state)
        svc(S.GetEntities, "get_entities", self.get_entities)
        svc(S.GetEntityState, "get_entity_state", self.get_entity_state)
        svc(S.GetEntitiesStates, "get_entities_states", self.get_entities_states)
        svc(S.SetEntityState, "set_entity_state", self.set_entity_state)
        svc(S.SpawnEntity, "spawn_entity", self.spawn)
        svc(S.DeleteEntity, "delete_entity", self.delete)
        svc(S.GetSpawnables, "get_spawnables", self.get_spawnables)
        self.action = ActionServer(node, SimulateSteps, "simulate_steps", execute_callback=self.simulate_steps,
                                   cancel_callback=lambda goal: CancelResponse.ACCEPT, callback_group=group)

    # --- simulation ---------------------------------------------------------------------------
    async def get_features(self, req, res):
        from simulation_interfaces.msg import SimulatorFeatures as F

        res.features.features = [F.SIMULATION_RESET, F.SIMULATION_STATE_GETTING, F.SIMULATION_STATE_SETTING,
                                 F.SIMULATION_STATE_PAUSE, F.STEP_SIMULATION_SINGLE, F.STEP_SIMULATION_MULTIPLE,
                                 F.STEP_SIMULATION_ACTION, F.ENTITY_STATE_GETTING, F.ENTITY_STATE_SETTING,
                                 F.SPAWNING, F.SPAWNING_RESOURCE_STRING, F.DELETING, F.SPAWNABLES]
        res.features.spawn_formats = SPAWN_FORMATS
        res.features.custom_info = ("ice_melt_sim: entities are ice_body_<id>, collider_<name>, heat_source_<name>, "
                                    "object_<name>; resource_string: YAML of the scene schema's HeatSource fields, or "
                                    "{object: {...}} / {collider: {...}}; objects, colliders and scenes are spawned and "
                                    "deleted while stopped (the scene restarts at t = 0), heat sources at any time; "
                                    "ResetSimulation resets everything (SCOPE_DEFAULT / SCOPE_ALL)")
        return res

    async def reset(self, req, res):
        from simulation_interfaces.msg import Result
        from simulation_interfaces.srv import ResetSimulation as R

        if req.scope not in (R.Request.SCOPE_DEFAULT, R.Request.SCOPE_ALL):
            res.result = _result(False, f"scope {req.scope}: only a full reset (SCOPE_DEFAULT or SCOPE_ALL)",
                                 Result.RESULT_FEATURE_UNSUPPORTED)
            return res
        r = await self.node.request(rt.Reset())
        res.result = _result(r.ok, r.message)
        return res

    async def step(self, req, res):
        from simulation_interfaces.msg import Result

        if not self.node.runner.paused:
            res.result = _result(False, "step_simulation works only while paused", Result.RESULT_OPERATION_FAILED)
            return res
        r = await self.node.request(self.node.step_command(req.steps))
        self.stopped = self.stopped and not r.ok
        res.result = _result(r.ok, r.message)
        return res

    def _state(self) -> int:
        from simulation_interfaces.msg import SimulationState as St

        if self.stopped:
            return St.STATE_STOPPED
        return St.STATE_PAUSED if self.node.runner.paused else St.STATE_PLAYING

    async def get_state(self, req, res):
        res.state.state = self._state()
        res.result = _result(True)
        return res

    async def set_state(self, req, res):
        from simulation_interfaces.msg import Result
        from simulation_interfaces.msg import SimulationState as St
        from simulation_interfaces.srv import SetSimulationState as SS

        target, now = req.state.state, self._state()
        if target == now:
            res.result = _result(True, "already in the target state", SS.Response.ALREADY_IN_TARGET_STATE)
            return res
        if target == St.STATE_PLAYING:
            r = await self.node.request(rt.Pause(False))
            self.stopped = False
        elif target == St.STATE_PAUSED:
            if now == St.STATE_STOPPED:
                res.result = _result(False, "pausing a stopped simulation: play it or step it",
                                     SS.Response.INCORRECT_TRANSITION)
                return res
            r = await self.node.request(rt.Pause(True))
        elif target == St.STATE_STOPPED:
            r = await self.node.request(rt.Pause(True))
            if r.ok:
                r = await self.node.request(rt.Reset())
            self.stopped = r.ok
        else:
            res.result = _result(False, f"state {target} is not one this simulator takes (playing, paused, stopped)",
                                 Result.RESULT_FEATURE_UNSUPPORTED)
            return res
        res.result = _result(r.ok, r.message, None if r.ok else SS.Response.STATE_TRANSITION_ERROR)
        return res

    async def simulate_steps(self, goal):
        from simulation_interfaces.action import SimulateSteps

        steps = int(goal.request.steps)
        result = SimulateSteps.Result()
        if not self.node.runner.paused:
            goal.abort()
            result.result = _result(False, "simulate_steps works only while paused")
            return result
        runner = self.node.runner
        fut = self.node.call(self.node.step_command(steps))
        feedback = SimulateSteps.Feedback()

        def report():
            req = runner.step_request
            done = req.done if req is not None else (steps if fut.done() else 0)
            if goal.is_cancel_requested and req is not None:
                runner.commands.put(rt.CancelSteps("cancelled by the action's client"))
            feedback.completed_steps, feedback.remaining_steps = done, max(0, steps - done)
            goal.publish_feedback(feedback)

        timer = self.node.create_timer(0.1, report)
        try:
            r = await fut
        finally:
            self.node.destroy_timer(timer)
            self.node.destroy_timer(fut.timer)
        self.stopped = self.stopped and not r.ok
        result.result = _result(r.ok, r.message)
        if r.ok:
            goal.succeed()
        elif goal.is_cancel_requested:
            goal.canceled()
        else:
            goal.abort()
        return result

    # --- entities -----------------------------------------------------------------------------
    def _entities(self, frame: Frame) -> dict:
        """name -> (pose position, orientation, linear velocity, angular velocity)"""
        out = {}
        for b in frame.bodies:
            out[f"ice_body_{b.id}"] = (b.center_of_mass_m, b.orientation_xyzw, b.linear_velocity_m_s,
                                       b.angular_velocity_rad_s)
        for c in frame.colliders:
            out[cv.collider_frame(c.name)] = (c.position_m, c.orientation_xyzw, c.linear_velocity_m_s,
                                              c.angular_velocity_rad_s)
        zero = np.zeros(3)
        for s in frame.heat_sources:
            out[f"heat_source_{s.name}"] = (s.pose.position_m, s.pose.orientation_xyzw, zero, zero)
        for o in self.node.sim.scene.objects:
            out[f"object_{o.name}"] = (o.pose.position_m, o.pose.orientation_xyzw, zero, zero)
        return out

    def _frame(self) -> Frame:
        # the last frame the node published: never a step half done (the solver thread owns the sim)
        frame = self.node.runner.last_frame
        return frame if frame is not None else self.node.sim.frame(particles=False)

    def _filtered(self, filters, names):
        from simulation_interfaces.msg import Result

        if filters.categories or filters.tags.tags or filters.bounds.type or filters.bounds.points:
            return None, _result(False, "only the name filter is supported", Result.RESULT_FEATURE_UNSUPPORTED)
        try:
            rx = re.compile(filters.filter) if filters.filter else None
        except re.error as e:
            return None, _result(False, f"filter: {e}", Result.RESULT_OPERATION_FAILED)
        return [n for n in names if rx is None or rx.search(n)], _result(True)

    def _state_msg(self, frame: Frame, entry):
        from simulation_interfaces.msg import EntityState

        p, q, v, w = entry
        st = EntityState(header=cv.header(frame.time_s, self.node.frame_id), pose=cv._pose(p, q))
        st.twist.linear, st.twist.angular = cv._vec(v), cv._vec(w)
        return st

    async def get_entities(self, req, res):
        names, res.result = self._filtered(req.filters, sorted(self._entities(self._frame())))
        res.entities = names or []
        return res

    async def get_entities_states(self, req, res):
        frame = self._frame()
        ents = self._entities(frame)
        names, res.result = self._filtered(req.filters, sorted(ents))
        res.entities = names or []
        res.states = [self._state_msg(frame, ents[n]) for n in res.entities]
        return res

    async def get_entity_state(self, req, res):
        from simulation_interfaces.msg import Result

        frame = self._frame()
        entry = self._entities(frame).get(req.entity)
        if entry is None:
            res.result = _result(False, f"no entity {req.entity!r}", Result.RESULT_NOT_FOUND)
            return res
        res.state = self._state_msg(frame, entry)
        res.result = _result(True)
        return res

    async def set_entity_state(self, req, res):
        from simulation_interfaces.msg import Result
        from simulation_interfaces.srv import SetEntityState as SE

        fields, why = self._pose(req.state.header.frame_id, req.state.pose)
        if why:
            res.result = _result(False, why, SE.Response.INVALID_POSE)
            return res
        name = req.entity
        sim = self.node.sim
        if name.startswith("collider_") and name[len("collider_"):] in sim.collider_names:
            cmd = rt.Teleport(name[len("collider_"):], fields["position_m"], fields["orientation_xyzw"])
        elif name.startswith("heat_source_") and name[len("heat_source_"):] in {s.name for s in sim.heat_sources}:
            cmd = rt.SetSourcePose(name[len("heat_source_"):], fields["position_m"], fields["orientation_xyzw"])
        elif name.startswith("ice_body_"):
            res.result = _result(False, "ice bodies move by the physics; their state cannot be set",
                                 Result.RESULT_OPERATION_FAILED)
            return res
        else:
            res.result = _result(False, f"no entity {name!r}", Result.RESULT_NOT_FOUND)
            return res
        r = await self.node.request(cmd)
        res.result = _result(r.ok, r.message, None if r.ok else SE.Response.INVALID_POSE)
        return res

    def _pose(self, frame_id: str, pose) -> tuple[dict, str]:
        """(pose fields, why it is refused or ""): finite, a unit quaternion, in the node's frame."""
        from ..scene.loader import first_error
        from ..scene.schema import Pose

        fields = cv.pose_fields(pose)
        if not cv.pose_finite(fields):
            return fields, "non-finite pose"
        if frame_id not in ("", self.node.frame_id):
            return fields, f"frame {frame_id!r} is not {self.node.frame_id!r}"
        try:
            Pose.model_validate(fields)
        except ValueError as e:
            return fields, first_error(e)
        return fields, ""

    # --- spawning -----------------------------------------------------------------------------
    async def get_spawnables(self, req, res):
        from simulation_interfaces.msg import Spawnable

        out = []
        for uri, (kind, fields) in builtin_spawnables().items():
            if kind == "heat_source":
                desc = "a heat source with the scene schema's defaults (a 5 cm disc at 800 K facing its +z), at initial_pose"
            elif kind == "scene":
                desc = "a built-in scene: replaces the world (while stopped)"
            else:
                desc = f"a {kind}: {fields.get('material', '')} {fields['shape']['type']} (while stopped)".replace("  ", " ")
            out.append(Spawnable(uri=uri, description=desc))
        res.spawnables = out
        res.result = _result(True)
        return res

    def _resource(self, req):
        """(kind, fields) of the request: a built-in uri, or resource_string YAML; or raises
        (code, message)."""
        from simulation_interfaces.srv import SpawnEntity as SP

        from ..scene.loader import SceneError, parse_yaml

        if req.uri:
            found = builtin_spawnables().get(req.uri)
            if found is None:
                raise _Refusal(SP.Response.UNSUPPORTED_FORMAT, f"uri {req.uri!r}: not a spawnable here (GetSpawnables), "
                               f"or give resource_string in one of {', '.join(SPAWN_FORMATS)}")
            kind, fields = found
            return kind, copy.deepcopy(fields or {})
        if not req.resource_string:
            raise _Refusal(SP.Response.NO_RESOURCE, "give uri or resource_string")
        try:
            spec = parse_yaml(req.resource_string, "resource_string")
        except SceneError as e:
            raise _Refusal(SP.Response.RESOURCE_PARSE_ERROR, str(e)) from None
        if not isinstance(spec, dict):
            raise _Refusal(SP.Response.RESOURCE_PARSE_ERROR, "resource_string: a YAML mapping")
        for kind in ("object", "collider", "heat_source"):
            if set(spec) == {kind}:
                if not isinstance(spec[kind], dict):
                    raise _Refusal(SP.Response.RESOURCE_PARSE_ERROR, f"resource_string: {kind}: a mapping of its fields")
                return kind, dict(spec[kind])
        return "heat_source", spec

    async def spawn(self, req, res):
        import yaml
        from simulation_interfaces.msg import Result
        from simulation_interfaces.srv import SpawnEntity as SP

        from ..scene.loader import first_error

        try:
            kind, spec = self._resource(req)
        except _Refusal as r:
            res.result = _result(False, r.message, r.code)
            return res
        if kind != "heat_source" and not self.stopped:
            res.result = _result(False, f"a {kind} is spawned while stopped (SetSimulationState STOPPED): it rebuilds "
                                 "the scene from t = 0", Result.RESULT_INCORRECT_STATE)
            return res
        if kind == "scene":
            r = await self.node.request(rt.LoadScene(path=req.uri[len(URI) + len("scenes/"):]))
            res.result = _result(r.ok, r.message)
            res.entity_name = ""
            return res
        sc = self.node.sim.scene
        taken = ({o.name for o in sc.objects} | {c.name for c in sc.colliders} | {e.name for e in sc.emitters}
                 | {s.name for s in self.node.sim.heat_sources})
        name = req.name or str(spec.get("name", ""))
        if (not name or name in taken) and req.allow_renaming:
            base = name or kind
            name = next(f"{base}_{k}" for k in range(1, 10_000) if f"{base}_{k}" not in taken)
        if not name:
            res.result = _result(False, "no name given (and allow_renaming is false)", SP.Response.NAME_INVALID)
            return res
        if name in taken:
            res.result = _result(False, f"the scene has a {name!r} already", SP.Response.NAME_NOT_UNIQUE)
            return res
        fields, why = self._pose(req.initial_pose.header.frame_id, req.initial_pose.pose)
        if why:
            res.result = _result(False, f"initial_pose: {why}", SP.Response.INVALID_POSE)
            return res
        if "pose" not in spec or any(fields["position_m"]) or fields["orientation_xyzw"] != [0.0, 0.0, 0.0, 1.0]:
            spec["pose"] = fields
        spec["name"] = name
        spec = yaml.safe_load(yaml.safe_dump(spec))  # plain data
        if kind == "heat_source":
            from ..scene.schema import HeatSource

            try:
                HeatSource.model_validate(spec)
            except ValueError as e:
                res.result = _result(False, first_error(e), SP.Response.RESOURCE_PARSE_ERROR)
                return res
            r = await self.node.request(rt.UpsertSource(spec))
        else:
            r = await self.node.request(rt.EditScene(add={"objects" if kind == "object" else "colliders": spec}))
            if not r.ok:
                res.result = _result(False, r.message, SP.Response.RESOURCE_PARSE_ERROR)
                return res
        res.result = _result(r.ok, r.message)
        res.entity_name = f"{'object' if kind == 'object' else kind}_{name}" if r.ok else ""
        return res

    async def delete(self, req, res):
        from simulation_interfaces.msg import Result

        name = req.entity
        sim = self.node.sim
        if name.startswith("heat_source_") and name[len("heat_source_"):] in {s.name for s in sim.heat_sources}:
            r = await self.node.request(rt.RemoveSource(name[len("heat_source_"):]))
            res.result = _result(r.ok, r.message)
            return res
        target = None
        if name.startswith("object_") and name[len("object_"):] in {o.name for o in sim.scene.objects}:
            target = name[len("object_"):]
        elif name.startswith("collider_") and name[len("collider_"):] in sim.collider_names:
            target = name[len("collider_"):]
        if target is not None:
            if not self.stopped:
                res.result = _result(False, "objects and colliders are deleted while stopped (SetSimulationState "
                                     "STOPPED): it rebuilds the scene from t = 0", Result.RESULT_INCORRECT_STATE)
                return res
            r = await self.node.request(rt.EditScene(remove=target))
            res.result = _result(r.ok, r.message)
        elif name in self._entities(self._frame()):
            res.result = _result(False, "ice bodies are not deleted: they melt (delete the object while stopped)",
                                 Result.RESULT_OPERATION_FAILED)
        else:
            res.result = _result(False, f"no entity {name!r}", Result.RESULT_NOT_FOUND)
        return res


class _Refusal(Exception):
    def __init__(self, code: int, message: str):
        super().__init__(message)
        self.code, self.message = code, message

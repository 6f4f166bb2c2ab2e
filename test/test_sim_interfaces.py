"""The simulation_interfaces standard (1.5, built here from its release definitions by
scripts/build_msgs.sh), driven by a client that uses only the standard's interfaces."""

import math
import time

import pytest
import yaml

rclpy = pytest.importorskip("rclpy")
si = pytest.importorskip("simulation_interfaces.srv")
from rclpy.action import ActionClient  # noqa: E402
from simulation_interfaces.action import SimulateSteps  # noqa: E402
from simulation_interfaces.msg import Result, SimulationState, SimulatorFeatures  # noqa: E402

from conftest import Client, node_scene, start_node, stop_node  # noqa: E402

NS = "/simif"
DT = 0.02


@pytest.fixture(scope="module")
def sim(ros, tmp_path_factory):
    s = node_scene()
    s.update(name="simif", fluid_enabled=False)
    s["colliders"] = [{"name": "probe", "shape": {"type": "box", "size_m": [0.01, 0.01, 0.01]},
                       "pose": {"position_m": [0.0, 0.0, 0.1]}}]
    f = tmp_path_factory.mktemp("simif") / "simif.yaml"
    f.write_text(yaml.safe_dump(s))
    proc = start_node(f, "-p", "paused:=true", "-r", f"__ns:={NS}")
    c = Client("simif_client", namespace=NS)
    try:
        c.ready(NS)
        yield c
    finally:
        stop_node(proc, c)


def call(c, typ, service, **fields):
    req = typ.Request()
    for k, v in fields.items():
        setattr(req, k, v)
    return c.call(typ, f"{NS}/{service}", req)


def state(c):
    return call(c, si.GetSimulationState, "get_simulation_state").state.state


def entity(c, name):
    r = call(c, si.GetEntityState, "get_entity_state", entity=name)
    return r.result.result, r.state


def stamp_s(st):
    return st.header.stamp.sec + 1e-9 * st.header.stamp.nanosec


def test_features_state_and_stepping(sim):
    c = sim
    f = call(c, si.GetSimulatorFeatures, "get_simulator_features").features
    for feat in (SimulatorFeatures.SIMULATION_RESET, SimulatorFeatures.SIMULATION_STATE_SETTING,
                 SimulatorFeatures.STEP_SIMULATION_ACTION, SimulatorFeatures.ENTITY_STATE_SETTING,
                 SimulatorFeatures.SPAWNING, SimulatorFeatures.DELETING, SimulatorFeatures.SPAWNABLES):
        assert feat in f.features
    assert state(c) == SimulationState.STATE_PAUSED
    assert call(c, si.ResetSimulation, "reset_simulation", scope=0).result.result == Result.RESULT_OK
    _, st0 = entity(c, "collider_probe")
    assert stamp_s(st0) == 0.0
    r = call(c, si.StepSimulation, "step_simulation", steps=3)
    assert r.result.result == Result.RESULT_OK
    assert stamp_s(entity(c, "collider_probe")[1]) == pytest.approx(3 * DT)
    # playing: time runs; stepping is refused; pausing again stops it
    playing = SimulationState(state=SimulationState.STATE_PLAYING)
    assert call(c, si.SetSimulationState, "set_simulation_state", state=playing).result.result == Result.RESULT_OK
    assert state(c) == SimulationState.STATE_PLAYING
    assert c.wait_for(lambda: stamp_s(entity(c, "collider_probe")[1]) > 0.3, 30.0)
    assert call(c, si.StepSimulation, "step_simulation", steps=1).result.result == Result.RESULT_OPERATION_FAILED
    again = call(c, si.SetSimulationState, "set_simulation_state", state=playing).result.result
    assert again == si.SetSimulationState.Response.ALREADY_IN_TARGET_STATE
    # stopped: reset and paused; pausing a stopped simulation is not a transition the standard allows
    stopped = SimulationState(state=SimulationState.STATE_STOPPED)
    assert call(c, si.SetSimulationState, "set_simulation_state", state=stopped).result.result == Result.RESULT_OK
    assert state(c) == SimulationState.STATE_STOPPED
    c.spin(0.5)
    assert stamp_s(entity(c, "collider_probe")[1]) == 0.0
    paused = SimulationState(state=SimulationState.STATE_PAUSED)
    r = call(c, si.SetSimulationState, "set_simulation_state", state=paused).result.result
    assert r == si.SetSimulationState.Response.INCORRECT_TRANSITION
    assert call(c, si.StepSimulation, "step_simulation", steps=1).result.result == Result.RESULT_OK
    assert state(c) == SimulationState.STATE_PAUSED  # stepping leaves stopped for paused
    r = call(c, si.ResetSimulation, "reset_simulation", scope=si.ResetSimulation.Request.SCOPE_TIME)
    assert r.result.result == Result.RESULT_FEATURE_UNSUPPORTED


def test_simulate_steps_action_with_feedback_and_cancel(sim):
    c = sim
    call(c, si.ResetSimulation, "reset_simulation", scope=0)
    client = ActionClient(c.node, SimulateSteps, f"{NS}/simulate_steps")
    assert client.wait_for_server(timeout_sec=30.0)
    feedback = []
    goal_fut = client.send_goal_async(SimulateSteps.Goal(steps=25), feedback_callback=lambda m: feedback.append(m))
    assert c.wait_for(goal_fut.done, 30.0) and goal_fut.result().accepted
    res_fut = goal_fut.result().get_result_async()
    assert c.wait_for(res_fut.done, 60.0)
    assert res_fut.result().result.result.result == Result.RESULT_OK
    assert stamp_s(entity(c, "collider_probe")[1]) == pytest.approx(25 * DT)
    # a long goal, cancelled: it ends early, with its steps counted in the feedback
    feedback.clear()
    goal_fut = client.send_goal_async(SimulateSteps.Goal(steps=100_000), feedback_callback=lambda m: feedback.append(m))
    assert c.wait_for(goal_fut.done, 30.0)
    handle = goal_fut.result()
    assert c.wait_for(lambda: feedback and feedback[-1].feedback.completed_steps > 3, 30.0)
    cancel = handle.cancel_goal_async()
    assert c.wait_for(cancel.done, 30.0)
    res_fut = handle.get_result_async()
    assert c.wait_for(res_fut.done, 30.0)
    from action_msgs.msg import GoalStatus

    assert res_fut.result().status == GoalStatus.STATUS_CANCELED
    fb = feedback[-1].feedback
    assert fb.completed_steps + fb.remaining_steps == 100_000 and fb.completed_steps < 100_000
    client.destroy()


def test_entities_states_and_setting_them(sim):
    c = sim
    call(c, si.ResetSimulation, "reset_simulation", scope=0)
    names = call(c, si.GetEntities, "get_entities").entities
    assert {"collider_probe", "heat_source_heater", "ice_body_0", "ice_body_1"} <= set(names)
    from simulation_interfaces.msg import EntityFilters, EntityState

    only = call(c, si.GetEntities, "get_entities", filters=EntityFilters(filter="^collider_")).entities
    assert only == ["collider_probe"]
    all_states = call(c, si.GetEntitiesStates, "get_entities_states")
    assert len(all_states.states) == len(all_states.entities) == len(names)
    code, body = entity(c, "ice_body_0")
    assert code == Result.RESULT_OK and body.pose.position.x == pytest.approx(-0.08, abs=0.006)  # on the lattice
    assert entity(c, "nothing_here")[0] == Result.RESULT_NOT_FOUND
    # set: a collider teleports, a heat source moves; an ice body or a NaN pose is refused
    target = EntityState()
    target.header.frame_id = "world"
    target.pose.position.x, target.pose.position.z, target.pose.orientation.w = 0.05, 0.12, 1.0
    r = call(c, si.SetEntityState, "set_entity_state", entity="collider_probe", state=target)
    assert r.result.result == Result.RESULT_OK
    assert entity(c, "collider_probe")[1].pose.position.x == pytest.approx(0.05)
    r = call(c, si.SetEntityState, "set_entity_state", entity="heat_source_heater", state=target)
    assert r.result.result == Result.RESULT_OK
    assert entity(c, "heat_source_heater")[1].pose.position.z == pytest.approx(0.12)
    r = call(c, si.SetEntityState, "set_entity_state", entity="ice_body_0", state=target)
    assert r.result.result == Result.RESULT_OPERATION_FAILED
    target.pose.position.y = math.nan
    r = call(c, si.SetEntityState, "set_entity_state", entity="collider_probe", state=target)
    assert r.result.result == si.SetEntityState.Response.INVALID_POSE


def test_spawn_and_delete_heat_sources(sim):
    c = sim
    from geometry_msgs.msg import PoseStamped

    uris = [s.uri for s in call(c, si.GetSpawnables, "get_spawnables").spawnables]
    for uri in ("ice_melt_sim://heat_sources/default", "ice_melt_sim://objects/ice_cube_in_tray/cube",
                "ice_melt_sim://colliders/gripper_lift/left_finger", "ice_melt_sim://scenes/icicle"):
        assert uri in uris
    pose = PoseStamped()
    pose.header.frame_id = "world"
    pose.pose.position.z, pose.pose.orientation.x, pose.pose.orientation.w = 0.2, 1.0, 0.0  # facing down
    text = yaml.safe_dump({"temperature_k": 900.0, "radius_m": 0.01, "photons_per_step": 1000})
    r = call(c, si.SpawnEntity, "spawn_entity", name="lamp2", resource_string=text, initial_pose=pose)
    assert r.result.result == Result.RESULT_OK and r.entity_name == "heat_source_lamp2", r.result.error_message
    code, st = entity(c, "heat_source_lamp2")
    assert code == Result.RESULT_OK and st.pose.position.z == pytest.approx(0.2)
    r = call(c, si.SpawnEntity, "spawn_entity", name="lamp2", resource_string=text, initial_pose=pose)
    assert r.result.result == si.SpawnEntity.Response.NAME_NOT_UNIQUE
    r = call(c, si.SpawnEntity, "spawn_entity", name="lamp2", allow_renaming=True,
             uri="ice_melt_sim://heat_sources/default", initial_pose=pose)
    assert r.result.result == Result.RESULT_OK and r.entity_name == "heat_source_lamp2_1"
    r = call(c, si.SpawnEntity, "spawn_entity", name="x", uri="model://robot.sdf")
    assert r.result.result == si.SpawnEntity.Response.UNSUPPORTED_FORMAT
    assert call(c, si.SpawnEntity, "spawn_entity", name="x").result.result == si.SpawnEntity.Response.NO_RESOURCE
    r = call(c, si.SpawnEntity, "spawn_entity", name="bad", resource_string="temperature_k: -3\n", initial_pose=pose)
    assert r.result.result == si.SpawnEntity.Response.RESOURCE_PARSE_ERROR
    bad_pose = PoseStamped()
    bad_pose.pose.orientation.x = 1.0  # with w = 1: not a unit quaternion
    r = call(c, si.SpawnEntity, "spawn_entity", name="bad", resource_string=text, initial_pose=bad_pose)
    assert r.result.result == si.SpawnEntity.Response.INVALID_POSE
    # delete
    assert call(c, si.DeleteEntity, "delete_entity", entity="heat_source_lamp2").result.result == Result.RESULT_OK
    time.sleep(0.2)
    assert entity(c, "heat_source_lamp2")[0] == Result.RESULT_NOT_FOUND
    r = call(c, si.DeleteEntity, "delete_entity", entity="ice_body_0")
    assert r.result.result == Result.RESULT_OPERATION_FAILED
    assert call(c, si.DeleteEntity, "delete_entity", entity="nope").result.result == Result.RESULT_NOT_FOUND


def test_tf_and_tf_static(sim):
    # tf2_msgs is built into the venv here (vendor/tf2_msgs), as every ROS install has it
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from tf2_msgs.msg import TFMessage

    c = sim
    dynamic, static = [], []
    c.node.create_subscription(TFMessage, "/tf", dynamic.append, 100)
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    c.node.create_subscription(TFMessage, "/tf_static", static.append, latched)
    assert c.wait_for(lambda: static, 20.0)  # latched: a late subscriber still gets it
    frames = {t.child_frame_id: t for t in static[-1].transforms}
    assert set(frames) == {"object_floor"} and frames["object_floor"].header.frame_id == "world"
    assert frames["object_floor"].transform.translation.z == pytest.approx(-0.005)
    c.spin(1.0)
    call(c, si.StepSimulation, "step_simulation", steps=2)
    assert c.wait_for(lambda: dynamic and len(dynamic[-1].transforms) >= 4, 20.0)
    names = {t.child_frame_id for t in dynamic[-1].transforms}
    assert {"ice_body_0", "ice_body_1", "collider_probe", "heat_source_heater"} <= names
    body = next(t for t in dynamic[-1].transforms if t.child_frame_id == "collider_probe")
    assert body.header.frame_id == "world"


def test_markers_for_rviz(sim):
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from visualization_msgs.msg import Marker, MarkerArray

    c = sim
    got = []
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    c.node.create_subscription(MarkerArray, f"{NS}/markers", got.append, latched)
    assert c.wait_for(lambda: got, 20.0)  # latched: the last frame's markers come at once
    ms = got[-1].markers
    assert ms[0].action == Marker.DELETEALL
    by_ns = {}
    for m in ms[1:]:
        by_ns.setdefault(m.ns, []).append(m)
    floor, = by_ns["objects"]
    assert floor.type == Marker.CUBE and (floor.scale.x, floor.scale.y) == pytest.approx((0.3, 0.06))
    heater = next(m for m in by_ns["heat_sources"] if m.text.startswith("heater "))  # (others spawned earlier)
    assert heater.type == Marker.CYLINDER and heater.scale.x == pytest.approx(0.03) and "1500 K" in heater.text
    probe, = by_ns["colliders"]
    assert probe.type == Marker.CUBE and probe.text == "probe"


def test_spawn_and_delete_objects_and_colliders_while_stopped(sim):
    from geometry_msgs.msg import PoseStamped

    c = sim
    pose = PoseStamped()
    pose.header.frame_id = "world"
    pose.pose.position.x, pose.pose.position.z, pose.pose.orientation.w = 0.0, 0.05, 1.0
    playing = SimulationState(state=SimulationState.STATE_PLAYING)
    call(c, si.SetSimulationState, "set_simulation_state", state=playing)
    cube = "ice_melt_sim://objects/ice_cube_in_tray/cube"
    r = call(c, si.SpawnEntity, "spawn_entity", name="cube2", uri=cube, initial_pose=pose)
    assert r.result.result == Result.RESULT_INCORRECT_STATE  # it would rebuild the running scene: refused
    stopped = SimulationState(state=SimulationState.STATE_STOPPED)
    assert call(c, si.SetSimulationState, "set_simulation_state", state=stopped).result.result == Result.RESULT_OK
    before = set(call(c, si.GetEntities, "get_entities").entities)
    r = call(c, si.SpawnEntity, "spawn_entity", name="cube2", uri=cube, initial_pose=pose)
    assert r.result.result == Result.RESULT_OK and r.entity_name == "object_cube2", r.result.error_message
    finger = yaml.safe_dump({"collider": {"shape": {"type": "capsule", "radius_m": 0.005, "height_m": 0.02},
                                          "thermal": {"mode": "fixed", "temperature_k": 320.0}}})
    pose.pose.position.x = 0.12
    r = call(c, si.SpawnEntity, "spawn_entity", name="finger", resource_string=finger, initial_pose=pose)
    assert r.result.result == Result.RESULT_OK and r.entity_name == "collider_finger", r.result.error_message
    after = set(call(c, si.GetEntities, "get_entities").entities)
    assert {"object_cube2", "collider_finger"} <= after - before
    assert len([n for n in after if n.startswith("ice_body_")]) == 3  # the new cube is a body of its own
    assert entity(c, "collider_finger")[1].pose.position.x == pytest.approx(0.12)
    assert state(c) == SimulationState.STATE_STOPPED  # (rebuilt from t = 0)
    r = call(c, si.SpawnEntity, "spawn_entity", name="cube2", uri=cube, initial_pose=pose)
    assert r.result.result == si.SpawnEntity.Response.NAME_NOT_UNIQUE
    bad = yaml.safe_dump({"object": {"material": "ice", "temperature_k": 300.0, "shape": {"type": "box",
                                                                                          "size_m": [0.02, 0.02, 0.02]}}})
    r = call(c, si.SpawnEntity, "spawn_entity", name="hot_ice", resource_string=bad, initial_pose=pose)
    assert r.result.result == si.SpawnEntity.Response.RESOURCE_PARSE_ERROR and "melting point" in r.result.error_message
    for name in ("object_cube2", "collider_finger"):
        assert call(c, si.DeleteEntity, "delete_entity", entity=name).result.result == Result.RESULT_OK
    final = set(call(c, si.GetEntities, "get_entities").entities)
    assert not {"object_cube2", "collider_finger"} & final and len([n for n in final if n.startswith("ice_body_")]) == 2

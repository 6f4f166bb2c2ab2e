"""Hostile and careless input at the runtime and solver level (no DDS): nothing kills the step
loop, long work is bounded and cancellable, values the device cannot hold are refused, remote
scene loading reads no file outside scene_paths, and clients cannot spend without limit."""

import threading
import time

import numpy as np
import pytest
import yaml

from conftest import DEVICE
from ice_melt_sim import runtime as rt
from ice_melt_sim.scene.loader import SceneError, load_scene, load_scene_text
from ice_melt_sim.solver import Simulation
from scenes import DOWN, lamp_cube_finger



def scene(**kw):
    pool = {"name": "pool", "material": "water", "temperature_k": 280.0,
            "shape": {"type": "box", "size_m": [0.03, 0.03, 0.02]}, "pose": {"position_m": [0.1, 0, 0]}}
    return lamp_cube_finger("hostile", 100.0, [pool], **kw)


def run(runner, *cmds):
    futs = [runner.commands.submit(c) for c in cmds]
    runner.process_commands()
    return [f.result(timeout=0) for f in futs]


def billion_laughs(depth=9):
    text = 'a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]\n'
    prev = "a"
    for k in "bcdefghijk"[:depth - 1]:
        text += f"{k}: &{k} [" + ",".join([f"*{prev}"] * 9) + "]\n"
        prev = k
    return text


@pytest.fixture()
def runner(tmp_path):
    allowed = tmp_path / "allowed"
    allowed.mkdir()
    return rt.Runner(Simulation(scene(), device=DEVICE), scene_paths=[allowed])


def test_no_scene_text_or_command_kills_the_loop(runner, monkeypatch):
    sim = runner.sim
    t0 = time.perf_counter()
    r = run(runner, rt.LoadScene(text="[" * 3000), rt.LoadScene(text=billion_laughs(9)),
            rt.LoadScene(text="x" * (2 << 20)), rt.LoadScene(text="name: a\nobjects: [\x00]\n"))
    # each answered at once (the bomb is refused on the event stream, never expanded), briefly
    assert time.perf_counter() - t0 < 5.0
    assert not any(x.ok for x in r) and all(len(x.message) < 300 for x in r)
    assert "nested deeper" in r[0].message and "aliases" in r[1].message and "characters" in r[2].message
    # too big for memory or for max_particles: refused with the numbers, before anything is allocated
    huge = scene(voxel_size_m=0.002, objects=[{"name": "block", "material": "ice", "temperature_k": 260.0,
                                                "shape": {"type": "box", "size_m": [1.0, 1.0, 1.0]}}], colliders=[])
    (r,) = run(runner, rt.LoadScene(text=yaml.safe_dump(huge)))
    assert not r.ok and "125,000,000 particles" in r.message and "max_particles=20,000,000" in r.message
    # whatever a command raises is answered with its reason, and the loop goes on
    monkeypatch.setattr(sim, "set_live", lambda *a: (_ for _ in ()).throw(RuntimeError("boom")))
    (r,) = run(runner, rt.SetLive("ambient.temperature_k", 280.0))
    assert not r.ok and "RuntimeError: boom" in r.message
    monkeypatch.setattr(sim, "set_live", lambda *a: (_ for _ in ()).throw(MemoryError()))
    (r,) = run(runner, rt.SetLive("ambient.temperature_k", 280.0))
    assert not r.ok and "MemoryError" in r.message
    assert runner.sim is sim
    runner.step_once()
    assert sim.state.step == 1


def test_error_messages_quote_little():
    with pytest.raises(SceneError) as e:
        load_scene({"name": "x", "objects": [{"name": "a", "material": "ice", "temperature_k": 260,
                                              "shape": {"type": "box", "size_m": [0.1, 0.1, 0.1]}}],
                    "api_token": "S3CR3T-" + "x" * 500})
    assert "unknown field" in str(e.value) and len(str(e.value)) < 300  # the value cut to ~40 characters
    with pytest.raises(SceneError, match="not valid YAML") as e:
        load_scene_text("a: [1, 2\n")
    assert "line 2" in str(e.value)


def test_scene_files_only_from_scene_paths(runner, tmp_path):
    secret = tmp_path / "secret.yaml"
    secret.write_text("api_token: S3CR3T-abc123\n")
    outside = [run(runner, rt.LoadScene(path=p))[0] for p in (str(secret), str(tmp_path / "missing.yaml"),
                                                                 "/proc/self/status", str(tmp_path / "allowed/../secret.yaml"))]
    # refused alike, whether the file exists or not, and nothing of it is echoed
    assert len({x.message for x in outside}) == 1 and not any(x.ok for x in outside)
    assert "S3CR3T" not in outside[0].message and "scene_paths" in outside[0].message
    good = tmp_path / "allowed" / "two.yaml"
    good.write_text(yaml.safe_dump(scene(name="two")))
    (r,) = run(runner, rt.LoadScene(path=str(good)))
    assert r.ok and runner.sim.scene.name == "two"
    (r,) = run(runner, rt.LoadScene(path="ice_cube_in_tray"))  # built-in scenes by name
    assert r.ok and runner.sim.scene.name == "ice_cube_in_tray"


def test_step_requests_run_in_chunks_and_are_cancelled_by_pause_reset_and_stop():
    sim = Simulation(scene(fluid_enabled=False), device=DEVICE)
    runner = rt.Runner(sim, paused=True)
    (r,) = run(runner, rt.Step(1_000_000))
    assert not r.ok and "max_steps_per_request" in r.message  # the documented cap (100000)
    stop = threading.Event()
    loop = threading.Thread(target=runner.run, args=(stop,))
    loop.start()
    try:
        for cancel, why in ((rt.Reset(), "reset"), (rt.Pause(False), "pause(false)")):
            fut = runner.commands.submit(rt.Step(50_000))
            while sim.state.step < 3 and runner.sim is sim:
                time.sleep(0.01)
            assert runner.commands.submit(cancel).result(timeout=10).ok  # got through within a step
            res = fut.result(timeout=10)
            assert not res.ok and why in res.message and "of 50000 steps" in res.message
            runner.commands.submit(rt.Pause(True)).result(timeout=10)
            sim = runner.sim
        fut = runner.commands.submit(rt.Step(50_000))
        while runner.step_request is None or runner.step_request.done < 3:
            time.sleep(0.01)
    finally:
        stop.set()
        loop.join(timeout=10)
    assert not loop.is_alive()  # the stop got through within one step of the 50000
    res = fut.result(timeout=0)
    assert not res.ok and "shutting down" in res.message and sim.state.step < 50_000


def test_values_the_device_cannot_hold_are_refused(runner):
    sim = runner.sim
    x0 = sim.particles()["position"].copy()
    huge = [1e308, 0.0, 0.0]
    r = run(runner, rt.Teleport("finger", huge, None), rt.ColliderPose("finger", huge, None),
            rt.SetSourcePose("lamp", huge, DOWN),
            rt.UpsertSource({"name": "far", "pose": {"position_m": [200.0, 0, 0]}, "radius_m": 0.01}))
    assert not any(x.ok for x in r), r
    assert "less than or equal to 10000" in r[0].message and "less than or equal to 10000" in r[2].message
    assert "8192 voxels" in r[3].message  # 200 m at 1 cm: float32 would lose the lattice
    for _ in range(3):
        sim.step()
    p = sim.particles()
    assert np.isfinite(p["position"]).all() and np.isfinite(p["velocity"]).all()
    assert np.allclose(p["position"][p["phase"] == 0], x0[p["phase"] == 0])  # pinned ice stayed
    far = scene()
    far["objects"][0]["pose"] = {"position_m": [1.0e6, 0.0, 0.0]}
    with pytest.raises(SceneError, match=r"objects.0.pose.position_m.0: Input should be less than or equal to 10000"):
        load_scene(far)
    far["objects"][0]["pose"] = {"position_m": [90.0, 0.0, 0.0]}  # finite, but 9000 voxels out
    with pytest.raises(SceneError, match=r"objects.0.pose.position_m: 90 m from the origin is more than 8192 voxels"):
        load_scene(far)


def test_client_spending_is_bounded_and_floods_coalesce(runner):
    sim = runner.sim
    runner.limits.max_heat_sources = 3
    runner.limits.max_photons_per_step = 2000
    src = lambda name, n=100: {"name": name, "pose": {"position_m": [0, 0, 0.2]}, "radius_m": 0.01,  # noqa: E731
                               "photons_per_step": n}
    r = run(runner, rt.UpsertSource(src("a")), rt.UpsertSource(src("b")), rt.UpsertSource(src("c")),
            rt.UpsertSource(src("a", 1400)), rt.UpsertSource(src("a", 1500)))  # 500 + 100 + a <= 2000
    assert [x.ok for x in r] == [True, True, False, True, False]
    assert "max_heat_sources" in r[2].message and "max_photons_per_step" in r[4].message
    assert [s.name for s in sim.heat_sources] == ["lamp", "a", "b"]
    # a flood of poses for one source is one command a step: the last wins
    for k in range(5000):
        runner.commands.put(rt.SetSourcePose("lamp", [0.0, 0.0, 0.1 + k * 1e-5], DOWN))
    assert len(runner.commands) == 1 and runner.commands.coalesced == 4999
    runner.process_commands()
    assert sim.heat_sources[0].pose.position_m[2] == pytest.approx(0.1 + 4999e-5)


def test_ambient_changes_do_not_recapture_the_graph():
    # (no heat source: photon deposits are atomic adds, whose order a GPU does not keep)
    sim = Simulation(scene(heat_sources=[]), device=DEVICE, graph=True)
    ref = Simulation(scene(heat_sources=[]), device=DEVICE, graph=False)
    still = Simulation(scene(heat_sources=[]), device=DEVICE, graph=True)  # the ambient never changes
    for s in (sim, ref, still):
        for _ in range(3):
            s.step()
    captures = sim.graph_captures
    for k in range(4):  # a stream of new ambient values, as a ROS topic gives
        for s in (sim, ref):
            s.set_live("ambient.temperature_k", 300.0 + 20 * k)
            s.set_live("ambient.heat_transfer_coefficient_w_m2k", 20.0 * (k + 2))
        for s in (sim, ref, still):
            s.step()
    assert sim.graph_captures == captures  # the graph reads them on the device
    if DEVICE == "cpu":
        np.testing.assert_array_equal(sim.enthalpy(), ref.enthalpy())  # and uses them: bitwise as launched
    else:
        # on a GPU, graph replay and kernel-by-kernel launching round differently where water moves
        # (seen before this change too; a discrete event such as a contact can amplify it later),
        # so: equal to rounding over these steps, while the ambient's effect is many joules
        effect = np.abs(still.enthalpy() - ref.enthalpy()).max()
        assert effect > 1.0 and np.abs(sim.enthalpy() - ref.enthalpy()).max() < 1e-6


def test_bad_files_name_the_field_and_say_what_is_wrong(tmp_path):
    def mesh_scene(path):
        return {"name": "m", "voxel_size_m": 0.01, "objects": [
            {"name": "blob", "material": "ice", "temperature_k": 260.0, "shape": {"type": "mesh", "path": str(path)}}]}
    junk = tmp_path / "junk.stl"
    junk.write_bytes(np.random.default_rng(0).bytes(4096))
    folder = tmp_path / "folder.stl"
    folder.mkdir()
    # (random bytes: "could not be read", or, where trimesh takes them for an empty binary STL, "no triangles")
    for path, why in ((junk, ("could not be read", "has no triangles")), (folder, ("not a regular file",)),
                      ("/dev/zero", ("not a regular file",)), (tmp_path / "none.stl", ("does not exist",))):
        with pytest.raises(ValueError) as e:
            Simulation(mesh_scene(path), device=DEVICE)
        assert "objects.0.shape.path" in str(e.value) and any(w in str(e.value) for w in why), str(e.value)
        assert "charset_normalizer" not in str(e.value)
    binary = tmp_path / "scene.yaml"
    binary.write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(range(256)))
    with pytest.raises(SceneError, match=r"scene.yaml: not a text \(UTF-8\) file"):
        load_scene(str(binary))

"""The ROS-free runtime: typed commands, the one step loop and the frame sinks, on the CPU
without DDS; and the layering rule (solver < runtime < ros / viz / cli)."""

import ast
import csv
import threading
from pathlib import Path

import numpy as np
import pytest

from conftest import DEVICE
from ice_melt_sim import runtime as rt
from ice_melt_sim.solver import Simulation
from ice_melt_sim.solver.frame import Frame
from scenes import DOWN, lamp_cube_finger



def scene(**kw):
    return lamp_cube_finger("rt", 500.0, **{"fluid_enabled": False, "solver": {"max_substeps": 100}, **kw})


class Recorder:
    """A sink that keeps every frame it gets."""

    def __init__(self, needs_particles=True):
        self.frames: list[Frame] = []
        self.needs_particles = needs_particles
        self.closed = False

    def write(self, frame):
        self.frames.append(frame)

    def close(self):
        self.closed = True


@pytest.fixture()
def sim():
    return Simulation(scene(), device=DEVICE)


def run_commands(runner, *cmds):
    futs = [runner.commands.submit(c) for c in cmds]
    runner.process_commands()
    return [f.result(timeout=0) for f in futs]


def test_commands_apply_in_order_and_refusals_change_nothing(sim):
    runner = rt.Runner(sim)
    (ok,) = run_commands(runner, rt.SetLive("ambient.temperature_k", 300.0))
    assert ok.ok and sim.control.ambient_temperature_k == 300.0 and sim.scene.ambient.temperature_k == 300.0
    # out of the schema's range: refused with the field named, the value in force unchanged
    (bad,) = run_commands(runner, rt.SetLive("ambient.temperature_k", -5.0))
    assert not bad.ok and bad.message.startswith("ambient.temperature_k:") and sim.control.ambient_temperature_k == 300.0
    (bad,) = run_commands(runner, rt.SetLive("voxel_size_m", 0.02))
    assert not bad.ok and "cannot change at run time" in bad.message and sim.scene.voxel_size_m == 0.01
    # a live change the solver cannot take (too many substeps) is refused before anything changes
    (bad,) = run_commands(runner, rt.SetLive("thermal_time_scale", 1e5))
    assert not bad.ok and "max_substeps" in bad.message and sim.model.params.thermal_scale == 500.0
    # gravity and friction reach the kernels' parameters through the one path
    run_commands(runner, rt.SetLive("gravity_m_s2", [0.0, 0.0, -5.0]), rt.SetLive("contact.friction", 0.25))
    assert tuple(sim.model.params.gravity) == (0.0, 0.0, -5.0) and sim.solver.contact.mu == pytest.approx(0.25)
    # heat sources: move, change, add; an unknown one refused
    r = run_commands(runner, rt.SetSourcePose("lamp", [0.01, 0, 0.1], DOWN), rt.SetSourcePose("nope", [0, 0, 1], DOWN),
                     rt.UpsertSource({"name": "lamp", "pose": {"position_m": [0, 0, 0.2], "orientation_xyzw": DOWN},
                                      "radius_m": 0.02, "temperature_k": 900.0}),
                     rt.UpsertSource({"name": "new", "pose": {"position_m": [0, 0, 0.3]}, "radius_m": 0.01}))
    assert [x.ok for x in r] == [True, False, True, True] and "no such source" in r[1].message
    lamp = next(s for s in sim.heat_sources if s.name == "lamp")
    assert lamp.temperature_k == 900.0 and lamp.pose.position_m == (0, 0, 0.2)
    assert [s.name for s in sim.heat_sources] == ["lamp", "new"]
    # the four refusals, each logged under its kind
    assert [w.split(":")[0] for w in runner.warnings] == ["rejected live"] * 3 + ["rejected source_pose"]


def test_pause_step_reset_and_load_scene(sim, tmp_path):
    sink = Recorder(needs_particles=False)
    runner = rt.Runner(sim, [sink])
    (r,) = run_commands(runner, rt.Step(3))
    assert not r.ok and "paused" in r.message  # step only while paused
    r = run_commands(runner, rt.Pause(True), rt.Step(3), rt.Step(0))
    assert [x.ok for x in r] == [True, True, False] and sim.state.step == 3
    assert [f.step for f in sink.frames] == [1, 2, 3]  # each step published, as running would
    (r,) = run_commands(runner, rt.Reset())
    assert r.ok and sim.state.step == 0 and sink.frames[-1].step == 0
    seen = []
    runner.scene_listeners.append(seen.append)
    r = run_commands(runner, rt.LoadScene(text="name: broken\nvoxel_size_m: -1\n"), rt.LoadScene("a", "b"))
    assert not any(x.ok for x in r) and runner.sim is sim and "voxel_size_m" in r[0].message and not seen
    good = tmp_path / "two.yaml"
    import yaml

    good.write_text(yaml.safe_dump(scene(name="two", colliders=[])))
    (r,) = run_commands(runner, rt.LoadScene(path=str(good)))
    assert r.ok and runner.sim is not sim and runner.sim.scene.name == "two" and seen == [runner.sim]
    assert sink.frames[-1].time_s == 0.0 and sink.frames[-1].colliders == []


def test_collider_commands_through_the_queue(sim):
    runner = rt.Runner(sim)
    r = run_commands(runner, rt.Teleport("finger", [0.06, 0, 0], None), rt.ColliderPose("finger", [0.061, 0, 0], None),
                     rt.ColliderPose("finger", [0.5, 0, 0], None), rt.Teleport("ghost", [0, 0, 0], None))
    assert [x.ok for x in r] == [True, True, False, False]
    assert "max_jump_m" in r[2].message and "unknown collider" in r[3].message
    sim.step()
    assert sim.colliders()[0].position_m[0] == pytest.approx(0.061, abs=1e-6)


def test_runner_publishes_at_its_rate_and_copies_particles_only_when_asked(sim, monkeypatch):
    calls = []
    view = sim.particles_view
    monkeypatch.setattr(sim, "particles_view", lambda *a, **k: calls.append(1) or view(*a, **k))
    stats_only, every = Recorder(needs_particles=False), Recorder()
    runner = rt.Runner(sim, [stats_only], publish_rate_hz=25.0)  # every 4th step of 0.01 s
    runner.run(steps=12)
    assert [round(f.time_s, 6) for f in stats_only.frames] == [0.0, 0.04, 0.08, 0.12]
    assert calls == [] and all(f.particles is None for f in stats_only.frames)
    runner.sinks.append(every)
    runner.publish_rate_hz = 0.0
    runner.run(steps=3)
    # one copy per published frame, however many sinks read it
    assert len(calls) == len(every.frames) == 4 and stats_only.frames[-1] is every.frames[-1]


def test_frames_own_their_arrays(sim):
    # a frame handed out is never changed by later steps (rerun keeps references to what it gets)
    sink = Recorder()
    runner = rt.Runner(sim, [sink])
    sim.set_live("gravity_m_s2", [0.0, 0.0, -9.81])
    runner.run(steps=3)
    first = sink.frames[0].particles["temperature_k"].copy()
    runner.run(steps=5)
    assert np.array_equal(sink.frames[0].particles["temperature_k"], first)
    assert not np.array_equal(sink.frames[-1].particles["temperature_k"], first)  # it did warm
    now = sim.particles()
    for k, v in sink.frames[-1].particles.items():
        np.testing.assert_array_equal(v, now[k], err_msg=k)
    f = sink.frames[-1]
    assert f.stats is sim.last_stats and f.time_s == sim.time_s and f.ambient_temperature_k == 290.0
    assert [c.name for c in f.colliders] == ["finger"] and [s.name for s in f.heat_sources] == ["lamp"]


def test_csv_and_npz_sinks(sim, tmp_path):
    csv_sink, npz = rt.CsvSink(tmp_path / "stats.csv"), rt.NpzSink(tmp_path)
    runner = rt.Runner(sim, [csv_sink, npz])
    runner.run(steps=4)
    runner.close()
    rows = list(csv.DictReader(open(tmp_path / "stats.csv")))
    assert [int(r["step"]) for r in rows] == [0, 1, 2, 3, 4]
    assert float(rows[-1]["total_energy_j"]) == pytest.approx(sim.last_stats.total_energy_j, rel=1e-12)
    final = np.load(tmp_path / "final_state.npz")
    now = sim.particles()
    for k in now:
        np.testing.assert_array_equal(final[k], now[k], err_msg=k)
    assert float(final["time_s"]) == pytest.approx(0.04)


def test_run_stops_when_asked_and_close_survives_a_failing_sink(sim):
    class Broken(Recorder):
        def close(self):
            raise OSError("disk full")

    stop = threading.Event()
    good, bad = Recorder(False), Broken(False)
    runner = rt.Runner(sim, [bad, good], before_step=[lambda: stop.set() if sim.state.step >= 2 else None])
    runner.run(stop)  # no step limit: the hook's stop ends it
    assert sim.state.step == 3
    runner.close()
    assert good.closed and any("disk full" in w for w in runner.warnings)


LAYERS = {"solver": 0, "scene": 0, "runtime": 1, "ros": 2, "viz": 2, "demos": 3, "cli": 3}
FORBIDDEN = {"solver": ("rclpy", "rerun"), "scene": ("rclpy", "rerun"), "runtime": ("rclpy", "rerun")}


def _imports(path: Path):
    """(level, module) of every import; `from . import x` gives (level, 'x')."""
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield 0, a.name
        elif isinstance(node, ast.ImportFrom):
            if node.module:
                yield node.level, node.module
            else:
                for a in node.names:
                    yield node.level, a.name


def test_no_module_imports_from_a_layer_above_its_own():
    pkg = Path(__file__).resolve().parents[1] / "ice_melt_sim"
    bad = []
    for path in pkg.rglob("*.py"):
        rel = path.relative_to(pkg).parts
        layer = rel[0].removesuffix(".py")
        if layer not in LAYERS:
            continue
        here = rel[:-1]  # the file's package, below ice_melt_sim
        for level, mod in _imports(path):
            if level == 0:
                parts = mod.split(".")
                if parts[0] in FORBIDDEN.get(layer, ()):
                    bad.append(f"{path.relative_to(pkg)} imports {mod}")
                target = parts[1] if parts[0] == "ice_melt_sim" and len(parts) > 1 else None
            else:
                target = (list(here[:len(here) - (level - 1)]) + mod.split("."))[0]
            if target in LAYERS and LAYERS[target] > LAYERS[layer]:
                bad.append(f"{path.relative_to(pkg)} imports {mod!r} (layer {target} above {layer})")
    assert not bad, bad

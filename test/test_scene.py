"""Scene files: validation errors name the file and the field; --set overrides; built-ins load."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from ice_melt_sim.scene import SceneError, builtin_scenes, load_scene
from ice_melt_sim.scene.loader import apply_overrides
from ice_melt_sim.scene.schema import Scene
from ice_melt_sim.solver.model import disc_offsets
from ice_melt_sim.solver.voxelize import voxelize_object
from ice_melt_sim.solver import Simulation
from conftest import DEVICE
from scenes import box, scene

GOOD = scene([box("cube", "ice", (0.02, 0.02, 0.02), (0, 0, 0), 260.0)], voxel_size_m=0.01)


def write(tmp_path, data, name="s.yaml"):
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data) if not isinstance(data, str) else data)
    return p


@pytest.mark.parametrize("mutate,field,words", [
    (lambda d: d.update(voxel_sise_m=0.01), "voxel_sise_m", "unknown field"),
    (lambda d: d.pop("objects"), "objects", "missing"),
    (lambda d: d.update(voxel_size_m="fine"), "voxel_size_m", "number"),
    (lambda d: d.update(voxel_size_m=-1.0), "voxel_size_m", "greater than"),
    (lambda d: d["objects"][0].update(temperature_k=300.0), "objects.0.temperature_k", "melting point"),
    (lambda d: d["objects"][0]["shape"].update(type="torus"), "objects.0.shape", "torus"),
    (lambda d: d["objects"][0]["pose"].update(orientation_xyzw=[0, 0, 0, 2]), "orientation_xyzw", "unit length"),
    (lambda d: d.update(gravity_m_s2=[0, 0, float("nan")]), "gravity_m_s2", "finite"),
    (lambda d: d["solver"].update(heat_operator="magic") if "solver" in d else d.update(solver={"heat_operator": "magic"}),
     "solver.heat_operator", "brookshaw"),
    (lambda d: d.update(domain={"open_faces": ["-q"]}), "domain.open_faces", "-z"),
    (lambda d: d.update(domain={"open_faces": ["-z", "-z"]}), "domain", "each face once"),
])
def test_bad_scene_fails_at_load_naming_file_and_field(tmp_path, mutate, field, words):
    data = yaml.safe_load(yaml.safe_dump(GOOD))
    mutate(data)
    p = write(tmp_path, data)
    with pytest.raises(SceneError) as e:
        load_scene(p)
    msg = str(e.value)
    assert str(p) in msg and field in msg and words in msg, msg


def test_malformed_yaml_and_missing_file(tmp_path):
    with pytest.raises(SceneError, match="not valid YAML"):
        load_scene(write(tmp_path, "objects: [unclosed"))
    with pytest.raises(SceneError, match="no such scene"):
        load_scene(tmp_path / "nope.yaml")
    with pytest.raises(SceneError, match="mapping"):
        load_scene(write(tmp_path, "- a\n- b\n"))


def test_overrides_by_dotted_path():
    d = apply_overrides(GOOD, ["objects.0.temperature_k=250", "solver.sound_speed_m_s=12",
                               "gravity_m_s2=[0, 0, 0]", "fluid_enabled=false"])
    s, _ = load_scene(d)
    assert s.objects[0].temperature_k == 250 and s.solver.sound_speed_m_s == 12
    assert s.gravity_m_s2 == (0, 0, 0) and s.fluid_enabled is False
    with pytest.raises(SceneError, match="index 3 out of range"):
        apply_overrides(GOOD, ["objects.3.temperature_k=250"])
    with pytest.raises(SceneError, match="key=value"):
        apply_overrides(GOOD, ["voxel_size_m"])


def test_every_builtin_scene_validates_and_builds_tiny():
    scenes = builtin_scenes()
    assert "ice_cube_in_tray" in scenes
    for name in scenes:
        sim = Simulation(name, overrides=["voxel_size_m=0.01"], device=DEVICE)
        assert sim.state.n > 0
        st = sim.step(2)  # and it runs
        assert st.step == 2 and np.isfinite(st.total_energy_j)


def test_voxel_counts_of_primitives():
    d = 0.01
    sim = Simulation(scene([
        box("b", "ice", (0.05, 0.05, 0.05), (0, 0, 0), 260.0),
        {"name": "s", "material": "ice", "temperature_k": 260.0, "shape": {"type": "sphere", "radius_m": 0.05},
         "pose": {"position_m": [0.5, 0, 0]}},
        {"name": "c", "material": "ice", "temperature_k": 260.0,
         "shape": {"type": "cylinder", "radius_m": 0.05, "height_m": 0.1}, "pose": {"position_m": [1.0, 0, 0]}},
        {"name": "k", "material": "ice", "temperature_k": 260.0,
         "shape": {"type": "capsule", "radius_m": 0.04, "height_m": 0.1}, "pose": {"position_m": [1.5, 0, 0]}},
    ], voxel_size_m=d, fluid_enabled=False), device=DEVICE)
    counts = dict(zip(sim.model.object_names, sim.model.object_counts))
    assert counts["b"] == 125  # a 5 cm cube is 5 voxels a side wherever the lattice falls
    # centre sampling: the count differs from V / d^3 only in the voxels the surface cuts (S / d^2
    # of them); lattice-point counts of spheres deviate by a small fraction of that. 15 % of S/d^2.
    r = 0.05
    assert abs(counts["s"] - 4 / 3 * np.pi * r**3 / d**3) < 0.15 * 4 * np.pi * r**2 / d**2
    assert abs(counts["c"] - np.pi * r**2 * 0.1 / d**3) < 0.15 * (2 * np.pi * r * 0.1 + 2 * np.pi * r**2) / d**2
    rk = 0.04  # capsule: a cylinder of 0.1 m between two hemispheres
    assert abs(counts["k"] - (np.pi * rk**2 * 0.1 + 4 / 3 * np.pi * rk**3) / d**3) < \
        0.15 * (2 * np.pi * rk * 0.1 + 4 * np.pi * rk**2) / d**2


def test_mesh_objects_closed_open_and_empty(tmp_path):
    import trimesh

    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.04)
    sphere.export(tmp_path / "ball.stl")
    sphere.export(tmp_path / "ball.obj")
    opened = sphere.copy()
    opened.update_faces(np.arange(len(opened.faces)) > 10)  # punch a hole
    opened.export(tmp_path / "open.ply")
    base = {"name": "m", "material": "ice", "temperature_k": 260.0, "pose": {"position_m": [0, 0, 0]}}
    for fname in ("ball.stl", "ball.obj"):
        obj = dict(base, shape={"type": "mesh", "path": fname})
        sc = scene([obj], voxel_size_m=0.01, fluid_enabled=False)
        p = write(tmp_path, sc, "mesh_scene.yaml")
        sim = Simulation(p, device=DEVICE)
        n = sim.model.object_counts[0]
        assert n == pytest.approx(4 / 3 * np.pi * 0.04**3 / 0.01**3, rel=0.1), (fname, n)
    for fname, words in (("open.ply", "not closed"), ("missing.obj", "does not exist")):
        sc = scene([dict(base, shape={"type": "mesh", "path": fname})], voxel_size_m=0.01)
        with pytest.raises(ValueError, match=words):
            Simulation(write(tmp_path, sc, "bad.yaml"), device=DEVICE)
    tiny = scene([dict(base, shape={"type": "sphere", "radius_m": 0.001}, pose={"position_m": [0.0033, 0.0033, 0.0033]})],
                 voxel_size_m=0.01)
    with pytest.raises(ValueError, match="no voxel"):
        Simulation(tiny, device=DEVICE)


def test_emitter_pours_at_its_rate():
    # 0.02 kg/s for 0.5 s from a nozzle: the emitted mass matches rate x time to within one layer
    rate = 0.02
    s = scene([box("floor", "rigid", (0.1, 0.1, 0.01), (0, 0, 0), 293.15)], voxel_size_m=0.005,
              time_step_s=0.01, emitters=[{"name": "n", "position_m": [0, 0, 0.1], "speed_m_s": 1.0,
                                            "flow_rate_kg_s": rate, "temperature_k": 293.15, "stop_s": 0.5}],
              duration_s=1.0)
    sim = Simulation(s, device=DEVICE)
    layer = sim.emitters.emitters[0]["count"] * sim.emitters.m
    sim.step(60)
    st = sim.last_stats
    assert abs(st.water_mass_kg - rate * 0.5) <= layer
    v = sim.particles()["velocity"][sim.particles()["phase"] == 1]
    assert np.all(np.isfinite(v))


@pytest.mark.parametrize("area_voxels", [0.33, 0.75, 1.33, 3.0, 12.0])
def test_emitter_layers_are_a_voxel_apart_and_carry_the_flow(area_voxels):
    # A layer of n particles leaves every n m / flow seconds, so consecutive layers are
    # v n m / flow = d n d^2 / A apart along the jet. With n = ceil(A / d^2) that is >= one voxel
    # (< 2 for A >= d^2) and the mass flow is exact. The lattice points inside the circle of area
    # A gave n = 1 for A = 3 d^2 (the paper's Fig. 7 pour at its shipped 5 mm voxels): layers a
    # third of a voxel apart, which blew the jet apart (20 m/s) and through the glass.
    d, v = 0.005, 0.8
    flow = area_voxels * d * d * v * 1000.0
    sc = Scene.model_validate(scene([box("floor", "rigid", (0.1, 0.1, 0.01), (0, 0, -0.3), 293.15)], voxel_size_m=d,
                                    emitters=[{"name": "jug", "position_m": [0, 0, 0.1], "direction": [0.3, 0, -1],
                                               "speed_m_s": v, "flow_rate_kg_s": flow, "temperature_k": 313.15}]))
    e = sc.emitters[0]
    offs = disc_offsets(e, sc)
    n = len(offs)
    assert n == max(1, int(np.ceil(area_voxels - 1e-9)))
    spacing = v * n * 1000.0 * d**3 / flow
    assert d * (1 - 1e-9) <= spacing < (3.1 if area_voxels < 1 else 2.0) * d, spacing
    np.testing.assert_allclose(offs @ np.asarray(e.direction), 0.0, atol=1e-12)  # in the nozzle's plane
    np.testing.assert_allclose(offs.mean(axis=0), 0.0, atol=1e-12)  # centred on the nozzle
    if n > 1:
        gaps = np.linalg.norm(offs[:, None] - offs[None], axis=2) + np.eye(n)
        assert gaps.min() == pytest.approx(d)  # lattice neighbours, none closer


def test_a_jet_falls_freely_without_blowing_apart():
    # The Fig. 7 jet (A = 3 d^2 at 0.8 m/s, 5 mm voxels) falling 0.15 s in the air: no particle
    # faster than free fall allows (0.8 + g t = 2.3 m/s, 10 % over), none closer than d / 2 to
    # another (before the fix: 20 m/s within 0.1 s, particles on top of each other; now 0.66 d at
    # the closest, measured 2026-12-18: Eq. 4's cohesion draws the jet together, as it should)
    d = 0.005
    s = scene([box("floor", "rigid", (0.1, 0.1, 0.01), (0, 0, -0.5), 293.15)], voxel_size_m=d, time_step_s=1 / 60,
              emitters=[{"name": "jug", "position_m": [0, 0, 0.14], "speed_m_s": 0.8, "flow_rate_kg_s": 0.06,
                         "temperature_k": 313.15, "stop_s": 0.15}], duration_s=1.0)
    sim = Simulation(s, device=DEVICE)
    sim.step(9)
    p = sim.particles()
    w = p["phase"] == 1
    x, vel = p["position"][w], p["velocity"][w]
    assert w.sum() > 50
    assert np.linalg.norm(vel, axis=1).max() < 1.1 * (0.8 + 9.81 * 0.15)
    gaps = np.linalg.norm(x[:, None] - x[None], axis=2) + np.eye(len(x))
    assert gaps.min() > 0.5 * d, gaps.min()


def test_cli_run_writes_stats_and_state(tmp_path, device):
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "ice_melt_sim.cli", "run", "ice_cube_in_tray", "--duration", "0.05",
                        "--device", device, "--set", "voxel_size_m=0.01", "--out", str(out), "--no-progress"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    header = (out / "stats.csv").read_text().splitlines()[0].split(",")
    for col in ("time_s", "step", "n_ice", "n_water", "ice_mass_kg", "water_mass_kg", "total_energy_j",
                "energy_in_air_j", "energy_in_sources_j", "n_bodies", "wall_ms_per_step"):
        assert col in header
    z = np.load(out / "final_state.npz")
    n = len(z["position"])
    assert z["position"].shape == (n, 3) and z["velocity"].shape == (n, 3)
    for k in ("temperature_k", "phase", "body_id", "mass_kg"):
        assert z[k].shape == (n,)
    assert set(np.unique(z["phase"])) <= {0, 1, 2}
    bad = subprocess.run([sys.executable, "-m", "ice_melt_sim.cli", "run", "ice_cube_in_tray", "--set",
                          "voxel_size_m=-1", "--out", str(out)], capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "voxel_size_m" in bad.stderr


@pytest.mark.parametrize("wall_voxels", [0.5, 1.0])
def test_a_thin_glass_holds_water_on_the_lattice(wall_voxels):
    # A curved wall one voxel thick is a ring whose voxels touch only along edges where it runs at
    # 45 degrees to the lattice: the empty cells inside and outside then meet corner to corner, and
    # water flowed through (the Fig. 7 pour lost half its water through a one-voxel glass). Grown
    # to sqrt(2) voxels the wall is face-connected: no path of empty cells, moving to any of the 26
    # neighbours, leads from the inside to the outside below the rim. (Before: reached.)
    d = 0.005
    glass = Scene.model_validate(scene([{"name": "glass", "material": "rigid", "temperature_k": 293.15,
                                         "shape": {"type": "glass", "radius_m": 0.045, "height_m": 0.12,
                                                   "wall_thickness_m": wall_voxels * d},
                                         "pose": {"position_m": [0, 0, 0.06]}}], voxel_size_m=d)).objects[0]
    ijk = voxelize_object(glass, d, Path("."), DEVICE, conservative=True)
    lo = ijk.min(axis=0) - 1
    top = ijk[:, 2].max() - 1  # below the rim: the glass is open above
    solid = np.zeros(tuple(ijk.max(axis=0) - lo + 2), bool)
    solid[tuple((ijk - lo).T)] = True
    solid = solid[:, :, :top - lo[2]]
    reached = np.zeros_like(solid)
    c = np.array(solid.shape) // 2
    reached[c[0], c[1], solid[c[0], c[1]].nonzero()[0].max() + 1] = True  # just above the floor, on the axis
    while True:  # flood the empty cells through all 26 neighbours
        grown = reached.copy()
        for off in [(a, b, e) for a in (-1, 0, 1) for b in (-1, 0, 1) for e in (-1, 0, 1) if (a, b, e) != (0, 0, 0)]:
            grown |= np.roll(reached, off, axis=(0, 1, 2))
        grown &= ~solid
        grown[[0, -1]] = grown[:, [0, -1]] = False  # (np.roll wraps: the box's faces stay out of the flood,
        grown[:, :, 0] = False  # and reaching the cells next to them is what is checked)
        if (grown == reached).all():
            break
        reached = grown
    outside = np.zeros_like(solid)
    outside[[1, -2]] = outside[:, [1, -2]] = True
    outside[:, :, 1] = True
    assert not (reached & outside).any()


def test_thin_walls_survive_coarse_voxels():
    # the default tray has 5 mm walls and floor: at 1 cm voxels, centre sampling kept two walls and
    # no floor, and the cube fell through to the domain floor; voxelised conservatively, every wall
    # and the floor are one layer, and the cube stays in the tray
    sim = Simulation("ice_cube_in_tray", overrides=["voxel_size_m=0.01", "thermal_time_scale=1.0"], device=DEVICE)
    assert any("objects.0 (tray): wall_thickness_m 0.005 m thinner than voxel_size_m=0.01" in w for w in sim.warnings)
    p = sim.particles()
    tray = p["position"][p["phase"] == 2]
    cube = p["position"][p["phase"] == 0]
    # a floor under every column of the cube, and four walls
    floor = tray[tray[:, 2] < cube[:, 2].min() - 0.005]
    cols = {(round(x, 3), round(y, 3)) for x, y in floor[:, :2]}
    assert all((round(x, 3), round(y, 3)) in cols for x, y in cube[:, :2])
    for axis in (0, 1):
        for side in (-1, 1):
            assert np.sum(np.isclose(tray[:, axis], side * tray[:, axis].__abs__().max(), atol=1e-6)) >= 9
    z0 = cube[:, 2].mean()
    for _ in range(30):  # half a second: a fall through a missing floor would be > 10 cm
        sim.step()
    z = sim.bodies()[0].center_of_mass_m[2]
    assert abs(z - z0) < 0.006  # it rests on the floor (within a voxel of where it started)


def test_heat_source_shape_fields_follow_their_rules():
    from ice_melt_sim.scene.schema import HeatSource

    # a disc is its radius: size_m may be zeros (what a HeatSource message has by default)
    disc = HeatSource(name="d", radius_m=0.02, size_m=(0.0, 0.0))
    assert disc.area_m2 == pytest.approx(np.pi * 0.02**2)
    with pytest.raises(ValueError, match="a rectangle's extents must be > 0"):
        HeatSource(name="r", shape="rectangle", size_m=(0.0, 0.1))
    assert HeatSource(name="r", shape="rectangle", size_m=(0.1, 0.2)).area_m2 == pytest.approx(0.02)


@pytest.mark.skipif(DEVICE != "cpu", reason="the README's example runs on the CPU")
def test_the_readme_headless_example_melts_ice(tmp_path):
    import re
    import shlex

    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    line = next(x for x in readme.splitlines() if x.startswith(".venv/bin/ice-melt-sim run "))
    args = shlex.split(line)[1:] + ["--out", str(tmp_path), "--no-progress"]
    r = subprocess.run([sys.executable, "-m", "ice_melt_sim.cli", *args], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    water = float(re.search(r"water ([0-9.]+) g", r.stderr).group(1))
    assert water > 5.0, r.stderr  # it shows melting in the time it runs

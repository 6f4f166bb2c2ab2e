"""rerun logging, read back with rerun's own reader; bag -> rerun replay; the melt curve."""

import os
import subprocess
import sys

import numpy as np
import pytest

rr = pytest.importorskip("rerun")

from conftest import DEVICE  # noqa: E402
from ice_melt_sim.solver import Simulation  # noqa: E402
from ice_melt_sim.viz.rerun_log import RerunLogger, temperature_colors  # noqa: E402


@pytest.fixture(autouse=True)
def quiet_rerun(tmp_path, monkeypatch):
    # the rerun SDK writes config/analytics under HOME: keep it in the test's folder
    monkeypatch.setenv("HOME", str(tmp_path))
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "cfg"))
    monkeypatch.setenv("RERUN_ANALYTICS", "false")


def read_rrd(path):
    """{entity: (rows, static, timelines, points per row)} from rerun's reader."""
    import rerun.chunk as rc

    out = {}
    for ch in rc.RrdReader(str(path)).store().stream():
        e = ch.entity_path
        rows, static, tl, pts = out.get(e, (0, False, set(), []))
        batch = ch.to_record_batch()
        if "Points3D:positions" in batch.schema.names:
            col = batch.column("Points3D:positions")
            pts = pts + [len(v) for v in col.to_pylist() if v is not None]
        out[e] = (rows + ch.num_rows, static or ch.is_static, tl | set(ch.timeline_names), pts)
    return out


def scene():
    return {"name": "rr", "voxel_size_m": 0.01, "time_step_s": 0.01, "thermal_time_scale": 500.0,
            "objects": [{"name": "cube", "material": "ice", "temperature_k": 265.0, "pinned": True,
                         "shape": {"type": "box", "size_m": [0.03, 0.03, 0.03]}}],
            "heat_sources": [{"name": "lamp", "pose": {"position_m": [0, 0, 0.1], "orientation_xyzw": [1, 0, 0, 0]},
                              "radius_m": 0.02, "photons_per_step": 2000}],
            "colliders": [{"name": "finger", "shape": {"type": "box", "size_m": [0.01, 0.03, 0.03]},
                           "pose": {"position_m": [0.03, 0, 0]}}]}


def test_live_logging_reads_back_with_rerun(tmp_path):
    sim = Simulation(scene(), device=DEVICE)
    path = tmp_path / "live.rrd"
    log = RerunLogger(save=str(path), rate_hz=50.0, voxel_size_m=0.01)  # every other step of 0.01 s
    for _ in range(10):
        sim.step()
        log.log_simulation(sim)
    log.close()
    assert log.frames == 5
    e = read_rrd(path)
    rows, static, tl, pts = e["/world/particles"]
    assert "sim_time" in tl and pts == [36] * 5  # one frame of all particles (27 ice, 9 collider) per logged time
    assert e["/world/particles"][1]  # the radius went in once, static
    assert "/world/heat_sources/lamp" in e and "/world/bodies/0" in e
    assert "/world/colliders/finger" in e and "/world/collider_forces/finger" in e  # its frame, its force arrow
    for plot in ("/plots/mass/ice", "/plots/mass/water", "/plots/melt_rate", "/plots/energy_in/sources",
                 "/plots/colliders/finger/force_x_n", "/plots/colliders/finger/heat_flow_w"):
        assert plot in e and "sim_time" in e[plot][2]


def test_drained_water_is_plotted_and_not_drawn(tmp_path):
    # water falling out through the domain's open floor (drains.py): its mass and energy get plots,
    # and its slots leave the particles drawn
    sc = {"name": "drain", "voxel_size_m": 0.01, "time_step_s": 1 / 60,
          "objects": [{"name": "water", "material": "water", "temperature_k": 300.0,
                       "shape": {"type": "box", "size_m": [0.03, 0.03, 0.03]}, "pose": {"position_m": [0, 0, 0.05]}}],
          "domain": {"min_m": [-0.05, -0.05, 0.0], "max_m": [0.05, 0.05, 0.1], "open_faces": ["-z"]}}
    sim = Simulation(sc, device=DEVICE)
    path = tmp_path / "drain.rrd"
    log = RerunLogger(save=str(path), rate_hz=1000.0, voxel_size_m=0.01)
    for _ in range(20):  # (a 3.5 cm fall takes 0.085 s)
        sim.step()
        log.log_simulation(sim)
    log.close()
    assert sim.last_stats.n_drained == 27
    e = read_rrd(path)
    assert "/plots/mass/drained" in e and "/plots/energy_in/drains" in e
    drawn = e["/world/particles"][3]  # (points a logged frame: all 27 until they reach the floor, none after)
    assert len(drawn) == 20 and drawn[0] == 27 and drawn[-1] == 0 and sorted(drawn, reverse=True) == drawn


def test_colour_map_is_blue_white_red():
    c = temperature_colors(np.array([200.0, 253.15, 273.15, 293.15, 400.0]), 253.15, 293.15)
    assert c[0].tolist() == [0, 0, 255] and c[1].tolist() == [0, 0, 255]
    assert c[2].tolist() == [255, 255, 255] and c[3].tolist() == [255, 0, 0] and c[4].tolist() == [255, 0, 0]


@pytest.mark.skipif(pytest.importorskip("rosbags") is None, reason="rosbags")
def test_bag_replays_into_the_same_view_and_prints_the_melt_curve(tmp_path, device):
    import yaml

    sc = tmp_path / "rr.yaml"
    sc.write_text(yaml.safe_dump(scene()))
    env = dict(os.environ)
    bag = tmp_path / "bag"
    r = subprocess.run([sys.executable, "-m", "ice_melt_sim.cli", "run", str(sc), "--duration", "0.05", "--device",
                        device, "--bag", str(bag), "--rerun", str(tmp_path / "live.rrd"), "--rerun-rate", "0",
                        "--out", str(tmp_path / "o"), "--no-progress"], capture_output=True, text=True, env=env,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    r = subprocess.run([sys.executable, "-m", "ice_melt_sim.cli", "replay", str(bag), "--rerun",
                        str(tmp_path / "replay.rrd"), "--stats"], capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    curve = [line.split(",") for line in r.stdout.strip().splitlines()]
    assert curve[0][:3] == ["time_s", "ice_mass_kg", "water_mass_kg"] and len(curve) == 1 + 6
    live, replay = read_rrd(tmp_path / "live.rrd"), read_rrd(tmp_path / "replay.rrd")
    # the same entities, on the same timeline, with the same point counts per frame
    assert set(replay) == set(live)
    # (the bag's cloud leaves out rigid particles, the live log has them: 27 ice, 9 collider)
    assert replay["/world/particles"][3] == [27] * 6 and live["/world/particles"][3] == [36] * 6
    assert "/world/collider_forces/finger" in replay


def listening(port):
    """Local addresses listening on `port` (from /proc/net/tcp and tcp6)."""
    out = []
    for name in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = open(name).read().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            local, state = line.split()[1], line.split()[3]
            addr, p = local.split(":")
            if int(p, 16) == port and state == "0A":  # LISTEN
                out.append(addr)
    return out


def test_serve_listens_on_loopback_only(tmp_path):
    sim = Simulation(scene(), device=DEVICE)
    log = RerunLogger(save=str(tmp_path / "both.rrd"), serve=True, rate_hz=0.0, voxel_size_m=0.01)
    try:
        port = int(log.url.rsplit(":", 1)[1].split("/")[0])
        assert log.url.startswith("rerun+http://127.0.0.1:")
        assert listening(port) == ["0100007F"]  # 127.0.0.1, and nothing else
        for _ in range(3):
            sim.step()
            log.log_simulation(sim)
    finally:
        log.close()
    assert read_rrd(tmp_path / "both.rrd")["/world/particles"][3] == [36] * 3  # the file sink still gets it all
    assert listening(port) == []  # the proxy stopped with the logger


def rrd_positions(path):
    """{sim_time [s]: positions (N, 3) float32} of /world/particles, as rerun stored them."""
    import rerun.chunk as rc

    out = {}
    for ch in rc.RrdReader(str(path)).store().stream():
        if ch.entity_path != "/world/particles":
            continue
        b = ch.to_record_batch()
        if "Points3D:positions" not in b.schema.names:
            continue
        for t, pos in zip(b.column("sim_time").to_pylist(), b.column("Points3D:positions").to_pylist()):
            if pos is not None:
                out[round(t.total_seconds(), 9)] = np.asarray(pos, np.float32)
    return out


def test_every_logged_frame_holds_that_steps_values(tmp_path):
    # rerun keeps references to what it is given: each frame owns its arrays, so no later step
    # can change an earlier frame (the t = 0 frame once showed a later position)
    from ice_melt_sim import runtime as rt

    sc = scene()
    sc["gravity_m_s2"] = [0.0, 0.0, -9.81]
    sc["objects"][0]["pinned"] = False  # it falls: positions change every step
    sc["colliders"] = []
    sim = Simulation(sc, device=DEVICE)
    log = RerunLogger(save=str(tmp_path / "bitwise.rrd"), rate_hz=0.0, voxel_size_m=0.01)
    kept = []
    runner = rt.Runner(sim, [log, rt.CallbackSink(kept.append, needs_particles=True)])
    runner.run(steps=12)
    log.close()
    logged = rrd_positions(tmp_path / "bitwise.rrd")
    assert len(logged) == len(kept) == 13
    for f in kept:
        np.testing.assert_array_equal(logged[round(f.time_s, 9)], f.particles["position"])
    assert not np.array_equal(kept[0].particles["position"], kept[-1].particles["position"])  # it did move


def test_surfaces_and_legend_in_the_recording(tmp_path):
    import rerun.chunk as rc

    sim = Simulation(scene(), device=DEVICE)
    path = tmp_path / "s.rrd"
    log = RerunLogger(save=str(path), rate_hz=0.0, voxel_size_m=0.01, surfaces=True)
    sim.step()
    log.log_simulation(sim)
    log.close()
    meshes, legend = {}, None
    for ch in rc.RrdReader(str(path)).store().stream():
        b = ch.to_record_batch()
        if ch.entity_path.startswith("/world/surfaces/") and "Mesh3D:vertex_positions" in b.schema.names:
            meshes[ch.entity_path] = {k: b.column(k).to_pylist()[0] for k in b.schema.names if k.startswith("Mesh3D:")}
        if ch.entity_path == "/legend":
            legend = b.column("TextDocument:text").to_pylist()[0][0]
    ice = meshes["/world/surfaces/ice"]
    sim_mesh = sim.surfaces()["ice"]
    assert len(ice["Mesh3D:vertex_positions"]) == len(sim_mesh.vertices) > 0
    assert len(ice["Mesh3D:vertex_normals"]) == len(sim_mesh.vertices)
    assert len(ice["Mesh3D:triangle_indices"]) == sim_mesh.n_triangles
    assert "/world/surfaces/water" not in meshes  # no water yet: nothing drawn
    assert legend is not None and "phase first" in legend


def test_run_surfaces_needs_an_output(tmp_path, device):
    r = subprocess.run([sys.executable, "-m", "ice_melt_sim.cli", "run", "ice_cube_in_tray", "--device", device,
                        "--duration", "0.02", "--surfaces", "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and "--surfaces" in r.stderr

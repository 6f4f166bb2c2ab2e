"""Small frictions a ROS 2 user hits in the first minutes: help text, overrides, pipes, notices."""

import subprocess
import sys

import pytest
import yaml

pytest.importorskip("rclpy")


def run(*args, timeout=120, **kw):
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, timeout=timeout, **kw)


def tiny_scene(tmp_path, **kw):
    s = {"name": "tiny", "voxel_size_m": 0.01, "time_step_s": 0.01, "fluid_enabled": False,
         "objects": [{"name": "cube", "material": "ice", "temperature_k": 270.0, "pinned": True,
                      "shape": {"type": "box", "size_m": [0.02, 0.02, 0.02]}}]}
    s.update(kw)
    p = tmp_path / "tiny.yaml"
    p.write_text(yaml.safe_dump(s))
    return p


def test_node_help_prints_usage_and_starts_nothing():
    for args in (["--help"], ["-h"], ["--ros-args", "--help"]):
        r = run("-m", "ice_melt_sim.ros.node", *args, timeout=60)
        assert r.returncode == 0 and r.stdout.startswith("usage: ice_melt_node"), (args, r.stdout + r.stderr)
        assert "scene_overrides" in r.stdout and "Traceback" not in r.stderr and "particles on" not in r.stdout


def test_node_rejects_bad_ros_arguments_without_a_traceback():
    r = run("-m", "ice_melt_sim.ros.node", "--ros-args", "--no-such-flag", timeout=60)
    assert r.returncode == 2 and "Traceback" not in r.stderr and "usage: ice_melt_node" in r.stderr


def test_scene_overrides_parameter(tmp_path):
    from ice_melt_sim.solver import Simulation

    want = Simulation("ice_cube_in_tray", overrides=["voxel_size_m=0.01"], device="cpu").state.n
    proc = subprocess.Popen([sys.executable, "-m", "ice_melt_sim.ros.node", "--ros-args", "-p", "device:=cpu",
                             "-p", "paused:=true", "-p", "scene_overrides:=['voxel_size_m=0.01']", "-r", "__ns:=/ovr"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        line = ""
        for line in proc.stdout:
            if "particles on" in line:
                break
        assert f"scene ice_cube_in_tray: {want} particles on cpu" in line, line
    finally:
        proc.terminate()
        proc.communicate(timeout=30)


def test_replay_is_safe_in_a_pipe(tmp_path):
    bag = tmp_path / "bag"
    r = run("-m", "ice_melt_sim.cli", "run", str(tiny_scene(tmp_path)), "--duration", "12", "--bag", str(bag),
            "--out", str(tmp_path / "o"), "--no-progress", "--set", "thermal_time_scale=1.0", timeout=600)
    assert r.returncode == 0, r.stderr
    # 1200 rows, more than a pipe holds: `head` closes it while replay still writes
    p = subprocess.run(f"{sys.executable} -m ice_melt_sim.cli replay {bag} --stats | head -n 2", shell=True,
                       capture_output=True, text=True, timeout=300)
    assert p.stdout.splitlines()[0].startswith("time_s,") and len(p.stdout.splitlines()) == 2
    assert "Traceback" not in p.stderr and "BrokenPipe" not in p.stderr, p.stderr


def test_no_cuda_notice_on_a_cpu_only_machine(tmp_path):
    import warp as wp

    if wp.get_cuda_device_count() > 0:
        pytest.skip("a machine with a GPU: the notice is not printed there anyway")
    r = run("-m", "ice_melt_sim.cli", "run", str(tiny_scene(tmp_path)), "--duration", "0.02", "--out",
            str(tmp_path / "o"), "--no-progress")
    assert r.returncode == 0 and "CUDA" not in r.stderr and "CUDA" not in r.stdout, r.stderr

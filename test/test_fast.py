"""The fast option set (scene/fast.py): one switch for the CLI (--fast) and the node (fast), after
the paper-scale preset and before the user's overrides."""

import subprocess
import sys

import pytest

from ice_melt_sim.scene.fast import FAST_OVERRIDES, fast_overrides
from ice_melt_sim.scene.loader import builtin_scenes, load_scene


@pytest.mark.parametrize("name", sorted(builtin_scenes()))
def test_every_builtin_scene_takes_the_fast_options(name):
    scene, _ = load_scene(name, fast_overrides())
    assert scene.solver.pressure_model == "dfsph" and scene.solver.adaptive_cfl and scene.solver.cfl_speed == "meeting"
    assert scene.contact.stiffness_scaling == "body" and scene.contact.sag_fraction == 0.02
    assert scene.solver.heat_stepping == "rkl1" and scene.solver.heat_interval == "contacts"
    assert scene.solver.pressure_warm_start
    assert scene.solver.pressure_chebyshev_rho == 0.9 and scene.solver.pressure_chebyshev_start_iteration == 10
    assert scene.solver.contact_limit == "when_near" and scene.solver.coupling_relaxation == 0.5
    assert len(FAST_OVERRIDES) == 12


def cli(*args, timeout=600):
    return subprocess.run([sys.executable, "-m", "ice_melt_sim.cli", "run", *args], capture_output=True, text=True,
                          timeout=timeout)


def test_cli_fast_runs_and_the_users_set_comes_after_it(tmp_path, device):
    # the suite's device (ICE_MELT_TEST_DEVICE): a GPU machine has no CPU backend's compiler
    r = cli("ice_cube_in_tray", "--fast", "--device", device, "--duration", "0.0334", "--set", "voxel_size_m=0.01",
            "--out", str(tmp_path / "a"), "--no-progress")
    assert r.returncode == 0, r.stderr
    assert "done: t=0.033 s" in r.stderr
    # a --set after --fast wins: Tait with the preset's adaptive CFL is refused, by name
    r = cli("ice_cube_in_tray", "--fast", "--device", device, "--set", "solver.pressure_model=tait",
            "--out", str(tmp_path / "b"), "--no-progress", timeout=300)
    assert r.returncode == 2 and "adaptive_cfl: only with pressure_model dfsph" in r.stderr, r.stderr


def test_node_fast_parameter_comes_before_its_scene_overrides(device):
    pytest.importorskip("rclpy")
    r = subprocess.run([sys.executable, "-m", "ice_melt_sim.ros.node", "--ros-args", "-p", f"device:={device}",
                        "-p", "fast:=true", "-p", "scene_overrides:=['solver.pressure_model=tait']",
                        "-r", "__ns:=/fast"], capture_output=True, text=True, timeout=120)
    assert r.returncode != 0 and "adaptive_cfl: only with pressure_model dfsph" in r.stdout + r.stderr, r.stdout + r.stderr
    assert "Traceback" not in r.stderr

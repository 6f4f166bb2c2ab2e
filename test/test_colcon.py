"""The package tree builds with colcon as on a normal ROS 2 Jazzy install (colcon from PyPI here)."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.skipif(shutil.which("colcon", path=str(Path(sys.executable).parent)) is None, reason="colcon not installed")
def test_colcon_builds_both_packages(tmp_path):
    venv = Path(sys.prefix)
    env = dict(os.environ, CMAKE_PREFIX_PATH=str(venv), AMENT_PREFIX_PATH=str(venv),
               PATH=f"{venv / 'bin'}:{os.environ['PATH']}")
    # colcon does not look for packages inside a package, so msg_defs is named as a base path too
    cmd = [str(venv / "bin" / "colcon"), "--log-base", str(tmp_path / "log"), "build", "--base-paths", ".", "msg_defs",
           "--build-base", str(tmp_path / "build"), "--install-base", str(tmp_path / "install"),
           "--cmake-args", "-DBUILD_TESTING=OFF", f"-DPython3_EXECUTABLE={sys.executable}",
           # the PyPI wheels' broken include paths (a normal Jazzy install needs no such thing)
           f"-DCMAKE_PROJECT_INCLUDE={ROOT / 'scripts' / 'cmake' / 'drop_missing_includes.cmake'}"]
    r = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    inst = tmp_path / "install"
    assert (inst / "ice_melt_msgs" / "share" / "ice_melt_msgs" / "msg" / "IceBodyArray.msg").is_file()
    assert (inst / "ice_melt_sim" / "lib" / "ice_melt_sim" / "ice_melt_node").is_file()
    assert (inst / "ice_melt_sim" / "share" / "ice_melt_sim" / "config" / "scenes" / "ice_cube_in_tray.yaml").is_file()
    assert (inst / "ice_melt_sim" / "share" / "ament_index" / "resource_index" / "packages" / "ice_melt_sim").is_file()
    share = inst / "ice_melt_sim" / "share" / "ice_melt_sim"
    for f in ("launch/ice_melt.launch.py", "launch/gripper_demo.launch.py", "rviz/ice_melt.rviz", "config/params.yaml",
              "config/gripper_demo.yaml"):
        assert (share / f).is_file(), f
    run_from_install_tree(inst, tmp_path, env)


def run_from_install_tree(inst, tmp_path, env):
    """The installed package works source-free: run from elsewhere, with only the install tree (and
    the venv's dependencies) on the paths, it finds its scenes through the ament index and the node
    starts on the default scene."""
    import time

    site = next((inst / "ice_melt_sim" / "lib").glob("python3*/site-packages"))
    msgs_site = next((inst / "ice_melt_msgs" / "local" / "lib").glob("python3*/dist-packages"), None) or next(
        (inst / "ice_melt_msgs" / "lib").glob("python3*/site-packages"))
    run_env = dict(env, PYTHONPATH=f"{site}:{msgs_site}",
                   AMENT_PREFIX_PATH=f"{inst / 'ice_melt_sim'}:{inst / 'ice_melt_msgs'}:{sys.prefix}",
                   LD_LIBRARY_PATH=f"{inst / 'ice_melt_msgs' / 'lib'}:{os.environ.get('LD_LIBRARY_PATH', '')}",
                   ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    where = subprocess.run([sys.executable, "-c", "import ice_melt_sim; print(ice_melt_sim.__file__); "
                            "from ice_melt_sim.scene.loader import builtin_scene_dirs; print(*builtin_scene_dirs())"],
                           cwd=tmp_path, env=run_env, capture_output=True, text=True)
    module, dirs = where.stdout.splitlines()
    assert module.startswith(str(inst)), where.stdout + where.stderr  # the installed copy, not the source tree
    assert dirs == str(inst / "ice_melt_sim" / "share" / "ice_melt_sim" / "config" / "scenes")  # by the ament index
    cli = inst / "ice_melt_sim" / "lib" / "ice_melt_sim" / "ice-melt-sim"
    r = subprocess.run([sys.executable, str(cli), "scenes"], cwd=tmp_path, env=run_env, capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0 and "ice_cube_in_tray" in r.stdout and "gripper_lift" in r.stdout, r.stdout + r.stderr
    node = subprocess.Popen([sys.executable, str(inst / "ice_melt_sim" / "lib" / "ice_melt_sim" / "ice_melt_node"),
                             "--ros-args", "-p", "paused:=true", "-p", "device:=cpu", "-r", "__ns:=/installed"],
                            cwd=tmp_path, env=run_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    import threading

    lines = []
    reader = threading.Thread(target=lambda: lines.extend(iter(node.stdout.readline, "")), daemon=True)
    reader.start()
    try:
        end = time.time() + 120
        while time.time() < end and not any("scene ice_cube_in_tray:" in x for x in lines) and node.poll() is None:
            time.sleep(0.2)
        assert any("scene ice_cube_in_tray:" in x for x in lines), "".join(lines)[-3000:]
    finally:
        node.terminate()
        node.wait(timeout=30)

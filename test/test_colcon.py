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
           "--cmake-args", "-DBUILD_TESTING=OFF", f"-DPython3_EXECUTABLE={sys.executable}"]
    r = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    inst = tmp_path / "install"
    assert (inst / "ice_melt_msgs" / "share" / "ice_melt_msgs" / "msg" / "IceBodyArray.msg").is_file()
    assert (inst / "ice_melt_sim" / "lib" / "ice_melt_sim" / "ice_melt_node").is_file()
    assert (inst / "ice_melt_sim" / "share" / "ice_melt_sim" / "config" / "scenes" / "ice_cube_in_tray.yaml").is_file()
    assert (inst / "ice_melt_sim" / "share" / "ament_index" / "resource_index" / "packages" / "ice_melt_sim").is_file()

"""The paper-scale presets (scene/paper_scale.py): each of the paper's six scenes voxelises to the
counts its figure states, within 15 % (issue 12); only the paper's scenes have one."""

import subprocess
import sys
from pathlib import Path

import pytest

from conftest import DEVICE
from ice_melt_sim.scene.loader import load_scene
from ice_melt_sim.scene.paper_scale import PAPER_SCALE, paper_overrides
from ice_melt_sim.solver.model import emitter_capacity
from ice_melt_sim.solver.voxelize import voxelize_scene


@pytest.mark.parametrize("name", sorted(PAPER_SCALE))
def test_preset_makes_the_papers_counts(name):
    paper = PAPER_SCALE[name]
    scene, base = load_scene(name, paper_overrides(name))
    counts = {"ice": 0, "water": 0, "rigid": 0}
    for obj, vox in zip(scene.objects, voxelize_scene(scene.objects, scene.voxel_size_m, base, DEVICE)):
        counts[obj.material] += len(vox)
    counts["water"] += emitter_capacity(scene)  # what the nozzles pour over the run
    counts["total"] = counts["ice"] + counts["water"] + counts["rigid"]
    for what, n_paper in paper.particles.items():
        assert counts[what] == pytest.approx(n_paper, rel=0.15), (what, counts)


def test_paper_scale_refuses_a_scene_the_paper_does_not_have(tmp_path, device):
    with pytest.raises(ValueError, match="not one of the paper's scenes"):
        paper_overrides("ice_cube_in_tray")
    r = subprocess.run([sys.executable, "-m", "ice_melt_sim.cli", "run", "ice_cube_in_tray", "--paper-scale",
                        "--device", device, "--out", str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and "paper's scenes" in r.stderr
    assert all((Path(__file__).parents[1] / "config" / "scenes" / f"{n}.yaml").exists() for n in PAPER_SCALE)


@pytest.mark.skipif(DEVICE != "cpu", reason="a CLI run on the CPU")
def test_run_paper_scale_steps_the_paper_sized_scene(tmp_path):
    # Fig. 10 at the paper's count: one step on the CPU (3 s), the preset applied, a --set after it wins
    r = subprocess.run([sys.executable, "-m", "ice_melt_sim.cli", "run", "ice_spike", "--paper-scale", "--device", "cpu",
                        "--duration", "0.0167", "--set", "thermal_time_scale=100", "--out", str(tmp_path), "--no-progress"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    first = r.stderr.splitlines()[0]
    n = int(first.split(":")[1].split("particles")[0].replace(",", ""))
    assert 20_800 <= n <= 20_800 + 7148  # the ice, and room for what the nozzle pours
    assert "done: t=0.017 s" in r.stderr

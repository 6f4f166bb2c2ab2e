"""A substep with no water skips the water's passes after its listing (Solver.skip_dry_water,
wp.capture_if on the listed count): every one of them walks the water list, or what the water
marked, and does nothing without it. The tests compare the skip with every pass launched, bit for
bit on the CPU (graphs captured, so the conditional node is replayed), through the substeps where
water appears (a block melting in warm air) and where the last of it freezes (a drop on cold ice),
with each pressure model.
"""

import numpy as np
import pytest

from conftest import DEVICE, assert_same_runs
from ice_melt_sim.solver import Simulation
from scenes import box, scene

D = 0.01


def melting_block(model):
    # a 4-voxel block at 273.1 K on a table in 330 K air, heat sped up 2000x: its surface melts
    # within a few steps and the water runs down it
    return scene([box("table", "rigid", (0.08, 0.08, 0.02), (0, 0, -0.01), 273.15, thermal={"mode": "insulated"}),
                  box("block", "ice", (4 * D,) * 3, (0, 0, 2 * D), 273.1)],
                 voxel_size_m=D, time_step_s=0.005, thermal_time_scale=2000.0,
                 ambient={"temperature_k": 330.0, "heat_transfer_coefficient_w_m2k": 500.0},
                 solver={"pressure_model": model, "pressure_warm_start": model == "dfsph",
                         "pressure_warm_start_from_iterations": 0})


def freezing_drop(model):
    # a 2-voxel drop at 273.2 K on a 200 K slab in 200 K air, heat sped up 2000x: the drop
    # freezes to the slab, and then there is no water left
    return scene([box("slab", "ice", (6 * D, 6 * D, 2 * D), (0, 0, D), 200.0, pinned=True),
                  box("drop", "water", (2 * D,) * 3, (0, 0, 3 * D), 273.2)],
                 voxel_size_m=D, time_step_s=0.005, thermal_time_scale=2000.0,
                 ambient={"temperature_k": 200.0, "heat_transfer_coefficient_w_m2k": 50.0},
                 solver={"pressure_model": model, "pressure_warm_start": model == "dfsph",
                         "pressure_warm_start_from_iterations": 0})


def run_both(make, steps):
    sims = []
    for skip in (True, False):
        sim = Simulation(make(), device=DEVICE)
        sim.solver.skip_dry_water = skip
        sims.append(sim)
    a, b = sims
    water = []
    for _ in range(steps):
        a.step()
        b.step()
        water.append(a.last_stats.n_water)
        assert_same_runs([a.state.x.numpy(), a.state.v.numpy(), a.state.temperature.numpy(), a.enthalpy()],
                         [b.state.x.numpy(), b.state.v.numpy(), b.state.temperature.numpy(), b.enthalpy()], DEVICE)
    assert a.last_stats.total_energy_j == pytest.approx(b.last_stats.total_energy_j, rel=1e-12)
    return np.array(water), a


@pytest.mark.parametrize("model", ["dfsph", "tait"])
def test_skipping_dry_substeps_changes_nothing_as_water_appears(model):
    water, sim = run_both(lambda: melting_block(model), 40)
    assert water[0] == 0 and water[-1] > 5, water  # dry steps first, then melt water
    assert sim.graph_captures >= 1  # (the conditional node was captured and replayed)


@pytest.mark.parametrize("model", ["dfsph", "tait"])
def test_skipping_dry_substeps_changes_nothing_as_the_last_water_freezes(model):
    water, _ = run_both(lambda: freezing_drop(model), 40)
    assert water[0] > 0 and water[-1] == 0, water  # wet steps first, then dry

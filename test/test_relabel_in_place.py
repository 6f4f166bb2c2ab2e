"""A step's relabelling in place (RigidBodies.relabel_in_place, Simulation._finish_relabel): where
the components are the bodies there were, in their order, it assigns the particles' slots and the
bodies' sums on the device with no host read; where they are not (a body splits, drops freeze
apart) the full relabelling runs from the same labels after the step's statistics. Either way the
bodies, ids and particles are those of the full relabelling every step: bit for bit on the CPU."""

import numpy as np
import pytest

from conftest import DEVICE, assert_same_runs
from ice_melt_sim.solver import Simulation


def _run(name, overrides, steps, in_place):
    sim = Simulation(name, overrides=overrides, device=DEVICE)
    sim.relabel_in_place = in_place
    ids = []
    for _ in range(steps):
        sim.step()
        ids.append(tuple(b.id for b in sim.bodies()))
    p = sim.particles()
    bodies = sim.bodies()
    out = [p["position"], p["velocity"], p["body_id"], sim.enthalpy(),
           np.array([b.center_of_mass_m for b in bodies]), np.array([b.orientation_xyzw for b in bodies]),
           np.array([b.linear_velocity_m_s for b in bodies]), np.array([b.mass_kg for b in bodies])]
    return sim, out, ids


@pytest.mark.parametrize("name,overrides,steps", [
    # Fig. 9 at 1 cm: hot water melts the statue's legs and it splits in two (the full relabelling
    # that step), then both parts melt (in place)
    ("statue_in_hot_water", ["voxel_size_m=0.01"], 60),
    # Fig. 10 at 6 mm: drops freeze onto the pinned block (ice of no body joining one: in place)
    ("ice_spike", ["voxel_size_m=0.006"], 150),
    # Fig. 8 at 4 mm: the heater melts the pinned figure's two bodies (in place)
    ("heater_behind_object", ["voxel_size_m=0.004"], 60),
])
def test_the_relabelling_in_place_gives_the_full_relabellings_bodies(name, overrides, steps):
    fast, a, ids_a = _run(name, overrides, steps, True)
    full, b, ids_b = _run(name, overrides, steps, False)
    assert ids_a == ids_b
    assert fast.relabels_in_place > 5 and full.relabels_in_place == 0
    # it held where it could, and fell back where the bodies changed
    assert fast.relabels_in_place_missed < fast.relabels_in_place
    if name == "statue_in_hot_water":
        assert fast.last_stats.n_bodies == 2 and fast.relabels_in_place_missed >= 1
    assert_same_runs(a, b, DEVICE)

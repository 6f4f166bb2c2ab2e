"""Rigid objects that neither conduct heat nor move keep only their voxels within reach of their
outside (solver.hollow_rigid_objects, model.hollow_mask): no process reads deeper into a solid
(model.shell_depth_voxels), so a scene gives the same results with or without the interior, bit
for bit on the CPU, where Warp runs threads in order (conftest.assert_same_runs)."""

import numpy as np
import pytest

from conftest import DEVICE, assert_same_runs
from ice_melt_sim.solver import Simulation
from ice_melt_sim.solver.model import shell_depth_voxels
from ice_melt_sim.solver.voxelize import shell_mask
from scenes import DOWN, box, scene

D = 0.01


def test_the_shell_is_every_voxel_within_its_depth_of_the_outside():
    # against a brute-force search on random blobs (holes, several pieces, one voxel thick parts)
    rng = np.random.default_rng(3)
    for _ in range(12):
        occ = rng.random(rng.integers(1, 12, 3)) < rng.uniform(0.6, 1.0)
        ijk = np.argwhere(occ) - 4
        depth = int(rng.integers(1, 4))
        have = set(map(tuple, ijk.tolist()))
        r = range(-depth, depth + 1)
        want = [any((i + a, j + b, k + c) not in have for a in r for b in r for c in r) for i, j, k in ijk.tolist()]
        np.testing.assert_array_equal(shell_mask(ijk, depth), want)


def _thick_floor_scene(**kw):
    """A floor 12 voxels thick (insulated), a hot cube 12 voxels wide beside the water on it (fixed
    at 330 K), an ice cube dropped into the water and a lamp on the floor:
    water, ice, the contacts, heat from a fixed solid, the photons and the wetted films all meet a
    thick solid."""
    floor = box("floor", "rigid", (0.16, 0.16, 0.12), (0, 0, -0.06), 293.15)
    hot = box("hot", "rigid", (0.12, 0.12, 0.12), (0, 0.10, 0.06), 330.0, thermal={"mode": "fixed"})
    water = box("water", "water", (0.08, 0.06, 0.03), (0, 0.01, 0.015), 290.0)
    ice = box("ice", "ice", (0.03, 0.03, 0.03), (0.0, 0.0, 0.06), 265.0)
    lamp = {"name": "lamp", "pose": {"position_m": [0.05, -0.05, 0.15], "orientation_xyzw": DOWN},
            "radius_m": 0.03, "photons_per_step": 2000}
    return scene([floor, hot, water, ice], voxel_size_m=D, time_step_s=1 / 60, thermal_time_scale=50.0,
                 ambient={"temperature_k": 300.0, "heat_transfer_coefficient_w_m2k": 20.0},
                 heat_sources=[lamp], **kw)


def _run(hollow, steps, overrides=()):
    sim = Simulation(_thick_floor_scene(), overrides=[f"solver.hollow_rigid_objects={hollow}", *overrides],
                     device=DEVICE)
    for _ in range(steps):
        sim.step()
    p = sim.particles()
    free = p["phase"] != 2
    s = sim.last_stats
    out = [p[k][free] for k in ("position", "velocity", "temperature_k", "phase", "body_id")]
    out.append(sim.enthalpy()[free])
    books = np.array([s.total_energy_j, s.energy_in_air_j, s.energy_in_fixed_j, s.energy_in_sources_j,
                      s.radiation_emitted_j, s.radiation_blocked_j, s.radiation_lost_j, s.ice_mass_kg,
                      s.water_mass_kg, s.n_bodies])
    return sim, out, books


@pytest.mark.parametrize("model", ["tait", "dfsph"])
def test_a_scene_runs_the_same_without_the_insides_of_its_thick_solids(model):
    overrides = [] if model == "tait" else ["solver.pressure_model=dfsph", "solver.adaptive_cfl=true"]
    hollow, a, books_a = _run(True, 25, overrides)
    whole, b, books_b = _run(False, 25, overrides)
    counts = dict(zip(whole.model.object_names, whole.model.object_counts))
    kept = dict(zip(hollow.model.object_names, hollow.model.object_counts))
    depth = shell_depth_voxels(whole.scene)
    assert depth == 5  # (the default settings: the wetted films' 3.08 d, rounded up, plus one)
    # the floor, 16 x 16 x 12: its top 5 and bottom 5 layers and a rim 5 wide in the 2 between;
    # the hot block (fixed at 330 K), 12 x 12 x 12: all but its middle 2 x 2 x 2
    assert counts["floor"] == 16 * 16 * 12 and kept["floor"] == 16 * 16 * 10 + (16 * 16 - 6 * 6) * 2
    assert counts["hot"] == 12**3 and kept["hot"] == 12**3 - 2**3
    assert kept["water"] == counts["water"] and kept["ice"] == counts["ice"]
    # something happened: the cube fell into the water, heat came from the hot block and the lamp
    s = hollow.last_stats
    assert s.energy_in_fixed_j > 1.0 and s.radiation_emitted_j > 0.0
    assert a[0][a[3] == 0][:, 2].min() < 0.045  # (the cube's lowest particle, released at 0.045 m)
    assert_same_runs(a, b, DEVICE)
    # the statistics sum over every particle, block by block: with fewer rigid particles the
    # blocks group the same terms otherwise, so their sums agree to rounding (a float64 sum of
    # ~5,000 terms), not bit for bit
    np.testing.assert_allclose(books_a, books_b, rtol=1e-12)


def test_a_conducting_solid_keeps_its_inside():
    sc = _thick_floor_scene()
    sc["objects"][0]["thermal"] = {"mode": "conducting"}
    sim = Simulation(sc, device=DEVICE)
    assert sim.model.object_counts[0] == 16 * 16 * 12


def test_an_object_too_large_for_the_dense_grid_keeps_every_voxel():
    ijk = np.argwhere(np.ones((12, 12, 12), bool))
    assert shell_mask(ijk, 5).sum() == 12**3 - 2**3
    assert shell_mask(ijk, 5, max_cells=1000).all()  # (its padded box: 24^3 cells)

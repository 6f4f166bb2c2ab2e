"""The water's area in the air (solver/exposed_area.py, water_area): Newton cooling of a settled pool
through its free surface against h A (T - T_air), and a free drop's area against the sphere of its
volume. The paper's face count (6 - n) d^2 alone finds a settled pool covered everywhere (water is not
on a lattice: 7-11 neighbours within 1.4 d), so before this rule a pool of hot water never lost heat
to the air."""

import math

import numpy as np
import pytest

from conftest import DEVICE
from ice_melt_sim.solver import Simulation
from scenes import box, scene

H_AIR = 10.0  # [W/(m^2 K)]
T_WATER, T_AIR = 300.0, 280.0


def pool(d, model):
    # 10 x 10 cm of water 5 cm deep in an insulated tank (walls one voxel thick), 20 K above the air
    tank = {"name": "tank", "material": "rigid", "temperature_k": T_WATER, "thermal": {"mode": "insulated"},
            "shape": {"type": "open_box", "size_m": [0.1 + 2 * d, 0.1 + 2 * d, 0.1], "wall_thickness_m": d},
            "pose": {"position_m": [0, 0, 0.05 - d]}}
    return scene([tank, box("water", "water", (0.1, 0.1, 0.05), (0, 0, 0.025), T_WATER)], voxel_size_m=d,
                 time_step_s=1 / 60, ambient={"temperature_k": T_AIR, "heat_transfer_coefficient_w_m2k": H_AIR},
                 solver={"pressure_model": model})


def water_area(sim) -> tuple[float, float]:
    """(the water's area in the air by water_area, by the face count alone) [m^2], this step's."""
    n = sim.state.n
    water = sim.state.phase.numpy()[:n] == 1
    d = sim.scene.voxel_size_m
    faces = np.maximum(6 - sim.solver.n_touch.numpy()[:n][water], 0).sum() * d * d
    return float(sim.solver.area_air.numpy()[:n][water].sum()), float(faces)


@pytest.mark.parametrize("model", ["tait", "dfsph"])
def test_a_settled_pool_loses_heat_to_the_air_through_its_surface(model):
    # Settled for 1 s (the lattice's start packs the surface layer, summed densities squeeze it 1.4
    # particles to a d^2), then the air's heat over 0.5 s against h A (T_air - T) with A = 0.01 m^2,
    # the tank's inside. Measured 2026-12-24 (CPU, d = 1 cm): the area 0.972 (tait) and 0.958 (dfsph)
    # of 0.01 m^2 at 1 s, the heat rate 0.966 and 0.959 of h A dT; at d = 5 mm 0.986 and 0.997 (both).
    # Bound 6 %: the water held off the walls' faces leaves the ring of columns beside them short
    # of a column's area (at 1 cm that ring is 36 % of the surface). Water's temperature falls by
    # ~0.002 K in the window: its mean is used.
    sim = Simulation(pool(0.01, model), device=DEVICE)
    sim.step(60)
    area, faces = water_area(sim)
    e0, t0 = sim.last_stats.energy_in_air_j, sim.time_s
    temps = []
    for _ in range(30):
        sim.step()
        p = sim.particles()
        temps.append(p["temperature_k"][p["phase"] == 1].mean())
    rate = (sim.last_stats.energy_in_air_j - e0) / (sim.time_s - t0)
    expected = H_AIR * 0.01 * (T_AIR - np.mean(temps))
    assert area == pytest.approx(0.01, rel=0.06), area
    assert rate == pytest.approx(expected, rel=0.06), (rate, expected)
    assert faces < 0.05 * 0.01, faces  # what the face count alone gives: the pool all but covered


def test_a_free_drop_keeps_most_of_a_spheres_area_and_a_lone_particle_its_six_faces():
    # A sphere of water of radius 6 voxels (d = 5 mm, 912 particles) in zero gravity, held together by
    # Eq. 4, after 1 s, against 4 pi r^2 of the sphere of its volume. Measured 2026-12-24 (CPU): 0.778
    # (tait; dfsph 0.813), 0.683 at radius 4 voxels, 0.53 at 2.5 (the drop packs to 0.88-0.98 of its
    # radius under Eq. 4, and the kernel's width, 2 d, rounds off a curved surface's gradient: the
    # estimate converges with r / d). The face count alone gave 0. Bounds: 0.70-1.05.
    d = 0.005
    drop = {"name": "drop", "material": "water", "temperature_k": T_WATER, "shape": {"type": "sphere", "radius_m": 6 * d},
            "pose": {"position_m": [0, 0, 0.1]}}
    sim = Simulation(scene([drop], voxel_size_m=d, time_step_s=1 / 60, gravity_m_s2=[0, 0, 0],
                           ambient={"temperature_k": T_AIR, "heat_transfer_coefficient_w_m2k": H_AIR},
                           domain={"min_m": [-0.1, -0.1, 0.0], "max_m": [0.1, 0.1, 0.2]}), device=DEVICE)
    n = sim.last_stats.n_water
    sim.step(60)
    area, faces = water_area(sim)
    sphere = 4 * math.pi * (3 * n / (4 * math.pi)) ** (2 / 3) * d * d
    assert 0.70 < area / sphere < 1.05, area / sphere
    assert faces < 0.05 * sphere
    # one particle alone: no gradient, so the face count's six faces
    lone = Simulation(scene([box("drop", "water", (0.01,) * 3, (0, 0, 0.1), T_WATER)], voxel_size_m=0.01,
                            time_step_s=1 / 60, gravity_m_s2=[0, 0, 0],
                            ambient={"temperature_k": T_AIR, "heat_transfer_coefficient_w_m2k": H_AIR},
                            domain={"min_m": [-0.1, -0.1, 0.0], "max_m": [0.1, 0.1, 0.2]}), device=DEVICE)
    assert lone.last_stats.n_water == 1
    e0 = lone.last_stats.energy_in_air_j
    lone.step()
    assert water_area(lone) == (0.0, pytest.approx(6e-4))
    t = lone.particles()["temperature_k"][0]
    assert lone.last_stats.energy_in_air_j - e0 == pytest.approx(H_AIR * 6e-4 * (T_AIR - T_WATER) / 60, rel=0.01)
    assert t < T_WATER

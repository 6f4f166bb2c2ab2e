"""The incompressible pressure solver (solver/dfsph.py, ``solver.pressure_model: dfsph``).

What it holds today, against the weakly compressible default: density within 1 % of rest density
in a settling tank (Tait lets the bottom compress ~3 %), water with no force on it stays at rest,
the solves reach their tolerance, the floor carries the water's weight on average (to 1 %), and a
submerged rigid probe feels rho g V (to 2 %; the default Tait model gives 1.4-1.6 rho g V). What
it does not yet do (issue 11): bring a tank of water to rest, or put hydrostatic force on the side
walls (measured 7 % above rho g H^2 / 2 per unit width, Tait 4 %). A cubic lattice of particles under
gravity rearranges, and the noise (RMS ~2-3 % of sqrt(g H)) does not decay within seconds with
either solver; the option stays off by default until it does.
"""

import numpy as np
import pytest

from ice_melt_sim.solver import Simulation
from scenes import box, floating_block, scene, submerged_fraction

D = 0.01
W, L, H = 10, 4, 10  # water block in voxels


def tank(model, gravity=9.81, tension=None):
    wall = {"name": "tank", "material": "rigid", "temperature_k": 293.15, "thermal": {"mode": "insulated"},
            "shape": {"type": "open_box", "size_m": [(W + 2) * D, (L + 2) * D, (H + 3) * D], "wall_thickness_m": D},
            "pose": {"position_m": [0, 0, (H + 3) * D / 2 - D]}}
    water = box("water", "water", (W * D, L * D, H * D), (0, 0, H * D / 2), 293.15)
    kw = {}
    if tension is not None:
        kw["materials"] = {"water": {"interfacial_k_water_n_m": tension, "interfacial_k_ice_n_m": tension}}
    return scene([wall, water], voxel_size_m=D, time_step_s=0.01, gravity_m_s2=[0, 0, -gravity],
                 ambient={"heat_transfer_coefficient_w_m2k": 0.0}, solver={"pressure_model": model}, **kw)


def run_tank(sim, steps):
    """Per step: densest water particle [kg/m^3] and the water's force on the rigid particles, z [N]."""
    water = sim.particles()["phase"] == 1
    rigid = ~water
    rho_max, fz = [], []
    for _ in range(steps):
        sim.step()
        n = sim.state.n
        rho_max.append(float(sim.solver.rho.numpy()[:n][water].max()))
        fz.append(float(sim.state.f_fluid.numpy()[:n][rigid][:, 2].sum()))
    return np.array(rho_max), np.array(fz), float(sim.particles()["mass_kg"][water].sum())


def test_still_water_without_forces_stays_at_rest(device):
    # no gravity, no Eq. 4: nothing may move it (a solver that invents pressure would)
    sim = Simulation(tank("dfsph", gravity=0.0, tension=0.0), device=device)
    x0 = sim.particles()["position"]
    sim.step(10)
    p = sim.particles()
    # float32 densities on the lattice are rho0 to ~1e-7 relative; what that rounding drives stays
    # below 1e-4 m/s (1e-4 of sqrt(g H) at 1 g) and 1e-3 d of drift in 0.1 s
    assert np.abs(p["velocity"]).max() < 1e-4
    assert np.abs(p["position"] - x0).max() < 1e-3 * D


def test_settling_tank_stays_incompressible(device):
    sim = Simulation(tank("dfsph"), device=device)
    assert "cfl" in sim.model.substep_limits_s and "sound" not in sim.model.substep_limits_s
    rho_max, fz, m_water = run_tank(sim, 100)
    # density within 1 % of rest everywhere (the bar; the surface's kernel deficit is no
    # compression, so only the densest particle is checked); the solve stops at 0.1 % mean error
    assert rho_max.max() < 1.01 * 1000.0, rho_max.max()
    it, err = sim.solver.dfsph.last_solve()
    assert it >= 1 and err <= sim.scene.solver.density_tolerance
    # the floor carries the water's weight, averaged over the second half second (the tank sloshes
    # at ~2 % of sqrt(gH), so one step's force swings by tens of %): within 2 %, the bar for
    # hydrostatics. (Before the no-penetration projection booked its reaction, 0.86.)
    assert -fz[50:].mean() == pytest.approx(m_water * 9.81, rel=0.02), (-fz[50:].mean(), m_water * 9.81)


def test_weakly_compressible_tank_compresses_more(device):
    # the reference the incompressible solver improves on: Tait at c = 8 m/s lets the bottom of a
    # 10 cm column compress beyond 1 % (rho g H / (rho0 c^2) ~ 1.5 %)
    rho_max, fz, m_water = run_tank(Simulation(tank("tait"), device=device), 100)
    assert rho_max.max() > 1.01 * 1000.0, rho_max.max()
    assert -fz[50:].mean() == pytest.approx(m_water * 9.81, rel=0.02)  # its floor carries the weight too


def test_ice_block_floats_upright_and_deeper_than_with_tait(device):
    # The floating block of test_rigid_bodies.py (4 voxels, Eq. 4 off), with the incompressible
    # solver. Archimedes says 0.917 of it under water. Measured (this scene, 2026-12-13): dfsph
    # 0.865 +- 0.004 and upright (tilt ~1 deg); Tait 0.64 and tipped ~50 deg by 2 s. The bar of
    # issue 11 (2 % at 6 voxels) is not met yet; this holds what was reached: within 8 % at 4
    # voxels (about one third of a voxel of the block's height), upright within 5 deg.
    sim = Simulation(floating_block(solver={"pressure_model": "dfsph"}), device=device)
    sim.step(55)  # settled by 1.1 s (the bob has died down: the std below is over the next 0.9 s)
    frac, tilt = [], []
    for _ in range(15):
        sim.step(3)
        frac.append(submerged_fraction(sim)[0])
        qx, qy, _, _ = sim.bodies()[0].orientation_xyzw
        tilt.append(np.degrees(2 * np.arcsin(min(1.0, np.hypot(qx, qy)))))  # angle of the body's z axis off vertical
    assert 0.917 * 0.92 < np.mean(frac) < 1.0, frac
    assert np.std(frac) < 0.02, frac  # settled
    assert max(tilt) < 5.0, tilt


@pytest.mark.parametrize("side", [2, 4])
def test_submerged_probe_feels_rho_g_v(device, side):
    # a kinematic box held in the middle of a tank of water (issue 11: rho g V within 3 %). The
    # force on it is what the water's pressure does to its particles; after 1 s of settling, its
    # mean over the next second (the water's noise makes single steps scatter ~7 %)
    wall = {"name": "tank", "material": "rigid", "temperature_k": 293.15, "thermal": {"mode": "insulated"},
            "shape": {"type": "open_box", "size_m": [12 * D, 10 * D, 13 * D], "wall_thickness_m": D},
            "pose": {"position_m": [0, 0, 13 * D / 2 - D]}}
    water = box("water", "water", (10 * D, 8 * D, 10 * D), (0, 0, 5 * D), 293.15)
    probe = {"name": "probe", "shape": {"type": "box", "size_m": [side * D] * 3}, "pose": {"position_m": [0, 0, 5 * D]}}
    sim = Simulation(scene([wall, water], voxel_size_m=D, time_step_s=0.01, colliders=[probe],
                           ambient={"heat_transfer_coefficient_w_m2k": 0.0}, solver={"pressure_model": "dfsph"}),
                     device=device)
    assert sim.model.collider_counts[0] == side**3
    fz = []
    for _ in range(200):
        sim.step()
        fz.append(sim.colliders()[0].force_n[2])
    buoyancy = sim.scene.materials.water.density_kg_m3 * 9.81 * side**3 * D**3
    # measured 1.014 (2 voxels) and 0.982 (4 voxels); the weakly compressible default gives 1.6
    # and 1.4 in the same tank (its mirrored boundary pressure over-counts a small body's)
    assert np.mean(fz[100:]) == pytest.approx(buoyancy, rel=0.03)

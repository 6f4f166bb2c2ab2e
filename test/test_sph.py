"""Meltwater SPH: hydrostatics in a tank, and Eq. 4 drops on ice."""

import numpy as np
import pytest

from ice_melt_sim.solver import Simulation
from scenes import box, scene

D = 0.01
G = 9.81


def tank_scene(**kw):
    tank = {"name": "tank", "material": "rigid", "temperature_k": 293.15,
            "shape": {"type": "open_box", "size_m": [0.08, 0.08, 0.16], "wall_thickness_m": 0.01},
            "pose": {"position_m": [0, 0, 0.08]}}
    water = box("water", "water", (0.06, 0.06, 0.10), (0, 0, 0.06), 293.15)
    return scene([tank, water], voxel_size_m=D, time_step_s=0.02,
                 ambient={"heat_transfer_coefficient_w_m2k": 0.0}, **kw)


@pytest.fixture(scope="module")
def settled_tank():
    sim = Simulation(tank_scene(), device="cpu")
    x0 = sim.particles()["position"]
    samples = []
    sim.step(25)  # 0.5 s: the start-up pressure wave (period 2H/c ~ 25 ms) has died down
    for _ in range(10):
        sim.step(2)
        p = sim.particles()
        w = p["phase"] == 1
        n = sim.state.n
        samples.append({
            "p": p, "w": w,
            "rho": sim.solver.rho.numpy()[:n][w],
            "pressure": sim.solver.pressure.numpy()[:n][w],
            "f_fluid": sim.state.f_fluid.numpy()[:n],
        })
    return sim, x0, samples


def test_water_column_does_not_leak(settled_tank):
    sim, x0, samples = settled_tank
    for s in samples:
        xw = s["p"]["position"][s["w"]]
        # inner faces of the tank: walls at |x|, |y| = 0.03 m, floor at z = 0.01 m. A water particle
        # centre stays at least ~half a voxel inside; none may reach the wall particles' plane.
        assert np.abs(xw[:, :2]).max() < 0.035
        assert xw[:, 2].min() > 0.005
        assert len(xw) == 360


def test_water_column_density_and_rest(settled_tank):
    sim, x0, samples = settled_tank
    for s in samples:
        # Tait with c = 8 m/s compresses by at most g H / c^2 = 1.5 % at the bottom; the free
        # surface reads low (kernel deficiency). The mean must stay within 1 %.
        assert abs(s["rho"].mean() / 1000.0 - 1.0) < 0.01
        speed = np.linalg.norm(s["p"]["velocity"][s["w"]], axis=1)
        # at rest: residual noise only. RMS speed 0.05 m/s is ~5 % of sqrt(2 g H), the speed a
        # particle falling the column's height would have; drift would show as a growing RMS.
        assert np.sqrt(np.mean(speed**2)) < 0.06
    # no drift: the column's centre of mass stays where it settled (within a tenth of a voxel)
    coms = [s["p"]["position"][s["w"]].mean(axis=0) for s in samples]
    assert np.linalg.norm(coms[-1] - coms[0]) < 0.1 * D


def test_hydrostatics(settled_tank):
    sim, x0, samples = settled_tank
    mass = 360 * 1000.0 * D**3
    fz, slopes = [], []
    for s in samples:
        rigid = s["p"]["phase"] == 2
        fz.append(s["f_fluid"][rigid][:, 2].sum())
        z = s["p"]["position"][s["w"]][:, 2]
        pr = s["pressure"]
        # below the surface layers (the top ~2 h read low from kernel truncation): dp/dz = -rho g
        deep = z < z.max() - 2 * 2 * D
        slope = np.polyfit(z[deep], pr[deep], 1)[0]
        slopes.append(slope)
    # the water's whole weight rests on the tank: the time-averaged vertical force of the water on
    # the tank equals -M g. Sloshing noise averages out over 10 samples; 3 % bounds what remains.
    assert np.mean(fz) == pytest.approx(-mass * G, rel=0.03), np.mean(fz)
    # WCSPH pressure is noisy particle by particle; the fitted gradient within 15 % of rho g
    assert np.mean(slopes) == pytest.approx(-1000.0 * G, rel=0.15), slopes

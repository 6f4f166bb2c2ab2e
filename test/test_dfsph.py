"""The incompressible pressure solver (solver/dfsph.py, ``solver.pressure_model: dfsph``).

What it holds today, against the weakly compressible default: density within 1 % of rest density
in a tank (Tait lets the bottom compress ~3 %), still water comes to rest (RMS below 0.5 % of
sqrt(g H) from 1 s on in the 10 cm test tank; Tait, with its default walls, 1.2 % at 1 s), hydrostatic force on the floor
to 3 % and the walls to 2 % (+x) and 6 % (+y, a narrow tank), water with no force on it stays at rest, the
solves reach their tolerance, an ice block floats upright. What it does not yet do (issue 11):
the rest bar in a tank 10 voxels wide (0.51 % after 1 s), and rho g V on a small submerged probe
(0.8-0.9 of it with the consistent cubic kernel; the previous poly6/spiky pair gave 1.0 but never
let a tank come to rest). With ``boundary_pressure: extrapolated`` (dfsph's option, Tait's
default; not dfsph's: the still tank's noise decays later, and a narrow tank's floor reads 0.90 of
rho g H over the water's footprint, the strips under the walls taking the rest) the probe feels
rho g V to 2 %, a floating block sits at
Archimedes' draft by the water's volume to 2 % and stays upright, a tall slab rolls where a cube
stays upright (in gravity 3 degrees off the lattice), and a drop under ice falls.
"""

import numpy as np
import pytest

from ice_melt_sim.solver import Simulation
from conftest import assert_same_runs
from scenes import MARTIN_MOYCE_Z, box, dam_break, dam_break_fronts, float_readings, floating_block, scene

D = 0.01
W, L, H = 10, 4, 10  # water block in voxels


def tank(model, gravity=9.81, tension=None, depth=H, width=L):
    """A W x width x depth voxel block of water at rest in an open box one voxel thick."""
    wall = {"name": "tank", "material": "rigid", "temperature_k": 293.15, "thermal": {"mode": "insulated"},
            "shape": {"type": "open_box", "size_m": [(W + 2) * D, (width + 2) * D, (depth + 3) * D],
                      "wall_thickness_m": D},
            "pose": {"position_m": [0, 0, (depth + 3) * D / 2 - D]}}
    water = box("water", "water", (W * D, width * D, depth * D), (0, 0, depth * D / 2), 293.15)
    kw = {}
    if tension is not None:
        kw["materials"] = {"water": {"interfacial_k_water_n_m": tension, "interfacial_k_ice_n_m": tension}}
    return scene([wall, water], voxel_size_m=D, time_step_s=0.01, gravity_m_s2=[0, 0, -gravity],
                 ambient={"heat_transfer_coefficient_w_m2k": 0.0}, solver={"pressure_model": model}, **kw)


def run_tank(sim, steps, depth=H, mean_from=None):
    """Step a tank and record, per step: "rho_max" the densest water particle [kg/m^3], "f" the
    fluid force on every particle [N] (n x 3; the step's last substep's), "rms" the water's RMS
    speed over sqrt(g depth), "v_max" its fastest particle [m/s] and, with dfsph, "iterations" of
    the last solve. Also "water" (mask) and "m_water" [kg]. mean_from: from that step on, "f_mean"
    is the fluid force averaged over every substep, in time (the sim launched, graph=False, so
    that each substep passes through Simulation._substep, which this wraps). The last substep's
    force is not that mean: in the 10 x 10 x 10 dfsph tank, a mean of one sample a step read the
    tank's load at 0.980-1.021 of the water's weight over six realisations where every
    substep's mean reads 1.0000 (CPU, 2026-12-24); the water's momentum, taken over the same
    second, gives 1.00007."""
    water = sim.particles()["phase"] == 1
    rec = {"rho_max": [], "f": [], "rms": [], "v_max": [], "iterations": []}
    n0 = sim.state.n
    mean = {"f": np.zeros((n0, 3)), "t": 0.0, "on": False}
    if mean_from is not None:
        assert not sim.graph, "a substep's mean needs the substeps launched (Simulation(graph=False))"
        substep = sim._substep

        def measured(heat_dt):
            substep(heat_dt)
            if mean["on"]:
                mean["f"] += sim.state.f_fluid.numpy()[:n0] * sim.dt_sub
                mean["t"] += sim.dt_sub

        sim._substep = measured
    for k in range(steps):
        mean["on"] = mean_from is not None and k >= mean_from
        sim.step()
        n = sim.state.n
        v = sim.particles()["velocity"][water]
        rec["rms"].append(np.sqrt((v**2).sum(1).mean()) / np.sqrt(9.81 * depth * D))
        rec["v_max"].append(float(np.sqrt((v**2).sum(1).max())))
        rec["rho_max"].append(float(sim.solver.rho.numpy()[:n][water].max()))
        rec["f"].append(sim.state.f_fluid.numpy()[:n].copy())  # (on the CPU numpy() is a view of the live array)
        if sim.solver.dfsph is not None:
            rec["iterations"].append(sim.solver.dfsph.last_solve()[0])
    out = {k: np.array(v) for k, v in rec.items()}
    out["water"], out["m_water"] = water, float(sim.particles()["mass_kg"][water].sum())
    if mean_from is not None:
        out["f_mean"] = mean["f"] / mean["t"]
    return out


def tank_loads(x, f, rigid, width=L, depth=H):
    """The fluid force f [N] (n x 3) on the tank's particles facing the water, against
    hydrostatics: (all of the tank's vertical load, the floor under the water against rho g H A,
    the +x wall beside it against rho g H^2 / 2 per unit width, the +y wall the same)."""
    floor = rigid & (x[:, 2] < 0) & (np.abs(x[:, 0]) < W / 2 * D) & (np.abs(x[:, 1]) < width / 2 * D)
    wall_x = rigid & (x[:, 0] > W / 2 * D) & (np.abs(x[:, 1]) < width / 2 * D) & (x[:, 2] > 0)
    wall_y = rigid & (x[:, 1] > width / 2 * D) & (np.abs(x[:, 0]) < W / 2 * D) & (x[:, 2] > 0)
    rho_g, h = 1000.0 * 9.81, depth * D
    return (-f[rigid, 2].sum(), -f[floor, 2].sum() / (rho_g * h * W * D * width * D),
            f[wall_x, 0].sum() / (rho_g * h**2 / 2 * width * D), f[wall_y, 1].sum() / (rho_g * h**2 / 2 * W * D))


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


def test_still_water_comes_to_rest_incompressible_and_hydrostatic(device):
    # Issue 11, item 1: a 10 x 4 x 10 voxel tank of water at rest, default Eq. 4, 2 s.
    sim = Simulation(tank("dfsph"), device=device, graph=False)
    assert "cfl" in sim.model.substep_limits_s and "sound" not in sim.model.substep_limits_s
    x = sim.particles()["position"]
    run = run_tank(sim, 200, mean_from=100)  # forces: every substep's, over the second second
    rigid, m_water = ~run["water"], run["m_water"]
    load, floor, wall_x, wall_y = tank_loads(x, run["f_mean"], rigid)
    rms, rho_max = run["rms"], run["rho_max"]
    # The voxel lattice rearranges as it takes its own weight; with the consistent kernel pair of
    # dfsph.py the noise decays (poly6 densities with spiky gradients kept 2-3 % forever). Measured
    # 2026-12-18 (CPU): 0.98 % at 0.5 s, 0.33 % at 1 s, 0.31 % at 1.5 s, 0.24 % at 2 s, at most
    # 0.41 % after 1 s (the 2026-12-14 reading was 0.54 % at 1 s, at most 0.55 %; which change
    # since moved it is not traced). The bar: below 0.5 % within 1 s and staying there. (In a tank 10
    # voxels wide in y, a script: 0.45 % at 1 s but 0.51 % at most after it, bench/RESULTS.md.)
    # This run is one realisation of the lattice's settling: with the water's start jittered by
    # 1 um the most after 1 s was 0.39-0.62 % on the CPU (3 of 8 above the bar) and 0.36-0.56 %
    # on an H100 (3 of 8), whatever the solves' tolerances (bench/RESULTS.md, 2026-12-23): the bar
    # is met here, not in every realisation (issue 11 stays open on it). Since the water is held
    # off the walls' voxel faces (sph.boundary_gap, 2026-12-24): at most 0.36-0.45 % after 1 s
    # over five realisations (before 0.40-0.55 %), this run 0.39 % at 1 s and 0.45 % at most.
    assert rms[100:].max() < 0.005, rms[100:].max()
    assert rms[150:].mean() < 0.004, rms[150:].mean()
    # density within 1 % of rest everywhere (the bar; measured 1000.6 kg/m^3 at most: the
    # solve stops at a mean error of 0.01 %). The surface's kernel deficit is no compression, so
    # only the densest particle is checked.
    assert max(rho_max) < 1.01 * 1000.0, max(rho_max)
    it, err = sim.solver.dfsph.last_solve()
    assert it >= 1 and err <= sim.scene.solver.density_tolerance
    # The tank carries the water's weight, exactly: every force on the water from a boundary
    # particle (pressure, viscosity, the no-penetration pass) is given back to that particle as
    # its reaction, so over a second in which the water's momentum barely changes, the tank's load
    # averaged over every substep is m g (measured 1.0000-1.0001 over three realisations, CPU,
    # 2026-12-24). A sampled mean of the step's last substep alone read 0.97-1.02 (its noise).
    # 0.1 %: ten times the measured spread; a reaction lost anywhere is more.
    assert load == pytest.approx(m_water * 9.81, rel=1e-3), (load, m_water * 9.81)
    # Pressure on the floor and walls: the force on the boundary particles facing the water (the
    # floor under it, each wall beside it) against rho g H A and rho g H^2 / 2 per unit width.
    # Over three realisations (the water's start jittered by 1 um; CPU, 2026-12-24) the floor
    # reads 1.002-1.005, the +x wall 0.967-0.977, the +y wall 0.917-0.926. Until 2026-12-24 this
    # test read the step's last substep once a step, and those readings scattered by +-2-3 % (the
    # floor 0.977-1.003, +x 0.941-0.972, +y 0.894-0.919 over five). The columns and strips at the
    # tank's corners and edges, outside the water's footprint, carry the rest of the kernel's reach
    # (a band one support radius wide, which shrinks as d / L): the +x wall is 4 voxels wide, and
    # the +y wall has every particle of the water within one support radius of a y wall, so the
    # band is half of it. Issue 11's 2 % holds for the floor here and for all three in a tank as
    # wide as it is long (below). Bounds: the floor 2 %, the +x wall 5 %, the +y wall 10 %.
    assert floor == pytest.approx(1.0, abs=0.02), floor
    assert wall_x == pytest.approx(1.0, abs=0.05), wall_x
    assert wall_y == pytest.approx(1.0, abs=0.10), wall_y


def test_still_water_in_a_square_tank_rests_with_hydrostatic_floor_and_walls(device):
    # Issue 11, item 1, whole, with dfsph and its default walls: a 10 x 10 x 10 voxel tank (1 cm
    # voxels, default Eq. 4), 3 s. Six realisations (the water's start jittered by 1 um; CPU,
    # 2026-12-24): RMS speed at 1 s 0.28-0.45 % of sqrt(g H), at most 0.39-0.45 % after 1 s and
    # 0.33-0.34 % after 2 s (two run to 4 s: 0.23-0.24 % on average over the last second); the
    # densest particle 1000.9 kg/m^3; averaged over every substep of the second second, the tank's
    # load 0.9999-1.0001 of the water's weight, the floor 1.0012-1.0027 of rho g H A, the +x wall
    # 0.981-0.987 and the +y wall 0.985-0.988 of rho g H^2 / 2 per unit width (this run, not
    # jittered, over 1-3 s as here: 1.00004, 1.0014, 0.985, 0.987; RMS at most 0.45 % after 1 s,
    # 0.33 % after 2 s; 1001.0 kg/m^3). The bars: below 0.5 % within 1 s and staying
    # there, density within 1 %, pressure within 2 %. After 2 s: 0.4 %, below the bar by more than
    # the settling's bumps after 1 s reached (0.45 %).
    sim = Simulation(tank("dfsph", width=W), device=device, graph=False)
    x = sim.particles()["position"]
    run = run_tank(sim, 300, mean_from=100)
    load, floor, wall_x, wall_y = tank_loads(x, run["f_mean"], ~run["water"], width=W)
    rms = run["rms"]
    assert rms[99] < 0.005 and rms[100:].max() < 0.005, (rms[99], rms[100:].max())
    assert rms[200:].max() < 0.004, rms[200:].max()  # still settling, not coming back
    assert max(run["rho_max"]) < 1.01 * 1000.0, max(run["rho_max"])
    assert load == pytest.approx(run["m_water"] * 9.81, rel=1e-3), (load, run["m_water"] * 9.81)
    for name, reading in (("floor", floor), ("+x wall", wall_x), ("+y wall", wall_y)):
        assert reading == pytest.approx(1.0, abs=0.02), (name, reading)


def test_weakly_compressible_tank_compresses_more_and_settles_slower(device):
    # the reference the incompressible solver improves on: Tait at c = 8 m/s lets the bottom of a
    # 10 cm column compress beyond 1 % (rho g H / (rho0 c^2) ~ 1.5 %). Its noise decays with its
    # default walls (extrapolated), but slower than dfsph's: measured 2026-12-18 (CPU) 2.15 % of
    # sqrt(g H) at 0.5 s, 1.24 % at 1 s, 0.75 % at 2 s, a mean of 0.77 % over the last 0.5 s; with
    # the mirrored walls Tait had before, 4.3-5.5 % throughout, never settling (issue 11's "still
    # water never comes to rest" was those walls' doing as much as Tait's). Bound: 1.2 % for that
    # mean (the mirrored walls' was 5.2 %), and half of the mean between 0.5 and 1 s (decaying).
    # No particle is kicked out of the walls: held off their particles' centres, water sank into
    # the square gaps between four wall particles and was shot out of them, the fastest particle
    # after 1 s 0.19, 0.68, 0.19 and 0.61 m/s in four realisations (the water's start jittered by
    # 1 um; with the boundary step bounded everywhere, 2026-12-24, this run's 0.60 m/s at 1.36 s,
    # its RMS jumping from 1.3 % to 3.8 %). Held off their voxel faces (sph.boundary_gap):
    # 0.08-0.16 m/s in the same four, and the RMS at 1 s 0.77-1.15 % (before 1.04-3.32 %) over
    # three. Bound: 0.3 m/s, half the kicks'.
    run = run_tank(Simulation(tank("tait"), device=device, graph=False), 200, mean_from=50)
    assert run["rho_max"].max() > 1.01 * 1000.0, run["rho_max"].max()
    # its tank carries the weight too: over every substep from 0.5 s, 1.0007 of it (CPU,
    # 2026-12-24; one substep a step read 1.0015), what the water's sloshing leaves; 0.5 %
    load = -run["f_mean"][~run["water"], 2].sum()
    assert load == pytest.approx(run["m_water"] * 9.81, rel=0.005), load
    assert run["rms"][150:].mean() < 0.012, run["rms"][150:].mean()
    assert run["rms"][150:].mean() < 0.5 * run["rms"][50:100].mean(), run["rms"]  # decaying
    assert max(run["v_max"][100:]) < 0.3, max(run["v_max"][100:])


def float_block(device, **solver):
    """The 4-voxel floating block (scenes.floating_block) with dfsph, settled for 1.1 s, then read
    every 3 steps over 0.9 s (scenes.float_readings; the bob has died down by then)."""
    sim = Simulation(floating_block(solver={"pressure_model": "dfsph", **solver}), device=device)
    return float_readings(sim, 55, 15)


def test_ice_block_floats_upright_and_deeper_than_with_tait(device):
    # The floating block of test_rigid_bodies.py (4 voxels, Eq. 4 off), with the incompressible
    # solver. Archimedes says 0.917 of it under water. Measured (this scene, 2026-12-14): dfsph with
    # the cubic kernel 0.945 +- 0.001 and upright (tilt 1.1 deg); with the earlier poly6/spiky pair
    # 0.865; Tait with the mirrored walls it had then 0.64 and tipped ~50 deg by 2 s (with its
    # walls extrapolated, the default since 2026-12-18: 0.873 and upright, test_rigid_bodies.py).
    # Within 4 % of Archimedes at 4 voxels (it rides
    # deep by about 0.1 voxel: the water packs closer to its faces, see the probe below); the
    # issue's 2 % at 6 voxels is not yet shown. Upright within 5 deg. What floats it is partly not
    # pressure: with free-slip walls (wall_artificial_viscosity 0) the same block sinks (fraction
    # 1.225; 0.934 with 0.05). Monaghan's term acts on approaching pairs only, so in water that is
    # never quite still it is a mean repulsion between the water and the ice, which makes up the
    # buoyancy the packing loses (bench/RESULTS.md, dam-break section).
    frac, _, tilt = float_block(device)
    assert np.mean(frac) == pytest.approx(0.917, rel=0.04), frac
    assert np.std(frac) < 0.02, frac  # settled
    assert max(tilt) < 5.0, tilt


def probe_in_tank(device, side, **solver):
    """(the fluid force's mean z over the second second of a kinematic box of side voxels held in
    the middle of a tank of water, over rho g V)."""
    wall = {"name": "tank", "material": "rigid", "temperature_k": 293.15, "thermal": {"mode": "insulated"},
            "shape": {"type": "open_box", "size_m": [12 * D, 10 * D, 13 * D], "wall_thickness_m": D},
            "pose": {"position_m": [0, 0, 13 * D / 2 - D]}}
    water = box("water", "water", (10 * D, 8 * D, 10 * D), (0, 0, 5 * D), 293.15)
    probe = {"name": "probe", "shape": {"type": "box", "size_m": [side * D] * 3}, "pose": {"position_m": [0, 0, 5 * D]}}
    sim = Simulation(scene([wall, water], voxel_size_m=D, time_step_s=0.01, colliders=[probe],
                           ambient={"heat_transfer_coefficient_w_m2k": 0.0},
                           solver={"pressure_model": "dfsph", **solver}), device=device)
    assert sim.model.collider_counts[0] == side**3
    fz = []
    for _ in range(200):
        sim.step()
        fz.append(sim.colliders()[0].force_n[2])
    return np.mean(fz[100:]) / (sim.scene.materials.water.density_kg_m3 * 9.81 * side**3 * D**3)


# The default walls' probe (boundary_pressure: akinci) is measured in bench/RESULTS.md, not
# here: 0.62 rho g V at 2 voxels, 0.82 at 4, 0.87 at 6 (2026-12-14), each the buoyancy of a box
# smaller by 0.13-0.15 d on every face (the water leans into each face with half a water
# neighbour's push). CI's time goes to the extrapolated walls' probe below, and to the rolling test.


@pytest.mark.parametrize("model", ["dfsph", "tait"])
def test_extrapolated_walls_give_a_submerged_probe_rho_g_v(device, model):
    # The 4-voxel probe with boundary_pressure: extrapolated (the water's pressure mirrored at the
    # walls, plus the hydrostatic step, sph.boundary_pressure; Tait's default, an option for
    # dfsph). Measured 2026-12-18: dfsph 1.020 (2 voxels: 1.071, not in the suite, which cannot
    # afford both; akinci: 0.82 and 0.62); Tait 1.020 (2 voxels: 1.056). The probe's faces each
    # carry 0.93-0.99 of rho g h A where akinci's carried 0.65. Issue 11's 3 % holds; 4 %: the
    # water is not quite still (the probe's sideways force reaches 0.1 rho g V), so a one-second
    # mean is noisy by about 1 %. 2026-12-24, the boundary step bounded everywhere and the water
    # held off the walls' voxel faces: dfsph 1.029, Tait 1.021 (the probe is a collider: its faces
    # hold the water off too).
    ratio = probe_in_tank(device, 4, pressure_model=model, boundary_pressure="extrapolated")
    assert ratio == pytest.approx(1.0, abs=0.04), ratio


def test_extrapolated_walls_float_a_block_upright(device):
    # The floating block with extrapolated walls. Measured 2026-12-18: by the water's volume 0.932
    # (+1.6 %; 0.925 at 6 voxels, a script), by the visible surface 0.879 +- 0.003 (0.871 at 6,
    # 0.943 at 8: the top water layer's ~0.3 d settling, see the default's test), tilt 1.2 deg (at
    # 6 voxels 1.2 deg, where akinci's walls tip it 12 deg). Bounds: 3 % by volume (the 2 %
    # is asked at 6 voxels, too slow here), 7 % visible, upright within 5 deg. 2026-12-24 (the
    # boundary step bounded everywhere, the water held off the tank's voxel faces): 0.934 by
    # volume, 0.866 visible, 3.2 deg.
    frac, by_volume, tilt = float_block(device, boundary_pressure="extrapolated")
    assert np.mean(by_volume) == pytest.approx(0.917, rel=0.03), by_volume
    assert np.mean(frac) == pytest.approx(0.917, rel=0.07), frac
    assert np.std(frac) < 0.02, frac
    assert max(tilt) < 5.0, tilt


def tilts_in_tilted_gravity(device, size_voxels, steps, **solver):
    """Tilts [deg] of a floating ice box's z axis off the vertical (-g), every 5 steps of 0.02 s.
    Gravity is 3 degrees off the tank's z axis (in the y-z plane), so a box voxelised upright on
    the lattice starts 3 degrees off its float's axis: a stable one comes back to the vertical, an
    unstable one rolls. A 8 x 8 voxel tank, water 5 deep, the box's bottom 2 voxels above the
    floor, Eq. 4 off."""
    tilt = np.radians(3.0)
    g = 9.81 * np.array([0.0, np.sin(tilt), -np.cos(tilt)])
    wall = {"name": "tank", "material": "rigid", "temperature_k": 273.15,
            "shape": {"type": "open_box", "size_m": [10 * D, 10 * D, 9 * D], "wall_thickness_m": D},
            "pose": {"position_m": [0, 0, 3.5 * D]}}
    ice = box("ice", "ice", [s * D for s in size_voxels], (0, 0, 2 * D + size_voxels[2] * D / 2), 273.15)
    water = box("water", "water", (8 * D, 8 * D, 5 * D), (0, 0, 2.5 * D), 273.15)
    sim = Simulation(scene([wall, ice, water], voxel_size_m=D, time_step_s=0.02, gravity_m_s2=list(g),
                           ambient={"heat_transfer_coefficient_w_m2k": 0.0},
                           materials={"water": {"interfacial_k_water_n_m": 0.0, "interfacial_k_ice_n_m": 0.0}},
                           solver={"pressure_model": "dfsph", **solver}), device=device)
    up = -g / 9.81
    out = []
    for _ in range(steps // 5):
        sim.step(5)
        x, y, z, w = sim.bodies()[0].orientation_xyzw
        axis = np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])  # the body's z, world
        out.append(np.degrees(np.arccos(np.clip(axis @ up, -1.0, 1.0))))
    return np.array(out)


@pytest.mark.parametrize("model", ["dfsph", "tait"])
@pytest.mark.parametrize("shape", ["tall_slab", "cube"])
def test_extrapolated_walls_roll_a_tall_slab_and_keep_a_cube_upright(device, shape, model):
    # Issue 11, item 2: upright where hydrostatics says it is stable, rolling where not. A box of
    # width b (across the tilt) and height h, density ratio s = 0.917, floats upright only if its
    # metacentre is above its centre of mass: b^2 / (12 s h) > h (1 - s) / 2, i.e. b / h >
    # sqrt(6 s (1 - s)) = 0.68. The 4 x 2 x 4 voxel slab (b / h = 0.5) must roll about its long
    # axis, the 4-voxel cube (1.0) must not. Measured 2026-12-18 (extrapolated walls): the slab
    # 8.7 deg at 0.2 s, 43.6 at 1 s, 57.4 at 1.5 s, 72.1 at 3 s (still turning to lie flat, slowly:
    # the walls' artificial viscosity); the cube 0.2-3.2 deg throughout. With dfsph's default walls
    # (akinci, 0.82 rho g V on a box) the slab did not roll: 3-15 deg over 1.5 s, riding deeper.
    # Past 45 deg and still turning is past the barrier between upright and lying.
    # The same with the default pressure model, Tait, whose walls are extrapolated by default
    # (measured 2026-12-18): the slab 4.5 deg at 0.1 s, 44.6 at 1.1 s, 57.6 at 1.5 s; the cube
    # rocks between 2.8 and 7.0 deg without rolling (Tait's water settles slower than dfsph's:
    # RMS 1.2 % of sqrt(g H) at 1 s in the still tank above), hence 10 deg for it, far from the
    # 45 deg a roll passes. On an H100 (2026-12-21) the Tait slab rolled later, where the noise
    # of its water differs: 42.9 deg at 1.5 s, 45.8 at 1.6, 62.4 at 2.0, 68.6 at 3.0; so the slab
    # runs longer with Tait (dfsph's rolled on time there: 1.5 s).
    # When the roll passes 45 deg, and how far the cube rocks, follow the noise of the water: on
    # this CPU (2026-12-24) the water's force on the boundaries summed in another order (the same
    # forces to float32 rounding) made another realisation. Tait's slab paused at 34-36 deg
    # for 0.3 s and reached 42.9 deg at 2 s, 68.6 at 3 s (before: 44.6 at 1.1 s, 69.6 at 3 s); dfsph's
    # cube rocked at 1.1-6.2 deg over 3 s (before: 0.2-3.7), without rolling. Summed in fixed
    # point (the twenty-fifth session: the same forces, rounded once) another again: Tait's cube
    # rocked to 11.0 deg at 1.3 s and back to 5.5-7.1 deg from 1.6 s to 3 s. So: the slab lies
    # past 45 deg over the run's last 0.5 s (3 s with Tait), and the cube, over the same 3 s with
    # Tait, rocks less than 15 deg (a third of the 45 deg a roll passes) and ends within 10.
    size = (4, 2, 4) if shape == "tall_slab" else (4, 4, 4)
    steps = 150 if model == "tait" else 75
    tilt = tilts_in_tilted_gravity(device, size, steps, pressure_model=model, boundary_pressure="extrapolated")
    if shape == "tall_slab":
        assert tilt[-5:].min() > 45.0, tilt  # rolled, and lying there: not back upright
    else:
        assert tilt.max() < 15.0 and tilt[-5:].max() < 10.0, tilt


def test_extrapolated_walls_hold_no_drop_up(device):
    # A drop of 8 water particles just under a pinned ice ceiling, Eq. 4 off: nothing may hold it.
    # The hydrostatic step of a boundary above the water is negative; left whole it would pull the
    # drop up with about its weight (adhesion that is not Eq. 4's), so where a particle is short
    # of neighbours the step is bounded to keep the pair's pressure >= 0. It falls freely: 0.0494 m
    # in 0.1 s (symplectic Euler in 0.01 s steps: g t^2 / 2 (1 + dt / t) = 0.0540 at most).
    ceiling = box("ceiling", "ice", (6 * D, 6 * D, D), (0, 0, 0.2), 263.15, pinned=True)
    drop = box("drop", "water", (2 * D, 2 * D, 2 * D), (0, 0, 0.2 - 1.5 * D), 273.15)
    sc = scene([ceiling, drop], voxel_size_m=D, time_step_s=0.01, ambient={"heat_transfer_coefficient_w_m2k": 0.0},
               materials={"water": {"interfacial_k_water_n_m": 0.0, "interfacial_k_ice_n_m": 0.0}},
               solver={"pressure_model": "dfsph", "boundary_pressure": "extrapolated"})
    sim = Simulation(sc, device=device)
    water = sim.particles()["phase"] == 1
    z0 = sim.particles()["position"][water, 2].mean()
    sim.step(10)
    p = sim.particles()
    fell = z0 - p["position"][water, 2].mean()
    assert 0.98 * 9.81 * 0.1**2 / 2 < fell < 1.1 * 9.81 * 0.1**2 / 2, fell
    assert p["velocity"][water, 2].mean() == pytest.approx(-9.81 * 0.1, rel=0.01)


def test_dam_break_front_against_martin_and_moyce(device):
    # Issue 11, item 5, at a/d = 10 (the resolution the suite can afford on a CPU; bench/
    # bench_dam_break.py runs 20 and 40). The channel is a slice four voxels wide of the
    # experiment's wide one, so its side walls are symmetry planes: free-slip (water_friction 0).
    # With the walls' friction on them (the earlier scene) the slice lagged more the finer it was,
    # -16.5 % late at a/d = 10, -20.9 % at 20: the wall viscosity's shear stress is rho alpha c U
    # whatever h, and a slice of four voxels is narrower in metres the finer the voxels, so the
    # friction per unit mass grew as 1/d. Measured 2026-12-18 (CPU), T = 0.83 ... 3.35: +2.4, +4.4,
    # +0.8, -3.0, -6.9 % at a/d = 10; +7.6, +8.5, +3.3, +0.1, -3.2 % at 20; +8.5, +10.3, +4.7,
    # +2.1, -1.1 % at 40 (late converging on the data; early ahead, by more the finer: the issue's
    # 5 % is not met early). Bounds: the first two within the 5 %, all within 9 %.
    sim = Simulation(dam_break(10, side_wall_friction=0.0, time_step_s=0.002, solver={"pressure_model": "dfsph"}),
                     device=device)
    err = dam_break_fronts(sim) / np.array(MARTIN_MOYCE_Z) - 1
    assert np.abs(err[:2]).max() < 0.05, err
    assert np.abs(err).max() < 0.09, err


def test_dam_break_front_with_the_default_pressure_within_five_percent_at_twenty_voxels(device):
    # Issue 11, item 5, with Tait (the default) at a/d = 20, free-slip side walls as above.
    # Measured 2026-12-24 (CPU), T = 0.83 ... 3.35: +4.5, +4.7, -0.9, -2.7, -4.1 %; at a/d = 10
    # +1.5, +0.6, -2.4, -6.0, -9.2 % and at 40 +6.9, +7.6, +2.5, -0.0, -2.5 % (bench/RESULTS.md):
    # the late front converges on the data and the early one runs ahead, by more the finer, so
    # the bar is met at 20 and missed at 40. Before this session's two changes to the
    # boundaries the late front lagged and did not converge (-7.4 % at T = 3.35 at 20, -8.2 % at
    # 40); with the hydrostatic step bounded everywhere (sph.boundary_pressure) -6.6 % at 20, and
    # with the water held off the walls' voxel faces as well (sph.boundary_gap, no water sunk into
    # the gaps between the floor's particles: a quarter-voxel roughness under the surge) -4.1 %.
    # Bound: the 5 % at every point.
    sim = Simulation(dam_break(20, side_wall_friction=0.0, time_step_s=0.002), device=device)
    assert sim.scene.solver.pressure_model == "tait"
    err = dam_break_fronts(sim) / np.array(MARTIN_MOYCE_Z) - 1
    assert np.abs(err).max() < 0.05, err


def test_warm_start_needs_fewer_iterations_and_keeps_the_tank_incompressible(device):
    # solver.pressure_warm_start: the density solve begins from half the last substep's pressure
    # (here from the first substep on: pressure_warm_start_from_iterations 0).
    # In the tank from 0.25 s to 0.5 s (each step's last solve) it takes about half the iterations of a cold start (measured
    # 2026-12-25: 3.48 against 7.36 a solve on the CPU, 3.88 against 7.16 on an NVIDIA H200, whose
    # atomics add in another order), and the water stays within 1 % of rest density and slows down
    # as it settles. The bar, 0.6 of the cold start's, holds both devices' halving with room for
    # that order and fails if the warm start saved less than 40 %.
    its, rho_max, rms = {}, {}, {}
    for warm in (False, True):
        sc = tank("dfsph")
        sc["solver"]["pressure_warm_start"] = warm
        sc["solver"]["pressure_warm_start_from_iterations"] = 0
        run = run_tank(Simulation(sc, device=device), 50)
        its[warm], rho_max[warm], rms[warm] = run["iterations"][25:].mean(), run["rho_max"][25:].max(), run["rms"][-1]
    assert its[True] < 0.6 * its[False], its
    assert rho_max[True] < 1.01 * 1000.0, rho_max
    assert rms[True] < 0.015, rms  # 0.5 s in: settling (the cold start: ~1 %)


def test_warm_start_engages_where_the_density_solve_takes_many_iterations(device):
    # pressure_warm_start_from_iterations (10 by default): a density solve starts warm once the
    # last one took 10 iterations or more. Water 3 voxels deep never takes that many, so its run is
    # the cold run's bit for bit (the warm start's pass applies nothing: 2.2 iterations a solve);
    # 20 voxels deep a cold solve takes ~16, so it engages and stays on (while a solve takes at
    # least 2), and the iterations fall (measured 2026-12-25, CPU, the last solve of each of the
    # second ten steps: 16.1 cold, 7.8 warm). 10 voxels deep a cold solve takes ~7 and now and
    # then 10: warm, it engages in the first step and stays on, 3.7 iterations against 7.5. (Until
    # it stayed on while a solve took at least a quarter of 10, 3, that tank went warm and cold
    # in turn: 7.1 iterations, and a noisier tank than either.)
    runs, on = {}, {}
    for depth, warm in ((3, False), (3, True), (10, False), (10, True), (20, False), (20, True)):
        sc = tank("dfsph", depth=depth)
        sc["solver"]["pressure_warm_start"] = warm
        sim = Simulation(sc, device=device)
        on[depth, warm] = []
        step = sim.step

        def stepped(n=1, step=step, sim=sim, seen=on[depth, warm]):
            step(n)
            seen.append(int(sim.solver.dfsph.warm_on.numpy()[0]))

        sim.step = stepped
        runs[depth, warm] = (run_tank(sim, 20, depth=depth), sim)
    assert on[10, True][1:] == [1] * 19, on[10, True]
    assert np.mean(runs[10, True][0]["iterations"][10:]) < 0.6 * np.mean(runs[10, False][0]["iterations"][10:]), (
        runs[10, True][0]["iterations"], runs[10, False][0]["iterations"])
    shallow_cold, shallow_warm = runs[3, False][1], runs[3, True][1]
    assert int(shallow_warm.solver.dfsph.warm_on.numpy()[0]) == 0
    np.testing.assert_array_equal(shallow_warm.state.x.numpy(), shallow_cold.state.x.numpy())
    np.testing.assert_array_equal(shallow_warm.state.v.numpy(), shallow_cold.state.v.numpy())
    deep_cold, deep_warm = runs[20, False][0], runs[20, True][0]
    assert int(runs[20, True][1].solver.dfsph.warm_on.numpy()[0]) == 1
    assert np.mean(deep_cold["iterations"][10:]) >= 10, deep_cold["iterations"]
    assert np.mean(deep_warm["iterations"][10:]) < 0.75 * np.mean(deep_cold["iterations"][10:]), (
        deep_warm["iterations"], deep_cold["iterations"])
    assert max(deep_warm["rho_max"][10:]) < 1.01 * 1000.0


def test_chebyshev_needs_fewer_iterations_in_deep_water_and_keeps_it_at_rest(device):
    # solver.pressure_chebyshev_rho: Chebyshev's semi-iteration over the solves' Jacobi iterations
    # (dfsph.chebyshev_step), from the fifth on (here only the density solve gets that far). A tank
    # 20 voxels deep, 0.5 s: measured
    # 2026-12-21 (CPU, 1.5 s) 16.1 -> 9.3 iterations a solve at rho = 0.9, RMS 0.37 % of sqrt(g H)
    # at 1 s against 0.24 % plain, at most 0.41 % after 1 s against 0.60 %. (rho = 0.95 diverged;
    # in the 10-voxel tank 7.4 -> 5.4 iterations but 0.52 % at most after 1 s, above issue 11's bar:
    # an option, not the default.) It is applied as an effective stiffness K~, so the boundaries'
    # forces (k_sum) are what the water took from them: over the second quarter second, the tank's
    # impulse on the water plus gravity's is the water's change of momentum. (The force of a
    # step's last substep alone swings more than plain Jacobi's: +6.5 % of the weight on average.)
    its, books = {}, {}
    for rho in (0.0, 0.9):
        sc = tank("dfsph", depth=20)
        sc["solver"]["pressure_chebyshev_rho"] = rho
        sim = Simulation(sc, device=device, graph=False)
        water = sim.particles()["phase"] == 1
        m = float(sim.particles()["mass_kg"][water].sum())
        impulse, momentum = [], []
        step = sim.solver.step

        def counted(state_in, state_out, control, dt, heat_cycles=1, heat_dt=None, step=step, water=water,
                    impulse=impulse, momentum=momentum, m=m):
            step(state_in, state_out, control, dt, heat_cycles, heat_dt=heat_dt)
            n = state_out.n
            f = state_out.f_fluid.numpy()[:n]
            impulse.append(-float(f[~water, 2].sum()) * dt)  # the reaction, on the water [N s]
            momentum.append(m * float(state_out.v.numpy()[:n][water, 2].mean()))

        sim.solver.step = counted
        run = run_tank(sim, 50, depth=20)
        its[rho] = run["iterations"][25:].mean()
        k = len(impulse) // 2
        books[rho] = (sum(impulse[k:]) - m * 9.81 * sim.dt_sub * (len(impulse) - k), momentum[-1] - momentum[k - 1],
                      m * 9.81 * sim.dt_sub * (len(impulse) - k))
        if rho > 0.0:
            assert run["rho_max"][25:].max() < 1.01 * 1000.0, run["rho_max"].max()
            assert run["rms"][-1] < 0.015, run["rms"][-1]  # 0.5 s in, settling (plain: ~1 %)
    assert its[0.9] < 0.75 * its[0.0], its
    for rho, (net, dp, weight_impulse) in books.items():
        # (f_fluid is the force of a substep: with the last substep's keep-out reactions, added in
        # the next, the sums agree to ~1e-4 of the weight's impulse)
        assert abs(net - dp) < 2e-3 * weight_impulse, (rho, net, dp, weight_impulse)


def test_chebyshev_from_the_tenth_iteration_leaves_shallow_solves_alone(device):
    # --fast's Chebyshev (rho 0.9 from a solve's tenth iteration, with the warm start): water 10
    # voxels deep, whose warm solves take 2-6 iterations, runs as without it, bit for bit on the
    # CPU; 30 voxels deep (warm solves ~12) it takes fewer iterations and the tank stays as still.
    # Measured 2026-12-25 (CPU): 1,720 iterations in either run of the shallow tank; 6,164 -> 5,361
    # (0.87) in the deep one's 30 steps, the densest particle 1002.9 -> 1002.6 kg/m^3, the RMS at
    # 0.3 s 1.21 % -> 1.23 % of sqrt(g H). Bounds: 0.93 of the iterations (a GPU's sums in another
    # order move the counts by a few per cent), density within 1 % (issue 11), RMS within 20 %.
    runs = {}
    for depth, steps in ((10, 20), (30, 30)):
        for rho in (0.0, 0.9):
            sc = tank("dfsph", depth=depth)
            sc["solver"].update(pressure_warm_start=True, pressure_chebyshev_rho=rho,
                                pressure_chebyshev_start_iteration=10)
            sim = Simulation(sc, device=device, graph=False)
            count, iteration = [0], sim.solver.dfsph._iteration

            def counted(*args, iteration=iteration, count=count, **kwargs):
                count[0] += 1
                return iteration(*args, **kwargs)

            sim.solver.dfsph._iteration = counted
            runs[depth, rho] = (run_tank(sim, steps, depth=depth), sim, count[0])
    shallow, shallow_cheb = runs[10, 0.0], runs[10, 0.9]
    # (on a GPU two runs of the same code differ in their sums' last bits, and so by a few iterations)
    assert abs(shallow_cheb[2] - shallow[2]) <= (0 if str(device).startswith("cpu") else 0.05 * shallow[2]), (
        shallow_cheb[2], shallow[2])
    assert_same_runs([shallow_cheb[1].state.x.numpy(), shallow_cheb[1].state.v.numpy()],
                     [shallow[1].state.x.numpy(), shallow[1].state.v.numpy()], device)
    deep, deep_cheb = runs[30, 0.0], runs[30, 0.9]
    assert deep_cheb[2] < 0.93 * deep[2], (deep_cheb[2], deep[2])
    assert deep_cheb[0]["rho_max"].max() < 1.01 * 1000.0, deep_cheb[0]["rho_max"].max()
    assert deep_cheb[0]["rms"][-1] < 1.2 * deep[0]["rms"][-1], (deep_cheb[0]["rms"][-1], deep[0]["rms"][-1])

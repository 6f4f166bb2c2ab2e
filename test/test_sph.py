"""Meltwater SPH: hydrostatics in a tank, and Eq. 4 drops on ice."""

import numpy as np
import pytest
import warp as wp

from ice_melt_sim.solver import Simulation
from ice_melt_sim.solver.params import RIGID, WATER, Params
from ice_melt_sim.solver.sph import Faces, project_out
from conftest import DEVICE, assert_same_runs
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
    sim = Simulation(tank_scene(), device=DEVICE)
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
            # copies: on the CPU .numpy() is a view that the next step overwrites
            "rho": sim.solver.rho.numpy()[:n][w].copy(),
            "pressure": sim.solver.pressure.numpy()[:n][w].copy(),
            "f_fluid": sim.state.f_fluid.numpy()[:n].copy(),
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
    rms = []
    for s in samples:
        # Tait with c = 8 m/s compresses by at most g H / c^2 = 1.5 % at the bottom; the free
        # surface reads low (kernel deficiency). The mean must stay within 1 %.
        assert abs(s["rho"].mean() / 1000.0 - 1.0) < 0.01
        speed = np.linalg.norm(s["p"]["velocity"][s["w"]], axis=1)
        rms.append(np.sqrt(np.mean(speed**2)))
    # at rest: residual WCSPH noise only (~0.05 m/s RMS measured, from the corners where the free
    # surface meets the walls; the same with Eq. 4 off). 0.1 m/s is 7 % of sqrt(2 g H), the speed
    # of a particle falling the column's height. And it must not grow (no instability).
    assert max(rms) < 0.1, rms
    assert np.mean(rms[5:]) < 1.5 * np.mean(rms[:5]), rms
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


def incline_scene(angle_deg=60.0, d=0.005, **kw):
    # a pinned ice slab at 0 degC tilted about y (its +x end down), a 3x3x3-voxel drop at 0 degC
    # on the upper end of its top face. Nothing melts or freezes (all at T_m, no air).
    a = np.radians(angle_deg)
    q = [0.0, float(np.sin(a / 2)), 0.0, float(np.cos(a / 2))]
    R = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    normal, along = R @ [0, 0, 1], R @ [1, 0, 0]
    centre = np.array([0, 0, 0.1])
    drop_c = centre - 0.035 * along + (0.005 + 0.0075 + 0.002) * normal
    slab = box("slab", "ice", (0.1, 0.03, 0.01), centre, 273.15, pinned=True)
    slab["pose"]["orientation_xyzw"] = q
    drop = box("drop", "water", (0.015, 0.015, 0.015), drop_c, 273.15)
    drop["pose"]["orientation_xyzw"] = q
    s = scene([slab, drop], voxel_size_m=d, time_step_s=0.01,
              ambient={"heat_transfer_coefficient_w_m2k": 0.0}, **kw)
    return s, centre, along


def run_drop(overrides=None):
    s, centre, along = incline_scene()
    sim = Simulation(s, overrides=overrides, device=DEVICE)
    p = sim.particles()
    ice = p["position"][p["phase"] == 0]
    tip_z = ice[:, 2].min()
    track = []
    for _ in range(16):
        sim.step(5)
        p = sim.particles()
        xw = p["position"][p["phase"] == 1]
        dist = np.min(np.linalg.norm(xw[:, None, :] - ice[None, :, :], axis=2), axis=1)
        track.append({"along": float(np.dot(xw.mean(0) - centre, along)),
                      # a drop 3 voxels thick on the ice: its top layer is ~3 d from the ice
                      "attached": float(np.mean(dist < 3.5 * s["voxel_size_m"])),
                      "fallen": int(np.sum(xw[:, 2] < tip_z - 3 * s["voxel_size_m"]))})
    return track


def test_drop_runs_along_ice_and_drips():
    track = run_drop()
    # 1. it runs: the drop's centre travels down the slope past the slab's lower half
    assert track[-1]["along"] > 0.03, track
    # 2. along the ice: until the first water leaves the tip, all of it stays on the ice (within
    #    the drop's own thickness of it): Eq. 4's k_ice holds it to the tilted face
    running = [t for t in track if t["fallen"] == 0]
    assert len(running) >= 3 and all(t["attached"] >= 0.95 for t in running), track
    # 3. it drips: part of the water leaves the tip and falls more than 3 voxels below it
    assert track[-1]["fallen"] >= 3, track
    # 4. and part clings: a drop remains hanging at the tip (gravity won only for the rest)
    assert track[-1]["attached"] >= 0.3, track


def test_without_interfacial_tension_water_does_not_cling():
    # the contrast that shows Eq. 4 is what holds the water on: with k_w = k_ice = 0 the drop
    # leaves the ice (nothing holds it under the tilted face) and far less of it stays
    free = run_drop(["materials.water.interfacial_k_ice_n_m=0", "materials.water.interfacial_k_water_n_m=0"])
    held = run_drop()
    assert free[-1]["attached"] < 0.5 * held[-1]["attached"], (free[-1], held[-1])


@pytest.mark.parametrize("pressure_model", ["tait", "dfsph"])
def test_interfacial_tension_in_the_fluid_force_pass_is_the_separate_pass(pressure_model):
    # Eq. 4 summed in sph.fluid_forces' neighbour loop (Solver.fuse_interfacial_tension, the
    # default) against its own kernel after that pass: the same pairs in the same order, the
    # tension summed apart and added last to the water's acceleration. The reactions on the ice
    # are added pair by pair into its fluid force, with each pair's other forces when fused and
    # after all of them apart: float32 sums in another order.
    # First one pass from one state (a floating block with Eq. 4 at its defaults, one step in):
    # the water's accelerations bit for bit on the CPU (the tension is added last either way) and
    # to float32 rounding on a GPU (the lanes add in another order: 9e-8 of the largest on an
    # H200, 2026-12-25), so 1e-6 there; the reactions (fixed point) to 1e-5 of the largest on
    # either (measured 1.2e-7 on the CPU, 1.5e-7 on the H200). A missed pair or a reaction left
    # out is far larger: over a step Eq. 4 changes a water particle's velocity by 0.007 m/s,
    # median, with Tait and 0.011 with dfsph, 0.003-0.005 at the 10th percentile, against largest
    # speeds of 0.14-0.16 m/s, so one of a particle's ~20 pairs is ~2e-3 of the largest (CPU,
    # 2026-12-24).
    # Then, on the CPU, one whole step agrees to 1e-5 of the largest value. Not on a GPU: the
    # block's plunge amplifies a difference ~3x a substep in the second step (CPU, dfsph: 1e-8 to
    # 4e-2 of the largest velocity within 12 substeps: bench/probe_fused_tension.py), and
    # a GPU's first differences are ~1e-7, so one step of dfsph there ended 3.6e-2 apart on an
    # H200 (2026-12-25; 2.9e-5 on 2026-12-24, the same rounding grown less by the state then):
    # the chaos of a splash, not a difference of the passes.
    from scenes import floating_block

    from ice_melt_sim.solver import interfacial_tension, sph

    def one_pass():
        s = floating_block(solver={"pressure_model": pressure_model})
        s["materials"] = {}  # Eq. 4 at its defaults
        sim = Simulation(s, device=DEVICE, graph=False)
        sim.step(1)
        sv, st, m = sim.solver, sim.state, sim.model
        sv.build_grid(st.x, st.n_sim)
        sv._clear_near_water(st.n_sim)
        if pressure_model == "dfsph":
            sv.dfsph.eval_density_alpha(st, sv.grid, sv.rho, sv.near_water, sv.water_lists, sv.acc)
        else:
            sph.eval_density_pressure(m, st, sv.grid, sv.rho, sv.pressure, sv.near_water, sv.water_lists, sv.acc)
        out = {}
        for fused in (True, False):
            sv.acc.zero_()
            sv.f_react.zero_()
            sph.eval_fluid_forces(m, st, sv.grid, sv.rho, sv.pressure, sv.p_implicit, sv.water_lists, sv.acc,
                                  sv.f_react, with_tension=fused)
            alone = sv.acc.numpy()[: st.n].copy()
            if not fused:
                interfacial_tension.eval_interfacial_tension(m, st, sv.grid, sv.water_lists, sv.acc, sv.f_react)
            out[fused] = (sv.acc.numpy()[: st.n].copy(), sv.f_react.numpy()[: st.n].astype(np.float64), alone)
        return out

    out = one_pass()
    (acc_f, react_f, _), (acc_s, react_s, acc_alone) = out[True], out[False]
    assert np.abs(acc_s - acc_alone).max() > 0.1 * np.abs(acc_s).max()  # (Eq. 4 is in it)
    if DEVICE == "cpu":
        np.testing.assert_array_equal(acc_f, acc_s)
    else:
        np.testing.assert_allclose(acc_f, acc_s, rtol=0.0, atol=1e-6 * float(np.abs(acc_s).max()))
    np.testing.assert_allclose(react_f, react_s, rtol=0.0, atol=1e-5 * float(np.abs(react_s).max()))

    def run(fused):
        s = floating_block(solver={"pressure_model": pressure_model})
        s["materials"] = {}  # Eq. 4 at its defaults
        sim = Simulation(s, device=DEVICE)
        sim.solver.fuse_interfacial_tension = fused
        sim.step(1)
        st = sim.state
        n = st.n
        return (st.x.numpy()[:n].copy(), st.v.numpy()[:n].copy(), st.f_fluid.numpy()[:n].copy(),
                sim.solver.rigid.com.numpy().copy())

    fused = run(True)
    if DEVICE == "cpu":
        separate = run(False)
        for a, b in zip(fused, separate, strict=True):
            np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-5 * float(np.max(np.abs(b))))
    # and Eq. 4 acted: without it the block's water force differs by far more than that
    s = floating_block(solver={"pressure_model": pressure_model})
    sim = Simulation(s, device=DEVICE)  # the scene's own Eq. 4 off (materials k = 0)
    sim.step(1)
    f_off = sim.state.f_fluid.numpy()[:sim.state.n]
    assert np.max(np.abs(f_off - fused[2])) > 1e-3 * np.max(np.abs(fused[2]))


@pytest.mark.parametrize("pressure_model", ["tait", "dfsph"])
def test_boundaries_far_from_water_skip_their_queries_exactly(pressure_model):
    # The water's density pass marks the boundary particles within r_e of it, and only those run
    # their own neighbour queries (the wetted contacts' passes; the water's forces on boundary
    # particles are the reactions of the water's own pairs since 2026-12-24, and walked no list
    # of boundary particles). The others' sums over water are exactly zero, so skipping them must change nothing,
    # bit for bit on the CPU (conftest.assert_same_runs): a floating block (a free body pushed by
    # the water) in a tank whose walls reach well above the water, Eq. 4 on, against every
    # boundary particle querying.
    from scenes import floating_block

    def run(skip):
        s = floating_block(solver={"pressure_model": pressure_model})
        s["materials"] = {}  # Eq. 4 at its defaults: ice feels the water's tension
        sim = Simulation(s, device=DEVICE)
        sim.solver.skip_far_boundaries = skip
        sim.step(6)
        st = sim.state
        n = st.n
        near = sim.solver.near_water.numpy()[:n].copy()
        return (near, st.x.numpy()[:n].copy(), st.v.numpy()[:n].copy(), st.f_fluid.numpy()[:n].copy(),
                sim.solver.rigid.com.numpy().copy(), sim.particles()["phase"])

    near, *skipped = run(True)
    _, *every = run(False)
    assert_same_runs(skipped, every, DEVICE)
    # the marking did its job: some boundary particles were skipped, and those near water weren't
    phase = skipped[-1]
    boundary = phase != 1
    assert 0 < int(near[boundary].sum()) < int(boundary.sum())
    f = skipped[2]
    assert np.all(np.linalg.norm(f[boundary & (near == 0)], axis=1) == 0.0)
    assert np.any(np.linalg.norm(f[boundary & (near == 1)], axis=1) > 0.0)


def holding(xi, xb, open_faces, d):
    """How many boundary particles (at xb, open voxel faces `open_faces`, a static scene) hold
    water at xi off (sph.boundary_gap below 0.75 d): a rigid one where xi is over one of its open
    faces' cells (half-open) less than 0.75 d out from its centre, ice by the distance between
    the centres."""
    rel = xi - xb
    held = np.zeros(len(xb), bool)
    for f in range(6):
        a, sign = f // 2, 1 - 2 * (f % 2)
        s = sign * rel[:, a]
        lat = np.delete(rel, a, axis=1)
        in_cell = np.all((lat >= -0.5 * d) & (lat < 0.5 * d), axis=1)
        held |= ((open_faces >> f) & 1).astype(bool) & in_cell & (s > 0) & (s < 0.75 * d)
    r = np.linalg.norm(rel, axis=1)
    return int((held | ((open_faces == 0) & (r < 0.75 * d) & (r > 1e-9))).sum())


@wp.kernel
def _project_each(grid: wp.uint64, p: Params, dt: float, phase: wp.array[wp.int32], mass: wp.array[float],
                  x: wp.array[wp.vec3], v: wp.array[wp.vec3], x_out: wp.array[wp.vec3], v_out: wp.array[wp.vec3],
                  f_react: wp.array2d[wp.int64], faces: Faces):
    # the per-particle no-penetration pass the listed one replaced: each water particle's own
    # query, its projections in the query's order
    i = wp.hash_grid_point_id(grid, wp.tid())
    if phase[i] == WATER:
        xo, vo = project_out(grid, i, x[i], v[i], p, dt, phase, mass, x, v, f_react, faces)
        x_out[i] = xo
        v_out[i] = vo


def test_no_penetration_holds_water_off_a_walls_face_not_in_the_gaps_between_its_particles():
    # A water particle 0.25 d behind the face of tank_scene's +x wall (face x = 3 cm, its
    # particles' centres at 3.5 cm), in the square gap between four of them (y = 1, z = 6 cm:
    # 0.75 d from each), moving into the wall at 0.1 m/s. By the distance from each particle's
    # centre (r_c = 0.75 d) nothing held it there: water sank into the gaps and was later shot
    # out of them (a still tank's fastest particles, 0.4-0.6 m/s; README, Boundaries). Off the
    # wall's open faces (sph.boundary_gap) it is put 0.75 d from the centre of the particle
    # whose face cell it is over (half-open: y in [0.5, 1.5) cm, z in [5.5, 6.5) cm), 0.25 d in
    # front of the face, and loses its velocity into the wall, which takes that momentum.
    sim = Simulation(tank_scene(), device=DEVICE)
    sim.step(1)
    st, m, sv = sim.state, sim.model, sim.solver
    n = st.n_sim
    x = st.x.numpy()[:n].copy()
    v = st.v.numpy()[:n].copy()
    water = np.nonzero(st.phase.numpy()[:n] == 1)[0]
    i = water[np.argmin(np.linalg.norm(x[water] - [0.025, 0.01, 0.06], axis=1))]  # water beside that wall
    x[i] = [0.0325, 0.01, 0.06]
    v[i] = [0.1, 0.02, 0.0]
    wall = (np.linalg.norm(x - x[i], axis=1) < 0.75 * D + 1e-6) & (st.phase.numpy()[:n] == RIGID)
    assert wall.sum() == 4  # the four around the gap
    st.x.assign(np.concatenate([x, st.x.numpy()[n:]]))
    st.v.assign(np.concatenate([v, st.v.numpy()[n:]]))
    from ice_melt_sim.solver import sph
    sv.build_grid(st.x, n)
    sv._clear_near_water(n)
    sph.eval_density_pressure(m, st, sv.grid, sv.rho, sv.pressure, sv.near_water, sv.water_lists, sv.acc)
    sv.f_react.zero_()
    sph.eval_keep_out_of_boundaries(m, st, sv.grid, sim.dt_sub, sv.f_react, sv.water_lists, sv.faces)
    xo, vo = st.x.numpy()[i], st.v.numpy()[i]
    np.testing.assert_allclose(xo, [0.0275, 0.01, 0.06], atol=1e-7)
    np.testing.assert_allclose(vo, [0.0, 0.02, 0.0], atol=1e-7)
    f = sv.f_react.numpy()[:n] / m.params.force_fix  # [N], fixed point
    held = np.nonzero(np.abs(f).sum(1) > 0)[0]
    assert len(held) == 1 and wall[held[0]], held  # one wall particle took it
    assert f[held[0]] == pytest.approx([m.mass.numpy()[i] * 0.1 / sim.dt_sub, 0, 0], rel=1e-5, abs=1e-9)


def test_no_penetration_over_the_water_list_is_the_per_particle_pass():
    # sph.keep_out_of_boundaries walks the water list, a block's lanes counting each particle's
    # boundary particles closer than 0.75 d, over its row of neighbours where it moved less than
    # 0.4 d this substep and over its cells where it moved more: one is projected by the lane that
    # found it, more by lane 0 in the query's order. Water pushed to 0.5 d of the tank's floor and
    # walls, moving towards them, has particles with none, one and several (the gaps between wall
    # particles). Half of it came there slowly, half from 1.5 d away in the substep (so its row, made
    # where the substep began, need not hold the wall particles now closest: a row used for it
    # anyway misses some, and the test fails). Positions and velocities come out bit for bit the
    # per-particle pass's on the CPU (on a GPU to an ulp), the momentum given to the walls exactly
    # (the same fixed-point additions, whose sum is the same in any order).
    sim = Simulation(tank_scene(), device=DEVICE)
    sim.step(2)  # (the water list: this substep's, built by the density pass)
    st, m, sv = sim.state, sim.model, sim.solver
    d = sim.scene.voxel_size_m
    n = st.n_sim
    phase = st.phase.numpy()[:n]
    x = st.x.numpy()[:n].copy()
    v = st.v.numpy()[:n].copy()
    water = phase == 1
    # each water particle beside a wall: 0.5 d from its nearest wall particle, jittered along the wall
    rng = np.random.default_rng(7)
    xb = x[~water]
    for i in np.nonzero(water)[0]:
        r = np.linalg.norm(xb - x[i], axis=1)
        j = int(np.argmin(r))
        if r[j] < 1.5 * d:
            n_ = (x[i] - xb[j]) / r[j]
            jitter = rng.uniform(-0.5, 0.5, 3) * d
            x[i] = xb[j] + 0.5 * d * n_ + (jitter - np.dot(jitter, n_) * n_)
            v[i] = -0.2 * n_
    dt = sim.dt_sub
    fast = water & (rng.uniform(size=n) < 0.5)
    v[fast] *= 1.5 * d / (0.2 * dt)  # (1.5 d in the substep: past the rows' 0.4 d)
    from ice_melt_sim.solver import sph
    # the substep's start: the grid, the water list and its rows of neighbours where the water was
    # (x - dt v); then the water where it moved to
    x_start = np.where(water[:, None], x - dt * v, x).astype(np.float32)
    st.x.assign(np.concatenate([x_start, st.x.numpy()[n:]]))
    sv.build_grid(st.x, n)
    sv._clear_near_water(n)
    sph.eval_density_pressure(m, st, sv.grid, sv.rho, sv.pressure, sv.near_water, sv.water_lists, sv.acc)
    assert int(sv.water_lists.counts.numpy()[0]) == int(water.sum())
    st.x.assign(np.concatenate([x, st.x.numpy()[n:]]))
    st.v.assign(np.concatenate([v, st.v.numpy()[n:]]))
    x_each, v_each = wp.clone(st.x), wp.clone(st.v)
    f_each, f_list = wp.zeros_like(sv.f_react), wp.zeros_like(sv.f_react)
    wp.launch(_project_each, dim=n, device=sim.device, inputs=[
        sv.grid.id, m.params, dt, st.phase, m.mass, st.x, st.v, x_each, v_each, f_each, sv.faces])
    sph.eval_keep_out_of_boundaries(m, st, sv.grid, dt, f_list, sv.water_lists, sv.faces)
    for sel in (fast[water], ~fast[water]):  # (both walks saw none, one and several)
        close = np.bincount([holding(xi, x[~water], m.open_faces.numpy()[:n][~water], d) for xi in x[water][sel]])
        # (several: in the tank's edges and corners, where the faces of two or three walls meet)
        assert len(close) >= 3 and close[0] and close[1] and close[2:].sum() >= 1, close
    if sim.device.is_cpu:
        np.testing.assert_array_equal(st.x.numpy()[:n], x_each.numpy()[:n])
        np.testing.assert_array_equal(st.v.numpy()[:n], v_each.numpy()[:n])
    else:
        # CUDA contracts the one-contact projection x + (r_c - r) n into a fused multiply-add, where
        # the per-particle walk adds a sum: measured on an H100, 6 of 2532 coordinates 1 ulp apart
        np.testing.assert_allclose(st.x.numpy()[:n], x_each.numpy()[:n], rtol=0.0, atol=1e-8)
        np.testing.assert_allclose(st.v.numpy()[:n], v_each.numpy()[:n], rtol=1e-6, atol=1e-9)
    if sim.device.is_cpu:
        np.testing.assert_array_equal(f_list.numpy()[:n], f_each.numpy()[:n])
    else:  # (the velocities an ulp apart, above)
        np.testing.assert_allclose(f_list.numpy()[:n], f_each.numpy()[:n], rtol=1e-6, atol=2.0**32 * 1e-6)
    assert np.abs(f_each.numpy()[:n]).sum() > 0

"""Heat transfer (Eq. 1, Newton cooling) against analytic solutions."""

import math

import numpy as np
import pytest
import warp as wp

from ice_melt_sim.solver import Simulation
from conftest import assert_same_runs
from scenes import box, scene

D = 0.01  # voxel size [m]
T_HOT, T_COLD = 263.15, 243.15  # both below melting: pure conduction in ice


def conduction_bar(heat_operator: str, thermal_scale=1000.0):
    # a 40-voxel bar along x (2x2 cross-section), left half hot, right half cold, no air, no fluid
    objs = [box("hot", "ice", (0.2, 0.02, 0.02), (-0.1, 0.0, 0.0), T_HOT),
            box("cold", "ice", (0.2, 0.02, 0.02), (0.1, 0.0, 0.0), T_COLD)]
    return scene(objs, voxel_size_m=D, time_step_s=0.05, thermal_time_scale=thermal_scale,
                 fluid_enabled=False, gravity_m_s2=[0, 0, 0],
                 ambient={"heat_transfer_coefficient_w_m2k": 0.0},
                 solver={"heat_operator": heat_operator})


def erf_error(heat_operator: str, device) -> float:
    sim = Simulation(conduction_bar(heat_operator), device=device)
    sim.run(1.0)
    p = sim.particles()
    x = p["position"][:, 0]
    t_eff = sim.time_s * sim.scene.thermal_time_scale
    m = sim.scene.materials.ice
    alpha = m.conductivity_w_mk / (m.density_kg_m3 * m.specific_heat_j_kgk)
    # interface at x = 0 (the shared voxel face) of two semi-infinite rods
    expect = 0.5 * (T_HOT + T_COLD) - 0.5 * (T_HOT - T_COLD) * np.vectorize(math.erf)(x / (2 * math.sqrt(alpha * t_eff)))
    return float(np.max(np.abs(p["temperature_k"] - expect)) / (T_HOT - T_COLD))


def test_conduction_matches_erf_solution(device):
    # Diffusion length 2 sqrt(alpha t) ~ 7 voxels; the bar ends are 20 voxels away, where erfc is
    # ~1e-4, so the semi-infinite solution holds. On the lattice the default operator is the
    # 7-point finite-volume Laplacian: its truncation error for this profile is O((d/L)^2) ~ 0.3 %
    # of the step; float32 temperatures add ~1e-6. 1 % of the temperature step is a safe bound.
    err = erf_error("brookshaw", device)
    assert err < 0.01, f"max error {err:.4f} of the temperature step"


def test_paper_operator_misestimates_diffusion(device):
    # Why the default is not Eq. 1 as printed: with the viscosity-kernel Laplacian at r_e = 2d the
    # discrete sum over the voxel lattice overestimates the diffusivity; the profile is off by many
    # percent of the step (measured ~5-10x the default's error). This documents the README claim.
    err_paper = erf_error("paper", device)
    err_default = erf_error("brookshaw", device)
    assert err_paper > 0.03 and err_paper > 5 * err_default, (err_paper, err_default)


def newton_scene(size, T0, Ta, hc, k):
    return scene([box("b", "ice", size, (0, 0, 0), T0)], voxel_size_m=D, time_step_s=0.1,
                 thermal_time_scale=100.0, fluid_enabled=False, gravity_m_s2=[0, 0, 0],
                 ambient={"temperature_k": Ta, "heat_transfer_coefficient_w_m2k": hc},
                 materials={"ice": {"conductivity_w_mk": k}})


@pytest.mark.parametrize("n_side,k,tol", [
    # one particle: dA = 6 d^2 exactly; only explicit Euler's error remains (added below)
    (1, 2.22, 0.0),
    # a 3x3x3 block: A = 6 faces x 9 voxel faces x d^2, counted from the geometry, which is what
    # the exposed areas (6 - n_i)/6 * 6 d^2 must sum to. k is raised to make the block a lumped
    # capacitance (Biot number h L / k = 50 * 0.015 / 100 ~ 0.008): the surface runs ~Bi/3 colder
    # than the mean, so 1 % of the step bounds the lumped model's own error.
    (3, 100.0, 0.01),
])
def test_newton_cooling(device, n_side, k, tol):
    T0, Ta, hc = 233.15, 263.15, 50.0
    sim = Simulation(newton_scene((n_side * D,) * 3, T0, Ta, hc, k), device=device)
    e0 = sim.last_stats.total_energy_j
    mi = sim.scene.materials.ice
    n = n_side**3
    mass = n * mi.density_kg_m3 * D**3
    area = 6 * n_side**2 * D**2
    tau = mass * mi.specific_heat_j_kgk / (hc * area)
    t_end, errs = 0.0, []
    while t_end < 1.2 * tau:
        sim.run(0.5)
        t_end = sim.time_s * sim.scene.thermal_time_scale
        T = sim.particles()["temperature_k"].mean()
        expect = Ta + (T0 - Ta) * math.exp(-t_end / tau)
        errs.append(abs(T - expect) / (Ta - T0))
    # explicit Euler's error on exp(-t/tau) peaks at dt/(2 e tau) (dt: the substep in thermal time);
    # 10 % on top of it for float32 temperatures
    dt_eff = sim.dt_sub * sim.scene.thermal_time_scale
    tol += 1.1 * dt_eff / (2 * math.e * tau)
    assert max(errs) < tol, (errs, tol)
    # the books: what came from the air is what the block gained (float64 sums of float64 terms)
    st = sim.last_stats
    assert st.total_energy_j - e0 == pytest.approx(st.energy_in_air_j, rel=1e-9)


def warm_tank_with_ice(**kw):
    """Ice at 258 K in 300 K water in a conducting tank (a fixed 320 K plate under it, an insulated
    post standing in the water), air at 290 K: every kind of heat pair, melting, and water that
    moves; thermal_time_scale sub-cycles the heat."""
    tank = {"name": "tank", "material": "rigid", "temperature_k": 290.0, "thermal": {"mode": "conducting"},
            "shape": {"type": "open_box", "size_m": [0.08, 0.08, 0.08], "wall_thickness_m": 0.01},
            "pose": {"position_m": [0, 0, 0.04]}}
    plate = box("plate", "rigid", (0.06, 0.06, 0.01), (0, 0, -0.005), 320.0, thermal={"mode": "fixed"})
    post = box("post", "rigid", (0.01, 0.01, 0.03), (0.025, 0.025, 0.015), 290.0, thermal={"mode": "insulated"})
    water = box("water", "water", (0.06, 0.06, 0.03), (0, 0, 0.025), 300.0)
    ice = box("ice", "ice", (0.03, 0.03, 0.03), (0, 0, 0.06), 258.0)
    return scene([tank, plate, post, water, ice], voxel_size_m=D, time_step_s=0.01, thermal_time_scale=3000.0,
                 ambient={"temperature_k": 290.0, "heat_transfer_coefficient_w_m2k": 30.0}, **kw)


@pytest.mark.parametrize("row", [None, 2])
def test_heat_pair_list_matches_direct_kernel(device, row):
    # Heat's sub-cycles read a pair list built once a substep (heat.HeatPairs) instead of querying
    # the grid each cycle. That is a change of speed only: the pairs, their weights and the order
    # of the sums are the query's, so enthalpies, books and phases must agree bit for bit with the
    # direct kernel (on the CPU; on a GPU to the bodies' atomic-sum noise: conftest.assert_same_runs).
    # row=2 overflows every row, so the list's fallback (a particle with more pairs than its row
    # queries the grid) is what runs, and must agree too.
    from ice_melt_sim.solver import heat

    def run(use_pairs):
        sim = Simulation(warm_tank_with_ice(), device=device)
        assert sim.heat_cycles >= 3  # the path under test runs only when heat is sub-cycled
        sim.solver.use_heat_pairs = use_pairs
        if use_pairs and row is not None:
            sim.solver._heat_pairs = heat.HeatPairs(sim.model, row=row)
        sim.step(8)
        st = sim.state
        n = st.n
        return (sim, st.enthalpy_j.numpy()[:n].copy(), st.phase.numpy()[:n].copy(), st.x.numpy()[:n].copy(),
                st.e_air.numpy()[:n].copy(), st.e_fixed.numpy()[:n].copy())

    sim, *direct = run(False)
    sim_pairs, *paired = run(True)
    assert_same_runs(direct, paired, device)
    # the scene did what it is for: ice warmed to the melting point and began to melt, the water
    # moved, the plate and the air gave heat
    h, phase = direct[0], direct[1]
    st = sim.last_stats
    assert st.energy_in_air_j != 0.0 and st.energy_in_fixed_j > 0.0
    assert np.any((phase == 0) & (h > 0.0)), "no ice particle is absorbing latent heat"
    if row is not None:
        assert int(sim_pairs.solver._heat_pairs.n_pairs.numpy()[: sim.state.n].max()) > row


def test_heat_pair_list_is_the_pairs_within_r_c(device):
    # The pair list against brute force, off the lattice: the warm tank's particles jittered by
    # 0.15 d (so that pairs lie at every distance around r_c), five times over, then squeezed. Each conducting
    # particle's list must hold exactly the conducting particles within r_c (as a set: the list
    # keeps the grid query's order), each with its compact weight s = (1 - (r/r_c)^2) /
    # (1 - (d/r_c)^2) (float32: 1e-5), and its touching count all particles within r_c.
    from ice_melt_sim.solver import heat

    sim = Simulation(warm_tank_with_ice(), device=device)
    m, st, solver = sim.model, sim.state, sim.solver
    n, p = st.n, m.params
    conducts = m.thermal_mode.numpy()[:n] != heat.THERMAL_INSULATED
    assert not conducts.all()  # (the post is insulated: its particles count as touching, not as pairs)
    pairs = heat.HeatPairs(m)
    rng = np.random.default_rng(7)
    x0 = st.x.numpy()[:n].copy()
    rc, d = np.float32(p.r_contact), p.d
    checked = most = 0
    for k in range(6):
        xs = (x0 + rng.normal(0.0, 0.15 * D, (n, 3))).astype(np.float32)
        if k == 5:
            # squeezed to 0.9 d apart (water frozen off the lattice packs so: the ice spike's rows
            # reached 18 pairs): the 12 edge neighbours come within r_c, 18 pairs in all
            c = x0.mean(axis=0)
            xs = (c + 0.9 * (x0 - c)).astype(np.float32)
        full = st.x.numpy()
        full[:n] = xs
        st.x.assign(full)
        solver.grid.build(st.x[:n], p.support_radius_m)
        pairs.build(m, st, solver.grid, solver.n_touch)
        r = np.linalg.norm(xs[:, None, :] - xs[None, :, :], axis=-1)
        near = (r < rc) & ~np.eye(n, dtype=bool)
        n_pairs, pair_j, pair_s = pairs.n_pairs.numpy(), pairs.pair_j.numpy(), pairs.pair_s.numpy()
        n_touch = solver.n_touch.numpy()
        for i in np.flatnonzero(conducts):
            want = np.flatnonzero(near[i] & conducts)
            assert n_pairs[i] == len(want) and n_touch[i] == np.count_nonzero(near[i]), i
            # a row holds every pair here (heat.pair_slots: 24 slots at r_c = 1.4 d; rows of 16
            # overflowed off the lattice, and an overflowing row queries the grid every cycle)
            assert len(want) <= pair_j.shape[1], (i, len(want))
            most = max(most, len(want))
            got = pair_j[i, : len(want)]
            assert np.array_equal(np.sort(got), want), i
            s_want = (1.0 - (r[i, got] / rc) ** 2) / (1.0 - (d / rc) ** 2)
            np.testing.assert_allclose(pair_s[i, : len(want)], s_want, rtol=1e-5, atol=1e-6)
            checked += len(want)
    assert checked > 5 * 3 * n  # (most particles have several pairs: the test saw them)
    assert most == 18, most  # (the squeezed rows: more than the 16 a row used to hold)


@pytest.mark.parametrize("row", [None, 2])
def test_heat_pair_rows_searched_by_lanes_are_the_querys(device, row):
    # A build searches its rows by the lanes of a block where few are searched
    # (heat.search_rows_by_lanes: lane l walks a run of the query's cells, an exclusive scan of the
    # lanes' counts places their pairs), else by one thread a row (search_rows_by_threads). Each
    # row the lanes give must be the one-thread query's, entry for entry and in its order, with
    # the same counts: the warm tank jittered off the lattice (pairs at every distance
    # around r_c), every row searched. row=2: the rows overflow, and a lane whose pairs start past
    # the row's end writes none. (On the CPU one lane walks every cell: the same walk as the
    # query's; on a GPU this is the check of the scan's placement.)
    from ice_melt_sim.solver import heat

    sim = Simulation(warm_tank_with_ice(), device=device)
    m, st, solver = sim.model, sim.state, sim.solver
    n = st.n
    rng = np.random.default_rng(11)
    full = st.x.numpy()
    full[:n] += rng.normal(0.0, 0.15 * D, (n, 3)).astype(np.float32)
    st.x.assign(full)
    solver.grid.build(st.x[:n], m.params.support_radius_m)
    rows = {}
    for lanes in (False, True):
        pairs = heat.HeatPairs(m, row=row)
        pairs.lane_rows = n if lanes else -1
        n_touch = wp.zeros_like(solver.n_touch)
        pairs.build(m, st, solver.grid, n_touch)
        rows[lanes] = _rows(pairs, n_touch, n)
    assert rows[True] == rows[False]
    assert sum(r[0] for r in rows[True]) > 5 * n  # (the rows hold pairs)
    if row is not None:
        assert max(r[0] for r in rows[True]) > row  # (and overflow)


def _rows(pairs, n_touch, n):
    """Each particle's pair row as the cycles read it: (count, pairs, weights, touching count)."""
    n_pairs, pair_j, pair_s, touch = (a.numpy() for a in (pairs.n_pairs, pairs.pair_j, pairs.pair_s, n_touch))
    return [(int(n_pairs[i]), tuple(pair_j[i, : min(n_pairs[i], pair_j.shape[1])]),
             tuple(pair_s[i, : min(n_pairs[i], pair_j.shape[1])]), int(touch[i])) for i in range(n)]


def test_heat_pair_rows_are_kept_only_where_nothing_moved(device):
    # A build keeps a particle's row where no particle within r_c of it moved since the last build
    # (heat.py, rows kept: a mover stamps the cells it left and entered with their neighbours, and
    # a row in a stamped cell is searched again). Every row is poisoned (weights -1) after a build,
    # so a kept row shows
    # itself; then: (1) nothing moves: every conducting row must be kept; (2) a few particles move
    # (off the lattice, into other cells, one far out of its neighbourhood): every row must be
    # bit for bit what a fresh list built at the new positions holds, every row whose content
    # changed must have been rebuilt, and the rows far from the moves kept.
    from ice_melt_sim.solver import heat

    sim = Simulation(warm_tank_with_ice(), device=device)
    m, st, solver = sim.model, sim.state, sim.solver
    n, p = st.n, m.params
    conducts = m.thermal_mode.numpy()[:n] != heat.THERMAL_INSULATED
    pairs = heat.HeatPairs(m)

    def build(into):
        solver.grid.build(st.x[:n], p.support_radius_m)
        into.build(m, st, solver.grid, solver.n_touch)
        return _rows(into, solver.n_touch, n)

    before = build(pairs)
    poisoned = np.full(pairs.pair_s.shape, -1.0, dtype=np.float32)
    pairs.pair_s.assign(poisoned)
    kept = build(pairs)
    assert all(all(w == -1.0 for w in kept[i][2]) for i in np.flatnonzero(conducts))
    assert sum(len(r[2]) for r in kept) > 3 * n  # (rows hold pairs: the check above saw them)

    pairs.pair_s.assign(poisoned)
    x = st.x.numpy()
    rng = np.random.default_rng(3)
    moved = rng.choice(np.flatnonzero(conducts), 5, replace=False)
    x[moved[:4]] += rng.normal(0.0, 0.3 * D, (4, 3)).astype(np.float32)
    x[moved[4]] = x[moved[4]] + np.float32(6 * D)  # out of its neighbourhood, into another's
    st.x.assign(x)
    after = build(pairs)
    fresh = build(heat.HeatPairs(m))
    n_kept = n_changed = 0
    for i in np.flatnonzero(conducts):
        if len(after[i][2]) and all(w == -1.0 for w in after[i][2]):
            n_kept += 1
            assert before[i] == fresh[i], f"row {i} changed but was kept"
        else:
            assert after[i] == fresh[i], f"row {i} rebuilt wrongly"
            n_changed += before[i] != fresh[i]
    # (a move stamps the 3 x 3 x 3 cells 1.47 d wide around where it was and is, and the rows in
    # them are searched: 4.4 d boxes, a good part of this small tank; measured 227 of 429 rows kept)
    assert n_changed >= 5 and n_kept > 0.4 * np.count_nonzero(conducts), (n_changed, n_kept)
    # (3) after invalidate() (the direct kernel wrote the touching counts) the next build
    # searches every row again: no poisoned row is left, and the list is the fresh one
    pairs.pair_s.assign(poisoned)
    pairs.invalidate()
    assert build(pairs) == fresh


def test_heat_pair_builds_skip_the_stamps_while_everything_moves(device):
    # Where the last build that stamped searched more than 7/8 of the rows, the next builds search
    # every row without stamping (heat.MOSTLY_MOVED), but for every STAMP_MEASURE_EVERY-th, which
    # stamps again: when everything then stood still it keeps every row and the skip ends. The
    # warm tank's rows, poisoned after each build (weights -1) so a kept row shows itself.
    from ice_melt_sim.solver import heat

    sim = Simulation(warm_tank_with_ice(), device=device)
    m, st, solver = sim.model, sim.state, sim.solver
    n, p = st.n, m.params
    conducts = np.flatnonzero(m.thermal_mode.numpy()[:n] != heat.THERMAL_INSULATED)
    pairs = heat.HeatPairs(m)
    poisoned = np.full(pairs.pair_s.shape, -1.0, dtype=np.float32)

    def build():
        solver.grid.build(st.x[:n], p.support_radius_m)
        pairs.build(m, st, solver.grid, solver.n_touch)
        rows = _rows(pairs, solver.n_touch, n)
        book = pairs.book.numpy()
        pairs.pair_s.assign(poisoned)
        kept = sum(1 for i in conducts if len(rows[i][2]) and all(w == -1.0 for w in rows[i][2]))
        return rows, int(book[heat.STAMP_NOW]), int(book[heat.MOSTLY_MOVED]), kept

    build()  # (the first: every row, asked for)
    x = st.x.numpy().copy()  # (a copy: on the CPU numpy() is a view)
    st.x.assign(x + np.float32(0.01 * D))  # every particle moves a little
    rows, now, mostly, kept = build()
    assert (now, mostly, kept) == (2, 1, 0)  # (stamped: every row searched, so the skip starts)
    fresh = None
    for now_want in range(3, heat.STAMP_MEASURE_EVERY):  # nothing moves; every row searched, no stamps
        rows, now, mostly, kept = build()
        fresh = fresh or _fresh_rows(sim, m, st, solver)
        assert (now, mostly, kept) == (now_want, 1, 0) and rows == fresh
    rows, now, mostly, kept = build()  # the 8th stamps: nothing moved since the 7th
    assert (now, mostly, kept) == (heat.STAMP_MEASURE_EVERY, 0, len([i for i in conducts if fresh[i][2]]))
    rows, now, mostly, kept = build()  # and keeps stamping
    assert (now, mostly) == (heat.STAMP_MEASURE_EVERY + 1, 0) and kept == len([i for i in conducts if fresh[i][2]])
    # skip_stamps off (bench_ab.py heat_rows): a build after everything moved stamps as ever
    pairs.skip_stamps = False
    st.x.assign(x)
    rows, now, mostly, kept = build()
    assert (mostly, kept) == (0, 0) and rows == _fresh_rows(sim, m, st, solver)
    rows, now, mostly, kept = build()
    assert kept == len([i for i in conducts if fresh[i][2]])


def _fresh_rows(sim, m, st, solver):
    from ice_melt_sim.solver import heat

    other = heat.HeatPairs(m)
    solver.grid.build(st.x[:st.n], m.params.support_radius_m)
    other.build(m, st, solver.grid, solver.n_touch)
    return _rows(other, solver.n_touch, st.n)


def test_kept_heat_pair_rows_give_the_runs_of_rebuilt_ones(device):
    # End to end: the warm tank (water moving, ice melting, a static tank and plate) and the ice
    # spike (a pinned block, an emitter adding particles every step, drops freezing on the block)
    # with the rows kept where nothing moved and with every row rebuilt every substep: the same
    # runs (bit for bit on the CPU).
    def run(sc, keep, steps):
        # (the spike sub-cycles its heat, and so builds the list, from thermal_time_scale 2000 on)
        sim = Simulation(sc, device=device, overrides=["thermal_time_scale=3000"] if sc == "ice_spike" else [])
        assert sim.heat_cycles >= 2 and sim.solver.heat_pairs is not None  # (the list is in use)
        sim.solver.heat_pairs.keep_unchanged_rows = keep
        sim.step(steps)
        st = sim.state
        n = st.n
        return [st.enthalpy_j.numpy()[:n].copy(), st.phase.numpy()[:n].copy(), st.x.numpy()[:n].copy(),
                st.e_air.numpy()[:n].copy(), st.e_fixed.numpy()[:n].copy()]

    for sc, steps in ((warm_tank_with_ice(), 8), ("ice_spike", 20)):
        kept, rebuilt = run(sc, True, steps), run(sc, False, steps)
        assert_same_runs(kept, rebuilt, device)
        if sc == "ice_spike":
            assert np.count_nonzero(kept[1] == 1) > 0  # (the drip is on: particles were added)


def test_rkl1_stages_conduct_as_the_erf_solution_says(device):
    # solver.heat_stepping: rkl1 covers a substep's heat cycles in s (s + 1) / 2 >= cycles RKL1
    # stages (heat.py). The conduction bar of test_conduction_matches_erf_solution, pinned, with
    # the fluid on so that the fluid's limit (the numerical sound speed) sets the substep and heat
    # (x50000) sub-cycles in it; the same thermal time (1000 s: 7 voxels of diffusion). RKL1 is
    # first order like the cycles, over the whole substep rather than each cycle: its time error
    # is that of an explicit step of ~tau / 2, here ~1e-3 of the profile's diffusion time, below
    # the lattice's 0.3 %; the bound is the erf test's 1 % (measured: cycles 0.12 %, rkl1 0.05 %,
    # 15 cycles in 5 stages), and the two must agree to 0.5 % of the step (measured 0.17 %).
    objs = [box("hot", "ice", (0.2, 0.02, 0.02), (-0.1, 0.0, 0.0), T_HOT, pinned=True),
            box("cold", "ice", (0.2, 0.02, 0.02), (0.1, 0.0, 0.0), T_COLD, pinned=True)]
    temps, errs = {}, {}
    for stepping in ("cycles", "rkl1"):
        sim = Simulation(scene(objs, voxel_size_m=D, time_step_s=0.005, thermal_time_scale=50000.0,
                               gravity_m_s2=[0, 0, 0], ambient={"heat_transfer_coefficient_w_m2k": 0.0},
                               solver={"heat_stepping": stepping}), device=device)
        assert sim.heat_cycles >= 10, sim.heat_cycles  # (so that rkl1 takes several times fewer evaluations)
        sim.run(0.02)
        p = sim.particles()
        t_eff = sim.time_s * sim.scene.thermal_time_scale
        m = sim.scene.materials.ice
        alpha = m.conductivity_w_mk / (m.density_kg_m3 * m.specific_heat_j_kgk)
        expect = 0.5 * (T_HOT + T_COLD) - 0.5 * (T_HOT - T_COLD) * np.vectorize(math.erf)(
            p["position"][:, 0] / (2 * math.sqrt(alpha * t_eff)))
        temps[stepping] = p["temperature_k"]
        errs[stepping] = float(np.max(np.abs(p["temperature_k"] - expect)) / (T_HOT - T_COLD))
    assert errs["rkl1"] < 0.01 and errs["cycles"] < 0.01, errs
    assert np.max(np.abs(temps["rkl1"] - temps["cycles"])) < 0.005 * (T_HOT - T_COLD)


def test_rkl1_stages_keep_the_books_exact_and_melt_as_cycles_do(device):
    # The warm tank (47 heat cycles a substep: 10 RKL1 stages): every kind of heat pair, the air,
    # a fixed plate, melting. Each stage is an affine combination of states whose rates conserve
    # energy pair by pair and book the air and the plate, so the energy gained is what the books
    # say, to float64 rounding (1e-9, the books' bar); and the ice melted over 0.2 s agrees with
    # the explicit cycles' to 1 % of what melted (measured: 0.03 %).
    out = {}
    for stepping in ("cycles", "rkl1"):
        sim = Simulation(warm_tank_with_ice(solver={"heat_stepping": stepping}), device=device)
        assert sim.heat_cycles >= 40
        s0 = sim.last_stats
        st = sim.step(20)
        gained = st.total_energy_j - s0.total_energy_j
        assert gained == pytest.approx(st.energy_in_total_j, rel=1e-9), (stepping, gained, st.energy_in_total_j)
        out[stepping] = (s0.ice_mass_kg - st.ice_mass_kg, st.energy_in_air_j, st.energy_in_fixed_j)
    melted_c, melted_r = out["cycles"][0], out["rkl1"][0]
    assert melted_c > 0.5 * out["cycles"][0] > 0.0
    assert abs(melted_r - melted_c) < 0.01 * melted_c, out
    for k in (1, 2):  # what the air took and the plate gave, to 1 %
        assert out["rkl1"][k] == pytest.approx(out["cycles"][k], rel=0.01), out

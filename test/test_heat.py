"""Heat transfer (Eq. 1, Newton cooling) against analytic solutions."""

import math

import numpy as np
import pytest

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
    moves (the ice drops into it); thermal_time_scale sub-cycles the heat."""
    tank = {"name": "tank", "material": "rigid", "temperature_k": 290.0, "thermal": {"mode": "conducting"},
            "shape": {"type": "open_box", "size_m": [0.08, 0.08, 0.08], "wall_thickness_m": 0.01},
            "pose": {"position_m": [0, 0, 0.04]}}
    plate = box("plate", "rigid", (0.06, 0.06, 0.01), (0, 0, -0.005), 320.0, thermal={"mode": "fixed"})
    post = box("post", "rigid", (0.01, 0.01, 0.03), (0.025, 0.025, 0.015), 290.0, thermal={"mode": "insulated"})
    water = box("water", "water", (0.06, 0.06, 0.03), (0, 0, 0.025), 300.0)
    ice = box("ice", "ice", (0.03, 0.03, 0.03), (0, 0, 0.06), 258.0)
    return scene([tank, plate, post, water, ice], voxel_size_m=D, time_step_s=0.01, thermal_time_scale=3000.0,
                 ambient={"temperature_k": 290.0, "heat_transfer_coefficient_w_m2k": 30.0}, **kw)


def run_warm_tank(device, steps=8, use_pairs=True, pairs=None):
    """warm_tank_with_ice for `steps` steps with heat over the pair list (a given heat.HeatPairs)
    or the direct kernel; returns the simulation, the particles' enthalpies, phases, positions,
    air and fixed-source books, and how many particles searched the grid in each step's last
    substep (of r_list, of r_c)."""
    from ice_melt_sim.solver import heat

    sim = Simulation(warm_tank_with_ice(), device=device)
    assert sim.heat_cycles >= 3  # heat is sub-cycled: the list serves many cycles a substep
    sim.solver.use_heat_pairs = use_pairs
    if pairs is not None:
        sim.solver._heat_pairs = pairs(sim.model.capacity, sim.model.device)
    searched = []
    for _ in range(steps):
        sim.step()
        if use_pairs:
            mode = sim.solver._heat_pairs.searched.numpy()[: sim.state.n]
            searched.append((int(np.count_nonzero(mode == heat.SEARCH_SKIN)),
                             int(np.count_nonzero(mode == heat.SEARCH_FAST))))
    st = sim.state
    n = st.n
    return sim, [st.enthalpy_j.numpy()[:n].copy(), st.phase.numpy()[:n].copy(), st.x.numpy()[:n].copy(),
                 st.e_air.numpy()[:n].copy(), st.e_fixed.numpy()[:n].copy()], searched


@pytest.mark.parametrize("row", [None, 2])
def test_heat_pair_list_matches_direct_kernel(device, row):
    # Heat's cycles read a pair list (heat.HeatPairs) instead of querying the grid each cycle.
    # That is a change of speed only: the list holds the pairs the query finds, with the same
    # weights, but sums them in index order where the query sums them in the grid's cell order.
    # So phases and positions agree as the same runs must (heat moves nothing but through a phase
    # change), and enthalpies and books to float64 rounding: 8 steps of 20 substeps x 15 cycles,
    # each a sum of ~10 float64 terms reordered, ~1e-16 each; rtol 1e-12 leaves room for that
    # and none for a pair missed or weighted wrong (one pair is ~1/6 of a particle's flux).
    # row=2 overflows every row of the list, so the list's fallback (a particle with more pairs
    # than its row queries the grid) is what runs, and must agree too.
    from ice_melt_sim.solver import heat

    sim, direct, _ = run_warm_tank(device, use_pairs=False)
    pairs = None if row is None else (lambda cap, dev: heat.HeatPairs(cap, dev, row=row))
    sim_pairs, paired, _ = run_warm_tank(device, pairs=pairs)
    h, phase, x, e_air, e_fixed = direct
    assert_same_runs([phase, x], paired[1:3], device)
    rtol = 1e-12 if str(device).startswith("cpu") else 1e-4
    for a, b in ((h, paired[0]), (e_air, paired[3]), (e_fixed, paired[4])):
        np.testing.assert_allclose(b, a, rtol=rtol, atol=rtol * float(np.max(np.abs(a))))
    # the scene did what it is for: ice warmed to the melting point and began to melt, the water
    # moved, the plate and the air gave heat
    st = sim.last_stats
    assert st.energy_in_air_j != 0.0 and st.energy_in_fixed_j > 0.0
    assert np.any((phase == 0) & (h > 0.0)), "no ice particle is absorbing latent heat"
    if row is not None:
        assert int(sim_pairs.solver._heat_pairs.n_pairs.numpy()[: sim.state.n].max()) > row


@pytest.mark.parametrize("candidates,fast_fraction", [(None, None), (None, 0.02), (4, None)])
def test_heat_pairs_kept_between_substeps_are_those_searched_every_substep(device, candidates, fast_fraction):
    # The list is kept from substep to substep: a particle searches the grid again only once it
    # has moved delta = 0.1 d from where it last searched, and enters itself among its new
    # candidates' candidates (heat.py says why no pair within r_c can be missed). The reference
    # is skin 0: every particle searches every substep. The list holds the conducting pairs
    # within r_c in index order however they were found, so the two runs must be the same bit
    # for bit (to the GPU's atomic-sum noise). In this scene the ice drops into the water and
    # the water sloshes, so searches, entries and kept candidates all run. Its water is slow
    # (no fast movers at the default fast_fraction); at 0.02 the moving water searches r_c
    # every substep, among particles that keep their candidates. candidates=4
    # overflows every row (18 candidates on the lattice): every particle falls back to the grid,
    # and that must agree too.
    from ice_melt_sim.solver import heat

    def pairs(skin):
        kw = {} if candidates is None else {"candidates": candidates}
        if fast_fraction is not None:
            kw["fast_fraction"] = fast_fraction
        return lambda cap, dev: heat.HeatPairs(cap, dev, skin_fraction=skin, **kw)

    sim, every, searched_every = run_warm_tank(device, pairs=pairs(0.0))
    _, kept, searched_kept = run_warm_tank(device, pairs=pairs(heat.SKIN_FRACTION))
    assert_same_runs(every, kept, device)
    n = sim.state.n
    assert searched_every == [(0, n)] * len(searched_every)  # skin 0: all are fast movers
    total = [a + b for a, b in searched_kept]
    if candidates is None:
        # after the first step the moving water searches, the tank and the plate do not
        assert 0 < total[-1] < 0.5 * n, (searched_kept, n)
        fast = sum(b for _, b in searched_kept[1:])
        slow = sum(a for a, _ in searched_kept[1:])
        assert slow > 0 and (fast > 0 or fast_fraction is None), searched_kept
    else:
        assert total == [n] * len(total)  # an overflowed row searches again
    st = sim.last_stats
    assert st.energy_in_fixed_j > 0.0 and np.any((every[1] == 0) & (every[0] > 0.0))  # heat flowed, ice melts


@pytest.mark.parametrize("fast_fraction", [0.5, math.inf])
def test_heat_pairs_kept_under_random_moves_are_the_pairs_within_r_c(device, fast_fraction):
    # The kept list against brute force: the warm tank's particles, jittered off the lattice,
    # two in three take 60 random steps of up to 0.05 d on each axis (a particle searches again
    # after two to three of them, at different substeps from its neighbours: the case the skin's
    # 3 delta is for), and the third that stays put never searches after the first update, so
    # its list is what the movers entered in it. After every update each conducting particle's list must be exactly the
    # conducting particles within r_c, in index order, and its touching count all within r_c.
    from ice_melt_sim.solver import heat

    sim = Simulation(warm_tank_with_ice(), device=device)
    m, st, solver = sim.model, sim.state, sim.solver
    n, p = st.n, m.params
    rng = np.random.default_rng(7)
    x = st.x.numpy()[:n].astype(np.float64) + rng.normal(0.0, 0.15 * D, (n, 3))
    mode = m.thermal_mode.numpy()[:n]
    conducts = mode != heat.THERMAL_INSULATED
    pairs = heat.HeatPairs(m.capacity, m.device, fast_fraction=fast_fraction)
    dt = 1e-3
    searched = 0
    moves = np.arange(n) % 3 != 0  # a third stay put: their candidates must come to list the movers
    for _ in range(60):
        step = rng.uniform(-0.05 * D, 0.05 * D, (n, 3)) * moves[:, None]
        x += step
        xs = x.astype(np.float32)
        full, vel = st.x.numpy(), st.v.numpy()
        full[:n] = xs
        vel[:n] = step / dt  # (what makes a particle fast: its speed times dt against fast_fraction * delta)
        st.x.assign(full)
        st.v.assign(vel)
        solver.grid.build(st.x[:n], p.support_radius_m)
        pairs.update(m, st, solver.grid, solver.n_touch, dt)
        searched += int(np.count_nonzero(pairs.searched.numpy()[:n]))
        r = np.linalg.norm(xs[:, None, :] - xs[None, :, :], axis=-1)
        near = (r < np.float32(p.r_contact)) & ~np.eye(n, dtype=bool)
        n_pairs, pair_j, n_touch = pairs.n_pairs.numpy(), pairs.pair_j.numpy(), solver.n_touch.numpy()
        for i in np.flatnonzero(conducts):
            want = np.flatnonzero(near[i] & conducts)
            assert n_pairs[i] == len(want) and n_touch[i] == np.count_nonzero(near[i]), i
            if len(want) <= pair_j.shape[1]:  # (a longer list overflows: the cycles query the grid for it)
                assert np.array_equal(pair_j[i, : len(want)], want), i
    # the skin saved searches (and the test ran both branches): fewer than one a particle per
    # two updates, more than the first update's (with fast_fraction 0.5, steps over 0.05 d on
    # some axis make a fast mover: about half the particles, so the two kinds of search mix)
    assert n < searched < 30 * n, (searched, n)

"""The water's table of neighbours (solver/water_neighbours.py): the density pass (dfsph's or the
weakly compressible one's) lists each water particle's neighbours once a substep, and the fluid
forces and every Jacobi iteration of dfsph's solves walk that row instead of the grid.
The table only saves work: the tests compare it, bit for bit on the CPU (conftest.assert_same_runs),
with every iteration walking the grid, with rows too narrow for any neighbourhood (every row
overflows and walks the grid), and with too few rows for the water (water listed past the rows
walks the grid until Simulation.step reserves more). The scenes: an ice block dropped into a
tank (the body moves, so boundary rows change), with the warm start and Chebyshev's iterations,
and a block melting in warm air (water appears within steps, past the rows reserved).

On a GPU the rows fill in whatever order the lanes append, so the sums differ in their last bits.
A whole step then differs by more than rounding wherever a particle sits on a switch: water at
rest on the lattice is at rest density to rounding, and dfsph's divergence solve treats a
particle by whether its density is at least rest density, so the tank's first step came out
deterministically 5e-4 of the largest fluid force apart, 7 % with Chebyshev (H200, 2026-12-23,
twice). So on a GPU dfsph's runs are not compared state by state; each pass that walks the table
is compared instead, once from the same state with the table and with the grid walk (its sums
to 1e-5 of their largest: a pair missed or listed twice is a few % of a sum). Tait's runs are
compared over the tank's first step, and the melting block's through the step after its water
first outgrew the 8 rows, where the grid walk for water past the rows is what is tested.
"""

import numpy as np
import pytest

from conftest import DEVICE, assert_same_runs
from ice_melt_sim.solver import Simulation, sph
from ice_melt_sim.solver.neighbour_lanes import DENSITY_THREADS_FROM, FORCES_THREADS_FROM, THREADS_FROM
from ice_melt_sim.solver.water_neighbours import MIN_ROWS, slots_for
from scenes import box, floating_block, scene

D = 0.01
ON_CPU = str(DEVICE).startswith("cpu")
# on a GPU: every solve runs its 30 iterations (see the module)
FIXED_ITERATIONS = {} if ON_CPU else {"density_tolerance": 1e-9, "divergence_tolerance": 1e-9,
                                       "pressure_max_iterations": 30}


def steps(on_cpu: int, on_gpu: int) -> int:
    return on_cpu if ON_CPU else on_gpu


def melting_block(model="dfsph"):
    # a 4-voxel block at 273.1 K on a table in 330 K air, heat sped up 2000x: its surface melts
    # within a few steps and the water runs down it
    return scene([box("table", "rigid", (0.08, 0.08, 0.02), (0, 0, -0.01), 273.15, thermal={"mode": "insulated"}),
                  box("block", "ice", (4 * D,) * 3, (0, 0, 2 * D), 273.1)],
                 voxel_size_m=D, time_step_s=0.005, thermal_time_scale=2000.0,
                 ambient={"temperature_k": 330.0, "heat_transfer_coefficient_w_m2k": 500.0},
                 solver={"pressure_model": model, **(FIXED_ITERATIONS if model == "dfsph" else {})})


def runs(make, steps, variants, compared=lambda water: True):
    """Step one simulation per variant (a function of its table) side by side, comparing states
    after every step for which compared(water counts so far) holds (on the CPU, every step);
    returns the simulations and the water counts per step."""
    sims = []
    for set_up in variants:
        sim = Simulation(make(), device=DEVICE)
        set_up(sim.solver.water_lists.neighbours)
        sims.append(sim)
    water = []
    for sim in sims:
        sim.replayed_steps = []
    for _ in range(steps):
        for sim in sims:
            sim.step()
            sim.replayed_steps.append(sim.replayed)
        water.append(sims[0].last_stats.n_water)
        if not (ON_CPU or compared(water)):
            continue
        ref = sims[0]
        for other in sims[1:]:
            assert_same_runs([ref.state.x.numpy(), ref.state.v.numpy(), ref.state.f_fluid.numpy(), ref.enthalpy()],
                             [other.state.x.numpy(), other.state.v.numpy(), other.state.f_fluid.numpy(),
                              other.enthalpy()], DEVICE)
    return sims, np.array(water)


def table_on(nb):
    pass


def table_off(nb):
    nb.enabled = False


def terms_off(nb):
    # dfsph's iterations compute each pair's gradient and mass again instead of reading them from the row
    nb.keep_terms = False


def narrow_rows(nb):
    # 4 slots: every water particle has more neighbours, so every row overflows
    nb.slots = 4
    nb._allocate(nb.rows)


def few_rows(nb):
    nb._allocate(8)


def test_the_table_is_stored_slot_major_from_deep_water_on_with_hysteresis():
    # WaterNeighbours.arrange, at a step's start: slot-major (for dfsph's iterations a thread a
    # particle) from THREADS_FROM water on, row-major again below three quarters of it; each
    # switch a new table (its graphs captured again), the same rows x slots to the kernels
    from ice_melt_sim.solver.water_neighbours import WaterNeighbours

    nb = WaterNeighbours(4 * THREADS_FROM, 2.0, DEVICE)
    g = nb.generation
    assert not nb.arrange(THREADS_FROM - 1) and not nb.slot_major
    assert nb.ids.shape == (nb.rows, nb.slots) and nb.ids.strides == (4 * nb.slots, 4)
    assert nb.arrange(THREADS_FROM) and nb.slot_major and nb.generation == g + 1
    assert nb.ids.shape == (nb.rows, nb.slots) and nb.ids.strides == (4, 4 * nb.rows)
    assert not nb.arrange(int(0.75 * THREADS_FROM)) and nb.slot_major  # (within the hysteresis)
    assert nb.arrange(int(0.75 * THREADS_FROM) - 1) and not nb.slot_major and nb.generation == g + 2
    nb.keep_terms = True
    nb.slot_major_from = 0
    assert nb.arrange(0) and nb.terms.shape == (nb.rows, nb.slots) and nb.terms.strides == (16, 16 * nb.rows)


def test_slots_cover_a_neighbourhood_at_rest_density():
    # (4/3) pi 2^3 = 33.5 neighbours on average at r_e = 2 d, times 1.5, to a multiple of 8
    assert slots_for(2.0) == 56
    assert slots_for(3.0) == 176


@pytest.mark.parametrize("solver", [{"pressure_model": "dfsph"},
                                    {"pressure_model": "dfsph", "pressure_warm_start": True,
                                     "pressure_warm_start_from_iterations": 0, "pressure_chebyshev_rho": 0.9},
                                    {"pressure_model": "tait"}], ids=["dfsph", "dfsph_warm_chebyshev", "tait"])
def test_the_table_changes_nothing_in_a_tank_with_a_floating_block(solver):
    fixed = FIXED_ITERATIONS if solver["pressure_model"] == "dfsph" else {}
    dfsph_on_gpu = solver["pressure_model"] == "dfsph"  # (where not ON_CPU: see the module)
    sims, water = runs(lambda: floating_block(solver={**solver, **fixed}), steps(12, 3),
                       [table_on, table_off, narrow_rows, terms_off],
                       compared=lambda water: len(water) == 1 and not dfsph_on_gpu)
    on = sims[0]
    assert water[-1] == 600  # 10 x 10 x 6 voxels of water
    # a row lists exactly the neighbours within reach (r_e and 1 %): the density pass again at the
    # present positions, against a count by brute force (pairs within 1e-5 of the reach either
    # way allowed: rounding)
    sv, s = on.solver, on.state
    sv.build_grid(s.x, s.n_sim)
    sv._clear_near_water(s.n_sim)
    if sv.dfsph is not None:
        sv.dfsph.eval_density_alpha(s, sv.grid, sv.rho, sv.near_water, sv.water_lists, sv.acc)
    else:
        sph.eval_density_pressure(on.model, s, sv.grid, sv.rho, sv.pressure, sv.near_water, sv.water_lists, sv.acc,
                                  on.dt_sub, sv.rho_sum, sv.rho_prev)
    nb = sv.water_lists.neighbours
    n_w = int(sv.water_lists.counts.numpy()[0])
    ids = sv.water_lists.water_ids.numpy()[:n_w]
    count = nb.count.numpy()[:n_w]
    x = s.x.numpy()[:s.n].astype(np.float64)
    r = np.linalg.norm(x[ids][:, None, :] - x[None], axis=2)
    reach = 1.01 * on.model.params.support_radius_m
    lo = ((r > 1e-9) & (r < reach * (1 - 1e-5))).sum(1)
    hi = ((r > 1e-9) & (r < reach * (1 + 1e-5))).sum(1)
    assert np.all((lo <= count) & (count <= hi))
    assert count.max() <= nb.slots  # no row overflowed in the tank
    assert 25 <= count.mean() <= 45, count.mean()  # (33.5 within r_e inside, about half at the surface)
    assert sims[2].solver.water_lists.neighbours.count.numpy()[:n_w].min() > 4  # (every narrow row overflowed)


@pytest.mark.parametrize("model", ["dfsph", "tait"])
def test_water_listed_past_the_rows_walks_the_grid_until_more_are_reserved(model):
    # (on a GPU: compared through the step after the water first outgrew the 8 rows)
    sims, water = runs(lambda: melting_block(model), 40, [table_on, table_off, few_rows, terms_off],
                       compared=lambda water: sum(w > 8 for w in water) <= 2)
    assert water[0] < 8 < water[-1], water  # the melt water outgrew the 8 rows within the run
    small = sims[2].solver.water_lists.neighbours
    # Simulation.step reserved 4x the water (at least MIN_ROWS) once it passed half of 8 rows
    assert small.rows == min(small.capacity, MIN_ROWS)
    assert sims[2].graph_captures >= 2  # (the new table was captured again)
    # at once: the table's growth launched no step kernel by kernel that the run whose table never
    # grew did not launch too (relabellings do; a pour grows its table every few steps at first,
    # and a launched step costs it twice a replayed one on an H100)
    assert sims[0].solver.water_lists.neighbours.rows == sims[0].solver.water_lists.neighbours.capacity
    assert sims[2].replayed_steps == sims[0].replayed_steps


def test_each_pass_over_the_table_sums_what_the_grid_walk_sums():
    # From one state of the tank with the floating block (3 steps in: water and block moving),
    # dfsph's density pass fills the table; then a stiffness pass (density mode), an application
    # of the same stiffness, the pressure it puts on the boundaries and the fluid forces each run
    # twice from the same inputs, over the rows and over the grid. On the CPU bit for bit; on a
    # GPU to rounding (see the module).
    import warp as wp

    from ice_melt_sim.solver import dfsph

    sim = Simulation(floating_block(solver={"pressure_model": "dfsph"}), device=DEVICE)
    sim.step(3)
    sv, s, m = sim.solver, sim.state, sim.model
    pr, lists = sv.dfsph, sv.water_lists
    nb = lists.neighbours
    sv.build_grid(s.x, s.n_sim)
    sv._clear_near_water(s.n_sim)
    pr.eval_density_alpha(s, sv.grid, sv.rho, sv.near_water, lists, sv.acc)
    n_w = int(lists.counts.numpy()[0])
    assert n_w == 600 and nb.count.numpy()[:n_w].min() > 10  # every row listed
    dt = sim.dt_sub
    v0 = wp.clone(s.v)
    # the application's stiffness: the same on both walks, different on every water particle
    push = np.zeros(pr.k.shape[0], np.float32)
    water = s.phase.numpy()[: s.n] == 1
    push[: s.n][water] = np.random.default_rng(0).uniform(0.5, 1.5, water.sum()) * 1.0e3

    def density_pass():
        sv._clear_near_water(s.n_sim)
        pr.eval_density_alpha(s, sv.grid, sv.rho, sv.near_water, lists, sv.acc)
        # (by particle: on a GPU the water is listed in whatever order its atomic adds come)
        w_ids = lists.water_ids.numpy()[:n_w]
        order = np.argsort(w_ids)
        count = nb.count.numpy()[:n_w][order]
        ids = nb.ids.numpy()
        rows = np.concatenate([np.sort(ids[q, : count[k]]) for k, q in enumerate(order)])
        w = w_ids[order]
        return [sv.rho.numpy()[w], pr.alpha.numpy()[w], sv.near_water.numpy()[: s.n].copy(), count, rows]

    def passes(enabled, terms=True):
        nb.enabled = enabled
        kept = nb.pair_terms() if terms else nb._off_terms
        wp.copy(s.v, v0)
        pr.err.zero_()  # (the passes' count and partial sums too: the pass adds into set 0)
        wp.launch(dfsph.begin_solve, dim=1, device=m.device, inputs=[pr.err, pr.running])
        lists.launch(dfsph.stiffness, m.device, [sv.grid.id, m.params, dt, 0, s.x, s.v, s.phase, m.mass, sv.rho,
                                                 pr.alpha, pr.err, pr.k, pr.chebyshev_rho, pr.chebyshev_start,
                                                 pr.k_eff, pr.threads_from, kept, *lists.table])
        k = pr.k.numpy()[: s.n].copy()
        e = pr.err.numpy()
        err = np.array([e[dfsph.ERR_PART:dfsph.ERR_PART + dfsph.ERR_SPREAD].sum(), lists.counts.numpy()[0]])
        pr.k.assign(push)
        pr.k_sum.zero_()
        m_terms = nb.terms
        if not terms:
            nb.terms = nb._off_terms  # (what pair_terms() gives where none are kept)
        pr.warm_on.fill_(1)  # (the warm start's application, which applies nothing where it is off)
        pr._apply(s, sv.grid, dt, 0, 0.0, 0)  # (no decision: K applied as it is)
        nb.terms = m_terms
        dv = s.v.numpy()[: s.n] - v0.numpy()[: s.n]
        # the pressure those stiffnesses put on the boundaries (from k_sum, as the application added it)
        s.f_fluid.zero_()
        sv.f_react.zero_()
        pr.eval_boundary_forces(s, sv.grid, sv.f_react)
        sph.apply_reactions(m, s, sv.f_react)
        f_push = s.f_fluid.numpy()[: s.n].copy()
        wp.copy(s.v, v0)
        sv.acc.zero_()
        s.f_fluid.zero_()
        sv.f_react.zero_()
        sph.eval_fluid_forces(m, s, sv.grid, sv.rho, sv.pressure, sv.p_implicit, lists, sv.acc, sv.f_react,
                              with_tension=True)
        sph.apply_reactions(m, s, sv.f_react)
        out = [k, err, dv, f_push, sv.acc.numpy()[: s.n].copy(), s.f_fluid.numpy()[: s.n].copy()]
        nb.enabled = True
        return out

    on, off, computed = passes(True), passes(False), passes(True, terms=False)
    # a thread a particle over a slot-major table (neighbour_lanes.list_walk; the solver's from
    # THREADS_FROM listed on, its density pass and the fluid forces from DENSITY_THREADS_FROM and
    # FORCES_THREADS_FROM, here for any list),
    # against the lanes over a row-major one: the density pass lists the same neighbours, each row
    # in the grid's order (where the lanes append in whatever order their atomic adds come on a
    # GPU), and the passes sum the same (bit for bit on the CPU, where both are one lane in order)
    lanes_density = density_pass()
    # (a thread a particle reads a slot-major table, which the solver stores from THREADS_FROM water on)
    nb.slot_major_from = 0
    assert nb.arrange(n_w) and nb.slot_major and nb.ids.strides == (4, 4 * nb.rows)
    pr.threads_from = pr.density_threads_from = lists.forces_threads_from = 0
    threads_density = density_pass()
    threads = passes(True)
    pr.threads_from, pr.density_threads_from = THREADS_FROM, DENSITY_THREADS_FROM
    lists.forces_threads_from = FORCES_THREADS_FROM
    nb.slot_major_from = THREADS_FROM
    assert nb.arrange(n_w) and not nb.slot_major
    for name, a, b in zip(["density", "alpha", "near water", "row counts", "rows"], lanes_density, threads_density,
                          strict=True):
        if ON_CPU or name in ("near water", "row counts", "rows"):
            np.testing.assert_array_equal(a, b, err_msg=f"{name}: threads against lanes")
        else:
            np.testing.assert_allclose(a, b, rtol=1e-6, atol=0.0, err_msg=f"{name}: threads against lanes")
    pr.eval_density_alpha(s, sv.grid, sv.rho, sv.near_water, lists, sv.acc)  # (the lanes' table again)
    assert nb.keep_terms and nb.pair_terms().shape[0] > 0  # (dfsph keeps them by default)
    if ON_CPU:
        for name, a, b in zip(["stiffness", "error", "velocity change", "boundary push"], on, computed):
            np.testing.assert_array_equal(a, b, err_msg=f"{name}: kept terms against computed")
    # a stiffness is K = (rho + dt D rho/Dt - rho0) alpha / dt^2: a difference of terms of rho0's size,
    # so a sum rounded in another order on a GPU moves it by a few float32 ulps of rho0 times
    # alpha / dt^2, however small K is (measured on an H200, 2026-12-24: one particle of 1380 off by
    # 5.4e-8 where 1e-5 of the largest K was 3.3e-9); 8 ulps of that scale, and 1e-5 of the largest
    # value for the rest
    k_round = 8.0 * float(np.spacing(np.float32(m.scene.materials.water.density_kg_m3))) * float(
        pr.alpha.numpy()[: s.n].max()) / dt**2
    for ref, other, what in ((on, off, "the grid walk"), (on, threads, "a thread a particle")):
        for name, a, b in zip(["stiffness", "error", "velocity change", "boundary push", "acceleration",
                               "fluid force"], ref, other, strict=True):
            assert np.abs(b).max() > 0.0, name  # (something to compare)
            if ON_CPU:
                np.testing.assert_array_equal(a, b, err_msg=f"{name}: {what}")
            else:
                atol = 1e-5 * float(np.abs(b).max()) + (k_round if name == "stiffness" else 0.0)
                np.testing.assert_allclose(a, b, rtol=0.0, atol=atol, err_msg=f"{name}: {what}")


def test_deep_water_iterates_a_thread_a_particle_with_the_same_results():
    # The CI-size statue with --fast (10.9k water: past THREADS_FROM) stores its table slot-major
    # and takes a thread a particle in dfsph's iterations (neighbour_lanes.list_walk); with
    # Solver.iterate_by_threads off, row-major and a warp a particle. On the CPU a block is one
    # lane either way, so the runs are the same bit for bit: the path the GPU takes for deep water
    # is the arithmetic the CPU tests. (On a GPU dfsph's runs are not compared state by state: see
    # the module; each pass is, in test_each_pass_over_the_table_sums_what_the_grid_walk_sums.)
    from ice_melt_sim.scene.fast import FAST_OVERRIDES

    sims = []
    for threads in (True, False):
        sim = Simulation("statue_in_hot_water", overrides=list(FAST_OVERRIDES), device=DEVICE)
        sim.solver.iterate_by_threads = threads
        sim.step(2)
        sims.append(sim)
    deep, shallow = (s.solver.water_lists.neighbours for s in sims)
    assert sims[0].last_stats.n_water >= THREADS_FROM
    assert deep.slot_major and not shallow.slot_major
    assert sims[0].solver.iterate_by_threads and not sims[1].solver.iterate_by_threads
    if ON_CPU:
        assert_same_runs([sims[0].state.x.numpy(), sims[0].state.v.numpy(), sims[0].enthalpy()],
                         [sims[1].state.x.numpy(), sims[1].state.v.numpy(), sims[1].enthalpy()], DEVICE)
    else:
        # the same water, moved alike (its mean height to a tenth of a voxel)
        z = [s.state.x.numpy()[: s.state.n][s.state.phase.numpy()[: s.state.n] == 1, 2].mean() for s in sims]
        assert abs(z[0] - z[1]) < 0.1 * sims[0].model.params.d

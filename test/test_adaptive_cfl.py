"""``solver.adaptive_cfl`` (dfsph): each step's substeps from the fastest ice or water there is,
read once a step, instead of from the fastest the scene may reach (Simulation._plan_adaptive).

What it holds: where the CFL limit sets the substeps (the heater scene's slow meltwater), the step
takes far fewer of them and melts the same ice with the energy books exact; where another limit
sets them (a floating block: the contact springs), nothing changes, bit for bit (on a GPU, to the
bodies' atomic sums); where no body can move (pinned ice, or none), the springs' limit is
dropped; the option is refused with the weakly compressible models, which the sound speed binds;
counts that change from step to step each replay their own captured graph, and the replayed run is
the launched one.
"""

import collections

import pytest

import test_dfsph as T
from conftest import assert_same_runs
from ice_melt_sim.scene.loader import SceneError
from ice_melt_sim.solver import Simulation


def run_counting(sim, steps, launched=None, plans=None):
    """Step sim `steps` times; the substep counts the steps took (a Counter) and the last stats.
    launched: a list that gets, for each step launched kernel by kernel, whether what a graph is
    captured under apart from the substep plan (arrays, bodies, parameters) changed at that step.
    plans: a set that gets each step's plan (its count, and whether it began dry: a graph each)."""
    counts = collections.Counter()
    s = None
    under = None
    for _ in range(steps):
        now = sim._graph_signature()[1:]  # (what this step's substeps run under: no emitter here)
        s = sim.step()
        counts[sim.substeps] += 1
        if plans is not None:
            plans.add((sim.substeps, sim.solver.dry_step))
        if launched is not None and not sim.replayed:
            launched.append(now != under)
        under = now
    return counts, s


def test_slow_meltwater_takes_fewer_substeps_and_melts_the_same(device):
    # heater_behind_object at its shipped (CI) size with dfsph, 60 steps of 1/60 s (1 s). Its
    # static plan takes 13 substeps a step (CFL 1.32 ms, from a fall through the domain's
    # height); the meltwater moves at most ~0.35 m/s, and the adaptive plan takes 5 (the
    # artificial viscosity's limit, 3.6 ms, then binds; 3-5 before it, 2026-12-18, when the
    # gravity and tension limits, 7.1 and 6.7 ms, bound). Measured 2026-12-24 (CPU): water
    # 9.461 g against 9.433 g static (0.30 %), ice 113.666 g against 113.694 g. Bounds: at
    # most half the static substeps on average; the melt to 1 % of the water made (the two
    # runs differ only in the step length: the melt rate is heat's, and heat is sub-cycled to
    # its own limit in both); the books as exact as the solver's
    # float64 sums (1e-9 of the energy moved, as in test_heat.py).
    ov = {"solver.pressure_model": "dfsph"}
    static = Simulation("heater_behind_object", overrides=ov, device=device)
    adaptive = Simulation("heater_behind_object", overrides={**ov, "solver.adaptive_cfl": True}, device=device)
    e0 = adaptive.last_stats.total_energy_j
    n_static = static.substeps
    c_static, s_static = run_counting(static, 60)
    c_adapt, s_adapt = run_counting(adaptive, 60)
    assert set(c_static) == {n_static}
    assert max(c_adapt) <= n_static
    mean_adapt = sum(k * v for k, v in c_adapt.items()) / 60
    assert mean_adapt <= 0.5 * n_static, c_adapt
    assert s_static.water_mass_kg > 1e-3  # something melted
    assert s_adapt.water_mass_kg == pytest.approx(s_static.water_mass_kg, rel=0.01)
    assert s_adapt.ice_mass_kg == pytest.approx(s_static.ice_mass_kg, abs=0.01 * s_static.water_mass_kg)
    moved = s_adapt.energy_in_total_j
    assert abs((s_adapt.total_energy_j - e0) - moved) < 1e-9 * max(abs(moved), 1.0)


def test_where_another_limit_binds_nothing_changes(device):
    # The floating block of scenes.py (a free 4-voxel cube in a tank) with dfsph: its contact
    # springs (0.71 ms) bind, not the CFL limit (3.1 ms), so the adaptive plan takes the static 29
    # substeps and the run is the same, bit for bit. (test_dfsph.py's still tank, which this test
    # used before 2026-12-24, holds no ice: no body the springs could move, so the plan now
    # drops their limit there; test_pinned_ice_alone_drops_the_contact_limit.)
    from scenes import floating_block

    sims = []
    for adapt in (False, True):
        sim = Simulation(floating_block(solver={"pressure_model": "dfsph", "adaptive_cfl": adapt}), device=device)
        assert sim.model.substep_limits_s["contact"] < sim.model.substep_limits_s["cfl"]
        counts, _ = run_counting(sim, 20)
        sims.append((sim, counts))
    (a, ca), (b, cb) = sims
    assert ca == cb == collections.Counter({29: 20})
    pa, pb = a.particles(), b.particles()
    assert_same_runs([pa["position"], pa["velocity"]], [pb["position"], pb["velocity"]], device)


@pytest.mark.parametrize("model", ["tait", "muller"])
def test_refused_with_the_weakly_compressible_models(model, device):
    sc = T.tank(model)
    sc["solver"]["adaptive_cfl"] = True
    with pytest.raises(SceneError, match="adaptive_cfl: only with pressure_model dfsph"):
        Simulation(sc, device=device)


def test_changing_counts_replay_their_graphs_and_match_launching(device):
    # The icicle at its shipped (CI) size with dfsph, 900 steps of 1/60 s (15 s): drops form and
    # fall, so the count the adaptive plan needs changes all the time (measured 2026-12-24, CPU:
    # 5-10 substeps, five counts, against 13 static, since its drops leave through the open floor
    # 2.6 cm below the tip; 5-13 and seven counts when they fell 10 cm onto a closed one; 3-13 and
    # nine before the artificial viscosity's limit, 3.6 ms here). Each count's graph is captured once and replayed whenever
    # the count comes back (8 captures with the dry first steps' own graph; before the per-count
    # cache, 86), and
    # the replayed run is the launched one, bit for bit on the CPU. The melt matches the static
    # plan's: water and drained water 10.473 g against 10.475 g, 9.860 g of it drained in each
    # (10.457 against 10.448 g with the closed floor; bound 1 %: heat is sub-cycled to its own
    # limit in both; only the step lengths differ).
    ov = {"solver.pressure_model": "dfsph", "solver.adaptive_cfl": True}
    replayed = Simulation("icicle", overrides=ov, device=device)
    launched = Simulation("icicle", overrides=ov, device=device, graph=False)
    static = Simulation("icicle", overrides={"solver.pressure_model": "dfsph"}, device=device)
    not_replayed = []
    plans = set()
    counts, s = run_counting(replayed, 900, not_replayed, plans)
    run_counting(launched, 900)
    _, s_static = run_counting(static, 900)
    assert len(counts) >= 3 and max(counts) <= static.substeps
    assert sum(k * v for k, v in counts.items()) / 900 <= 0.75 * static.substeps, counts
    # (a plan is a count and whether the step began dry, Solver.dry_step: the icicle's first
    # steps are, before the first drop melts; nine counts, ten plans)
    assert 2 <= replayed.graph_captures <= len(plans), (replayed.graph_captures, counts, plans)
    # a new count alone is captured at once: a step is launched kernel by kernel only where its
    # arrays or bodies changed (the first, a relabelling as drops form and fall)
    assert not_replayed and all(not_replayed), not_replayed
    # the plan's speeds replayed from their graph (Simulation._plan_adaptive) every step but the
    # first two (launched, then captured); the icicle's relabellings from theirs (_relabel)
    assert replayed._speeds_graph.replays >= 890 and launched._speeds_graph.replays == 0, replayed._speeds_graph.replays
    assert replayed._relabel_graph.replays > 800 and launched._relabel_graph.replays == 0, replayed._relabel_graph.replays
    pr, pl = replayed.particles(), launched.particles()
    assert_same_runs([pr["position"], pr["velocity"], replayed.enthalpy()],
                     [pl["position"], pl["velocity"], launched.enthalpy()], device)
    # (the melt: the water there is and what left through the icicle's open floor, drains.py)
    melted, melted_static = s.water_mass_kg + s.drained_mass_kg, s_static.water_mass_kg + s_static.drained_mass_kg
    assert melted_static > 0.005
    assert melted == pytest.approx(melted_static, rel=0.01)


@pytest.mark.parametrize("n", [1, 255, 257, 1000])
def test_the_fastest_speed_is_the_largest_of_the_ice_and_water_alone(n):
    # one block's largest and then one atomic per block: the same maximum, whatever the count's
    # remainder over the block; rigid particles (phase 2), however fast, do not count
    import types

    import numpy as np
    import warp as wp

    from conftest import DEVICE
    from ice_melt_sim.solver.dfsph import eval_fastest_speed

    rng = np.random.default_rng(n)
    v = rng.normal(size=(n + 7, 3)).astype(np.float32)  # 7 slots past n, which must not count
    phase = rng.integers(0, 3, n + 7).astype(np.int32)
    v[n:] = 100.0
    v[phase == 2] *= 50.0
    state = types.SimpleNamespace(n=n, v=wp.array(v, dtype=wp.vec3, device=DEVICE),
                                  phase=wp.array(phase, dtype=wp.int32, device=DEVICE))
    out = wp.full(1, 7.0, dtype=float, device=DEVICE)  # (zeroed by the call)
    eval_fastest_speed(state, out, DEVICE)
    moving = phase[:n] != 2
    want = float(np.linalg.norm(v[:n][moving], axis=1).max()) if moving.any() else 0.0
    assert out.numpy()[0] == pytest.approx(want, rel=1e-6)


def test_pinned_ice_alone_drops_the_contact_limit(device):
    # The ice spike (Fig. 10) at 1 cm voxels with --fast's options: drops freeze onto a pinned
    # block and are pinned with it, so no body can move and the contact springs' limit (2.0 ms
    # here, at least 9 substeps a step) guards nothing; the plan takes the CFL's (measured
    # 2026-12-24, CPU: 2-3 substeps a step, against 12 with the limit kept, and after 4 s the
    # same 79 ice and 10 water particles). The spike must still grow as test_paper_scenes' does
    # (its block's top layer passed), one pinned body, and the books
    # stay exact. Where a body is free (the floating block above) the limit binds as before;
    # where there is no ice at all (test_dfsph.py's still tank) it is dropped as here.
    import math

    from ice_melt_sim.scene.fast import FAST_OVERRIDES

    sim = Simulation("ice_spike", overrides=[*FAST_OVERRIDES, "voxel_size_m=0.01"], device=device)
    n_contact = math.ceil(sim.scene.time_step_s / sim.model.substep_limits_s["contact"] - 1e-9)
    p = sim.particles()
    n0, top0, e0 = sim.last_stats.n_ice, p["position"][:, 2].max(), sim.last_stats.total_energy_j
    counts, s = run_counting(sim, 240)
    assert max(counts) < n_contact, (counts, n_contact)
    p = sim.particles()
    ice = p["phase"] == 0
    assert s.n_ice > n0 + 3
    assert p["position"][ice][:, 2].max() > top0 + 0.004
    assert s.n_bodies == 1 and sim.bodies()[0].pinned
    tank = Simulation(T.tank("dfsph") | {"solver": {"pressure_model": "dfsph", "adaptive_cfl": True}}, device=device)
    assert "contact" in tank.model.substep_limits_s
    counts, _ = run_counting(tank, 5)
    assert max(counts) < 15, counts  # (15 with the springs' limit)
    moved = s.energy_in_total_j
    assert abs((s.total_energy_j - e0) - moved) < 1e-9 * max(abs(moved), 1.0)


@pytest.mark.parametrize("where, share", [("flat_wall", 0.904), ("hole", 0.5)])
def test_the_artificial_viscosity_rate_bounds_the_kernels(where, share):
    # model.artificial_viscosity_rate, the bound behind the substep limit below, against the
    # acceleration sph.pair_acceleration gives a water particle moving at 1 m/s (-z) into still
    # boundary particles of the voxel lattice (pressure 0, physical viscosity off): 0.75 d above
    # a flat wall (all its neighbours ahead) and at a site of a full lattice (a one-voxel hole:
    # only the half ahead is approached). The shares are the lattice sums' (h = 2 d), to 0.1 %.
    import numpy as np
    import warp as wp

    from conftest import DEVICE
    from ice_melt_sim.solver import params as P
    from ice_melt_sim.solver.model import artificial_viscosity_rate
    from ice_melt_sim.solver.sph import pair_acceleration

    @wp.kernel
    def walk(p: P.Params, xs: wp.array[wp.vec3], x0: wp.vec3, v0: wp.vec3, alpha: float, out: wp.array[wp.vec3]):
        a = wp.vec3(0.0)
        for j in range(xs.shape[0]):
            a += pair_acceleration(x0, v0, p.rho0, 0.0, xs[j], wp.vec3(0.0), p.rho0 * p.d * p.d * p.d, p.rho0,
                                   0.0, alpha, p)
        out[0] = a

    d = 0.0015
    p = P.Params()
    p.d, p.support_radius_m, p.sound_speed, p.rho0, p.mu = d, 2 * d, 8.0, 1000.0, 0.0
    p.grad_norm = 1.0 / P.spiky_gradient_lattice_moment(d, 2 * d)
    offs = P.lattice_offsets(d, 3 * d)
    if where == "flat_wall":
        lattice, x0 = offs[offs[:, 2] <= 0], (0.0, 0.0, 0.75 * d)
    else:
        lattice, x0 = offs[np.any(offs != 0, axis=1)], (0.0, 0.0, 0.0)
    out = wp.zeros(1, dtype=wp.vec3, device=DEVICE)
    wp.launch(walk, dim=1, inputs=[p, wp.array(lattice.astype(np.float32), dtype=wp.vec3, device=DEVICE),
                                   wp.vec3(*x0), wp.vec3(0.0, 0.0, -1.0), 0.1, out], device=DEVICE)
    a = out.numpy()[0]
    assert abs(a[0]) < 1e-3 * a[2] and abs(a[1]) < 1e-3 * a[2]
    assert a[2] == pytest.approx(share * artificial_viscosity_rate(p, 0.1), rel=1e-3)


def test_long_substeps_do_not_fling_meltwater(device):
    # A pinned ice ball (9 mm radius, 1.5 mm voxels) at 0 degC on a plate in air at 300 K
    # (thermal_time_scale 2000), dfsph with the adaptive plan: meltwater appears at step 6 and
    # runs down the ball's voxel steps. The artificial viscosity is explicit, at a rate set by
    # the numerical sound speed (8 m/s): its limit here is 1.34 ms (one substep reverses no
    # particle, model.artificial_viscosity_rate), where the plan's other limits (gravity 4.4 ms,
    # Eq. 4 4.1 ms) would take 5 substeps of 3.3 ms. Without the limit (measured 2026-12-24,
    # CPU: the limit taken out of the model's), water was flung off at 5.1 m/s at step 9 and the
    # plan rose to 29 substeps; with it, 14 substeps a step and the water at most 0.17 m/s to
    # step 12 (0.33 m/s to step 29). Bound: 1 m/s, since nothing in the scene gives water more
    # than a fall from the ball's top to the plate, sqrt(2 g 2 R) = 0.59 m/s.
    import numpy as np

    from scenes import box, scene

    d, radius = 0.0015, 0.009
    ball = {"name": "ball", "material": "ice", "shape": {"type": "sphere", "radius_m": radius},
            "pose": {"position_m": [0, 0, radius + d]}, "temperature_k": 273.149, "pinned": True}
    plate = box("plate", "rigid", (3 * radius, 3 * radius, d), (0, 0, 0.5 * d), 283.15)
    sim = Simulation(scene([plate, ball], voxel_size_m=d, time_step_s=1 / 60, thermal_time_scale=2000.0,
                           ambient={"temperature_k": 300.0, "heat_transfer_coefficient_w_m2k": 50.0},
                           solver={"pressure_model": "dfsph", "adaptive_cfl": True}), device=device)
    limit = sim.model.substep_limits_s["artificial_viscosity"]
    assert limit == pytest.approx(0.00134, rel=0.01)
    fastest = 0.0
    for _ in range(12):
        sim.step()
        assert sim.dt_sub <= limit
        p = sim.particles()
        water = p["phase"] == 1
        if water.any():
            fastest = max(fastest, float(np.linalg.norm(p["velocity"][water], axis=1).max()))
    assert sim.last_stats.n_water > 100
    assert fastest < 1.0


def test_a_speeds_graph_that_fails_falls_back_to_launching(monkeypatch, device):
    # should the CFL speeds' graph fail on a device (capture or instantiation), the plan launches
    # them from then on, with a warning the runner logs, and the run goes on as launched
    from ice_melt_sim.solver import simulation

    ov = {"solver.pressure_model": "dfsph", "solver.adaptive_cfl": True, "solver.cfl_speed": "meeting"}
    sim = Simulation("icicle", overrides=ov, device=device)
    launch = simulation.wp.capture_launch

    def failing(graph, *a, **k):
        if graph is sim._speeds_graph.graph:
            raise RuntimeError("Graph creation error (a test's)")
        return launch(graph, *a, **k)
    monkeypatch.setattr(simulation.wp, "capture_launch", failing)
    launched = Simulation("icicle", overrides=ov, device=device, graph=False)
    for _ in range(12):
        sim.step()
        launched.step()
    assert sim._speeds_graph.replays == 0 and sim._speeds_graph.disabled
    assert sum("the CFL speeds' graph failed" in w for w in sim.warnings) == 1, sim.warnings
    assert sim.substeps == launched.substeps and sim.cfl_speed_m_s == launched.cfl_speed_m_s
    p, q = sim.particles(), launched.particles()
    assert_same_runs([p["position"], p["velocity"]], [q["position"], q["velocity"]], device)

"""The substep loop replayed as a captured graph gives bitwise the results of launching it kernel by
kernel, through the cases that must make it recapture or not capture at all."""

import math

import numpy as np

from conftest import DEVICE
from ice_melt_sim.demos.gripper_driver import drive_headless
from ice_melt_sim.solver import Simulation
from scenes import box, scene


def same_run(make, steps, between=None):
    sims = []
    for graph in (False, True):
        sim = make(graph)
        for k in range(steps):
            if between is not None:
                between(sim, k)
            sim.step()
        sims.append(sim)
    a, b = sims
    pa, pb = a.particles(), b.particles()
    for k in pa:
        np.testing.assert_array_equal(pa[k], pb[k], err_msg=k)
    np.testing.assert_array_equal(a.enthalpy(), b.enthalpy())
    assert a.bodies() == [] or all(np.array_equal(getattr(x, k), getattr(y, k)) for x, y in zip(a.bodies(), b.bodies())
                                   for k in vars(x))
    assert a.last_stats.total_energy_j == b.last_stats.total_energy_j
    assert a.graph_captures == 0 and not a.replayed
    return b


def test_graph_replay_matches_with_colliders_contacts_and_live_changes():
    # the gripper closing and lifting (collider commands every few steps: uploaded in place, no
    # recapture), then a live gravity change halfway (a parameter baked into the graph: recapture)
    drivers = {}

    def make(graph):
        sim = Simulation("gripper_lift", overrides=["voxel_size_m=0.01"], device=DEVICE, graph=graph)
        drivers[id(sim)] = drive_headless(sim)
        return sim

    replayed = []

    def between(sim, k):
        drivers[id(sim)]()
        if k == 40:
            sim.set_live("gravity_m_s2", [0.0, 0.0, -5.0])
        if sim.graph:
            replayed.append(sim.replayed)  # (the step before k's)

    b = same_run(make, 70, between)
    assert b.graph_captures == 2 and b.replayed  # (the last steps replay the graphs captured after the change)
    # a substep's graphs are captured at once after the change: no step but the first is launched
    assert not replayed[1] and all(replayed[2:]), replayed


def test_graph_replay_matches_through_melting_and_splitting():
    # a hot wire cuts a pinned block: phase changes relabel the bodies (new body count: recapture)
    q_y = (math.sin(math.pi / 4), 0.0, 0.0, math.cos(math.pi / 4))
    s = scene([box("block", "ice", (0.05, 0.03, 0.03), (0.005, 0.005, 0.015), 263.15, pinned=True)],
              colliders=[{"name": "wire", "shape": {"type": "capsule", "radius_m": 0.004, "height_m": 0.04},
                          "pose": {"position_m": [0.005, 0.005, 0.045], "orientation_xyzw": list(q_y)},
                          "thermal": {"mode": "fixed", "temperature_k": 500.0}}],
              voxel_size_m=0.01, time_step_s=0.02, fluid_enabled=False, gravity_m_s2=[0, 0, -9.81],
              thermal_time_scale=100.0)

    def between(sim, k):
        if k % 5 == 0:
            sim.set_collider_pose("wire", (0.005, 0.005, 0.045 - 0.01 * sim.time_s), stamp_s=sim.time_s)

    b = same_run(lambda graph: Simulation(s, device=DEVICE, graph=graph), 250, between)
    assert b.last_stats.n_bodies == 2 and b.graph_captures >= 2
    # the relabellings in place ran from a captured graph (Simulation._relabel), its conditional
    # node skipping the steps in which no phase changed, and the split itself launched in full
    assert b._relabel_graph.captures >= 2 and b._relabel_graph.replays > 100 and b.relabels_in_place_missed >= 1
    assert 0 < b.relabels_in_place < b._relabel_graph.replays, (b.relabels_in_place, b._relabel_graph.replays)


def test_a_new_body_replays_the_graph_it_was_captured_in():
    # The body count is a device value the graph reads (RigidBodies.count_d): the wire splits the
    # pinned block while a loose cube keeps bodies moving, so nothing baked into the graph changes
    # and the split (2 -> 3 bodies) is replayed, not launched and recaptured. Bitwise the launched
    # run; and the fragment, integrated only if the graph reads the new count, falls to the floor.
    q_y = (math.sin(math.pi / 4), 0.0, 0.0, math.cos(math.pi / 4))
    s = scene([box("block", "ice", (0.05, 0.03, 0.03), (0.005, 0.005, 0.015), 263.15, pinned=True),
               box("loose", "ice", (0.02, 0.02, 0.02), (-0.06, 0.005, 0.01), 263.15)],
              colliders=[{"name": "wire", "shape": {"type": "capsule", "radius_m": 0.004, "height_m": 0.04},
                          "pose": {"position_m": [0.005, 0.005, 0.045], "orientation_xyzw": list(q_y)},
                          "thermal": {"mode": "fixed", "temperature_k": 500.0}}],
              voxel_size_m=0.01, time_step_s=0.02, fluid_enabled=False, gravity_m_s2=[0, 0, -9.81],
              thermal_time_scale=100.0)
    seen = []

    def between(sim, k):
        if k % 5 == 0:
            sim.set_collider_pose("wire", (0.005, 0.005, 0.045 - 0.01 * sim.time_s), stamp_s=sim.time_s)
        if sim.graph:
            seen.append((sim.last_stats.n_bodies, sim.graph_captures, sim.replayed))

    b = same_run(lambda graph: Simulation(s, device=DEVICE, graph=graph), 200, between)
    seen.append((b.last_stats.n_bodies, b.graph_captures, b.replayed))
    split = [k for k in range(1, len(seen)) if seen[k][0] != seen[k - 1][0]]
    assert len(split) == 1 and seen[split[0] - 1][0] == 2 and seen[split[0]][0] == 3, seen
    k = split[0]  # (seen[k] is after step k - 1, the step whose relabelling split the block)
    assert seen[k + 2][1] == seen[k - 1][1] and seen[k + 1][2] and seen[k + 2][2]  # no capture: replayed
    fragment = [x for x in b.bodies() if not x.pinned and x.center_of_mass_m[0] > 0.03]
    assert len(fragment) == 1 and fragment[0].center_of_mass_m[2] < -0.05, b.bodies()  # fell (it hung at 0.015 m)


def test_pouring_replays_one_graph_through_emissions_and_parked_slots_change_nothing():
    # an emitter adds a disc of particles every few steps. The substeps advance the live particles
    # and slots parked ahead of the emitter (emitters.py), so a graph is captured once per chunk of
    # parked slots and replayed through the emissions between, bitwise as launched kernel by kernel
    seen = []

    def between(sim, k):
        if k:
            seen.append((sim.replayed, sim.state.n, sim.state.n_sim))

    b = same_run(lambda graph: Simulation("pour_on_ice", overrides=["voxel_size_m=0.01"], device=DEVICE,
                                          graph=graph), 40, between)
    graphed = seen[len(seen) // 2:]  # (the graph run's steps 0-38: replayed, and n, n_sim after)
    assert graphed[-1][1] > graphed[0][1], "no emission while replaying"
    widths = {w for _, _, w in graphed}
    assert len(widths) >= 2, widths  # (chunks of slots parked while it ran)
    assert b.graph_captures == len(widths), b.graph_captures  # (one graph a width)
    # every step but the first (launched) replays: a new width (a chunk parked) is captured at once
    assert not graphed[0][0] and all(r for r, _, _ in graphed[1:]), graphed
    # readouts are the live particles alone
    assert len(b.particles()["position"]) == b.state.n < b.state.n_sim

    # parked slots are inert: a run that parks none ahead (n_sim == n after each emission) is the
    # same bit for bit
    def tight(graph):
        sim = Simulation("pour_on_ice", overrides=["voxel_size_m=0.01"], device=DEVICE, graph=graph)
        sim.emitters.park_chunk = 0
        return sim

    c = tight(False)
    for _ in range(40):
        c.step()
    assert c.state.n == c.state.n_sim == b.state.n
    pc, pb = c.particles(), b.particles()
    for k in pb:
        np.testing.assert_array_equal(pc[k], pb[k], err_msg=k)
    np.testing.assert_array_equal(c.enthalpy(), b.enthalpy())
    assert c.last_stats.total_energy_j == b.last_stats.total_energy_j


def test_graph_replay_matches_with_heat_in_rkl1_stages():
    # solver.heat_stepping rkl1 (heat.HeatStages): its stages rotate three buffer sets, ending in the
    # state's, all inside the captured substeps; the warm tank's 47 cycles are 10 stages
    from test_heat import warm_tank_with_ice

    b = same_run(lambda graph: Simulation(warm_tank_with_ice(solver={"heat_stepping": "rkl1"}), device=DEVICE,
                                          graph=graph), 6)
    assert b.heat_cycles >= 40 and b.graph_captures >= 1


def test_substep_graphs_replay_what_a_whole_steps_graph_and_the_launches_do():
    # the default graphs are a substep's, one of each kind: with heat and without where heat runs
    # every k-th substep (--fast's solver.heat_interval: contacts, cfl until 2026-12-24; the warm tank with ice, 8 substeps a
    # step, heat in RKL1 stages at the first). Bitwise the launched run and the run with a whole
    # step's graph (graph="step"), with the same count of captures (a plan's graphs count once)
    from ice_melt_sim.scene.fast import fast_overrides
    from test_heat import warm_tank_with_ice

    def make(graph):
        return Simulation(warm_tank_with_ice(), overrides=fast_overrides(), device=DEVICE, graph=graph)

    b = same_run(make, 12)
    assert b.heat_every > 1 and b.graph_granularity == "substep"
    kinds = [len(g) for g in b._graphs.values()]
    assert kinds and all(isinstance(g, dict) for g in b._graphs.values()) and 2 in kinds, b._graphs
    c = make("step")
    for _ in range(12):
        c.step()
    assert c.graph_captures == b.graph_captures and c.replayed and not isinstance(c._graphs[c._last_key[0]], dict)
    pb, pc = b.particles(), c.particles()
    for k in pb:
        np.testing.assert_array_equal(pb[k], pc[k], err_msg=k)
    np.testing.assert_array_equal(b.enthalpy(), c.enthalpy())
    assert b.last_stats.n_water > 100  # (the water's passes ran too)


def test_a_full_emitter_stops_with_one_warning_and_keeps_replaying():
    # solver.max_particles caps the emitters' room: the slots parked never pass it, the pour stops
    # at it with one warning, and the steps after it replay the graph captured at the last width
    ov = ["voxel_size_m=0.01"]
    n0 = Simulation("pour_on_ice", overrides=ov, device=DEVICE).state.n
    sim = Simulation("pour_on_ice", overrides=[*ov, f"solver.max_particles={n0 + 12}"], device=DEVICE)
    assert sim.model.capacity == n0 + 12
    replayed = []
    for _ in range(60):
        sim.step()
        replayed.append(sim.replayed)
        assert sim.state.n <= sim.state.n_sim <= sim.model.capacity
    full = [w for w in sim.warnings if "particle capacity" in w]
    assert len(full) == 1, sim.warnings
    assert n0 < sim.state.n <= n0 + 12 and sim.state.n_sim == sim.model.capacity
    assert all(replayed[-10:]), replayed
    assert len(sim.particles()["position"]) == sim.state.n


def test_heat_over_the_pairs_motion_replays_its_intervals_of_every_length():
    # solver.heat_interval: contacts splits a step into intervals of k substeps that need not divide
    # the step's n: the last is shorter, and has a graph of its own (Simulation._loop). Fig. 10 as
    # shipped with --fast's options and contacts: plans of 7 substeps with heat every 2, 3 or 4
    # (measured 2026-12-24). Bitwise the launched run
    from ice_melt_sim.scene.fast import fast_overrides

    plans = set()

    def note(sim, k):
        plans.add((sim.substeps, sim.heat_every))

    def make(graph):
        return Simulation("ice_spike", overrides=[*fast_overrides(), "solver.heat_interval=contacts"], device=DEVICE,
                          graph=graph)

    b = same_run(make, 90, between=note)
    assert any(n % k for n, k in plans), plans
    assert any(len(g) == 3 for g in b._graphs.values()), b._graphs  # none, k, and the remainder

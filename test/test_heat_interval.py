"""solver.heat_interval: cfl (part of --fast until 2026-12-24): where contact springs set a shorter substep than the
water's CFL limit, heat (Eq. 1, Newton cooling) and the phase change run once per whole number of
substeps that fits in that limit, over it (Simulation._set_plan). Between two heat evaluations no
ice or water then moves more than 0.4 r_e, as between two substeps where the CFL sets the substep.
The books stay exact; the melt matches heat every substep; where the CFL (or a collider) sets the
substep, heat runs every substep as before. contacts (part of --fast since): over the longest
interval in which no pair of heat's moves by more than 0.4 r_e against its partner, up to the step."""

import math

import pytest

from conftest import DEVICE
from ice_melt_sim.scene.fast import fast_overrides
from ice_melt_sim.solver import Simulation
from ice_melt_sim.solver.simulation import pair_motion_interval
from scenes import box, scene

D = 0.01


def fast_solver(interval):
    return {"pressure_model": "dfsph", "adaptive_cfl": True, "heat_stepping": "rkl1", "heat_interval": interval}


def block_in_warm_air(interval):
    # a free 6-voxel block at 272 K resting on a table in 300 K air (heat sped up 1000x): the
    # contact springs (per body, 2 % sag) set the substep; the block melts from its faces
    return scene([box("table", "rigid", (0.12, 0.12, 0.02), (0, 0, -0.01), 273.15, thermal={"mode": "insulated"}),
                  box("block", "ice", (6 * D,) * 3, (0, 0, 3 * D), 272.0)],
                 voxel_size_m=D, time_step_s=1 / 60, thermal_time_scale=1000.0,
                 ambient={"temperature_k": 300.0, "heat_transfer_coefficient_w_m2k": 50.0},
                 contact={"stiffness_scaling": "body", "sag_fraction": 0.02}, solver=fast_solver(interval))


def books(sim, s0):
    st = sim.last_stats
    return abs(st.total_energy_j - s0.total_energy_j - st.energy_in_total_j) / abs(st.energy_in_total_j)


def test_heat_once_a_cfl_step_melts_as_heat_every_substep():
    runs = {}
    for interval in ("substep", "cfl"):
        sim = Simulation(block_in_warm_air(interval), device=DEVICE)
        s0 = sim.last_stats
        everies = set()
        for _ in range(90):
            sim.step()
            everies.add(sim.heat_every)
        runs[interval] = sim.last_stats
        assert books(sim, s0) < 1e-9  # the books exact either way (issue 12's bar)
        if interval == "substep":
            assert everies == {1}
        else:
            assert min(everies) > 1, everies  # heat ran on intervals of several substeps
            assert sim.substeps > 4
    a, b = runs["substep"], runs["cfl"]
    assert a.water_mass_kg > 0.05 * (a.water_mass_kg + a.ice_mass_kg)  # it melted (5 % or more)
    # The same melt to 1 %, and the air's heat: the block's heat geometry changes only as it sags
    # and settles (measured 2026-12-23, CPU: 12 substeps, heat every 6 or 12 of them; 46 % melted;
    # water 0.091212 against 0.091201 kg, +0.012 %; air 31025.1 against 31018.9 J, +0.02 %).
    assert b.water_mass_kg == pytest.approx(a.water_mass_kg, rel=0.01), (a.water_mass_kg, b.water_mass_kg)
    assert b.energy_in_air_j == pytest.approx(a.energy_in_air_j, rel=0.01)


def test_heat_runs_every_substep_where_the_cfl_or_a_collider_sets_it():
    # a 10 cm water column collapsing (the dam break's first steps), Eq. 4 and ice bodies off
    # (their limits would set a shorter substep, and heat would run once per CFL step of those):
    # the CFL limit is the substep
    column = scene([box("water", "water", (4 * D, 4 * D, 10 * D), (0, 0, 5 * D), 290.0)],
                   voxel_size_m=D, time_step_s=1 / 60, domain={"min_m": [-0.1, -0.03, 0.0], "max_m": [0.3, 0.03, 0.2]},
                   materials={"water": {"interfacial_k_water_n_m": 0.0, "interfacial_k_ice_n_m": 0.0}},
                   rigid_bodies_enabled=False, solver=fast_solver("cfl"))
    sim = Simulation(column, device=DEVICE)
    for _ in range(15):
        sim.step()
    assert sim.last_stats.kinetic_energy_water_j > 0.0
    assert sim.substeps > 1 and sim.heat_every == 1, (sim.substeps, sim.heat_every, sim.model.substep_limits_s)
    # the gripper (fingers closing at their own limit, 0.2 d a substep): heat's interval keeps
    # within 0.4 r_e of their motion
    grip = Simulation("gripper_lift", overrides=fast_overrides() + ["voxel_size_m=0.01"], device=DEVICE)
    grip.step(3)
    p = grip.model.params
    limit = grip.model.substep_limits_s["colliders"]
    assert grip.heat_every * grip.dt_sub <= 2.0 * p.support_radius_m / p.d * limit * (1 + 1e-9)


def test_pair_motion_interval_is_the_time_to_separate_by_the_reach():
    # speed t + accel t^2 / 2 = reach, for each term alone and both
    assert pair_motion_interval(2.0, 0.0, 0.001) == pytest.approx(0.0005)
    assert pair_motion_interval(0.0, 9.81, 0.001) == pytest.approx(math.sqrt(2 * 0.001 / 9.81))
    t = pair_motion_interval(0.3, 9.81, 0.002)
    assert 0.3 * t + 0.5 * 9.81 * t * t == pytest.approx(0.002)
    assert pair_motion_interval(0.0, 0.0, 0.001) == math.inf


def falling_drop(interval):
    # a 3-voxel cube of water falling 1.4 m through the air: the CFL of its growing speed sets the
    # substep (dfsph, adaptive_cfl), while its own pairs move together
    return scene([box("drop", "water", (3 * D,) * 3, (0, 0, 1.5), 300.0)], voxel_size_m=D, time_step_s=1 / 60,
                 thermal_time_scale=100.0, ambient={"temperature_k": 250.0, "heat_transfer_coefficient_w_m2k": 20.0},
                 domain={"min_m": [-0.2, -0.2, 0.0], "max_m": [0.2, 0.2, 1.7]}, solver=fast_solver(interval))


def test_heat_over_the_pairs_motion_runs_once_a_step_for_a_falling_drop():
    sim = Simulation(falling_drop("contacts"), device=DEVICE)
    ref = Simulation(falling_drop("cfl"), device=DEVICE)
    s0 = sim.last_stats
    for _ in range(30):
        sim.step()
        ref.step()
    # the drop fell ~1.2 m at up to ~5 m/s: the CFL split the step into many substeps, and the cfl
    # interval (the water's own CFL) runs heat every one of them; over the pairs' motion (a drop's
    # pairs move together) heat runs once over the whole step
    assert ref.substeps >= 8 and ref.heat_every == 1, (ref.substeps, ref.heat_every)
    assert sim.substeps == ref.substeps and sim.heat_every == sim.substeps, (sim.substeps, sim.heat_every)
    assert books(sim, s0) < 1e-9


def test_heat_over_the_pairs_motion_freezes_the_spikes_drops_as_heat_every_substep():
    # Fig. 10 as shipped (d = 5 mm) with --fast's options: drops land on the -40 degC block and freeze. Heat over
    # the pairs' motion runs on intervals of several substeps (the drops' fall no longer sets
    # them) and freezes the same ice. Measured 2026-12-25 (240 steps, --fast with its meeting
    # speed): frozen mass +0.33 % against heat every substep (-0.30 % with the absolute rule,
    # whose plans it shares but for a few early steps). Measured 2026-12-24: frozen mass -0.30 % against
    # heat every substep (the cfl interval is every substep here: the CFL sets it; before the
    # water's area in the air, exposed_area.water_area, +0.15 %), and -0.30 to +0.69 % over four
    # realisations (the nozzle moved by 0-2 um: which drop lands where changes; heat every substep
    # itself spreads by 0.2 %, heat over the pairs' motion by 0.85 %); on an NVIDIA H200 -1.19 %.
    # Bound 2 %. The air's net heat differs by
    # -23 % (56 against 73 J, beside 4.1 kJ of latent heat frozen out), the difference of what the
    # warmer air gives the block (367 against 372 J, -1.3 %) and what it takes from the drops (311
    # against 299 J, +4 %): a new contact (a drop landing) is seen at the next evaluation
    # (the reference counts the fastest drop's speed, solver.cfl_speed: absolute, so that its CFL
    # sets the substep and heat runs every one; with --fast's meeting speed a drop falling free
    # past nothing sets no substep, and the cfl interval spans several)
    runs = {}
    for interval in ("cfl", "contacts"):
        rule = ["solver.cfl_speed=absolute"] if interval == "cfl" else []
        sim = Simulation("ice_spike", overrides=fast_overrides() + [f"solver.heat_interval={interval}", *rule],
                         device=DEVICE)
        s0 = sim.last_stats
        everies = []
        for _ in range(240):
            sim.step()
            everies.append(sim.heat_every)
        assert books(sim, s0) < 1e-9
        runs[interval] = (s0, sim.last_stats, everies)
    (a0, a, ev_a), (b0, b, ev_b) = runs["cfl"], runs["contacts"]
    assert max(ev_a) == 1 and max(ev_b) > 1
    frozen_a, frozen_b = a.ice_mass_kg - a0.ice_mass_kg, b.ice_mass_kg - b0.ice_mass_kg
    assert frozen_a > 0.005  # the spike grew (12 g)
    assert frozen_b == pytest.approx(frozen_a, rel=0.02), (frozen_a, frozen_b)
    assert b.n_bodies == 1

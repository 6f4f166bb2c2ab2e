"""Melting and freezing: the Stefan problem and energy books."""

import math

import numpy as np
import pytest

from ice_melt_sim.solver import Simulation
from scenes import box, scene

D = 0.01


def stefan_lambda(st: float) -> float:
    """Root of lambda exp(lambda^2) erf(lambda) = St / sqrt(pi) (one-phase Stefan problem), by
    bisection (the left side is increasing in lambda)."""
    f = lambda lam: lam * math.exp(lam * lam) * math.erf(lam) - st / math.sqrt(math.pi)
    lo, hi = 1e-9, 5.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if f(mid) < 0 else (lo, mid)
    return 0.5 * (lo + hi)


def test_stefan_slab_melted_by_hot_plate(device):
    # One-phase Stefan problem: ice at the melting point, one face held at T_w by a hot plate.
    # Melt front s(t) = 2 lambda sqrt(alpha_w t). The water does not move (fluid off), so it keeps
    # the ice's density: alpha_w = k_w / (rho_ice c_w), the classical equal-density assumption.
    # The plate conducts 1e4 W/(m K): the harmonic mean then puts T_w on the ice face itself.
    tw = 353.15
    objs = [box("plate", "rigid", (D, 2 * D, 2 * D), (0.5 * D, D, D), tw,
                thermal={"mode": "fixed", "conductivity_w_mk": 1.0e4}),
            box("slab", "ice", (30 * D, 2 * D, 2 * D), (16 * D, D, D), 273.15)]
    s = scene(objs, voxel_size_m=D, time_step_s=0.5, thermal_time_scale=1.0e4, fluid_enabled=False,
              gravity_m_s2=[0, 0, 0], ambient={"heat_transfer_coefficient_w_m2k": 0.0})
    sim = Simulation(s, device=device)
    mi, mw = sim.scene.materials.ice, sim.scene.materials.water
    st = mw.specific_heat_j_kgk * (tw - mi.melting_point_k) / mi.latent_heat_j_kg
    lam = stefan_lambda(st)
    alpha_w = mw.conductivity_w_mk / (mi.density_kg_m3 * mw.specific_heat_j_kgk)
    e0 = sim.last_stats.total_energy_j
    err = []
    for _ in range(6):
        sim.run(0.75)
        t = sim.time_s * sim.scene.thermal_time_scale
        p = sim.particles()
        ice_or_water = p["phase"] != 2
        frac = np.clip(sim.enthalpy()[ice_or_water] / (p["mass_kg"][ice_or_water] * mi.latent_heat_j_kg), 0, 1)
        s_num = frac.sum() / 4 * D  # 4 particles per cross-section
        s_ana = 2 * lam * math.sqrt(alpha_w * t)
        err.append((s_num - s_ana) / D)
    assert 5 * D < s_ana < 25 * D  # the front crossed several voxels but is far from the far end
    # The front is resolved to a voxel: the partly melted voxel holds latent heat at T_m but none
    # of the sensible heat the continuous profile has there, so the front runs ahead by a constant
    # fraction of a voxel (~St/4 d plus the half-voxel discreteness; ~0.35 d measured). Half a
    # voxel is the resolution limit; the relative error falls as 1/s.
    assert max(abs(e) for e in err) < 0.5, err
    # energy books: everything the slab gained came from the plate
    stats = sim.last_stats
    assert stats.total_energy_j - e0 == pytest.approx(stats.energy_in_fixed_j, rel=1e-9)


def closed_scene():
    # hot water poured on cold ice in an insulated tray, no air: melting and freezing both happen
    tray = {"name": "tray", "material": "rigid", "temperature_k": 293.15,
            "shape": {"type": "open_box", "size_m": [0.08, 0.08, 0.08], "wall_thickness_m": 0.01},
            "pose": {"position_m": [0, 0, 0.03]}}
    objs = [tray, box("ice", "ice", (0.06, 0.06, 0.02), (0, 0, 0.0), 250.0),
            box("water", "water", (0.04, 0.04, 0.04), (0, 0, 0.06), 330.0)]
    return scene(objs, voxel_size_m=D, time_step_s=0.02, thermal_time_scale=3000.0,
                 ambient={"heat_transfer_coefficient_w_m2k": 0.0})


def test_energy_books_closed_scene(device):
    sim = Simulation(closed_scene(), device=device)
    s0 = sim.last_stats
    scale = float(np.sum(np.abs(sim.enthalpy())))
    n_changes = 0
    for _ in range(40):
        s = sim.step()
        n_changes += abs(s.n_ice - s0.n_ice)
    assert s.n_water > 0 and s.n_ice > 0
    p = sim.particles()
    assert np.any(p["phase"] == 1) and p["temperature_k"][p["phase"] == 1].max() < 330.0  # heat moved
    assert s.ice_mass_kg != s0.ice_mass_kg or n_changes > 0  # phase changes happened
    # Pairwise exchange is exactly antisymmetric and summed in float64: the total may drift only
    # by float64 rounding of the per-particle additions (~1e-16 each, ~1e5 of them).
    assert abs(s.total_energy_j - s0.total_energy_j) < 1e-10 * scale, (s.total_energy_j, s0.total_energy_j)
    assert s.energy_in_air_j == 0.0 and s.energy_in_fixed_j == 0.0


def test_energy_books_open_scene(device):
    # air, a fixed-temperature hot plate and a nozzle all bring heat in; the books must add up
    objs = [box("plate", "rigid", (0.08, 0.08, 0.02), (0, 0, -0.01), 320.0, thermal={"mode": "fixed"}),
            box("ice", "ice", (0.04, 0.04, 0.03), (0, 0, 0.015), 260.0)]
    s = scene(objs, voxel_size_m=D, time_step_s=0.02, thermal_time_scale=200.0,
              ambient={"temperature_k": 300.0, "heat_transfer_coefficient_w_m2k": 25.0},
              emitters=[{"name": "nozzle", "position_m": [0, 0, 0.09], "speed_m_s": 0.5,
                         "flow_rate_kg_s": 0.05, "temperature_k": 285.0}])
    sim = Simulation(s, device=device)
    s0 = sim.last_stats
    for _ in range(15):
        st = sim.step()
    assert st.energy_in_air_j > 0 and st.energy_in_fixed_j > 0 and st.energy_in_emitters_j > 0
    assert st.n_water > 0
    gained = st.total_energy_j - s0.total_energy_j
    assert gained == pytest.approx(st.energy_in_total_j, rel=1e-9), (gained, st)


def test_water_freezes_on_cold_ice(device):
    # a 2x2x2 drop at 1 degC set on a block of ice at -33 degC: the block has ~2.5x the cold needed
    # to take the drop's sensible and latent heat, so the drop must freeze onto it, where it sits
    objs = [box("block", "ice", (0.06, 0.06, 0.03), (0, 0, 0.015), 240.0, pinned=True),
            box("drop", "water", (0.02, 0.02, 0.02), (0, 0, 0.04), 274.15)]
    s = scene(objs, voxel_size_m=D, time_step_s=0.02, thermal_time_scale=1000.0,
              ambient={"heat_transfer_coefficient_w_m2k": 0.0})
    sim = Simulation(s, device=device)
    e0 = sim.last_stats.total_energy_j
    drop = sim.particles()["phase"] == 1
    for _ in range(30):
        st = sim.step(5)
        if st.n_water == 0:
            break
    assert st.n_water == 0, st
    p = sim.particles()
    assert np.all(p["phase"][drop] == 0)  # the drop's particles are ice now ...
    # ... on top of the block (top voxel centres at z = 0.025 m), where they froze
    assert np.all(p["position"][drop][:, 2] > 0.025)
    assert np.all(p["temperature_k"] < 273.15)
    assert st.n_bodies == 1  # frozen onto the block: one body
    scale = float(np.sum(np.abs(sim.enthalpy())))
    assert abs(st.total_energy_j - e0) < 1e-10 * scale


@pytest.mark.parametrize("case,stepping", [("melting", "cycles"), ("freezing", "cycles"), ("melting", "rkl1"),
                                           ("freezing", "rkl1"), ("melting", "rkl1_cfl"), ("freezing", "rkl1_cfl")])
def test_calorimetry_final_state(device, case, stepping):
    # Ice and water in an insulated box (no air, no walls) reach the textbook final state. The
    # heat the warm side can give, set against what the cold side can take, fixes how much
    # changes phase: m_changed L = m_w c_w (T_w - T_m) - m_i c_i (T_m - T_i) (melting; the
    # opposite sign freezes), and the mixture ends at T_m. A column along x: water | ice | water.
    # The fluid is off: calorimetry needs no flow, and the water then stays where it conducts.
    # With solver.heat_stepping rkl1 the fluid is on (without gravity), so that its limit sets the
    # substep and heat, 10x faster for the same thermal time a step, takes 19 cycles a substep:
    # 6 RKL1 stages (heat.py), which must reach the same final state. rkl1_cfl: that with dfsph,
    # adaptive CFL and solver.heat_interval: cfl, the still water's CFL limit longer than the
    # step: heat once a step, over all its substeps.
    tw, ti, n_water = (303.15, 263.15, 4) if case == "melting" else (275.15, 233.15, 2)
    n_ice = 8
    objs = [box("left", "water", (n_water * D, 2 * D, 2 * D), (0.5 * n_water * D, D, D), tw),
            box("ice", "ice", (n_ice * D, 2 * D, 2 * D), ((n_water + 0.5 * n_ice) * D, D, D), ti),
            box("right", "water", (n_water * D, 2 * D, 2 * D), ((1.5 * n_water + n_ice) * D, D, D), tw)]
    rkl = stepping.startswith("rkl1")
    solver = {"heat_stepping": "rkl1" if rkl else stepping}
    if stepping == "rkl1_cfl":
        solver.update(pressure_model="dfsph", adaptive_cfl=True, heat_interval="cfl")
    s = scene(objs, voxel_size_m=D, time_step_s=0.01 if rkl else 0.1, thermal_time_scale=1.0e5 if rkl else 1.0e4,
              fluid_enabled=rkl, gravity_m_s2=[0, 0, 0], ambient={"heat_transfer_coefficient_w_m2k": 0.0},
              solver=solver)
    sim = Simulation(s, device=device)
    if rkl:
        from ice_melt_sim.solver.heat import rkl1_stages

        assert rkl1_stages(sim.heat_cycles) <= sim.heat_cycles / 3, sim.heat_cycles
    mi, mw = sim.scene.materials.ice, sim.scene.materials.water
    tm, lat = mi.melting_point_k, mi.latent_heat_j_kg
    s0 = sim.last_stats
    m_ice0, m_water0 = s0.ice_mass_kg, s0.water_mass_kg
    assert m_ice0 == pytest.approx(4 * n_ice * mi.density_kg_m3 * D**3, rel=1e-6)
    melted = (m_water0 * mw.specific_heat_j_kgk * (tw - tm) - m_ice0 * mi.specific_heat_j_kgk * (tm - ti)) / lat
    # the mixture ends part ice, part water: a third to a half of one side changes phase
    assert (0.3 * m_ice0 < melted < 0.5 * m_ice0) if case == "melting" else (0.3 * m_water0 < -melted < 0.5 * m_water0)
    if stepping == "rkl1_cfl":
        sim.step()
        assert sim.substeps > 1 and sim.heat_every == sim.substeps, (sim.substeps, sim.heat_every)
    for _ in range(60):
        st = sim.step(10)
        t = sim.particles()["temperature_k"]
        if np.abs(t - tm).max() < 0.02:
            break
    # Equilibrium reached: every particle within 0.02 K of T_m. What is left of sensible heat is then
    # below 192 particles x m c x 0.02 K, ~0.3 % of the latent heat that changed phase.
    assert np.abs(t - tm).max() < 0.02, (st.time_s, np.abs(t - tm).max())
    # Ice mass by liquid fraction within 2 % of the mass that changed phase (the bar; what
    # remains is that residual sensible heat and float32 temperatures).
    assert abs((m_ice0 - st.ice_mass_kg) - melted) < 0.02 * abs(melted), (m_ice0 - st.ice_mass_kg, melted)
    assert st.ice_mass_kg + st.water_mass_kg == pytest.approx(m_ice0 + m_water0, rel=1e-9)  # mass is kept
    # The labels lag: a particle changes label only once it has taken or given all of its latent
    # heat, so the labelled ice mass is off the calorimetric value (this is what the books were)
    assert st.ice_label_mass_kg + st.water_label_mass_kg == pytest.approx(m_ice0 + m_water0, rel=1e-9)
    assert abs((m_ice0 - st.ice_label_mass_kg) - melted) > 0.05 * abs(melted)
    scale = float(np.sum(np.abs(sim.enthalpy())))
    assert abs(st.total_energy_j - s0.total_energy_j) < 1e-10 * scale

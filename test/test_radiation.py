"""Heat sources: thermal photons traced with 3D-DDA (paper Sec. 4, 6)."""

import math

import numpy as np
import pytest

from conftest import DEVICE
from ice_melt_sim.solver import Simulation
from ice_melt_sim.solver.radiation import view_factor_coaxial_discs
from scenes import box, scene

D = 0.01
DOWN = [1.0, 0.0, 0.0, 0.0]  # 180 degrees about x: the source's +z face looks down


def source(name="heater", pos=(0, 0, 0.11), radius=0.05, t=600.0, n=100_000, **kw):
    s = {"name": name, "pose": {"position_m": list(pos), "orientation_xyzw": DOWN}, "radius_m": radius,
         "temperature_k": t, "emissivity": 1.0, "photons_per_step": n}
    s.update(kw)
    return s


def still(objs, sources, **kw):
    # heat transfer alone: no fluid motion, no gravity, no air
    kw.setdefault("ambient", {"heat_transfer_coefficient_w_m2k": 0.0})
    return scene(objs, voxel_size_m=D, time_step_s=0.01, fluid_enabled=False, gravity_m_s2=[0, 0, 0],
                 heat_sources=sources, **kw)


def disc_receiver(radius=0.1):
    return {"name": "rx", "material": "ice", "temperature_k": 250.0,
            "shape": {"type": "cylinder", "radius_m": radius, "height_m": 0.02}, "pose": {"position_m": [0, 0, 0]}}


def receiver_geometry(sim):
    p = sim.particles()
    top = p["position"][:, 2].max()
    n_top = int(np.sum(np.abs(p["position"][:, 2] - top) < 1e-6))
    return math.sqrt(n_top * D * D / math.pi), top + D / 2  # equivalent radius, face height


def test_absorbed_power_matches_view_factor_between_coaxial_discs():
    sim = Simulation(still([disc_receiver()], [source()]), device=DEVICE)
    b, face = receiver_geometry(sim)
    F = view_factor_coaxial_discs(0.05, b, 0.11 - face)
    sim.step(3)
    st = sim.last_stats
    n = 3 * 100_000
    frac = st.energy_in_sources_j / st.radiation_emitted_j
    # Monte Carlo: the absorbed fraction is binomial, sigma = sqrt(F (1 - F) / N) ~ 0.1 %. The
    # receiver's staircase rim is replaced by the disc of equal area (second order in d / b).
    # 4 sigma + 0.5 % for the rim.
    sigma = math.sqrt(F * (1 - F) / n)
    assert abs(frac - F) < 4 * sigma + 0.005 * F, (frac, F)
    # the books: emitted = absorbed + lost (+ blocked), to float64 rounding of ~3e5 additions
    # (each <= 1.1e-16 relative: at most ~3e-11)
    assert st.energy_in_sources_j + st.radiation_lost_j + st.radiation_blocked_j == pytest.approx(
        st.radiation_emitted_j, rel=1e-10)
    # emitted power: eps sigma T^4 H per second of thermal time
    expect = 5.670374419e-8 * 600.0**4 * math.pi * 0.05**2 * 3 * 0.01
    assert st.radiation_emitted_j == pytest.approx(expect, rel=1e-12)


def test_slab_covering_the_hemisphere_takes_all_emitted_power():
    slab = box("slab", "ice", (0.6, 0.6, 0.01), (0, 0, 0), 250.0)
    sim = Simulation(still([slab], [source(pos=(0, 0, 0.015), radius=0.01, n=50_000)]), device=DEVICE)
    sim.step(2)
    st = sim.last_stats
    F = view_factor_coaxial_discs(0.01, math.sqrt(0.6 * 0.6 / math.pi), 0.01)  # ~0.9995
    assert st.energy_in_sources_j / st.radiation_emitted_j == pytest.approx(F, abs=0.002)


def test_shadowed_block_receives_nothing_while_the_front_one_melts():
    front = box("front", "ice", (0.1, 0.1, 0.02), (0, 0, 0.0), 273.15)
    back = box("back", "ice", (0.04, 0.04, 0.02), (0, 0, -0.05), 250.0)
    s = still([front, back], [source(pos=(0, 0, 0.05), radius=0.02, t=1500.0, n=20_000)], thermal_time_scale=200.0)
    sim = Simulation(s, device=DEVICE)
    back_ix = np.arange(sim.model.object_counts[0], sim.state.n)
    for _ in range(40):
        st = sim.step()
    e_src = sim.state.e_sources.numpy()[: sim.state.n].copy()
    assert st.n_water > 0  # the front block melts where the photons land
    assert np.all(e_src[back_ix] == 0.0)  # every line from the disc to the back block crosses the front
    assert e_src[: sim.model.object_counts[0]].sum() == pytest.approx(st.energy_in_sources_j, rel=1e-12)


def test_moving_a_source_moves_where_the_heat_lands():
    left = box("left", "ice", (0.06, 0.06, 0.02), (-0.1, 0, 0), 250.0)
    right = box("right", "ice", (0.06, 0.06, 0.02), (0.1, 0, 0), 250.0)
    sim = Simulation(still([left, right], [source(pos=(-0.1, 0, 0.03), radius=0.01, n=20_000)]), device=DEVICE)
    nl = sim.model.object_counts[0]

    def split():
        e = sim.state.e_sources.numpy()[: sim.state.n].copy()
        return e[:nl].sum(), e[nl:].sum()

    sim.step(2)
    l1, r1 = split()
    # only grazing photons (a solid angle of ~1e-3 of the hemisphere) reach the far block
    assert l1 > 0 and r1 < 0.01 * l1
    sim.set_heat_source("heater", position_m=[0.1, 0, 0.03])
    sim.step(2)
    l2, r2 = split()
    assert l2 - l1 < 0.01 * l1  # next to nothing more lands on the left ...
    # ... and the mirror image lands on the right (MC noise at 4e4 photons: ~0.5 %)
    assert r2 - r1 == pytest.approx(l1, rel=0.03)


def run_seeded(seed, bounces=0, steps=2):
    s = still([disc_receiver(0.06)], [source(n=20_000)], seed=seed, radiation={"max_bounces": bounces})
    sim = Simulation(s, device=DEVICE)
    sim.step(steps)
    return sim


@pytest.mark.parametrize("bounces", [0, 3])
def test_same_seed_same_result_different_seed_consistent(bounces):
    a, b, c = run_seeded(7, bounces), run_seeded(7, bounces), run_seeded(8, bounces)
    assert np.array_equal(a.enthalpy(), b.enthalpy())
    ea, ec = a.last_stats.energy_in_sources_j, c.last_stats.energy_in_sources_j
    assert not np.array_equal(a.enthalpy(), c.enthalpy())
    # two independent binomial estimates of the same fraction: within 5 sigma of each other
    n = 2 * 20_000
    f = ea / a.last_stats.radiation_emitted_j
    sigma = math.sqrt(2 * f * (1 - f) / n) * a.last_stats.radiation_emitted_j
    assert abs(ea - ec) < 5 * sigma


def test_bounces_keep_the_books_and_reflect_energy_away():
    # absorptivity 0.5, up to 2 bounces: a flat receiver keeps about half of what hits it first
    s = still([disc_receiver()], [source(n=50_000)],
              radiation={"max_bounces": 2, "absorptivity_ice": 0.5})
    sim = Simulation(s, device=DEVICE)
    b, face = receiver_geometry(sim)
    F = view_factor_coaxial_discs(0.05, b, 0.11 - face)
    st = sim.step(2)
    frac = st.energy_in_sources_j / st.radiation_emitted_j
    assert 0.5 * F * 0.97 < frac < 0.75 * F  # re-emitted light mostly leaves a flat receiver
    assert st.energy_in_sources_j + st.radiation_lost_j + st.radiation_blocked_j == pytest.approx(
        st.radiation_emitted_j, rel=1e-10)


def test_energy_books_with_sources_and_air():
    s = still([disc_receiver(0.06)], [source(n=20_000)], thermal_time_scale=10.0,
              ambient={"temperature_k": 280.0, "heat_transfer_coefficient_w_m2k": 20.0})
    sim = Simulation(s, device=DEVICE)
    e0 = sim.last_stats.total_energy_j
    st = sim.step(5)
    assert st.energy_in_sources_j > 0 and st.energy_in_air_j > 0
    assert st.total_energy_j - e0 == pytest.approx(st.energy_in_sources_j + st.energy_in_air_j, rel=1e-10)


def test_rigid_insulated_objects_block_and_are_booked():
    shield = box("shield", "rigid", (0.2, 0.2, 0.01), (0, 0, 0.05), 293.15)
    sim = Simulation(still([disc_receiver(0.05), shield], [source(pos=(0, 0, 0.1), n=20_000)]), device=DEVICE)
    st = sim.step(2)
    assert st.energy_in_sources_j == 0.0 and st.radiation_blocked_j > 0
    assert st.radiation_blocked_j + st.radiation_lost_j == pytest.approx(st.radiation_emitted_j, rel=1e-10)


def test_runtime_source_changes_are_validated():
    sim = Simulation(still([disc_receiver(0.05)], [source(n=1000)]), device=DEVICE)
    with pytest.raises(ValueError, match="temperature_k"):
        sim.set_heat_source("heater", temperature_k=-5.0)
    with pytest.raises(ValueError, match="unit length"):
        sim.set_heat_source("heater", orientation_xyzw=[0, 0, 0, 3])
    assert sim.heat_sources[0].temperature_k == 600.0
    with pytest.raises(KeyError):
        sim.set_heat_source("nope", temperature_k=500.0)
    sim.set_heat_source("heater", enabled=False)
    st = sim.step()
    assert st.radiation_emitted_j == 0.0
    sim.add_heat_source(source(name="lamp", pos=(0, 0, 0.2), radius=0.02, n=1000, shape="rectangle", size_m=[0.02, 0.03]))
    with pytest.raises(ValueError, match="exists"):
        sim.add_heat_source(source(name="lamp"))
    st = sim.step()
    assert st.radiation_emitted_j == pytest.approx(5.670374419e-8 * 600.0**4 * 0.02 * 0.03 * 0.01, rel=1e-12)
    sim.remove_heat_source("lamp")
    assert [s.name for s in sim.heat_sources] == ["heater"]

"""Water leaves through the domain's open faces (domain.open_faces, drains.py): its mass and
enthalpy are booked (the energy books stay exact), its slots leave the read-outs, and a closed
face still stops it."""

import numpy as np
import pytest

from conftest import DEVICE
from ice_melt_sim.solver import Simulation
from ice_melt_sim.solver.drains import DRAINED_OBJECT
from scenes import box, scene

D = 0.01


def _falling_block(open_faces, model):
    """A 6 x 6 x 4 voxel block of water at 300 K, 7 cm above the domain's floor (z = 0), beside
    a rigid post and a pinned ice cube standing on that floor, in 280 K air: with the floor open
    the water falls through it."""
    water = box("water", "water", (0.06, 0.06, 0.04), (0.0, 0.0, 0.09), 300.0)
    post = box("post", "rigid", (0.02, 0.02, 0.06), (0.06, 0.0, 0.03), 290.0)
    ice = box("ice", "ice", (0.02, 0.02, 0.02), (-0.06, 0.0, 0.01), 265.0, pinned=True)
    solver = {"pressure_model": model}
    if model == "dfsph":
        solver["adaptive_cfl"] = True
    return scene([water, post, ice], voxel_size_m=D, time_step_s=1 / 60, thermal_time_scale=20.0,
                 ambient={"temperature_k": 280.0, "heat_transfer_coefficient_w_m2k": 20.0}, solver=solver,
                 domain={"min_m": [-0.1, -0.1, 0.0], "max_m": [0.1, 0.1, 0.2], "open_faces": open_faces})


@pytest.mark.parametrize("model", ["tait", "dfsph"])
def test_water_falls_out_through_an_open_floor_and_its_books_close(model):
    sim = Simulation(_falling_block(["-z"], model), device=DEVICE)
    s0 = sim.last_stats
    n0, m_water = sim.state.n, s0.water_mass_kg
    rigid0 = s0.n_rigid
    for _ in range(30):  # 0.5 s: a 7 cm fall takes 0.12 s, the block's 4 cm more
        st = sim.step()
    # every water particle left (none of them froze or stayed), none was lost from the books
    assert st.n_water == 0 and st.n_drained == 144
    assert st.drained_mass_kg == pytest.approx(m_water, rel=1e-12)
    assert st.ice_mass_kg + st.water_mass_kg + st.drained_mass_kg == pytest.approx(
        s0.ice_mass_kg + s0.water_mass_kg, rel=1e-12)
    # the energy books: what the scene holds changed by what came in from the air (and left with
    # the water), to rounding; the drained water took its enthalpy out (warm water: positive)
    assert st.energy_in_drains_j < -144 * 1000.0 * D**3 * 4186.0 * 10.0  # (more than 10 K above the ice's T_m)
    assert st.total_energy_j - s0.total_energy_j == pytest.approx(st.energy_in_total_j, rel=1e-9)
    # the slots are gone from the read-outs and from the rigid count, not from the state
    assert st.n_rigid == rigid0 and sim.state.n == n0
    fr = sim.frame()
    assert len(fr.particles["phase"]) == n0 - 144 and len(fr.roles) == n0 - 144
    p = sim.particles()
    assert len(p["phase"]) == n0 - 144 and p["position"][:, 2].min() >= 0.0
    assert np.sum(sim.model.object_id.numpy()[:n0] == DRAINED_OBJECT) == 144
    rigid = sim.surfaces(("rigid",))["rigid"]
    assert rigid.vertices[:, 2].min() > -0.01 and rigid.vertices[:, 2].max() < 0.07  # (the post alone)
    # the ice stands on the open floor (ice is held at every face) and the post stays
    assert st.n_ice == 8 and p["position"][p["phase"] == 0][:, 2].min() == pytest.approx(0.005, abs=1e-3)


def test_a_closed_floor_still_stops_the_water():
    sim = Simulation(_falling_block([], "tait"), device=DEVICE)
    for _ in range(30):
        st = sim.step()
    p = sim.particles()
    assert st.n_drained == 0 and st.drained_mass_kg == 0.0 and st.energy_in_drains_j == 0.0
    # (on the floor: its face holds the water's centres at z = 0, which the no-penetration pass
    # after it may move by rounding)
    assert st.n_water == 144 and p["position"][p["phase"] == 1][:, 2].min() > -1e-4
    assert sim.readout_mask() is None


def test_an_emitters_jet_drains_and_its_slots_are_not_reused():
    # a nozzle pours 50 degC water straight down through the open floor: the emitter fills its own
    # parked slots past the live ones, the drain parks the slots it takes out among the live ones,
    # and neither touches the other's: the water there is and the water drained are what was
    # poured, the energy books close
    post = box("post", "rigid", (0.02, 0.02, 0.02), (0.08, 0.08, 0.01), 290.0)
    nozzle = {"name": "nozzle", "position_m": [0.0, 0.0, 0.1], "direction": [0.0, 0.0, -1.0], "speed_m_s": 0.5,
              "flow_rate_kg_s": 0.05, "temperature_k": 323.15}
    sc = scene([post], voxel_size_m=D, time_step_s=1 / 60, emitters=[nozzle],
               ambient={"temperature_k": 290.0, "heat_transfer_coefficient_w_m2k": 10.0},
               domain={"min_m": [-0.1, -0.1, 0.0], "max_m": [0.1, 0.1, 0.2], "open_faces": ["-z"]})
    sim = Simulation(sc, device=DEVICE)
    s0, n0 = sim.last_stats, sim.state.n
    for _ in range(40):
        st = sim.step()
    poured = sim.state.n - n0
    m = 1000.0 * D**3
    assert st.n_drained > 20 and st.n_water > 0 and st.n_water + st.n_drained == poured
    assert st.water_mass_kg + st.drained_mass_kg == pytest.approx(poured * m, rel=1e-6)
    assert st.total_energy_j - s0.total_energy_j == pytest.approx(st.energy_in_total_j, rel=1e-9)
    assert len(sim.particles()["phase"]) == sim.state.n - st.n_drained

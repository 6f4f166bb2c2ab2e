"""The paper's scenes, tiny on the CPU, do qualitatively what their figures show."""

import numpy as np

from conftest import DEVICE
from ice_melt_sim.solver import Simulation


def test_icicle_drips_from_its_tip():
    # Fig. 6, sped up (x3000, 300 K air) so that it melts within a second of simulated time
    sim = Simulation("icicle", overrides=["voxel_size_m=0.006", "thermal_time_scale=3000.0",
                                          "ambient.temperature_k=300.0"], device=DEVICE)
    p = sim.particles()
    tip = p["position"][p["phase"] == 0][:, 2].min()
    dripped_while_ice_left = False
    for _ in range(20):
        st = sim.step(5)
        p = sim.particles()
        # (or left through the domain's open floor, 2.6 cm below the tip: drains.py)
        fallen = np.sum((p["phase"] == 1) & (p["position"][:, 2] < tip - 0.02)) + st.n_drained
        if fallen > 0 and st.n_ice > 0:
            dripped_while_ice_left = True
            break
    # water has left the icicle and fallen more than 2 cm below its tip while the icicle still hangs
    assert dripped_while_ice_left


def test_ice_spike_grows_from_freezing_drops():
    # Fig. 10: drops at 0 degC on ice at -40 degC freeze where they land: the ice grows upward
    sim = Simulation("ice_spike", overrides=["voxel_size_m=0.01"], device=DEVICE)
    p = sim.particles()
    n0, top0 = sim.last_stats.n_ice, p["position"][:, 2].max()
    sim.run(4.0)
    p = sim.particles()
    ice = p["phase"] == 0
    assert sim.last_stats.n_ice > n0 + 3
    assert p["position"][ice][:, 2].max() > top0 + 0.004  # above the block's top layer
    assert sim.last_stats.n_bodies == 1  # frozen onto the base, not loose


def test_statue_splits_into_two_bodies_that_rise():
    # Fig. 9: one body of four primitives (a scene group); hot water melts the thin legs first
    sim = Simulation("statue_in_hot_water", overrides=["voxel_size_m=0.01"], device=DEVICE)
    assert sim.last_stats.n_bodies == 1
    (statue,) = sim.bodies()
    for _ in range(20):
        st = sim.step(5)
        if st.n_bodies >= 2:
            break
    assert st.n_bodies == 2
    bodies = sorted(sim.bodies(), key=lambda b: -b.particle_count)
    assert bodies[0].id == statue.id and bodies[1].id > statue.id  # the larger part keeps the id
    assert sum(b.particle_count for b in bodies) == st.n_ice
    z_split = {b.id: b.center_of_mass_m[2] for b in bodies}
    sim.step(30)
    after = {b.id: b for b in sim.bodies()}
    pedestal = after[bodies[1].id]
    # The upper part floats near the surface (water 0.01-0.11 m); the freed pedestal, 2 voxels
    # thick and melting away in the hot water (30 particles at the split, ~7 after 0.5 s), rises
    # off the floor. Measured 2026-12-18 with Tait's walls extrapolated (the default since then):
    # the upper part at 0.085-0.09 m; the pedestal up by 0.003-0.0045 m in the 0.5 s (0.034 ->
    # 0.038, three runs with Eq. 4 or the walls' viscosity off alike), slower than a free block:
    # the water's force on it averaged ~0.97 of its weight where rho g V is 1.09 of it (a
    # melting body of a few voxels; not traced, README). With the walls before (mirrored, 1.4
    # rho g V on a submerged box) it shot up to 0.081 m: buoyancy 40 % too strong. With dfsph's
    # default walls it sank (-1.6 mm). A body of 9-11 particles melting away rises by what the
    # water's noise gives it: on this CPU (2026-12-24) +4.1 mm, and +1.7 mm after the water's force
    # on the boundaries was summed in another order (the same forces to float32 rounding). So:
    # up by more than a tenth of a voxel, which sinking or hovering on the floor does not give.
    assert after[bodies[0].id].center_of_mass_m[2] > 0.08
    assert pedestal.center_of_mass_m[2] > z_split[pedestal.id] + 0.001


def test_large_melt_dragon_rests_as_one_body_and_melts():
    # Fig. 5: one ice object (a torso, a head and a tail: one group) melting in warm air on a
    # tray. Before the group, each part was its own body and the head, resting half over the
    # torso's end, fell off it and rolled. Over 1.5 s (x1000 heat, 298 K air) the dragon must
    # stay one body where it was put (its centre of mass within 1 mm, a tenth of a voxel: it
    # moves 0.16 mm, the sag of its contacts and what melting moves; the head rolling off moved
    # it centimetres), at rest, and melt: water runs off it (42 g by then).
    sim = Simulation("large_melt", overrides=["voxel_size_m=0.01"], device=DEVICE)
    assert sim.n_bodies == 1
    sim.step()
    rb = sim.solver.rigid
    com0 = rb.com.numpy()[0].copy()
    sim.run(1.5)
    st = sim.last_stats
    assert st.n_bodies == 1
    com, v, w = rb.com.numpy()[0], rb.vel.numpy()[0], rb.omega.numpy()[0]
    assert np.linalg.norm(com - com0) < 0.001, (com0, com)
    assert np.linalg.norm(v) < 0.005 and np.linalg.norm(w) < 0.05, (v, w)
    assert st.water_mass_kg > 0.01  # (the test at 1 cm: 179 g by 4 s of the docs' run)

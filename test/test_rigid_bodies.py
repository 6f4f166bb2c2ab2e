"""Ice bodies: connected components, stable ids, rigid motion, contact, buoyancy."""

import math

import numpy as np
import pytest

from conftest import DEVICE
from ice_melt_sim.solver import Simulation, connected_components
from scenes import box, float_readings, floating_block, released_cube, scene, submerged_fraction

D = 0.01
G = 9.81


def reference_components(pts, radius):
    """Union-find over all pairs closer than radius (the reference labelling)."""
    n = len(pts)
    parent = list(range(n))

    def find(a):
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    d2 = np.sum((pts[:, None, :] - pts[None, :, :]) ** 2, axis=2)
    for i, j in zip(*np.nonzero(np.triu(d2 < radius * radius, 1))):
        parent[find(i)] = find(j)
    roots = [find(i) for i in range(n)]
    _, lab = np.unique(roots, return_inverse=True)
    return lab


def same_partition(a, b):
    # equal up to renaming: the pairs (a_i, b_i) form a bijection
    pairs = set(zip(a.tolist(), b.tolist()))
    return len(pairs) == len(set(a.tolist())) == len(set(b.tolist()))


@pytest.mark.parametrize("seed,n,radius", [(0, 400, 0.06), (1, 800, 0.045), (2, 300, 0.1)])
def test_labels_match_reference_on_random_clouds(seed, n, radius):
    pts = np.random.default_rng(seed).random((n, 3)).astype(np.float32)
    lab = connected_components(pts, radius, device=DEVICE)
    ref = reference_components(pts.astype(np.float64), radius)
    assert same_partition(lab, ref)
    assert len(set(lab.tolist())) > 1  # a case with several components, not a trivial one


@pytest.mark.parametrize("layout", ["cloud_in_groups", "line", "slab"])
def test_union_find_labels_are_the_papers_sweeps_labels(layout):
    # connected_components: union-find (the default) and the paper's sweeps give each component
    # its largest index, exactly. A random cloud whose particles are in bodies -1 (new ice), 0, 1
    # and 2 (touching bodies do not fuse unless new ice joins them), some not ice; a line of
    # 3000 (the deepest trees: pairs linked in order); a lattice slab (every particle touching 6).
    import warp as wp

    from ice_melt_sim.solver.connected_components import ConnectedComponents

    rng = np.random.default_rng(7)
    if layout == "cloud_in_groups":
        pts = rng.random((1500, 3)).astype(np.float32)
        radius = 0.06
        group = rng.integers(-1, 3, len(pts)).astype(np.int32)
        phase = np.where(rng.random(len(pts)) < 0.1, 1, 0).astype(np.int32)  # 10 % water
    elif layout == "line":
        pts = np.zeros((3000, 3), np.float32)
        pts[:, 0] = np.arange(3000) * 0.01
        pts = pts[rng.permutation(3000)]
        radius, group, phase = 0.0105, np.zeros(3000, np.int32), np.zeros(3000, np.int32)
        phase[1500] = 1  # one water particle cuts it in two
    else:
        g = np.stack(np.meshgrid(np.arange(40), np.arange(30), np.arange(3), indexing="ij"), -1).reshape(-1, 3)
        pts = (g * 0.01).astype(np.float32)
        radius, group, phase = 0.0105, np.zeros(len(pts), np.int32), np.zeros(len(pts), np.int32)
        phase[(g[:, 0] == 20)] = 1  # a melted plane: two slabs
    n = len(pts)
    x = wp.array(pts, dtype=wp.vec3, device=DEVICE)
    grid = wp.HashGrid(64, 64, 64, device=DEVICE)
    grid.build(x, radius)
    labels = {}
    for method in ("union_find", "sweeps"):
        cc = ConnectedComponents(n, DEVICE)
        cc.method = method
        labels[method] = cc.label(grid, x, wp.array(phase, device=DEVICE), wp.array(group, device=DEVICE), n,
                                  radius).numpy()[:n].copy()
    np.testing.assert_array_equal(labels["union_find"], labels["sweeps"])
    lab = labels["union_find"]
    assert np.all(lab[phase != 0] == -1)
    roots = np.unique(lab[phase == 0])
    for r in roots:  # each component is labelled by its largest index
        assert r == np.nonzero(lab == r)[0].max()
    if layout in ("line", "slab"):
        assert len(roots) == 2  # (cut in two by the water)


def test_labels_of_a_dumbbell_with_and_without_its_bridge():
    g = np.arange(5) * 1.0
    block = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    left, right = block, block + [10.0, 0, 0]
    bridge = np.array([[x, 2.0, 2.0] for x in range(5, 10)])
    pts = np.concatenate([left, bridge, right]).astype(np.float32)
    lab = connected_components(pts, 1.4, device=DEVICE)
    assert len(set(lab.tolist())) == 1
    cut = np.concatenate([left, bridge[:2], bridge[3:], right]).astype(np.float32)
    lab2 = connected_components(cut, 1.4, device=DEVICE)
    assert same_partition(lab2, reference_components(cut.astype(np.float64), 1.4))
    assert len(set(lab2.tolist())) == 2


def dumbbell_scene():
    # blocks of 4^3 and 3^3 voxels joined by a 1x1 bridge of 3 voxels, on the floor of a fixed hot
    # plate that only the bridge touches (blocks raised on their own pedestal height above it)
    objs = [
        box("left", "ice", (0.04, 0.04, 0.04), (-0.035, 0, 0.02), 268.15),
        box("bridge", "ice", (0.03, 0.01, 0.01), (0.0, 0, 0.005), 273.15),
        box("right", "ice", (0.03, 0.03, 0.03), (0.03, 0, 0.015), 268.15),
        box("plate", "rigid", (0.01, 0.01, 0.01), (0.0, 0, -0.005), 400.0, thermal={"mode": "fixed"}),
    ]
    return scene(objs, voxel_size_m=D, time_step_s=0.02, thermal_time_scale=500.0, fluid_enabled=False,
                 gravity_m_s2=[0, 0, 0], ambient={"heat_transfer_coefficient_w_m2k": 0.0})


def test_dumbbell_splits_when_its_bridge_melts():
    sim = Simulation(dumbbell_scene(), device=DEVICE)
    # scene objects start as separate bodies even though they touch (touching is not fusing)
    assert sim.last_stats.n_bodies == 3
    first = {b.id: b for b in sim.bodies()}
    for _ in range(200):
        st = sim.step()
        bridge_left = np.sum(sim.particles()["phase"][64:67] == 0)
        if bridge_left == 0:
            break
    assert bridge_left == 0, "the bridge did not melt"
    bodies = sim.bodies()
    p = sim.particles()
    ice_mass = p["mass_kg"][p["phase"] == 0].sum()
    assert sum(b.mass_kg for b in bodies) == pytest.approx(ice_mass, rel=1e-6)
    # the blocks keep their ids (they only shrank); the bridge's body is gone
    ids = {b.id for b in bodies}
    assert ids <= set(first) and len(bodies) == 2
    assert st.n_bodies == 2


def test_a_split_gives_the_largest_part_the_id_and_new_ids_are_fresh():
    # one ice object: two blocks joined by a bridge of ice (all one body), the bridge melted by the
    # plate beneath it: the larger block must keep the id, the smaller get a new one
    objs = [box("plate", "rigid", (0.01, 0.01, 0.01), (0.0, 0, -0.005), 400.0, thermal={"mode": "fixed"})]
    s = dumbbell_scene()
    s["objects"] = objs
    s["objects"].append({"name": "dumbbell", "material": "ice", "temperature_k": 268.15,
                         "shape": {"type": "box", "size_m": [0.1, 0.01, 0.01]}, "pose": {"position_m": [0, 0, 0.005]}})
    sim = Simulation(s, device=DEVICE)
    (b0,) = sim.bodies()
    # the plate is under the middle voxel only; bar of 10: left part 5, right part 4 after the split
    for _ in range(300):
        st = sim.step()
        if st.n_bodies >= 2:
            break
    bodies = sorted(sim.bodies(), key=lambda b: -b.particle_count)
    assert len(bodies) == 2, bodies
    assert bodies[0].id == b0.id and bodies[0].particle_count > bodies[1].particle_count
    assert bodies[1].id > b0.id  # a fresh id, never one used before


def test_block_dropped_on_floor_comes_to_rest_without_sinking_or_gaining_energy():
    s = scene([box("floor", "rigid", (0.2, 0.2, 0.02), (0, 0, -0.01), 273.15),
               box("b", "ice", (0.03, 0.03, 0.03), (0, 0, 0.065), 260.0)],
              voxel_size_m=D, time_step_s=0.01, fluid_enabled=False, ambient={"heat_transfer_coefficient_w_m2k": 0.0})
    sim = Simulation(s, device=DEVICE)
    (b,) = sim.bodies()
    M = b.mass_kg

    def energy(b):
        return 0.5 * M * float(np.dot(b.linear_velocity_m_s, b.linear_velocity_m_s)) + M * G * b.center_of_mass_m[2]

    e0 = energy(b)
    energies, zmins = [], []
    for _ in range(60):
        sim.step()
        (b,) = sim.bodies()
        energies.append(energy(b))
        p = sim.particles()
        zmins.append(p["position"][p["phase"] == 0][:, 2].min())
    # never more mechanical energy than at the start (the dashpot only takes energy away); the
    # 1e-4 slack is the symplectic integrator's bounded energy error in flight
    assert max(energies) <= e0 * (1 + 1e-4)
    # at rest on the floor: floor top particles at z = -0.005, contact at one voxel; overlap
    # under the block's weight (9 contacts, 3 particles each) ~1.5 % of d; never 20 %
    assert min(zmins) > -0.005 + 0.8 * D
    assert abs(zmins[-1] - (-0.005 + D)) < 0.05 * D
    assert np.linalg.norm(b.linear_velocity_m_s) < 1e-3


def L_from_omega(sim, b, omega):
    p = sim.particles()
    r = p["position"] - b.center_of_mass_m
    m = p["mass_kg"]
    inertia = np.sum(m[:, None, None] * (np.einsum("ij,ij->i", r, r)[:, None, None] * np.eye(3) -
                                          r[:, :, None] * r[:, None, :]), axis=0) + m.sum() * D * D / 6 * np.eye(3)
    return inertia @ np.asarray(omega)


def test_spinning_block_keeps_its_angular_momentum():
    # an asymmetric block in free space spinning about a non-principal axis: no torque, so L is
    # constant exactly; omega precesses (I changes with the orientation) and the kinetic energy
    # 1/2 omega.L stays within the exponential-map integrator's small drift
    s = scene([box("b", "ice", (0.05, 0.03, 0.02), (0, 0, 0), 260.0, angular_velocity_rad_s=[3.0, 1.0, 2.0])],
              voxel_size_m=D, time_step_s=0.01, fluid_enabled=False, gravity_m_s2=[0, 0, 0],
              ambient={"heat_transfer_coefficient_w_m2k": 0.0})
    sim = Simulation(s, device=DEVICE)
    (b0,) = sim.bodies()
    L0 = b0.angular_momentum_kg_m2_s
    b0_check = L_from_omega(sim, b0, [3.0, 1.0, 2.0])
    p0 = sim.particles()["position"]
    d0 = np.linalg.norm(p0[:, None] - p0[None], axis=2)
    ke, omegas = [], []
    for _ in range(50):
        sim.step()
        (b,) = sim.bodies()
        ke.append(0.5 * float(np.dot(b.angular_velocity_rad_s, b.angular_momentum_kg_m2_s)))
        omegas.append(b.angular_velocity_rad_s)
    assert np.allclose(b.angular_momentum_kg_m2_s, L0, rtol=1e-5, atol=1e-12)
    # L from the particles themselves: orbital sum m r x v plus each voxel's own spin m d^2/6 omega
    p = sim.particles()
    r = p["position"] - b.center_of_mass_m
    L_particles = np.sum(p["mass_kg"][:, None] * np.cross(r, p["velocity"]), axis=0)
    L_particles += p["mass_kg"].sum() * D * D / 6 * b.angular_velocity_rad_s
    assert np.allclose(L_particles, L0, rtol=1e-4)
    # and the body spins as the scene asked: its initial omega is the object's angular velocity
    assert np.allclose(L0, b0_check, rtol=1e-4)
    assert np.ptp(np.array(omegas), axis=0).max() > 0.05  # it precesses: not a trivial spin
    assert max(ke) / min(ke) - 1 < 0.01
    # rigid: all pairwise distances kept
    d1 = np.linalg.norm(p["position"][:, None] - p["position"][None], axis=2)
    assert np.abs(d1 - d0).max() < 1e-5


def test_ice_block_floats_upright_near_the_density_ratio():
    # Issue 11, item 2, with the default pressure model (Tait) and its default walls
    # (boundary_pressure: extrapolated): a 4-voxel ice cube dropped into a tank of water (Eq. 4
    # off: buoyancy alone), settled for 1.1 s, then read every 3 steps to 3 s. Archimedes: 0.917
    # of it under water, and a cube of that density is stable upright. Measured 2026-12-18 (CPU):
    # 0.873 +- 0.006 below the visible surface, tilt at most 1.9 deg (2026-12-24, with the
    # boundary step bounded everywhere, below: 0.870 +- 0.003, at most 1.4 deg; and with the water
    # held off the tank's voxel faces, sph.boundary_gap: 0.879 +- 0.003, 1.9 deg); with the walls Tait had
    # before (mirrored: p_b = p_i, 1.40 rho g V on a submerged 4-voxel box) it rode at 0.64 and
    # rolled over, 13 deg at 1.2 s, 50 deg at 1.8 s, 76 deg at 3 s. The visible surface's top layer
    # carries no pressure (p clamped at 0) and sits lower than the level the water's volume
    # gives, so the block reads ~0.2-0.4 d shallower than it floats: 7 % at 4 voxels (0.25 of a
    # voxel of its height is 6 %). The level by the water's volume (test_dfsph.py) is no measure
    # with Tait: its water is compressed by ~1.5 %, which raises that level by ~0.1 d.
    # No water hangs on the tank's walls above the surface. It did, until the boundary pressure's
    # hydrostatic step was bounded everywhere (sph.boundary_pressure): a surface particle pressed
    # into a wall's dimple counted as inside the water and the step of the wall particles above
    # it held it there, 0.39 d above the median column's top from 1.5 s on (4 particles at
    # z = 6.00 cm, the dimples' height; CPU, 2026-12-24). On an H200 enough of them sat there to
    # be the top 1 % the visible surface is read at, which rose to their height by 3 s: this
    # test's spread was 0.029 there. Bounded: at most 0.17 d, the surface's own ripple. Bound:
    # 0.25 d, between the two.
    sim = Simulation(floating_block(), device=DEVICE)
    above = []
    frac, _, tilt = float_readings(sim, 55, 32, above=above)
    bottom, top = submerged_fraction(sim)[1:]
    assert bottom > 0.01 and top < 0.12  # neither on the tank floor (z = 0) nor thrown out
    assert np.mean(frac) == pytest.approx(0.917, rel=0.07), frac
    assert np.std(frac) < 0.02, frac  # settled, bobbing gently
    assert max(tilt) < 5.0, tilt  # upright to the end, 3 s
    assert max(above) < 0.25, above


def test_a_released_cube_rises_through_eq4s_skin_when_it_scales_as_d_squared():
    # A 4 cm ice cube released with its centre at 0.06 m, 5 cm under the surface of 10 cm of
    # water, 1 cm voxels, Eq. 4 on. With the default scaling of Eq. 4's coefficients, (d/5mm)^4,
    # the pull of the surface's skin on its top face (~4.3 k_w / d a particle, 0.067 N over 16)
    # beats its net buoyancy (0.052 N) and it stops at 0.066 m (measured 2026-12-18, CPU: 0.0659,
    # 0.0661, 0.0665 m at 0.5, 1, 3 s). With interfacial_scaling_exponent 2 (k a quarter of
    # that at 1 cm) it rises as with Eq. 4 off: 0.0686, 0.0794, 0.0838 m at 0.5, 1, 3 s. Bound
    # at 1 s: 0.075, nearly a voxel above the default's stop and below what the exponent-2 run
    # reached. It still stops ~1 cm short of floating (0.093 m) under a last
    # layer of water (README, Eq. 4), so the bound is not "afloat".
    sim = Simulation(released_cube(0.06, materials={"water": {"interfacial_scaling_exponent": 2.0}}), device=DEVICE)
    assert sim.model.params.k_w == pytest.approx(0.6e-6 * 4.0)  # (1 cm / 5 mm)^2 times the reference
    sim.step(60)
    z = sim.bodies()[0].center_of_mass_m[2]
    assert 0.075 < z < 0.095, z


def tilted(mu, angle_deg=20.0):
    # a flat floor with gravity tilted by the angle: the same physics as a tilted floor without
    # the voxel staircase a rotated floor would have
    a = math.radians(angle_deg)
    g = [G * math.sin(a), 0.0, -G * math.cos(a)]
    s = scene([box("floor", "rigid", (0.4, 0.1, 0.02), (0, 0, -0.01), 273.15),
               box("b", "ice", (0.03, 0.03, 0.02), (-0.1, 0, 0.01), 260.0)],
              voxel_size_m=D, time_step_s=0.01, fluid_enabled=False, gravity_m_s2=g,
              ambient={"heat_transfer_coefficient_w_m2k": 0.0}, contact={"friction": mu})
    return Simulation(s, device=DEVICE), a


def test_friction_holds_a_block_on_a_slope_below_the_friction_angle():
    held, _ = tilted(mu=0.6)  # tan 20 deg = 0.36 < 0.6: held by friction
    free, _ = tilted(mu=0.1)
    held.step(10)
    free.step(10)
    x_held, x_free = held.bodies()[0].center_of_mass_m[0], free.bodies()[0].center_of_mass_m[0]
    held.step(30)
    free.step(30)
    moved_held = held.bodies()[0].center_of_mass_m[0] - x_held
    moved_free = free.bodies()[0].center_of_mass_m[0] - x_free
    # Against rigid particles friction has a tangential spring (static friction): a held block
    # stays (before the spring it crept at load/eta_t, ~1.4 cm/s here), while one below the friction
    # angle accelerates away. Held: under 1 % of the sliding block's travel over the same 0.3 s.
    assert moved_free > 0.05
    assert abs(moved_held) < 0.01 * moved_free, (moved_held, moved_free)


def test_block_slides_down_a_slope_with_coulomb_friction():
    sim, a = tilted(mu=0.1)  # tan 20 deg > 0.1: slides with a = g (sin - mu cos)
    sim.step(5)
    t0, v0 = sim.time_s, sim.bodies()[0].linear_velocity_m_s[0]
    sim.step(15)
    acc = (sim.bodies()[0].linear_velocity_m_s[0] - v0) / (sim.time_s - t0)
    expect = G * (math.sin(a) - 0.1 * math.cos(a))
    # on a flat face kinetic friction is mu f_n exactly once sliding and f_n settles to the weight's
    # normal part (measured: to 1e-5); 1 % leaves room for the contact springs' ringing
    assert acc == pytest.approx(expect, rel=0.01)


def test_blocks_stack_and_rest():
    s = scene([box("floor", "rigid", (0.2, 0.2, 0.02), (0, 0, -0.01), 273.15),
               box("base", "ice", (0.04, 0.04, 0.02), (0, 0, 0.01), 260.0),
               box("top", "ice", (0.02, 0.02, 0.02), (0, 0, 0.035), 260.0)],
              voxel_size_m=D, time_step_s=0.01, fluid_enabled=False, ambient={"heat_transfer_coefficient_w_m2k": 0.0})
    sim = Simulation(s, device=DEVICE)
    assert sim.last_stats.n_bodies == 2  # touching objects stay separate bodies
    sim.step(40)
    base, top = sorted(sim.bodies(), key=lambda b: b.center_of_mass_m[2])
    p = sim.particles()
    nb = sim.model.object_counts[1]
    nfl = sim.model.object_counts[0]
    zb = p["position"][nfl:nfl + nb][:, 2]
    zt = p["position"][nfl + nb:][:, 2]
    # the top block rests one voxel above the base's top layer (contact overlap under its
    # weight: 2 layers on 4 contacts, ~1 % of d); both at rest, none passing into the other
    assert zt.min() - zb.max() == pytest.approx(D, abs=0.05 * D)
    assert np.linalg.norm(base.linear_velocity_m_s) < 1e-3 and np.linalg.norm(top.linear_velocity_m_s) < 1e-3


def test_pinned_body_melts_and_splits_and_the_part_that_breaks_off_falls():
    # an icicle-like bar pinned in place (gravity on): the plate melts it near one end; the long
    # part keeps the id and stays pinned, the short part breaks off free and falls
    objs = [box("plate", "rigid", (0.01, 0.01, 0.01), (0.025, 0, 0.105), 400.0, thermal={"mode": "fixed"}),
            {"name": "bar", "material": "ice", "temperature_k": 268.15, "pinned": True,
             "shape": {"type": "box", "size_m": [0.1, 0.01, 0.01]}, "pose": {"position_m": [0, 0, 0.095]}}]
    s = scene(objs, voxel_size_m=D, time_step_s=0.02, thermal_time_scale=500.0, fluid_enabled=False,
              ambient={"heat_transfer_coefficient_w_m2k": 0.0})
    sim = Simulation(s, device=DEVICE)
    (b0,) = sim.bodies()
    assert b0.pinned
    for _ in range(300):
        st = sim.step()
        if st.n_bodies >= 2:
            break
    assert st.n_bodies == 2
    z_split = min(b.center_of_mass_m[2] for b in sim.bodies())
    sim.step(4)  # 0.08 s: in free fall, before it reaches the floor of the domain
    big, small = sorted(sim.bodies(), key=lambda b: -b.particle_count)
    assert big.id == b0.id and big.pinned and np.allclose(big.linear_velocity_m_s, 0)
    assert not small.pinned and small.id > b0.id
    # falling freely: v = -g t after the 4 steps (the split step's own fall included, within one step)
    assert small.linear_velocity_m_s[2] == pytest.approx(-G * 0.08, abs=G * 0.021)
    assert small.center_of_mass_m[2] < z_split - 0.02


def test_bodies_frozen_together_keep_the_larger_ones_id():
    # two very cold blocks a voxel apart, bridged by water at 0 degC: the water freezes onto both
    # and the merged body keeps the id of the larger block; the smaller block's id is not reused
    objs = [box("big", "ice", (0.04, 0.04, 0.04), (-0.03, 0, 0.02), 230.0),  # x in [-0.05, -0.01)
            box("bridge", "water", (0.01, 0.02, 0.02), (-0.005, 0, 0.01), 273.15),  # [-0.01, 0)
            box("small", "ice", (0.02, 0.02, 0.02), (0.01, 0, 0.01), 230.0)]  # [0, 0.02)
    s = scene(objs, voxel_size_m=D, time_step_s=0.02, thermal_time_scale=1000.0, fluid_enabled=False,
              gravity_m_s2=[0, 0, 0], ambient={"heat_transfer_coefficient_w_m2k": 0.0})
    sim = Simulation(s, device=DEVICE)
    before = {b.particle_count: b.id for b in sim.bodies()}
    assert sim.last_stats.n_bodies == 2
    for _ in range(200):
        st = sim.step()
        if st.n_water == 0:
            break
    assert st.n_water == 0 and st.n_bodies == 1
    (b,) = sim.bodies()
    assert b.id == before[64] and b.particle_count == 64 + 4 + 8
    assert b.id < before[8]  # the larger (first) block's id; the smaller's is gone for good


def test_body_sums_by_block_match_numpy_for_blocks_in_one_body_and_across_bodies():
    # rigid_bodies.reduce_mass and body_frame sum a block of BODY_BLOCK particles at once where the
    # block's particles are all in one body (or in none), and particle by particle where it
    # straddles bodies. Slots laid out so that a GPU sees every case: whole blocks of body 0, a
    # block that changes body midway, bodies 1 and 2 interleaved, no body with body 0 scattered,
    # body 3 among particles in no body, and a last block cut short by n. (On the CPU a block is
    # one particle.) Against numpy's float64 sums of the same float32 inputs: only the order of
    # the float64 additions differs, ~1e-16 relative; a block added twice or a particle lost is
    # 1/n or more.
    import warp as wp

    from ice_melt_sim.solver import rigid_bodies as rb
    from ice_melt_sim.solver.neighbour_lanes import tiled_blocks

    rng = np.random.default_rng(3)
    slot = np.concatenate([np.zeros(600), np.arange(300) % 2 + 1, np.where(np.arange(200) % 37 == 0, 0, -1),
                           np.where(np.arange(333) % 3 == 0, -1, 3)]).astype(np.int32)
    n, k = len(slot), 4
    mass = rng.uniform(0.5, 2.0, n).astype(np.float32)
    x = rng.normal(0.0, 0.1, (n, 3)).astype(np.float32)
    v = rng.normal(0.0, 1.0, (n, 3)).astype(np.float32)
    a = {name: wp.array(val, device=DEVICE) for name, val in (("slot", slot), ("mass", mass))}
    xa, va = wp.array(x, dtype=wp.vec3, device=DEVICE), wp.array(v, dtype=wp.vec3, device=DEVICE)
    m_b = wp.zeros(k, dtype=wp.float64, device=DEVICE)
    mx_b, mv_b = wp.zeros(k, dtype=wp.vec3d, device=DEVICE), wp.zeros(k, dtype=wp.vec3d, device=DEVICE)
    count_b = wp.zeros(k, dtype=wp.int32, device=DEVICE)
    blocks = [tiled_blocks(n, rb.BODY_BLOCK, DEVICE)]
    wp.launch_tiled(rb.reduce_mass, dim=blocks, block_dim=rb.BODY_BLOCK, device=DEVICE,
                    inputs=[a["slot"], a["mass"], xa, va, n, m_b, mx_b, mv_b, count_b])
    com = np.tile(np.array([0.01, -0.02, 0.03], np.float32), (k, 1))  # (any centre: the offsets are about it)
    q = np.tile(np.array([0.0, 0.0, np.sin(0.3), np.cos(0.3)], np.float32), (k, 1))
    r_body = wp.zeros(n, dtype=wp.vec3, device=DEVICE)
    inertia_b = wp.zeros(k, dtype=wp.mat33d, device=DEVICE)
    ang_b = wp.zeros(k, dtype=wp.vec3d, device=DEVICE)
    own = 1e-4
    wp.launch_tiled(rb.body_frame, dim=blocks, block_dim=rb.BODY_BLOCK, device=DEVICE,
                    inputs=[a["slot"], a["mass"], xa, va, n, wp.array(com, dtype=wp.vec3, device=DEVICE),
                            wp.array(q, dtype=wp.quat, device=DEVICE), own, r_body, inertia_b, ang_b])
    rot_inv = np.array([[np.cos(0.6), np.sin(0.6), 0], [-np.sin(0.6), np.cos(0.6), 0], [0, 0, 1]])  # 0.6 rad about z
    m64, x64, v64 = mass.astype(np.float64), x.astype(np.float64), v.astype(np.float64)
    for s in range(k):
        sel = slot == s
        assert count_b.numpy()[s] == sel.sum()
        np.testing.assert_allclose(m_b.numpy()[s], m64[sel].sum(), rtol=1e-12)
        np.testing.assert_allclose(mx_b.numpy()[s], (m64[sel, None] * x64[sel]).sum(0), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(mv_b.numpy()[s], (m64[sel, None] * v64[sel]).sum(0), rtol=1e-12, atol=1e-12)
        rw = x64[sel] - com[s]
        rb_ = rw @ rot_inv.T
        np.testing.assert_allclose(r_body.numpy()[sel], rb_, atol=1e-6)
        inertia = sum(mi * (r @ r * np.eye(3) - np.outer(r, r)) + mi * own * np.eye(3) for mi, r in zip(m64[sel], rb_))
        # (the kernel forms each particle's term in float32: 1e-6 relative)
        np.testing.assert_allclose(inertia_b.numpy()[s], inertia, rtol=1e-5, atol=1e-6 * np.abs(inertia).max())
        L = (m64[sel, None] * np.cross(rw, v64[sel])).sum(0)
        np.testing.assert_allclose(ang_b.numpy()[s], L, rtol=1e-5, atol=1e-6 * np.abs(L).max())
    assert np.all(r_body.numpy()[slot < 0] == 0.0)  # (a particle in no body keeps its offset)

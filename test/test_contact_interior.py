"""Interior particles skip the contact passes (contact.find_interior, Solver.skip_interior_contacts).

An ice particle whose six lattice faces are covered by ice of its own body touches nothing unless
something overlaps one of those six by 0.08 d or more, so its contact terms are exactly zero and
skipping it changes no result: the tests compare the skip with every particle computed, bit for bit
on the CPU (conftest.assert_same_runs), while bodies land, stack, press on a gripper and melt (a face
neighbour that melts ends the skip).
"""

import numpy as np
import pytest
import warp as wp

from conftest import DEVICE, assert_same_runs
from ice_melt_sim.solver import Simulation
from ice_melt_sim.solver import contact
from scenes import box, scene

D = 0.01


def test_a_point_touching_a_particle_overlaps_one_of_its_six_face_neighbours_by_8_percent():
    # the module's bound: over every direction, the nearest of the six face neighbours of a
    # particle is at most 0.9194 d (sqrt(2 - 2/sqrt(3))) from a point at distance d from it (and
    # nearer for any point closer in): a contact of the interior particle needs that overlap
    rng = np.random.default_rng(1)
    u = rng.normal(size=(200_000, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    faces = np.vstack([np.eye(3), -np.eye(3)])
    for r in (1.0, 0.9, 0.7, 0.5):
        nearest = np.linalg.norm((r * u)[:, None, :] - faces[None], axis=2).min(axis=1)
        assert nearest.max() <= np.sqrt(2 - 2 / np.sqrt(3)) + 1e-9
    assert np.sqrt(2 - 2 / np.sqrt(3)) == pytest.approx(0.9194, abs=1e-4)


@wp.kernel
def _interior_flags(phase: wp.array[wp.int32], nbr: wp.array2d[wp.int32], out: wp.array[wp.int32]):
    i = wp.tid()
    out[i] = wp.where(phase[i] == 0 and contact.is_interior(i, phase, nbr), 1, 0)


def interior_count(sim) -> int:
    st = sim.state
    out = wp.zeros(st.n, dtype=wp.int32, device=sim.device)
    wp.launch(_interior_flags, dim=st.n, inputs=[st.phase, sim.solver.interior_nbr], outputs=[out],
              device=sim.device)
    return int(out.numpy().sum())


def test_the_interior_of_a_cube_and_a_melted_particle_ends_its_neighbours_skip():
    s = scene([box("floor", "rigid", (0.1, 0.1, 0.02), (0, 0, -0.01), 260.0),
               box("b", "ice", (5 * D,) * 3, (0, 0, 2.5 * D), 260.0)],
              voxel_size_m=D, time_step_s=0.005, fluid_enabled=False,
              ambient={"heat_transfer_coefficient_w_m2k": 0.0})
    sim = Simulation(s, device=DEVICE)
    assert interior_count(sim) == 27  # the 3 x 3 x 3 core of a 5-voxel cube
    # melt the centre particle (its phase is all the skip reads): its six face neighbours are
    # surface from then on, before any relabelling
    p = sim.particles()
    ice = np.flatnonzero(p["phase"] == 0)
    centre = ice[np.argmin(np.linalg.norm(p["position"][ice] - p["position"][ice].mean(axis=0), axis=1))]
    phase = sim.state.phase.numpy()
    phase[centre] = 1
    sim.state.phase.assign(phase)
    assert interior_count(sim) == 26 - 6


def skip_interior(sim, on: bool) -> None:
    sim.solver.skip_interior_contacts = on


def skip_zero_forces(sim, on: bool) -> None:
    sim.solver.rigid.skip_zero_forces = on


def list_contacts(sim, on: bool) -> None:
    # count_contacts' lists of touching candidates walked by ice_contacts, or the grid queried again
    sim.solver.list_contacts = on


def contacts_by_lanes(sim, on: bool) -> None:
    # count_contacts' rows by the lanes of a block always, or by one thread a listed particle always
    # (contact.ContactLists.lane_rows: a GPU picks by the count; the CPU's one block, at most 4)
    t = sim.solver.touching
    t.lane_rows = t.ids.shape[0] if on else -1


def keep_lists(sim, on: bool) -> None:
    # count_contacts' candidates kept over substeps (contact.ContactLists), or queried every substep
    sim.solver.keep_contact_lists = on


def rows_of_none(rows: str, switch: str):
    """A switch: on, the solver's touching lists get `rows` of no entries (every particle with any
    overflows and queries the grid); off, the solver's `switch` is off (no such rows used)."""

    def set_rows(sim, on: bool) -> None:
        t = sim.solver.touching
        if on:
            setattr(t, rows, wp.zeros((getattr(t, rows).shape[0], 0), dtype=wp.int32, device=sim.device))
        else:
            setattr(sim.solver, switch, False)

    return set_rows


# kept rows of none: every listed particle overflows its kept row and queries the grid each substep
keep_no_candidate = rows_of_none("kept_rows", "keep_contact_lists")
# rows of none: a particle touching anything queries the grid (the overflow path)
list_no_contact = rows_of_none("rows", "list_contacts")


def run_pair(make_scene, steps: int, check=None, switch=skip_interior):
    """The same scene stepped with a skip (switch) on and off; positions compared every step."""
    sims = []
    for skip in (True, False):
        sim = Simulation(make_scene(), device=DEVICE)
        switch(sim, skip)
        sims.append(sim)
    a, b = sims
    n_interior0 = interior_count(a)
    for _ in range(steps):
        a.step()
        b.step()
        assert a.state.n == b.state.n
        assert_same_runs([a.state.x.numpy()[:a.state.n]], [b.state.x.numpy()[:b.state.n]], DEVICE)
    assert_same_runs([a.state.v.numpy(), a.solver.rigid.f_contact.numpy(), a.solver.spring.numpy()],
                     [b.state.v.numpy(), b.solver.rigid.f_contact.numpy(), b.solver.spring.numpy()], DEVICE)
    if check is not None:
        check(a, n_interior0)
    return a


@pytest.mark.parametrize("scaling, switch", [("particle", skip_interior), ("body", skip_interior),
                                             ("particle", skip_zero_forces), ("body", skip_zero_forces),
                                             ("body", list_contacts), ("body", list_no_contact),
                                             ("body", contacts_by_lanes), ("body", keep_lists),
                                             ("body", keep_no_candidate)])
def test_the_skip_changes_nothing_while_a_stack_lands_and_melts(scaling, switch):
    # a 5-voxel cube at 272.9 K on a table and a 3-voxel one at 240 K dropped 1 cm on to it, in air
    # warm enough that the base melts to its core within the run (thermal_time_scale 250): ice-ice
    # and ice-rigid contacts, landing, at rest, and a body losing particles under another
    def make():
        return scene([box("table", "rigid", (0.08, 0.08, 0.02), (0, 0, -0.01), 290.0),
                      box("base", "ice", (5 * D,) * 3, (0, 0, 2.5 * D), 272.9),
                      box("top", "ice", (3 * D,) * 3, (0.005, 0.005, 0.075), 240.0)],
                     voxel_size_m=D, time_step_s=0.005, fluid_enabled=False, thermal_time_scale=250.0,
                     ambient={"temperature_k": 330.0, "heat_transfer_coefficient_w_m2k": 200.0},
                     contact={"stiffness_scaling": scaling})

    def check(sim, n_interior0):
        st = sim.last_stats
        assert n_interior0 == 27 + 1  # the base's 3 x 3 x 3 core and the top's centre
        assert st.n_water > 20  # melted during the run: the skip's phase check was exercised
        assert interior_count(sim) < n_interior0 - 3  # the melt reached the cores
        # the top cube at rest on the base (its centre 1.5 d above the base's top face, 0.065 m
        # less the sag before the melt; both have lost particles since): contacts held it
        tops = [b for b in sim.bodies() if b.center_of_mass_m[2] > 0.045]
        assert len(tops) == 1, [b.center_of_mass_m for b in sim.bodies()]
        assert 0.05 < tops[0].center_of_mass_m[2] < 0.0650
        assert np.linalg.norm(tops[0].linear_velocity_m_s) < 0.01

    # (the same for the bodies' force sums skipping particles whose force is exactly zero,
    # rigid_bodies.accumulate_forces: most of a body's particles, inside it; and for the listed
    # contacts, with rows of CONTACT_ROW and of none, where every touching particle overflows)
    # 200 steps: from ~210 on the base's top layer melts through under the top cube, which then
    # drops (2026-12-24: from step 210 with the water's area in the air by exposed_area.water_area,
    # 230 with the face count alone, which found the top cube's melt water off the base's lattice
    # covered on every side), so "at rest" is read before that; 4 of the 28 interior particles
    # have melted by then
    run_pair(make, 200, check, switch)


@pytest.mark.parametrize("switch", [skip_interior, list_contacts, contacts_by_lanes])
def test_the_skip_changes_nothing_when_a_gripper_squeezes_and_lifts_a_block(switch):
    # two kinematic fingers squeeze a 5-voxel block 0.1 d past touching and lift it 2 cm (the
    # scene of test_colliders.py's squeeze test, per-body springs): collider contacts and the
    # reactions summed on the colliders, with the skip and without
    def make():
        return scene([box("table", "rigid", (0.2, 0.2, 0.02), (0.005, 0.005, -0.01), 273.15),
                      box("cube", "ice", (0.05, 0.05, 0.05), (0.005, 0.005, 0.025), 260.0)],
                     colliders=[{"name": n, "shape": {"type": "box", "size_m": [0.02, 0.05, 0.04]},
                                 "pose": {"position_m": [x, 0.005, 0.03]}, "friction": 0.6}
                                for n, x in (("left", -0.04), ("right", 0.05))],
                     voxel_size_m=D, time_step_s=0.01, fluid_enabled=False,
                     ambient={"heat_transfer_coefficient_w_m2k": 0.0}, contact={"stiffness_scaling": "body"})

    sims = [Simulation(make(), device=DEVICE) for _ in range(2)]
    switch(sims[0], True)
    switch(sims[1], False)
    z0 = sims[0].bodies()[0].center_of_mass_m[2]
    assert interior_count(sims[0]) == 27
    for k in range(70):
        t = k * 0.01
        close = min(t / 0.2, 1.0) * 1.1 * D
        lift = min(max(t - 0.25, 0.0) / 0.3, 1.0) * 0.02
        for sim in sims:
            if k % 5 == 0:
                sim.set_collider_pose("left", (-0.04 + close, 0.005, 0.03 + lift), stamp_s=sim.time_s)
                sim.set_collider_pose("right", (0.05 - close, 0.005, 0.03 + lift), stamp_s=sim.time_s)
            sim.step()
        a, b = sims
        assert_same_runs([a.state.x.numpy(), a.solver.colliders.force.numpy()],
                         [b.state.x.numpy(), b.solver.colliders.force.numpy()], DEVICE)
    # lifted with the fingers (the contacts the skip keeps held it), at least half the way so far
    assert sims[0].bodies()[0].center_of_mass_m[2] - z0 > 0.01


def test_the_bodies_force_sums_skip_exact_zeros_without_a_change_in_water():
    # a free 6-voxel block dropped into a tank with Eq. 4 at its defaults: the water's forces on
    # the particles within r_e (2 d) of it, zero on the core beyond (rigid_bodies.accumulate_forces'
    # skip), 40 steps
    from scenes import floating_block

    def make():
        s = floating_block()
        s["materials"] = {}
        ice = next(o for o in s["objects"] if o["name"] == "ice")
        ice["shape"]["size_m"] = [0.06, 0.06, 0.06]
        ice["pose"]["position_m"] = [0.0, 0.0, 0.095]
        return s

    sim = run_pair(make, 40, switch=skip_zero_forces)
    f = sim.state.f_fluid.numpy()[:sim.state.n]
    ice = sim.particles()["phase"] == 0
    zero = np.all(f[ice] == 0.0, axis=1)
    assert 0 < zero.sum() < ice.sum()  # the block's core feels no water (skipped), the rest does


@pytest.mark.parametrize("skip", [True, False])
def test_contact_rows_by_the_lanes_of_a_block_are_the_threads_rows(skip):
    # count_contacts' two forms (contact.ContactLists.lane_rows picks one by the count) on one
    # state: a 3-voxel cube landed on a 5-voxel one on a table. Each particle's candidates, their order in its
    # row and each body's contacts are integers, the same entry for entry (on a GPU too: the lanes'
    # scan places them in the query's order), with the interior skipped and without.
    s = scene([box("table", "rigid", (0.08, 0.08, 0.02), (0, 0, -0.01), 273.15),
               box("base", "ice", (5 * D,) * 3, (0, 0, 2.5 * D), 250.0),
               box("top", "ice", (3 * D,) * 3, (0.005, 0.005, 0.065), 250.0)],
              voxel_size_m=D, time_step_s=0.005, fluid_enabled=False,
              ambient={"heat_transfer_coefficient_w_m2k": 0.0}, contact={"stiffness_scaling": "body"})
    sim = Simulation(s, device=DEVICE)
    if not skip:
        skip_interior(sim, False)
    for _ in range(40):
        sim.step()
    sv, st = sim.solver, sim.state
    lists = sv.touching
    sv.build_grid(st.x, st.n_sim)

    def rows(lane_rows):
        lists.lane_rows = lane_rows
        lists.counts.fill_(-7)
        lists.rows.fill_(-7)
        contact.eval_count_contacts(sim.model, st, sv.grid, sv.contact, sv.rigid, sv.colliders,
                                    sv._interior_for_contacts(), lists)
        n = st.n_sim
        listed = lists.ids.numpy()[:int(lists.count.numpy()[0])]
        return (np.sort(listed), lists.counts.numpy()[:n], lists.rows.numpy()[:n], sv.rigid.contacts.numpy()[:2])

    by_threads, by_lanes = rows(-1), rows(lists.ids.shape[0])
    listed, counts, _, contacts = by_threads
    phase = st.phase.numpy()[:st.n_sim]
    assert len(listed) == (np.sum(phase == 0) - (0 if not skip else 28))  # every ice particle but the cores
    # the top's 3 x 3 face on the base; the base's 5 x 5 on the table and the top's 9 on it
    assert np.sum(counts[listed] > 0) > 9 and sorted(contacts) == [9, 34]
    for a, b in zip(by_threads, by_lanes, strict=True):
        np.testing.assert_array_equal(a, b)


def test_kept_contact_rows_list_once_a_step_at_rest_and_as_often_as_a_fall_needs():
    # contact.ContactLists: a 5-voxel cube dropped 2 cm on to a table (cold, no heat exchange: no
    # phase changes), with kept rows and with a query every substep. The runs agree bit for bit
    # (each substep's rows are put in the query's order), and the kept rows are listed again
    # only where they must be: while the cube falls (faster than half the skin, 0.125 d, every few
    # substeps) and once a step (a step begins with them stale) once it rests
    def make():
        return scene([box("table", "rigid", (0.08, 0.08, 0.02), (0, 0, -0.01), 260.0),
                      box("cube", "ice", (5 * D,) * 3, (0, 0, 0.045), 260.0)],
                     voxel_size_m=D, time_step_s=0.005, fluid_enabled=False,
                     ambient={"heat_transfer_coefficient_w_m2k": 0.0}, contact={"stiffness_scaling": "body"})

    sims = [Simulation(make(), device=DEVICE) for _ in range(2)]
    sims[1].solver.keep_contact_lists = False
    a, b = sims
    listings = a.solver.touching.listings

    def run(steps):
        before = int(listings.numpy()[0])
        for _ in range(steps):
            a.step()
            b.step()
            assert_same_runs([a.state.x.numpy(), a.solver.rigid.f_contact.numpy(), a.solver.rigid.contacts.numpy()],
                             [b.state.x.numpy(), b.solver.rigid.f_contact.numpy(), b.solver.rigid.contacts.numpy()],
                             DEVICE)
        return int(listings.numpy()[0]) - before

    n_sub = a.substeps
    assert n_sub >= 4
    falling = run(14)  # 2 cm fall: 64 ms, landed by step 13
    # at least once a half skin fallen (2 cm / 1.25 mm: 16; 20 on the CPU, 2026-12-24), more than once a step
    assert falling >= 0.02 / (0.5 * contact.CONTACT_SKIN * D)
    run(66)  # settles
    resting = run(20)
    assert resting == 20  # once a step: the rows kept over the step's other substeps
    cube = a.bodies()[0]
    assert np.linalg.norm(cube.linear_velocity_m_s) < 1e-3
    assert cube.center_of_mass_m[2] == pytest.approx(0.025, abs=0.001)  # on the table (its top at z = 0)
    assert int(a.solver.rigid.contacts.numpy()[0]) == 25  # its 5 x 5 face on the table's faces

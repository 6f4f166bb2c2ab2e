"""A step's relabelling in place (RigidBodies.relabel_in_place, Simulation._finish_relabel): where
the components are the bodies there were, in their order, it assigns the particles' slots and the
bodies' sums on the device with no host read; where they are not (a body splits, drops freeze
apart) the full relabelling runs from the same labels after the step's statistics. Either way the
bodies, ids and particles are those of the full relabelling every step: bit for bit on the CPU."""

import numpy as np
import pytest

from conftest import DEVICE, assert_same_runs
from ice_melt_sim.solver import Simulation


def _run(name, overrides, steps, in_place):
    sim = Simulation(name, overrides=overrides, device=DEVICE)
    sim.relabel_in_place = in_place
    ids = []
    for _ in range(steps):
        sim.step()
        ids.append(tuple(b.id for b in sim.bodies()))
    p = sim.particles()
    bodies = sim.bodies()
    out = [p["position"], p["velocity"], p["body_id"], sim.enthalpy(),
           np.array([b.center_of_mass_m for b in bodies]), np.array([b.orientation_xyzw for b in bodies]),
           np.array([b.linear_velocity_m_s for b in bodies]), np.array([b.mass_kg for b in bodies])]
    return sim, out, ids


@pytest.mark.parametrize("name,overrides,steps", [
    # Fig. 9 at 1 cm: hot water melts the statue's legs and it splits in two (the full relabelling
    # that step), then both parts melt (in place)
    ("statue_in_hot_water", ["voxel_size_m=0.01"], 60),
    # Fig. 10 at 6 mm: drops freeze onto the pinned block (ice of no body joining one: in place)
    ("ice_spike", ["voxel_size_m=0.006"], 150),
    # Fig. 8 at 4 mm: the heater melts the pinned figure's two bodies (in place)
    ("heater_behind_object", ["voxel_size_m=0.004"], 60),
])
def test_the_relabelling_in_place_gives_the_full_relabellings_bodies(name, overrides, steps):
    fast, a, ids_a = _run(name, overrides, steps, True)
    full, b, ids_b = _run(name, overrides, steps, False)
    assert ids_a == ids_b
    assert fast.relabels_in_place > 5 and full.relabels_in_place == 0
    # it held where it could, and fell back where the bodies changed
    assert fast.relabels_in_place_missed < fast.relabels_in_place
    if name == "statue_in_hot_water":
        assert fast.last_stats.n_bodies == 2 and fast.relabels_in_place_missed >= 1
    assert_same_runs(a, b, DEVICE)


def _held(labels, slots, k):
    """RigidBodies.relabel_in_place's decision (its check kernels) for these labels (-1: not ice,
    else the component's root) and old slots (-1: in no body), k old bodies."""
    import warp as wp

    from ice_melt_sim.solver import rigid_bodies as R

    n = len(labels)
    lab = wp.array(np.asarray(labels, np.int32), dtype=wp.int32, device=DEVICE)
    slot = wp.array(np.asarray(slots, np.int32), dtype=wp.int32, device=DEVICE)
    unset = int(R.UNSET)
    slot_lo = wp.full(n, unset, dtype=wp.int32, device=DEVICE)
    slot_hi = wp.full(n, -1, dtype=wp.int32, device=DEVICE)
    comp_lo = wp.full(k, unset, dtype=wp.int32, device=DEVICE)
    comp_hi = wp.full(k, -1, dtype=wp.int32, device=DEVICE)
    held = wp.array([1.0], dtype=wp.float64, device=DEVICE)
    wp.launch(R.gather_slots, dim=n, inputs=[lab, slot, slot_lo, slot_hi, comp_lo, comp_hi], device=DEVICE)
    wp.launch(R.check_roots, dim=n, inputs=[lab, slot_lo, slot_hi, comp_lo, comp_hi, held], device=DEVICE)
    wp.launch(R.check_slots, dim=k, inputs=[comp_lo, comp_hi, k, held], device=DEVICE)
    return bool(held.numpy()[0])


def _held_reference(labels, slots, k):
    """What the full relabelling keeps: every component of the ice holds particles of exactly one
    old body and every old body's particles one component, and numbering the components by their
    roots' order gives each its old body's slot."""
    comp_slots, slot_comps = {}, {}
    for c, s in zip(labels, slots):
        if c < 0:
            continue
        comp_slots.setdefault(c, set())
        if s >= 0:
            comp_slots[c].add(s)
            slot_comps.setdefault(s, set()).add(c)
    if any(len(v) != 1 for v in comp_slots.values()) or len(slot_comps) != k:
        return False
    if any(len(v) != 1 for v in slot_comps.values()):
        return False
    return [next(iter(comp_slots[c])) for c in sorted(comp_slots)] == list(range(k))


@pytest.mark.parametrize("labels,slots,held", [
    ([2, 2, 2, 5, 5, 5], [0, 0, 0, 1, 1, 1], True),     # the same bodies in the same order
    ([2, 2, -1, 5, 5, 5], [0, 0, 0, 1, 1, 1], True),    # a particle melted off the first
    ([2, 2, 2, 5, 5, 5], [0, 0, 0, 1, 1, -1], True),    # ice frozen onto the second
    ([2, 2, 2, 5, 5, 5], [1, 1, 1, 0, 0, 0], False),    # the bodies' order changed
    ([1, 1, 3, 3, 5, 5], [0, 0, 0, 0, 1, 1], False),    # the first split
    ([5, 5, 5, 5, 5, 5], [0, 0, 0, 1, 1, 1], False),    # the two joined
    ([2, 2, 2, -1, -1, -1], [0, 0, 0, 1, 1, 1], False),  # the second melted away
    ([2, 2, 2, 5, 5, 5], [0, 0, 0, -1, -1, -1], False),  # ice frozen apart (no body)
])
def test_the_in_place_check_holds_exactly_where_the_bodies_keep_their_slots(labels, slots, held):
    assert _held(labels, slots, max(slots) + 1) == _held_reference(labels, slots, max(slots) + 1) == held


def test_the_in_place_check_agrees_with_the_full_relabelling_on_random_bodies():
    # random ice over up to 4 old bodies: components made by relabelling runs of particles, with
    # melted, new and moved particles; the check (over the slots, no scan) against the reference
    rng = np.random.default_rng(7)
    seen = {True: 0, False: 0}
    for _ in range(300):
        n, k = int(rng.integers(2, 12)), int(rng.integers(1, 5))
        slots = np.sort(rng.integers(0, k, n))
        slots[rng.random(n) < 0.1] = -1
        cuts = np.sort(rng.choice(np.arange(1, n), size=int(rng.integers(0, min(4, n - 1) + 1)), replace=False))
        labels = np.empty(n, np.int64)
        for lo, hi in zip([0, *cuts], [*cuts, n]):
            labels[lo:hi] = hi - 1  # (a component's root: its largest index)
        if rng.random() < 0.3:  # a component's particles moved to another run (order changes)
            labels = labels[rng.permutation(n)]
            roots = {c: max(np.nonzero(labels == c)[0]) for c in set(labels.tolist())}
            labels = np.array([roots[c] for c in labels])
        labels[rng.random(n) < 0.1] = -1
        k_old = int(slots.max()) + 1 if (slots >= 0).any() else 1
        ref = _held_reference(labels.tolist(), slots.tolist(), k_old)
        assert _held(labels.tolist(), slots.tolist(), k_old) == ref, (labels, slots, k_old)
        seen[ref] += 1
    assert seen[True] > 20 and seen[False] > 20, seen

"""``solver.cfl_speed: meeting`` (solver/cfl.py): the adaptive plan's CFL speed is the largest
speed of a particle relative to what can come within reach of it within the step.

What it holds: the geometry of the test is exact where it is sharp (a drop falling onto a floor,
past a wall, two drops head on, a closed face of the domain): on one side of each threshold the
particle counts its relative speed, on the other nothing; slow particles count their own speed;
too many fast boxes give the absolute rule; and in a run, a drop falling free through an open
floor takes fewer substeps and follows the same path, while a drop falling onto a floor is met by
the absolute rule's substeps before it lands.
"""

import numpy as np
import pytest
import warp as wp

from ice_melt_sim.solver import Simulation
from ice_melt_sim.solver import cfl
from ice_melt_sim.solver.dfsph import eval_fastest_speed
from ice_melt_sim.solver.params import RIGID, WATER

D = 0.01  # voxel [m]: support radius 2 cm, reach 2.02 cm
STEP_S = 1 / 60
FAR = 10.0  # [m] where a particle not in a case is put (outside the coarse grid: not binned)


def probe_sim(device, open_faces=()):
    """A rigid slab (the floor, 20 x 20 x 2 cm, top at z = 0) and a water voxel, in a domain
    40 cm on a side far from both (its faces 20-30 cm away); the cases below move the particles."""
    floor = {"name": "floor", "material": "rigid", "temperature_k": 273.15,
             "shape": {"type": "box", "size_m": [0.2, 0.2, 0.02]}, "pose": {"position_m": [0, 0, -0.01]}}
    wall = {"name": "wall", "material": "rigid", "temperature_k": 273.15,
            "shape": {"type": "box", "size_m": [0.02, 0.2, 0.2]}, "pose": {"position_m": [0.3, 0, 0.1]}}
    drops = [{"name": f"drop{k}", "material": "water", "temperature_k": 280.0,
              "shape": {"type": "box", "size_m": [D, D, D]}, "pose": {"position_m": [-0.05 + 0.1 * k, 0, 0.1]}}
             for k in range(2)]
    sc = {"name": "cfl_probe", "voxel_size_m": D, "time_step_s": STEP_S, "objects": [floor, wall, *drops],
          "domain": {"min_m": [-0.25, -0.25, -0.2], "max_m": [0.4, 0.25, 0.4], "open_faces": list(open_faces)},
          "solver": {"pressure_model": "dfsph", "adaptive_cfl": True, "cfl_speed": "meeting"}}
    return Simulation(sc, device=device)


def place(sim, moves):
    """moves: {particle index: (x, v)}; every other water particle is put FAR away (not binned)."""
    st = sim.state
    x, v, ph = st.x.numpy(), st.v.numpy(), st.phase.numpy()
    v[:] = 0.0
    for i in np.flatnonzero(ph[: st.n] == WATER):
        x[i] = (FAR, FAR, FAR)
    for i, (xi, vi) in moves.items():
        x[i], v[i] = xi, vi
    st.x.assign(x)
    st.v.assign(v)


def meeting(sim, raw=False, **lists):
    """The speed the plan counts (Simulation._plan_adaptive): the smaller of the meeting speed and
    the fastest (where a list overflows, the meeting speed is cfl.OVERFLOW); raw: the meeting speed."""
    out = wp.zeros(3, dtype=float, device=sim.device)
    eval_fastest_speed(sim.state, out, sim.device)
    cfl.MeetingSpeed(sim.model, **lists).eval(sim.state, STEP_S, out, 2)
    speeds = out.numpy()
    return float(speeds[2]) if raw else min(float(speeds[2]), float(speeds[0]))


def water_ids(sim):
    return np.flatnonzero(sim.state.phase.numpy()[: sim.state.n] == WATER)


def rigid_x(sim):
    x, ph = sim.state.x.numpy()[: sim.state.n], sim.state.phase.numpy()[: sim.state.n]
    return x[ph == RIGID]


def floor_top(sim):
    x = rigid_x(sim)
    return float(x[x[:, 0] < 0.2, 2].max())


def wall_face(sim):
    x = rigid_x(sim)
    return float(x[x[:, 0] > 0.2, 0].min())


@pytest.fixture(scope="module")
def sim(device):
    return probe_sim(device)


def reach(sim):
    return 1.01 * sim.model.params.support_radius_m


def widen_z():
    return 0.5 * 9.81 * cfl.HORIZON_STEPS * STEP_S


def test_a_drop_falling_onto_a_floor_counts_its_speed_only_within_reach_of_the_step(sim):
    # the floor's top particles at z_f, the drop at 1 m/s down: it reaches r above them within
    # the horizon T = 1.25 steps iff its gap D <= r + (1 + g T / 2) T (a held floor and a falling
    # drop: the relative velocity grows by up to g T): 4.32 cm. 2 mm either side of it
    i = water_ids(sim)[0]
    zf = floor_top(sim)
    horizon = cfl.HORIZON_STEPS * STEP_S
    gap = reach(sim) + (1.0 + widen_z()) * horizon
    place(sim, {i: ((0.0, 0.0, zf + gap - 0.002), (0.0, 0.0, -1.0))})
    assert meeting(sim) == pytest.approx(1.0, rel=1e-6)
    place(sim, {i: ((0.0, 0.0, zf + gap + 0.002), (0.0, 0.0, -1.0))})
    assert meeting(sim) == 0.0
    # rising away from the floor from within reach: it is within reach now, so it counts
    place(sim, {i: ((0.0, 0.0, zf + 0.5 * reach(sim)), (0.0, 0.0, 1.0))})
    assert meeting(sim) == pytest.approx(1.0, rel=1e-6)


def test_a_drop_falling_past_a_wall_counts_only_within_reach_of_it(sim):
    # the wall's face at x_w (its particles' lowest x); a drop falling at 1 m/s beside it: gravity
    # widens only z, so it threatens iff its horizontal gap is within r
    i = water_ids(sim)[0]
    xw = wall_face(sim)
    r = reach(sim)
    place(sim, {i: ((xw - r + 0.001, 0.0, 0.15), (0.0, 0.0, -1.0))})
    assert meeting(sim) == pytest.approx(1.0, rel=1e-6)
    place(sim, {i: ((xw - r - 0.001, 0.0, 0.15), (0.0, 0.0, -1.0))})
    assert meeting(sim) == 0.0


def test_two_drops_head_on_count_their_relative_speed(sim):
    # 0.5 m/s each toward the other, level (gravity widens only z): they come within r iff their
    # gap G <= r + 1.0 m/s x T; both are in fast boxes (the listed boxes' path). The plan counts
    # the smaller of that and the fastest speed (0.5 m/s: the absolute rule's count)
    a, b = water_ids(sim)[:2]
    horizon = cfl.HORIZON_STEPS * STEP_S
    g_star = reach(sim) + 1.0 * horizon
    for gap, want in ((g_star - 0.002, 1.0), (g_star + 0.002, 0.0)):
        place(sim, {a: ((-0.5 * gap, 0.0, 0.2), (0.5, 0.0, 0.0)), b: ((0.5 * gap, 0.0, 0.2), (-0.5, 0.0, 0.0))})
        assert meeting(sim, raw=True) == pytest.approx(want, rel=1e-6), gap
        assert meeting(sim) == pytest.approx(min(want, 0.5), rel=1e-6), gap
    # side by side at the same velocity: nothing to meet (their relative speed is 0)
    place(sim, {a: ((0.0, 0.0, 0.2), (0.7, 0.0, 0.0)), b: ((0.0, 0.5 * D, 0.2), (0.7, 0.0, 0.0))})
    assert meeting(sim) == 0.0


def test_a_drop_beside_ice_in_one_cell_counts_only_within_reach(device):
    # one ice-like obstacle (a rigid particle at rest) and a drop moving past it at 1 m/s, in the
    # same coarse cell (4.04 cm wide here), 2.4 cm apart across the motion: beyond the reach (2.02
    # cm) nothing counts, their boxes being kept apart (cfl.box_of); 1.6 cm apart, the drop's
    # whole speed
    s = probe_sim(device)
    ms = cfl.MeetingSpeed(s.model)
    g = ms.grid
    corner = np.array(g.origin) + g.cell * np.array([5, 5, 8])  # (a cell well inside the grid)
    x = s.state.x.numpy()
    x[:] = FAR
    s.state.x.assign(x)
    rid = int(np.flatnonzero(s.state.phase.numpy()[: s.state.n] == RIGID)[0])
    a = water_ids(s)[0]
    # the same beside slower water (0.2 m/s the same way: another speed band's box), whose
    # relative speed is 0.8 m/s
    for gap, other, want in ((0.024, 0.0, 0.0), (0.016, 0.0, 1.0), (0.024, 0.2, 0.0), (0.016, 0.2, 0.8)):
        place(s, {rid: (corner + (0.005, 0.02, 0.02), (0.0, other, 0.0)),
                  a: (corner + (0.005 + gap, 0.02, 0.02), (0.0, 1.0, 0.0))})
        assert meeting(s) == pytest.approx(want, rel=1e-6), (gap, other)


def test_slow_particles_count_their_own_speed(sim):
    i = water_ids(sim)[0]
    place(sim, {i: ((0.0, 0.0, 0.2), (0.0, 0.06, 0.0))})
    assert meeting(sim) == pytest.approx(0.06, rel=1e-6)


@pytest.mark.parametrize("lists", [{"max_fast_boxes": 1}, {"max_fast_particles": 1}, {"max_tests": 3}])
def test_too_many_fast_boxes_or_particles_give_the_absolute_rule(sim, lists):
    # two drops far apart (each free), one listed box or particle allowed, or fewer tests than
    # their 2 x 2: the fastest counts
    a, b = water_ids(sim)[:2]
    place(sim, {a: ((-0.1, 0.0, 0.2), (0.0, 0.0, -0.8)), b: ((0.1, 0.0, 0.2), (0.0, 0.0, -0.5))})
    assert meeting(sim) == 0.0
    assert meeting(sim, **lists) == pytest.approx(0.8, rel=1e-6)


def test_the_grid_is_left_empty_after_a_step(sim):
    # the cells a step filled are cleared (clear_cells): a second evaluation sees only its own
    a = water_ids(sim)[0]
    ms = cfl.MeetingSpeed(sim.model)
    out = wp.zeros(3, dtype=float, device=sim.device)
    place(sim, {a: ((0.0, 0.0, 0.2), (0.0, 0.0, -0.8))})
    ms.eval(sim.state, STEP_S, out, 2)
    for arr, empty in ((ms.pos_lo, cfl.EMPTY), (ms.pos_hi, -cfl.EMPTY), (ms.vel_lo, cfl.EMPTY), (ms.vel_hi, -cfl.EMPTY)):
        assert np.all(arr.numpy() == np.float32(empty))
    assert not ms.fast.numpy().any()


@pytest.mark.parametrize("open_floor", [False, True])
def test_a_closed_face_of_the_domain_is_a_wall(device, open_floor):
    # the domain's floor (z = -0.2 m) with no particle near it: closed, a drop falling onto it
    # within reach of the step counts its speed; open (a drain), nothing
    s = probe_sim(device, open_faces=["-z"] if open_floor else [])
    i = water_ids(s)[0]
    r = reach(s)
    place(s, {i: ((-0.2, 0.0, -0.2 + r + 0.01), (0.0, 0.0, -1.0))})
    assert meeting(s) == (0.0 if open_floor else pytest.approx(1.0, rel=1e-6))


def drop_scene(cfl_speed, floor):
    """A 3-voxel water cube (27 particles, 280 K, no air) released at rest with its centre at
    z = 0.3 m: through the domain's open floor (floor False, the domain down to z = -1 m) or onto
    a rigid slab whose top is at z = 0 (floor True)."""
    objs = [{"name": "drop", "material": "water", "temperature_k": 280.0,
             "shape": {"type": "box", "size_m": [3 * D, 3 * D, 3 * D]}, "pose": {"position_m": [0, 0, 0.3]}}]
    if floor:
        objs.append({"name": "floor", "material": "rigid", "temperature_k": 280.0, "thermal": {"mode": "insulated"},
                     "shape": {"type": "box", "size_m": [0.3, 0.3, 0.02]}, "pose": {"position_m": [0, 0, -0.01]}})
    return {"name": "drop", "voxel_size_m": D, "time_step_s": STEP_S, "objects": objs,
            "ambient": {"heat_transfer_coefficient_w_m2k": 0.0},
            "domain": {"min_m": [-0.2, -0.2, -1.0 if not floor else -0.05], "max_m": [0.2, 0.2, 0.4],
                       "open_faces": [] if floor else ["-z"]},
            "solver": {"pressure_model": "dfsph", "adaptive_cfl": True, "cfl_speed": cfl_speed}}


def drop_of(sim):
    st = sim.state
    w = st.phase.numpy()[: st.n] == WATER
    return st.x.numpy()[: st.n][w], st.v.numpy()[: st.n][w]


def test_a_drop_falling_free_takes_fewer_substeps_on_the_same_path(device):
    # 24 steps (0.4 s) of free fall from rest: the absolute rule follows the drop's speed (3.9 m/s
    # at the end: 12 substeps a step), the meeting rule only the drop's own spread (2 substeps:
    # the gravity limit, 0.25 sqrt(h / g) = 11 ms). Each run's centre against z0 - g t^2 / 2:
    # symplectic Euler's position runs ahead by g dt t / 2 (x_n = x_0 - g dt^2 n (n + 1) / 2), dt
    # its longest substep, so each to that bound plus 1 mm (the drop's own motion: tension and
    # pressure inside it); the drop stays one drop (its particles within 3 voxels of its centre)
    runs = {}
    for rule in ("absolute", "meeting"):
        sim = Simulation(drop_scene(rule, floor=False), device=device)
        x0 = drop_of(sim)[0].mean(axis=0)
        counts = []
        for _ in range(24):
            sim.step()
            counts.append(sim.substeps)
        x, v = drop_of(sim)
        t = 24 * STEP_S
        c = x.mean(axis=0)
        dt_max = STEP_S / min(counts)
        assert c[2] == pytest.approx(x0[2] - 0.5 * 9.81 * t * t, abs=0.5 * 9.81 * dt_max * t + 1e-3), rule
        assert np.max(np.linalg.norm(x - c, axis=1)) < 3 * D, rule
        assert np.linalg.norm(v.mean(axis=0) - (0.0, 0.0, -9.81 * t)) < 0.01 * 9.81 * t, rule
        runs[rule] = counts
    assert runs["absolute"][-1] >= 12 and runs["meeting"][-1] <= 2, runs
    assert all(m <= a for m, a in zip(runs["meeting"], runs["absolute"], strict=True)), runs


def test_a_drop_falling_onto_a_floor_is_met_by_the_absolute_rule_before_it_lands(device):
    # from 28.5 cm above the slab (its lowest particles), 1/60 s steps: it lands after ~0.24 s at
    # ~2.4 m/s. Every step at whose end the drop is within reach of the floor was planned with at
    # least the drop's speed at its start (the absolute rule's count), and while it was far
    # (beyond the reach plus two steps' fall) with at most its own spread (the diagonal of the
    # box of its velocities: the drop rounds itself off, ~0.14 m/s), under a third of its speed
    # once it falls faster than 1 m/s
    sim = Simulation(drop_scene("meeting", floor=True), device=device)
    r = 1.01 * sim.model.params.support_radius_m
    far = near = 0
    for _ in range(30):
        x, v = drop_of(sim)
        speed = float(np.max(np.linalg.norm(v, axis=1)))
        gap0 = float(x[:, 2].min())
        sim.step()
        gap1 = float(drop_of(sim)[0][:, 2].min())
        if gap1 < r:
            near += 1
            assert sim.cfl_speed_m_s >= speed * (1 - 1e-6), (gap0, gap1, speed, sim.cfl_speed_m_s)
        elif gap0 > r + 2 * (speed + 2 * 9.81 * STEP_S) * STEP_S * cfl.HORIZON_STEPS and speed > 0.5:
            far += 1
            spread = float(np.linalg.norm(v.max(axis=0) - v.min(axis=0)))
            assert sim.cfl_speed_m_s <= spread + 1e-6, (gap0, speed, spread, sim.cfl_speed_m_s)
            assert speed < 1.0 or sim.cfl_speed_m_s < speed / 3, (gap0, speed, sim.cfl_speed_m_s)
    assert far >= 5 and near >= 5, (far, near)

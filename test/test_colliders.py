"""Kinematic colliders (solver/colliders.py): pushing, squeezing and lifting ice, heated tools,
interpolation of pose commands, refused commands. Small scenes at 1 cm voxels, fluid off where the
water plays no part, so that contact and heat alone are measured."""

import math

import numpy as np
import pytest

from conftest import DEVICE
from ice_melt_sim.scene.loader import SceneError
from ice_melt_sim.solver import Simulation
from ice_melt_sim.solver.colliders import ColliderCommandError, StaleCommand, restitution_damping_ratio
from scenes import box, scene

D = 0.01
G = 9.81
NO_AIR = {"heat_transfer_coefficient_w_m2k": 0.0}


def collider(name, size, pos, **kw):
    c = {"name": name, "shape": {"type": "box", "size_m": list(size)}, "pose": {"position_m": list(pos)}}
    c.update(kw)
    return c


def drive(sim, targets, rate_hz, duration_s):
    """Send every collider's target pose (targets(t) -> {name: position}) at rate_hz, stamped with
    the simulation time, as a ROS driver would; step in between. Returns per-step records."""
    period = int(round(1.0 / (rate_hz * sim.scene.time_step_s)))
    steps = int(round(duration_s / sim.scene.time_step_s))
    out = []
    for k in range(steps):
        if k % period == 0:
            for name, pos in targets(sim.time_s).items():
                sim.set_collider_pose(name, pos, stamp_s=sim.time_s)
        sim.step()
        out.append((sim.time_s, sim.colliders(), sim.bodies()))
    return out


# --- pushing -----------------------------------------------------------------------------------
def test_push_wrench_opposes_the_push_and_equals_the_blocks_momentum_change():
    # zero gravity, no floor, no fluid: the collider is the only thing touching the block, so the
    # impulse the wrench reports must be minus the block's change of momentum
    s = scene([box("block", "ice", (0.05, 0.05, 0.05), (0.005, 0.005, 0.005), 260.0)],
              colliders=[collider("pusher", (0.02, 0.05, 0.05), (-0.04, 0.005, 0.005), restitution=0.0)],
              voxel_size_m=D, time_step_s=0.01, fluid_enabled=False, gravity_m_s2=[0, 0, 0], ambient=NO_AIR)
    sim = Simulation(s, device=DEVICE)
    x0 = sim.colliders()[0].position_m[0]
    # accelerating at 1 m/s^2 from 1 cm short of touching: at 20 Hz its speed rises in steps, and
    # each step kicks the block ahead of it again (contact comes and goes)
    acc = 1.0
    rec = drive(sim, lambda t: {"pusher": (x0 + 0.5 * acc * (t + 0.05) ** 2, 0.005, 0.005)}, 20.0, 0.4)
    speed = acc * 0.15
    impulse = np.zeros(3)
    touched = 0
    for _, cols, _ in rec:
        f = cols[0].force_n
        impulse += f * sim.scene.time_step_s
        if np.linalg.norm(f) > 0:
            touched += 1
            assert f[0] < 0, f  # the block pushes back, against the push (+x)
    b = sim.bodies()[0]
    p_block = b.mass_kg * b.linear_velocity_m_s
    assert touched >= 5 and p_block[0] > 0.5 * b.mass_kg * speed
    # the pair forces on block and collider are the same numbers (float32 per pair, float64 sums):
    # 1e-4 of the momentum leaves room for the block's float32 velocity only
    assert impulse[0] == pytest.approx(-p_block[0], rel=1e-4)
    assert abs(impulse[1]) < 1e-4 * abs(impulse[0]) and abs(impulse[2]) < 1e-4 * abs(impulse[0])
    # a push through the block's centre line has no torque about the collider's centre line
    torque = rec[-5][1][0].torque_nm
    assert np.linalg.norm(torque) < 1e-3 * 0.05 * np.linalg.norm(rec[-5][1][0].force_n) + 1e-12


def test_restitution_sets_the_damping_ratio():
    # zeta = -ln e / sqrt(pi^2 + ln^2 e): the rebound of a linear spring-dashpot
    for e in (0.1, 0.5, 0.9):
        z = restitution_damping_ratio(e)
        assert math.exp(-z * math.pi / math.sqrt(1 - z * z)) == pytest.approx(e, rel=1e-12)
    assert restitution_damping_ratio(0.0) == 1.0 and restitution_damping_ratio(1.0) == 0.0


# --- squeezing and lifting ---------------------------------------------------------------------
def gripper_scene(friction):
    # cube centres at x = -1.5..2.5 cm (5 voxels), fingers two voxels thick, a voxel clear of it
    return scene([box("table", "rigid", (0.2, 0.2, 0.02), (0.005, 0.005, -0.01), 273.15),
                  box("cube", "ice", (0.05, 0.05, 0.05), (0.005, 0.005, 0.025), 260.0)],
                 colliders=[collider("left", (0.02, 0.05, 0.04), (-0.04, 0.005, 0.03), friction=friction),
                            collider("right", (0.02, 0.05, 0.04), (0.05, 0.005, 0.03), friction=friction)],
                 voxel_size_m=D, time_step_s=0.01, fluid_enabled=False, ambient=NO_AIR)


def squeeze_and_lift(friction, lift_m=0.03):
    sim = Simulation(gripper_scene(friction), device=DEVICE)
    z_cube0 = sim.bodies()[0].center_of_mass_m[2]
    squeeze = 0.1 * D  # past touching (one voxel between particle centres)

    def targets(t):
        close = min(t / 0.2, 1.0) * (D + squeeze)
        lift = min(max(t - 0.25, 0.0) / 0.3, 1.0) * lift_m
        return {"left": (-0.04 + close, 0.005, 0.03 + lift), "right": (0.05 - close, 0.005, 0.03 + lift)}

    rec = drive(sim, targets, 20.0, 0.9)
    return sim, rec, z_cube0


def test_squeezed_block_is_lifted_with_friction_and_slips_out_without():
    # normal force per finger ~ 20 contacts x k x 1 mm = 3.6 N; weight 1.1 N. mu = 0.6 holds it
    # (2 x 0.6 x 3.6 > 1.1); mu = 0.05 cannot (0.36 < 1.1)
    held, rec_h, z0 = squeeze_and_lift(0.6)
    slip, rec_s, _ = squeeze_and_lift(0.05)
    z_held = held.bodies()[0].center_of_mass_m[2] - z0
    z_slip = slip.bodies()[0].center_of_mass_m[2] - z0
    # held: lifted with the fingers; static friction (tangential spring) lets it lag by < 3 mm
    assert z_held == pytest.approx(0.03, abs=0.003), z_held
    assert abs(held.bodies()[0].linear_velocity_m_s[2]) < 0.01
    # slipping: it stays on the table (a few mm of friction drag at most)
    assert z_slip < 0.005, z_slip
    # the fingers feel the cube: they squeeze it (left finger pushed back -x), and while holding
    # it they carry its weight: vertical forces on the two fingers sum to -m g
    left, right = rec_h[-1][1]
    assert left.force_n[0] < 0 < right.force_n[0]
    m = held.bodies()[0].mass_kg
    fz = np.mean([c[0].force_n[2] + c[1].force_n[2] for _, c, _ in rec_h[-10:]])
    assert fz == pytest.approx(-m * G, rel=0.05), (fz, -m * G)
    # the slipping fingers carry almost nothing once the cube rests on the table
    fz_s = slip.colliders()[0].force_n[2] + slip.colliders()[1].force_n[2]
    assert abs(fz_s) < 0.5 * m * G


# --- heated tools ------------------------------------------------------------------------------
def test_hot_collider_melts_the_ice_it_touches_and_its_heat_is_in_the_books():
    s = scene([box("block", "ice", (0.05, 0.05, 0.03), (0.005, 0.005, 0.015), 273.15, pinned=True)],
              colliders=[collider("iron", (0.03, 0.03, 0.02), (0.005, 0.005, 0.04),
                                  thermal={"mode": "fixed", "temperature_k": 373.15})],
              voxel_size_m=D, time_step_s=0.02, fluid_enabled=False, gravity_m_s2=[0, 0, 0], ambient=NO_AIR,
              thermal_time_scale=200.0)
    sim = Simulation(s, device=DEVICE)
    e0 = sim.last_stats.total_energy_j
    ice0 = sim.last_stats.n_ice
    sim.step(40)
    st = sim.last_stats
    col = sim.colliders()[0]
    p = sim.particles()
    melted = (p["phase"] == 1)
    assert st.n_ice < ice0 and melted.any()
    # what melted is what the iron touched: the 3 x 3 cells under it, in the top layers
    xy = p["position"][melted]
    assert np.all(np.abs(xy[:, 0] - 0.005) <= 0.015 + 1e-6) and np.all(np.abs(xy[:, 1] - 0.005) <= 0.015 + 1e-6)
    # books: the scene gained exactly what the iron gave (air off), and the iron is the only
    # fixed-temperature thing there
    assert col.heat_j > 0 and col.heat_flow_w > 0
    assert st.total_energy_j - e0 == pytest.approx(st.energy_in_fixed_j, rel=1e-9)
    assert col.heat_j == pytest.approx(st.energy_in_fixed_j, rel=1e-9)
    # latent heat: melting n particles took at least n m L of it
    m = sim.model.scene.materials.ice.density_kg_m3 * D**3
    assert col.heat_j >= melted.sum() * m * 333.55e3 * (1 - 1e-9)


def test_insulated_collider_exchanges_no_heat():
    s = scene([box("block", "ice", (0.03, 0.03, 0.03), (0.005, 0.005, 0.015), 260.0, pinned=True)],
              colliders=[collider("cold_finger", (0.03, 0.03, 0.02), (0.005, 0.005, 0.04))],
              voxel_size_m=D, time_step_s=0.02, fluid_enabled=False, ambient=NO_AIR, thermal_time_scale=200.0)
    sim = Simulation(s, device=DEVICE)
    h0 = sim.enthalpy()
    sim.step(5)
    assert sim.colliders()[0].heat_j == 0.0
    np.testing.assert_array_equal(sim.enthalpy(), h0)


# --- interpolation ---------------------------------------------------------------------------------
def test_commands_at_10_hz_move_the_collider_smoothly_at_1_khz():
    s = scene([box("block", "ice", (0.02, 0.02, 0.02), (0.5, 0.5, 0.01), 260.0, pinned=True)],
              colliders=[collider("tool", (0.04, 0.02, 0.02), (0.0, 0.0, 0.1), max_jump_m=0.002)],
              voxel_size_m=D, time_step_s=0.001, fluid_enabled=False, gravity_m_s2=[0, 0, 0], ambient=NO_AIR)
    sim = Simulation(s, device=DEVICE)
    speed, spin = 0.2, 2.0  # [m/s], [rad/s] about z

    def pose(t):
        a = spin * t
        return (speed * t, 0.0, 0.1), (0.0, 0.0, math.sin(a / 2), math.cos(a / 2))

    xs, angles = [], []
    for k in range(400):
        if k % 100 == 0:  # 10 Hz
            p, q = pose(sim.time_s)
            sim.set_collider_pose("tool", p, q, stamp_s=sim.time_s)
        sim.step()
        c = sim.colliders()[0]
        xs.append(c.position_m[0])
        q = c.orientation_xyzw
        angles.append(2 * math.atan2(q[2], q[3]))
    # from the second command on, each 1 ms step moves it by the same amount: 0.2 mm and 2 mrad,
    # with no jump where a new command takes over (one command period behind the driver)
    dx = np.diff(xs[100:])
    da = np.diff(angles[100:])
    assert np.allclose(dx, speed * 1e-3, rtol=1e-3, atol=0), (dx.min(), dx.max())
    assert np.allclose(da, spin * 1e-3, rtol=2e-3, atol=0), (da.min(), da.max())
    # the particles carry the implied velocity v + omega x r (to the chord's O(omega dt) error)
    c = sim.colliders()[0]
    part = sim.particles()
    k0 = sim.model.collider_first
    r = part["position"][k0:] - c.position_m
    expect = c.linear_velocity_m_s + np.cross(c.angular_velocity_rad_s, r)
    np.testing.assert_allclose(part["velocity"][k0:], expect, atol=1e-4)
    assert sim.colliders()[0].linear_velocity_m_s[0] == pytest.approx(speed, rel=1e-6)
    assert sim.colliders()[0].angular_velocity_rad_s[2] == pytest.approx(spin, rel=1e-5)


# --- refused commands ------------------------------------------------------------------------------
def test_bad_commands_are_refused_and_change_nothing():
    s = scene([box("block", "ice", (0.02, 0.02, 0.02), (0.5, 0.5, 0.01), 260.0, pinned=True)],
              colliders=[collider("tool", (0.02, 0.02, 0.02), (0.0, 0.0, 0.1), max_jump_m=0.01)],
              voxel_size_m=D, time_step_s=0.01, fluid_enabled=False, gravity_m_s2=[0, 0, 0], ambient=NO_AIR)
    sim = Simulation(s, device=DEVICE)
    sim.set_collider_pose("tool", (0.005, 0, 0.1), stamp_s=0.0)  # fine: 5 mm in a step
    sim.step(3)
    x_before = sim.particles()["position"].copy()
    track = vars(sim.control.colliders.tracks[0]).copy()
    bad = [
        (ColliderCommandError, dict(name="tool", position_m=(math.nan, 0, 0.1))),
        (ColliderCommandError, dict(name="tool", position_m=(0, 0, 0.1), orientation_xyzw=(0, 0, 0, 2))),
        (ColliderCommandError, dict(name="tool", position_m=(0, 0, 0.1), orientation_xyzw=(0, 0, math.inf, 1))),
        (ColliderCommandError, dict(name="gripper", position_m=(0, 0, 0.1))),
        (ColliderCommandError, dict(name="tool", position_m=(0.5, 0, 0.1), stamp_s=0.05)),  # 0.1 m per step
        (ColliderCommandError, dict(name="tool", position_m=(0, 0, 0.1), stamp_s=math.nan)),
        (StaleCommand, dict(name="tool", position_m=(0.006, 0, 0.1), stamp_s=-0.01)),
    ]
    for err, kw in bad:
        with pytest.raises(err):
            sim.set_collider_pose(**kw)
    assert vars(sim.control.colliders.tracks[0])["p1"].tolist() == track["p1"].tolist()
    sim.step()
    np.testing.assert_array_equal(sim.particles()["position"], x_before)
    assert sim.colliders()[0].refused == 6  # the unknown name belongs to no collider


def test_collider_scene_errors_name_the_field():
    base = dict(voxel_size_m=D, fluid_enabled=False)
    objs = [box("block", "ice", (0.02, 0.02, 0.02), (0.0, 0.0, 0.01), 260.0)]
    with pytest.raises(SceneError, match=r"colliders\.0\.friction"):
        Simulation(scene(objs, colliders=[collider("c", (0.02, 0.02, 0.02), (0, 0, 0.1), friction=-1)], **base))
    with pytest.raises(SceneError, match=r"colliders\.0\.shape"):
        Simulation(scene(objs, colliders=[{"name": "c", "shape": {"type": "torus"}}], **base))
    with pytest.raises((SceneError, ValueError), match=r"colliders\.0 \(c\): overlaps objects\.0 \(block\)"):
        Simulation(scene(objs, colliders=[collider("c", (0.02, 0.02, 0.02), (0, 0, 0.01))], **base), device=DEVICE)
    with pytest.raises(SceneError, match="unique"):
        Simulation(scene(objs, colliders=[collider("block", (0.02, 0.02, 0.02), (0, 0, 0.1))], **base))


def test_hot_wire_cuts_a_block_in_two():
    # a 500 K wire (a capsule along y, one voxel thick) lowered at 1 cm/s through a pinned block at
    # -10 degC melts its way down: the block falls apart into two bodies, water between them (the
    # fluid is off, so the meltwater stays where it melted). At one voxel the kerf is three voxels
    # wide: the wire passes through the middle column and conducts to its face neighbours beside.
    q_y = (math.sin(math.pi / 4), 0.0, 0.0, math.cos(math.pi / 4))  # capsule axis z -> y
    s = scene([box("block", "ice", (0.05, 0.03, 0.03), (0.005, 0.005, 0.015), 263.15, pinned=True)],
              colliders=[{"name": "wire", "shape": {"type": "capsule", "radius_m": 0.004, "height_m": 0.04},
                          "pose": {"position_m": [0.005, 0.005, 0.045], "orientation_xyzw": list(q_y)},
                          "thermal": {"mode": "fixed", "temperature_k": 500.0}}],
              voxel_size_m=D, time_step_s=0.02, fluid_enabled=False, gravity_m_s2=[0, 0, 0], ambient=NO_AIR,
              thermal_time_scale=100.0)
    sim = Simulation(s, device=DEVICE)
    assert sim.model.collider_counts == [5] and sim.last_stats.n_bodies == 1
    e0 = sim.last_stats.total_energy_j
    drive(sim, lambda t: {"wire": (0.005, 0.005, 0.045 - 0.01 * t)}, 10.0, 6.0)  # 1 cm/s down to -1.5 cm
    st = sim.last_stats
    p = sim.particles()
    melted = p["phase"] == 1
    assert st.n_bodies == 2, st.n_bodies
    # what melted is the wire's path: the middle column (x = 5 mm) and the columns beside it
    assert np.all(np.abs(p["position"][melted][:, 0] - 0.005) < 0.011)
    assert np.sum(np.abs(p["position"][melted][:, 0] - 0.005) < 1e-4) == 9  # the whole 3 x 3 column
    sides = sorted(b.center_of_mass_m[0] for b in sim.bodies())
    assert sides[0] < 0.005 < sides[1]
    assert st.total_energy_j - e0 == pytest.approx(st.energy_in_fixed_j, rel=1e-9)


def test_compose_puts_a_pose_given_in_a_parent_frame_into_the_world():
    # what the node does with TF for a collider whose parent_frame is not the simulation's
    from ice_melt_sim.solver.transforms import compose

    r = (0.0, 0.0, math.sin(math.pi / 4), math.cos(math.pi / 4))  # parent turned 90 deg about z
    p, q = compose((1.0, 2.0, 3.0), r, (0.1, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))
    np.testing.assert_allclose(p, [1.0, 2.1, 3.0], atol=1e-12)  # its x axis is the world's y
    np.testing.assert_allclose(q, r, atol=1e-12)


def test_cli_drives_the_gripper_demo_headless(tmp_path, capsys):
    from ice_melt_sim.cli import main

    out = tmp_path / "o"
    rc = main(["run", "gripper_lift", "--drive", "gripper", "--duration", "0.1", "--device", DEVICE,
               "--set", "fluid_enabled=false", "--out", str(out), "--no-progress"])
    assert rc == 0 and (out / "stats.csv").is_file()
    # a scene without two colliders cannot be driven by it: a clear error, not a crash
    rc = main(["run", "icicle", "--drive", "gripper", "--duration", "0.1", "--device", DEVICE,
               "--set", "voxel_size_m=0.01", "--out", str(out), "--no-progress"])
    assert rc == 2 and "needs two colliders" in capsys.readouterr().err


def test_a_collider_displaces_water_and_the_water_pushes_it_up():
    # a probe held under water: it takes the place of the water it starts in, and the wrench has
    # the water's force in it: upward, the buoyancy rho g V. Measured 2026-12-18 (a 4 x 4 x 2 voxel
    # body, Tait, walls extrapolated: the default): 1.08 rho g V, a mean of 50 steps from 0.3 s
    # whose readings range over -0.3 ... 2.0 of it (the water is still settling). With the
    # mirrored walls Tait had before: 1.47 (their excess on small bodies, which made a floating
    # block ride high and roll). 20 %: the settling noise of the mean; it catches that excess,
    # and a missing, doubled or wrongly signed water force.
    s = scene([{"name": "tank", "material": "rigid", "temperature_k": 273.15,
                "shape": {"type": "open_box", "size_m": [0.12, 0.12, 0.11], "wall_thickness_m": 0.01},
                "pose": {"position_m": [0.005, 0.005, 0.055]}},
               box("water", "water", (0.10, 0.10, 0.08), (0.005, 0.005, 0.05), 280.0)],
              colliders=[collider("probe", (0.04, 0.04, 0.02), (0.005, 0.005, 0.04))],
              voxel_size_m=D, time_step_s=0.01, ambient=NO_AIR)
    sim = Simulation(s, device=DEVICE)
    n = sim.model.collider_counts[0]
    assert n == 32 and sim.model.object_counts[1] == 800 - 32
    buoyancy = 1000.0 * G * n * D**3
    sim.step(30)
    fz, fxy = [], []
    for _ in range(50):
        sim.step()
        f = sim.colliders()[0].force_n
        fz.append(f[2])
        fxy.append(np.hypot(f[0], f[1]))
    ratio = np.mean(fz) / buoyancy
    assert ratio == pytest.approx(1.0, abs=0.2), ratio
    assert np.mean(fxy) < 0.2 * np.mean(fz)


def test_teleport_places_a_collider_at_rest_without_the_jump_check():
    s = scene([box("block", "ice", (0.02, 0.02, 0.02), (0.5, 0.5, 0.01), 260.0, pinned=True)],
              colliders=[collider("tool", (0.02, 0.02, 0.02), (0.0, 0.0, 0.1), max_jump_m=0.01)],
              voxel_size_m=D, time_step_s=0.01, fluid_enabled=False, gravity_m_s2=[0, 0, 0], ambient=NO_AIR)
    sim = Simulation(s, device=DEVICE)
    with pytest.raises(ColliderCommandError, match="max_jump_m"):
        sim.set_collider_pose("tool", (0.3, 0.0, 0.1))  # 0.3 m in a step: refused as a command
    k0 = sim.model.collider_first
    x0 = sim.particles()["position"][k0:].copy()
    q = (0.0, 0.0, math.sin(0.25), math.cos(0.25))  # and turned by 0.5 rad about z
    sim.teleport_collider("tool", (0.3, 0.0, 0.1), q)
    p = sim.particles()
    np.testing.assert_array_equal(p["velocity"][k0:], 0.0)  # at rest, not flung by the jump
    c, s_ = math.cos(0.5), math.sin(0.5)
    r0 = x0 - np.array([0.0, 0.0, 0.1])
    expect = np.array([0.3, 0.0, 0.1]) + r0 @ np.array([[c, s_, 0], [-s_, c, 0], [0, 0, 1]])
    np.testing.assert_allclose(p["position"][k0:], expect, atol=1e-6)
    sim.step()
    assert sim.colliders()[0].position_m == pytest.approx([0.3, 0.0, 0.1])
    np.testing.assert_allclose(sim.particles()["position"][k0:], expect, atol=1e-6)  # it stays
    sim.set_collider_pose("tool", (0.305, 0.0, 0.1), stamp_s=sim.time_s)  # and is driven from there
    with pytest.raises(ColliderCommandError):
        sim.teleport_collider("tool", (math.nan, 0, 0))
    with pytest.raises(ColliderCommandError):
        sim.teleport_collider("nope", (0, 0, 0))


def test_paddle_pushing_water_feels_minus_the_waters_change_of_momentum():
    # zero gravity, a free block of water, nothing else within reach: every force on the water is
    # pairwise (SPH pressure, viscosity, Eq. 4) or the paddle's, so the water's change of momentum is
    # minus the impulse the paddle's wrench reports (measured: equal to 1e-6 relative)
    s = scene([box("water", "water", (0.06, 0.06, 0.06), (0.005, 0.005, 0.005), 280.0)],
              colliders=[collider("paddle", (0.01, 0.06, 0.06), (-0.035, 0.005, 0.005))],
              voxel_size_m=D, time_step_s=0.01, gravity_m_s2=[0, 0, 0], ambient=NO_AIR)
    sim = Simulation(s, device=DEVICE)

    def water_momentum():
        p = sim.particles()
        w = p["phase"] == 1
        return (p["mass_kg"][w, None] * p["velocity"][w].astype(np.float64)).sum(axis=0)

    p0 = water_momentum()
    x0 = sim.colliders()[0].position_m[0]
    rec = drive(sim, lambda t: {"paddle": (x0 + 0.1 * (t + 0.02), 0.005, 0.005)}, 50.0, 0.3)
    impulse = sum(c[0].force_n for _, c, _ in rec) * sim.scene.time_step_s
    dp = water_momentum() - p0
    assert dp[0] > 0.01  # it was pushed (0.22 kg at ~0.1 m/s)
    np.testing.assert_allclose(impulse, -dp, rtol=1e-4, atol=1e-4 * abs(dp[0]))

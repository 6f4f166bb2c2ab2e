"""solver.contact_limit: when_near and solver.coupling_relaxation (with solver.adaptive_cfl; both in
--fast). The contact springs' limit bounds a step only where a free body can touch something within
it (contact.contact_threat, on the device in the plan's speeds graph); elsewhere a free body in
water is bounded by body_coupling, half the artificial viscosity's 1 / rate. The water's force on a
body's particles is relaxed over substeps (rigid_bodies.relaxed_water_force), which damps the
substep-to-substep oscillation of a light body against the water.

Scenes: scenes.released_cube (a 4 cm ice cube, d = 1 cm, in a tank of water 10 cm deep; afloat its
centre sits at 0.093 m) and a cube dropped onto the floor of a tank of shallow water."""

import numpy as np
import pytest

from ice_melt_sim.solver import Simulation
from scenes import box, released_cube, scene

D = 0.01
DFSPH = {"pressure_model": "dfsph", "adaptive_cfl": True}


def cube_z(sim):
    p = sim.particles()
    return p["position"][p["phase"] == 0][:, 2]


def run(sim, steps, record):
    """Step, recording after each step: substeps, whether the plan held the contact limit and
    the body coupling's, the cube's lowest particle z and its body's speed."""
    for _ in range(steps):
        sim.step()
        b = sim.bodies()
        record.append((sim.substeps, "contact" in sim.plan_limits_s, "body_coupling" in sim.plan_limits_s,
                       float(cube_z(sim).min()), float(np.linalg.norm(b[0].linear_velocity_m_s)) if b else 0.0))
    return record


def test_a_floating_cube_clear_of_everything_steps_without_the_contact_limit_and_floats_as_before(device):
    # Released at its floating height, clear of the floor (6 voxels) and walls (4): no step can
    # bring it into contact, so every plan drops the springs' limit (1.5 ms: 12 substeps of 1/60 s)
    # for the body coupling's (3.1 ms at 1 cm) and takes fewer substeps. It floats where the
    # contact-limited run floats it, to 0.1 d (a tenth of a voxel: the two runs' substeps differ,
    # so their water's noise does too), and stays as calm (the body's speed at most 1 cm/s after
    # 1 s: buoyancy's bobbing has died down)
    runs = {}
    for mode in ("always", "when_near"):
        sim = Simulation(released_cube(0.093, solver={**DFSPH, "contact_limit": mode, "coupling_relaxation": 0.5}),
                         device=device)
        runs[mode] = (sim, run(sim, 90, []))
    (a, ra), (w, rw) = runs["always"], runs["when_near"]
    assert all(c for _, c, _, _, _ in ra)
    assert not any(c for _, c, _, _, _ in rw) and all(bc for _, _, bc, _, _ in rw)
    assert max(n for n, *_ in rw) < min(n for n, *_ in ra), ([n for n, *_ in rw], [n for n, *_ in ra])
    za, zw = cube_z(a).mean(), cube_z(w).mean()
    assert abs(za - zw) < 0.1 * D, (za, zw)
    assert max(v for *_, v in rw[60:]) < 0.01, [round(v, 4) for *_, v in rw]


def dropped_cube(mode):
    """A 4 cm ice cube (free, -10 degC) released with its bottom 3 cm above a rigid pedestal 6 cm
    square whose top (z = 0.06 m) stands 4 cm out of a tank's 2 cm of water: it falls through the
    air and lands on the pedestal, dry."""
    tank = {"name": "tank", "material": "rigid", "temperature_k": 293.15, "thermal": {"mode": "insulated"},
            "shape": {"type": "open_box", "size_m": [0.14, 0.14, 0.14], "wall_thickness_m": 0.01},
            "pose": {"position_m": [0, 0, 0.07]}}
    pedestal = box("pedestal", "rigid", (0.06, 0.06, 0.05), (0, 0, 0.035), 293.15, thermal={"mode": "insulated"})
    ice = box("cube", "ice", (0.04, 0.04, 0.04), (0, 0, 0.11), 263.15)
    water = box("water", "water", (0.12, 0.12, 0.02), (0, 0, 0.02), 293.15)
    return scene([tank, pedestal, ice, water], voxel_size_m=D, time_step_s=1 / 60,
                 ambient={"heat_transfer_coefficient_w_m2k": 0.0},
                 solver={**DFSPH, "contact_limit": mode, "coupling_relaxation": 0.5})


def test_a_falling_cube_gets_the_contact_limit_back_before_it_lands(device):
    # The cube falls 3 cm (0.08 s: ~5 steps) onto the pedestal (a particle touches its top layer,
    # at z = 0.055 m, below z = 0.065 m). While it falls clear, the plan drops the springs' limit;
    # from the step before it can touch (its gap closing within 2.5 steps at its speed, plus what
    # gravity adds) the limit is back, so every step that ends in contact, and the one before it,
    # was planned with it. It bounces (the springs' damping) and then rests where the
    # contact-limited run rests it, on the springs' sag (2 % of a voxel here: within 0.02 d)
    rec = {}
    for mode in ("always", "when_near"):
        rec[mode] = run(Simulation(dropped_cube(mode), device=device), 30, [])
    ra, rw = rec["always"], rec["when_near"]
    touching = [k for k, (_, _, _, zmin, _) in enumerate(rw) if zmin < 0.065]
    assert touching, [round(z, 4) for *_, z, _ in rw]
    first = touching[0]
    assert first >= 3  # it fell for a while first
    assert not all(c for _, c, _, _, _ in rw[:first - 1]), rw[:first]  # some of the fall without the limit
    # (between bounces, at the top of one, a step may go without: it cannot touch within it)
    assert all(rw[k][1] and rw[k - 1][1] for k in touching), [(c, round(z, 4)) for _, c, _, z, _ in rw]
    assert rw[-1][3] == pytest.approx(ra[-1][3], abs=0.02 * D), (rw[-1], ra[-1])
    assert rw[-1][4] < 0.01 and ra[-1][4] < 0.01


def test_the_relaxed_coupling_damps_the_cube_s_oscillation_and_keeps_its_buoyancy(device):
    # A cube released a voxel below its floating height, at the static plan's substeps either way
    # (24: the contact springs' limit). As given, the water's force on it swings from one substep
    # to the next: the body's velocity carries a substep-to-substep (period-two) part of ~1 cm/s
    # rms in every direction, the explicit coupling of a light body with the water it displaces
    # (CPU, 2026-12-25: 0.83-0.99 cm/s over the last 20 steps). Relaxed by half, that part falls
    # below a tenth (0.015-0.044 cm/s) and the cube's sideways drift with it; the steady force is
    # the same, so it floats at the same height (0.1 d; 0.02 d apart then)
    zigzag, drift, z = {}, {}, {}
    for relax in (1.0, 0.5):
        sim = Simulation(released_cube(0.083, solver={"pressure_model": "dfsph", "coupling_relaxation": relax}),
                         device=device)
        vel = []
        orig = sim._substep

        def substep(heat_dt, _orig=orig, _sim=sim, _vel=vel):
            _orig(heat_dt)
            _vel.append(_sim.solver.rigid.vel.numpy()[0].copy())
        sim._substep = substep
        sim.graph = False
        sim.step(60)
        v = np.array(vel[-sim.substeps * 20:])  # the last 20 steps, substep by substep
        alt = v[1:-1] - 0.5 * (v[2:] + v[:-2])  # the period-two part
        zigzag[relax] = np.sqrt((alt**2).mean(axis=0))
        drift[relax] = float(np.sqrt((v[:, :2] ** 2).mean()))
        z[relax] = cube_z(sim).mean()
    assert np.all(zigzag[1.0] > 0.003), zigzag
    assert np.all(zigzag[0.5] < 0.1 * zigzag[1.0]), zigzag
    assert drift[0.5] < 0.5 * drift[1.0], drift
    assert abs(z[1.0] - z[0.5]) < 0.1 * D, z


def two_cubes(b_material="ice", domain=None):
    """Two 2 cm cubes (d = 1 cm) side by side along x, 3 d apart face to face (centres +-2.5 cm),
    in air, no floor: the contact threat's cases."""
    a = box("a", "ice", (0.02, 0.02, 0.02), (-0.025, 0, 0.05), 263.15)
    b = box("b", b_material, (0.02, 0.02, 0.02), (0.025, 0, 0.05), 263.15)
    kw = {"domain": domain} if domain else {}
    return scene([a, b], voxel_size_m=D, time_step_s=1 / 60, ambient={"heat_transfer_coefficient_w_m2k": 0.0},
                 solver={**DFSPH, "contact_limit": "when_near"}, **kw)


def threat(sim, v_a):
    """contact.contact_threat at the scene's start with cube a's particles (x < 0) moving at v_a
    [m/s]: 1.0 where a contact can begin within the step, 0.0 where none can."""
    import warp as wp

    from ice_melt_sim.solver import contact

    st = sim.state
    v = st.v.numpy()
    v[: st.n][st.x.numpy()[: st.n, 0] < 0] = v_a
    st.v.assign(v)
    speeds = wp.zeros(4, dtype=float, device=sim.device)
    speeds.assign(np.array([np.linalg.norm(v_a), 0.0, 0.0, 0.0]))  # (the fastest speed, as the plan's pass before)
    sim.solver.build_grid(st.x, st.n)
    dt = sim.scene.time_step_s
    contact.eval_contact_threat(sim.model, st, sim.solver.grid, sim.solver.rigid, dt, 1.25 * dt, speeds, 0, 3)
    return float(speeds.numpy()[3])


@pytest.mark.parametrize("b_material", ["ice", "rigid"])
def test_the_contact_threat_is_the_gap_closing_within_two_and_a_half_steps(b_material, device):
    # Facing particles 3 d = 3 cm apart (gap: 4 cm between centres less one diameter). Within 2.5
    # steps (41.7 ms) at speed v, plus gravity's fall over 1.25 steps for each (2 x 2.1 mm): at rest
    # 4.3 mm, far short; at 0.5 m/s 25.1 mm, short; at 0.7 m/s 33.5 mm, past. Against another
    # body's ice and against a rigid object alike
    sim = Simulation(two_cubes(b_material), device=device)
    assert sim.solver.rigid.count == (2 if b_material == "ice" else 1)
    assert threat(sim, (0.0, 0.0, 0.0)) == 0.0
    assert threat(sim, (0.5, 0.0, 0.0)) == 0.0
    assert threat(sim, (0.7, 0.0, 0.0)) == 1.0
    # speeds, not directions: moving away at 0.7 m/s counts too (conservative; a body's direction
    # can turn within the step)
    assert threat(sim, (-0.7, 0.0, 0.0)) == 1.0


def test_the_contact_threat_counts_the_domain_s_faces(device):
    # Cube a's outer particles 1.5 cm from the domain's -x face (x = -0.045 m), whose contact
    # begins half a diameter out (contact.wall_contact): a gap of 1 cm. At rest 2.1 mm of fall,
    # short; at 0.3 m/s toward it 12.5 + 2.1 mm, past
    # (in the scene's own domain, its faces a margin away, the same speed threatens nothing: cube
    # b's gap of 3 cm closes by 12.5 + 4.3 mm)
    assert threat(Simulation(two_cubes(), device=device), (-0.3, 0.0, 0.0)) == 0.0
    sim = Simulation(two_cubes(domain={"min_m": [-0.045, -0.1, -0.1], "max_m": [0.1, 0.1, 0.2]}), device=device)
    assert threat(sim, (0.0, 0.0, 0.0)) == 0.0
    assert threat(sim, (-0.3, 0.0, 0.0)) == 1.0

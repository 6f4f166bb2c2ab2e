"""How contact springs scale with a body (contact.py, ``contact.stiffness_scaling``).

Against the analytic spring-dashpot: a body of mass M on springs of total stiffness K and damping
C, landing at v, compresses them to the peak of M x'' = M g - max(K x + C x', 0) (the dashpot never
pulls) and rests at M g / K. With ``body`` (an option) a body's n contacts share N k, so K / M =
k / m and C / M = 2 zeta sqrt(k / m) whatever its size: every body sags ``sag_fraction`` (0.5 %) of
a voxel and takes an impact as one particle does. With ``particle`` (the default, the paper's DEM)
every pair has k, so a block N voxels tall on its N^2 face contacts has K / M = k / (N m): it sags
0.5 % N of a voxel and rings sqrt(N) slower, with a damping ratio sqrt(N) smaller, than the single
particle the substep limit is set for.
"""

import math

import numpy as np
import pytest

from conftest import DEVICE
from ice_melt_sim.solver import Simulation
from scenes import box, scene

D = 0.01
G = 9.81
ZETA = 0.3  # contact.damping_ratio's default
SAG = 0.005  # contact.sag_fraction's default


def peak_compression(v0: float, w2: float, zeta: float) -> float:
    """Peak of x for x'' = g - max(w2 x + 2 zeta sqrt(w2) x', 0), x(0) = 0, x'(0) = v0 [m]
    (semi-implicit Euler at 1e-7 s: converged to 1e-5 relative)."""
    c = 2.0 * zeta * math.sqrt(w2)
    x, v, dt = 0.0, v0, 1.0e-7
    while v > 0.0:
        v += (G - max(w2 * x + c * v, 0.0)) * dt
        x += v * dt
    return x


def drop(n: int, scaling: str, fall_m: float = 0.05, steps: int = 400, **contact):
    """A cube n voxels across dropped fall_m onto a floor in 1 ms steps (so the impact's peak is
    sampled to a few %). Returns (fall height, lowest penetration per step [d], the sim)."""
    s = scene([box("floor", "rigid", (n * D + 0.1, n * D + 0.1, 0.02), (0, 0, -0.01), 273.15),
               box("b", "ice", (n * D,) * 3, (0, 0, n * D / 2 + fall_m), 260.0)],
              voxel_size_m=D, time_step_s=0.001, fluid_enabled=False,
              ambient={"heat_transfer_coefficient_w_m2k": 0.0}, contact={"stiffness_scaling": scaling, **contact})
    sim = Simulation(s, device=DEVICE)
    p = sim.particles()
    ice = p["phase"] == 0
    contact_z = p["position"][p["phase"] == 2][:, 2].max() + D  # an ice particle touches the floor below it
    h = p["position"][ice][:, 2].min() - contact_z
    pen = []
    for _ in range(steps):
        sim.step()
        pen.append((contact_z - sim.particles()["position"][ice][:, 2].min()) / D)
    return h, np.array(pen), sim


@pytest.mark.parametrize("n, sag", [(1, SAG), (3, SAG), (6, SAG), (1, 0.02), (6, 0.02), (1, 0.08), (6, 0.08)])
def test_every_body_rests_with_one_particles_sag_and_takes_an_impact_as_one(n, sag):
    h, pen, sim = drop(n, "body", sag_fraction=sag)
    (b,) = sim.bodies()
    # at rest after 0.4 s with one particle's sag whatever the size (the floor's half-open face
    # cells give each bottom particle exactly one contact); to 5 % of the sag
    assert pen[-1] == pytest.approx(sag, rel=0.05), pen[-1]
    assert np.linalg.norm(b.linear_velocity_m_s) < 1e-3
    # the impact: one spring-dashpot of one particle's k / m and zeta (measured at a 2 % sag
    # 0.2995 d for 1, 3 and 6 voxels against 0.3126: the peak falls between 1 ms samples and the
    # substep, 1/20 of the contact period, rounds it); 6 %, and never deeper than the analytic peak.
    # (An 8 % sag, twice the contact limit of 2 %, for the README's trade: 0.651 d analytic.)
    x = peak_compression(math.sqrt(2 * G * h), G / (sag * D), ZETA) / D
    assert pen.max() == pytest.approx(x, rel=0.06), (pen.max(), x)
    assert pen.max() <= x


@pytest.mark.parametrize("n", [1, 3, 6])
def test_per_particle_springs_make_a_larger_body_softer(n):
    # the default (the paper's DEM): K / M = k / (n m), zeta / sqrt(n) (measured 0.146,
    # 0.310, 0.480 d against 0.153, 0.314, 0.483); the larger the body, the deeper it goes
    h, pen, _ = drop(n, "particle", steps=150)
    x = peak_compression(math.sqrt(2 * G * h), G / (SAG * n * D), ZETA / math.sqrt(n)) / D
    assert pen.max() == pytest.approx(x, rel=0.06), (pen.max(), x)


def test_a_fourfold_sag_doubles_the_contact_substep_limit():
    def limit(**contact):
        s = scene([box("floor", "rigid", (0.1, 0.1, 0.02), (0, 0, -0.01), 273.15),
                   box("b", "ice", (0.02,) * 3, (0, 0, 0.02), 260.0)],
                  voxel_size_m=D, time_step_s=0.01, fluid_enabled=False, contact=contact)
        return Simulation(s, device=DEVICE).model.substep_limits_s["contact"]
    # a 2 % sag against 0.5 %: a quarter of the stiffness, twice the period 2 pi sqrt(m / k); the
    # limit is one particle's, which with body scaling is every body's
    assert limit(sag_fraction=0.02) / limit() == pytest.approx(2.0, rel=1e-9)
    assert limit() == pytest.approx(limit(stiffness_scaling="particle"), rel=1e-12)
    # a stiffness given in N/m is the stiffness of one pair, whatever the sag
    assert limit(stiffness_n_m=500.0) == pytest.approx(limit(stiffness_n_m=500.0, sag_fraction=0.02))


@pytest.mark.parametrize("base_pinned", [False, True])
def test_a_body_resting_on_another_shares_the_lower_scale(base_pinned):
    # A 2 x 2 x 2 block on a 4 x 4 x 2 base: the pair between two bodies takes the smaller of their
    # N / n (antisymmetric force, neither body's springs above N k): the top's 4 contacts get the
    # base's 32 / (16 + 4) = 1.6, not its own 8 / 4 = 2, so it sags 2 / 1.6 of a lone body's sag
    # (0.5 %): 0.625 % of d. The base carries its own 32 particles' weight and the top's 8 on its 16
    # floor contacts at 1.6: 40 / (16 x 1.6) x 0.5 % = 0.78 % of d. Softer than a lone body, never
    # stiffer; to 5 %. A pinned base does not move, so against it the top keeps its own 2: 0.5 %.
    s = scene([box("floor", "rigid", (0.2, 0.2, 0.02), (0, 0, -0.01), 273.15),
               box("base", "ice", (0.04, 0.04, 0.02), (0, 0, 0.01), 260.0, pinned=base_pinned),
               box("top", "ice", (0.02, 0.02, 0.02), (0, 0, 0.03), 260.0)],
              voxel_size_m=D, time_step_s=0.01, fluid_enabled=False, ambient={"heat_transfer_coefficient_w_m2k": 0.0},
              contact={"stiffness_scaling": "body"})
    sim = Simulation(s, device=DEVICE)
    sim.step(60)
    p = sim.particles()
    nfl, nb = sim.model.object_counts[0], sim.model.object_counts[1]
    zf, zb, zt = (p["position"][sl][:, 2] for sl in (slice(0, nfl), slice(nfl, nfl + nb), slice(nfl + nb, None)))
    base_sag = (zf.max() + D - zb.min()) / D
    top_sag = (zb.max() + D - zt.min()) / D
    if base_pinned:
        assert top_sag == pytest.approx(SAG, rel=0.05), top_sag
        assert base_sag == pytest.approx(0.0, abs=1e-6), base_sag  # placed touching, held there
        return
    assert top_sag == pytest.approx(2 / 1.6 * SAG, rel=0.05), top_sag
    assert base_sag == pytest.approx(40 / (16 * 1.6) * SAG, rel=0.05), base_sag


@pytest.mark.parametrize("scaling", ["body", "particle"])
@pytest.mark.parametrize("depth", [3, 6])
def test_a_finger_presses_with_its_contact_area_whatever_the_body(depth, scaling):
    # Contacts with colliders keep one spring per pair: a finger pressed 0.1 d into a 4 x 4 voxel
    # face pushes back with 16 k x 0.1 d (k = m g / (0.005 d): 2.88 N) whether the block behind the
    # face is 3 or 6 voxels deep, with or without body scaling, as the force sensor of a real finger
    # on a rigid block reads the finger's squeeze, not the block's size. Pinned block, no gravity;
    # the force is static, so 0.5 % (the float32 positions of a 0.1 d overlap).
    from test_colliders import collider, drive
    s = scene([box("block", "ice", (depth * D, 0.04, 0.04), (0, 0, 0), 260.0, pinned=True)],
              colliders=[collider("finger", (0.02, 0.04, 0.04), (depth * D / 2 + 0.02, 0, 0))],
              voxel_size_m=D, time_step_s=0.01, fluid_enabled=False, gravity_m_s2=[0, 0, 0],
              ambient={"heat_transfer_coefficient_w_m2k": 0.0}, contact={"stiffness_scaling": scaling})
    sim = Simulation(s, device=DEVICE)
    x0 = sim.colliders()[0].position_m[0]
    gap = 0.01  # between the block's face and the finger's (particle centres one voxel + this apart)
    drive(sim, lambda t: {"finger": (x0 - gap - 0.1 * D, 0, 0)}, 20.0, 0.5)
    m = 917.0 * D**3
    assert sim.colliders()[0].force_n[0] == pytest.approx(16 * m * G / (0.005 * D) * 0.1 * D, rel=0.005)

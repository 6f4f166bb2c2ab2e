"""The area of ice in the air (solver/exposed_area.py): the surface-fit rule against a sphere's and a
cube's true areas, in a rotating body's own frame, and Newton cooling of a sphere against the
lumped solution; the paper's face-count rule is kept and keeps its staircase."""

import math

import numpy as np
import pytest

from conftest import DEVICE
from ice_melt_sim.solver import Simulation
from scenes import scene

D = 0.01  # voxel size [m]


def ice_scene(shape, rule="surface_fit", T0=260.0, Ta=260.0, hc=10.0, k=2.22, pose=None, **kw):
    obj = {"name": "ice", "material": "ice", "temperature_k": T0, "shape": shape, "pinned": kw.pop("pinned", True)}
    if pose:
        obj["pose"] = pose
    kw = {"time_step_s": 0.01, **kw}
    return scene([obj], voxel_size_m=D, fluid_enabled=False, gravity_m_s2=[0, 0, 0],
                 ambient={"temperature_k": Ta, "heat_transfer_coefficient_w_m2k": hc},
                 materials={"ice": {"conductivity_w_mk": k}}, solver={"exposed_area": rule}, **kw)


def air_area(sim) -> float:
    """Total dA of the ice [m^2] as the last substep used it."""
    sim.step()
    n = sim.state.n
    ice = sim.state.phase.numpy()[:n] == 0
    if sim.scene.solver.exposed_area == "surface_fit":
        return float(sim.solver.area_air.numpy()[:n][ice].sum())
    return float((np.maximum(6 - sim.solver.n_touch.numpy()[:n][ice], 0) * D * D).sum())


@pytest.mark.parametrize("r_vox", [4, 8])
def test_sphere_area_is_the_true_area(r_vox):
    r = r_vox * D
    fit = air_area(Simulation(ice_scene({"type": "sphere", "radius_m": r}), device=DEVICE))
    count = air_area(Simulation(ice_scene({"type": "sphere", "radius_m": r}, rule="face_count"), device=DEVICE))
    true = 4 * math.pi * r * r
    # issue 11's bar is 5 %; measured 1.010 at 4 d and 1.017 at 8 d (the fit's residual on terraces)
    assert fit == pytest.approx(true, rel=0.05)
    assert count / true > 1.4  # the staircase the paper's rule counts: x1.5 on a sphere


def test_box_area_is_exact_with_either_rule():
    size = (0.10, 0.06, 0.04)
    true = 2 * (size[0] * size[1] + size[1] * size[2] + size[0] * size[2])
    for rule in ("surface_fit", "face_count"):
        a = air_area(Simulation(ice_scene({"type": "box", "size_m": list(size)}, rule=rule), device=DEVICE))
        # a flat side's faces of one direction are coplanar: slope 0, edges and corners included
        assert a == pytest.approx(true, rel=1e-5), rule


@pytest.mark.parametrize("angle_deg", [30, 45])
def test_a_slanted_cube_on_the_lattice_keeps_its_true_area(angle_deg):
    # a 16-voxel cube turned about z is voxelised as a staircase on its two slanted pairs of sides
    a = math.radians(angle_deg)
    q = [0.0, 0.0, math.sin(a / 2), math.cos(a / 2)]
    shape = {"type": "box", "size_m": [0.16, 0.16, 0.16]}
    fit = air_area(Simulation(ice_scene(shape, pose={"orientation_xyzw": q}), device=DEVICE))
    count = air_area(Simulation(ice_scene(shape, rule="face_count", pose={"orientation_xyzw": q}), device=DEVICE))
    true = 6 * 0.16**2
    # the paper's rule counts a side of normal n as |n|_1 = cos a + sin a times its area (measured
    # 1.250 and 1.260 against 1.244 and 1.276 for four of six sides so slanted)
    assert count / true == pytest.approx((2 + 4 * (math.cos(a) + math.sin(a))) / 6, rel=0.03)
    assert fit == pytest.approx(true, rel=0.03)  # measured 1.012 and 1.010


def test_area_is_measured_in_the_body_frame_as_it_turns():
    # a free sphere-ish body spinning in zero gravity: its lattice turns with it, its area does not
    shape = {"type": "sphere", "radius_m": 0.05}
    sim = Simulation(ice_scene(shape, pinned=False), device=DEVICE)
    a0 = air_area(sim)
    # give it a spin: 3 rad/s about a tilted axis, 0.5 s: about 86 degrees
    sc = sim.scene.model_dump(mode="json")
    sc["objects"][0]["angular_velocity_rad_s"] = [1.5, 0.0, 2.6]
    spun = Simulation(sc, device=DEVICE)
    spun.run(0.5)
    q = spun.bodies()[0].orientation_xyzw
    assert abs(q[3]) < math.cos(math.radians(30))  # it turned more than 60 degrees
    assert air_area(spun) == pytest.approx(a0, rel=1e-4)  # the same faces, weighted the same


def test_newton_cooling_of_a_sphere_matches_the_lumped_solution():
    T0, Ta, hc, k = 233.15, 263.15, 50.0, 100.0
    r = 0.04
    sim = Simulation(ice_scene({"type": "sphere", "radius_m": r}, T0=T0, Ta=Ta, hc=hc, k=k, thermal_time_scale=100.0,
                               time_step_s=0.1), device=DEVICE)
    mi = sim.scene.materials.ice
    mass = float(sim.model.mass.numpy()[:sim.state.n].sum())
    # k raised so the sphere is a lumped capacitance: Bi = h r / (3 k) = 0.007
    tau = mass * mi.specific_heat_j_kgk / (hc * 4 * math.pi * r * r)  # with the true area
    e0 = sim.last_stats.total_energy_j
    errs = []
    while sim.time_s * sim.scene.thermal_time_scale < 1.2 * tau:
        sim.run(1.0)
        t = sim.time_s * sim.scene.thermal_time_scale
        T = sim.particles()["temperature_k"].mean()
        errs.append(abs(T - (Ta + (T0 - Ta) * math.exp(-t / tau))) / (Ta - T0))
    # 5 % (issue 11): the area's residual (1 % at 4 d), the voxelised mass against the sphere's
    # (taken from the particles, so none), explicit Euler (< 0.2 %) and Bi / 3; measured 0.6 %
    assert max(errs) < 0.05, errs
    st = sim.last_stats
    assert st.total_energy_j - e0 == pytest.approx(st.energy_in_air_j, rel=1e-9)  # the books stay exact

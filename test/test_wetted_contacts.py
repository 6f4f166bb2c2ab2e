"""The water's pressure in the contacts it reaches (solver/wetted_contacts.py; issue 11, item 2: a
slab lying flat on a submerged floor floats up).

A 6 x 6 x 2 voxel ice slab lies on the floor of a tank of water 6 voxels deep: no water particle
fits under it, so without the film its underside feels nothing and the water on top holds it
down. With the film (the default) the face on the floor feels the water's pressure at its depth,
read from the height of the water at the contact's edge, and the slab rises to float. The same
film must not lift what hydrostatics keeps down: a 4-voxel cube in a puddle 2 voxels deep
(buoyancy 0.5 of its weight even with water under all of it) stays on the floor.
"""

import numpy as np
import pytest

from ice_melt_sim.solver import Simulation
from scenes import box, scene

D = 0.01
RHO_ICE = 917.0  # materials.ice.density_kg_m3's default [kg/m^3]


def tank_with(ice, water_depth_voxels, wetted=True, **solver):
    """A 12 x 12 voxel open tank (10 x 10 inside), the ice listed first so that it keeps its voxels
    where the water box overlaps it, the water 10 x 10 x depth voxels from the floor (z = 0), Eq. 4
    off (pressure alone), the air off."""
    tank = {"name": "tank", "material": "rigid", "temperature_k": 273.15,
            "shape": {"type": "open_box", "size_m": [0.12, 0.12, 0.12], "wall_thickness_m": D},
            "pose": {"position_m": [0, 0, 0.05]}}
    water = box("water", "water", (0.10, 0.10, water_depth_voxels * D), (0, 0, water_depth_voxels * D / 2), 273.15)
    return scene([tank, ice, water], voxel_size_m=D, time_step_s=0.02, contact={"wetted_contacts": wetted},
                 ambient={"heat_transfer_coefficient_w_m2k": 0.0},
                 materials={"water": {"interfacial_k_water_n_m": 0.0, "interfacial_k_ice_n_m": 0.0}},
                 solver=solver)


def slab_on_floor(device, steps, wetted=True, **solver):
    """(the slab's centre height [m] after steps of 0.02 s, its centre height afloat by the water's
    volume [m], the lowest ice particle [m], the water particles on its top face). Afloat: the
    water's volume plus the 0.917 of the slab under the level fill the tank's inside up to that
    level (Archimedes)."""
    sim = Simulation(tank_with(box("slab", "ice", (0.06, 0.06, 0.02), (0, 0, 0.01), 273.15), 6, wetted, **solver),
                     device=device)
    p = sim.particles()
    n_water = int((p["phase"] == 1).sum())
    sim.step(steps)
    frac = RHO_ICE / 1000.0
    level = (n_water * D**3 + frac * 0.06 * 0.06 * 0.02) / 0.10**2
    afloat = level - frac * 0.02 + 0.01
    p = sim.particles()
    zi = p["position"][p["phase"] == 0][:, 2]
    return float(sim.bodies()[0].center_of_mass_m[2]), afloat, float(zi.min()), water_on_top(p)


def water_on_top(p):
    """Water particles resting on the slab's top face (p: sim.particles()): within its 6 x 6 voxel
    footprint and the voxel above its top layer."""
    ice, w = p["phase"] == 0, p["phase"] == 1
    top = p["position"][ice][:, 2].max()
    xw = p["position"][w]
    on = (np.abs(xw[:, 0]) < 0.03) & (np.abs(xw[:, 1]) < 0.03) & (xw[:, 2] > top) & (xw[:, 2] < top + 1.5 * D)
    return int(on.sum())


def test_slab_on_a_submerged_floor_floats_up(device):
    # Tait (the default pressure model, its walls extrapolated): with the film the slab leaves the
    # floor and floats, 1 s. Measured 2026-12-18: centre 0.0401 m, its underside 2.8 d above the
    # floor (past the film's reach: water carries it), 33 water particles on its top face. That
    # layer stays: Archimedes leaves a 2-voxel slab 0.17 d of freeboard, less than a particle, and
    # on a flat top face nothing pushes a particle sideways (the top layer carries no pressure),
    # so the slab floats loaded with it, one voxel lower for a full layer: afloat by the water's
    # volume 0.0511 m, loaded with 33 particles 0.0419. (With Tait's walls before, mirrored, the
    # slab floated at 0.048 unloaded: buoyancy 1.4 rho g V.) Within 0.5 d of the loaded height:
    # the visible surface's top layer sits ~0.3 d lower than the volume's level.
    z, afloat, zmin, n_top = slab_on_floor(device, 50)
    assert zmin > 0.005 + 2 * D, zmin  # off the floor by more than the film's reach
    assert n_top >= 18, n_top  # the layer on its top face (36 voxels)
    loaded = afloat - n_top / 36 * D
    assert z == pytest.approx(loaded, abs=0.5 * D), (z, loaded, n_top)


def test_without_the_film_the_slab_stays_on_the_floor(device):
    # The control: contact.wetted_contacts false is the paper's model, in which only water
    # particles push. The slab's centre stays at d (measured 0.0097 m after 1 s: resting on the
    # floor's contact springs), so what lifts it above is the film.
    z, _, zmin, _ = slab_on_floor(device, 25, wetted=False)
    assert z == pytest.approx(0.01, abs=0.05 * D), z
    assert zmin == pytest.approx(0.005, abs=0.05 * D), zmin


def test_slab_on_a_submerged_floor_rises_with_dfsph(device):
    # The incompressible solver with the walls that give rho g V (boundary_pressure: extrapolated,
    # test_dfsph.py). Measured 2026-12-18: centre 0.039 m at 0.9 s (0.040 at 3 s), lifted 3 d. It stops about one
    # voxel short of afloat (0.0511): a layer of water one particle thick stays on its top face,
    # and a 2-voxel slab feels that layer as half its height (DFSPH's top layer carries no
    # pressure; a 4-voxel block floats to 2-4 %, test_dfsph.py). With dfsph's default walls
    # (akinci, which give 0.65 of rho g h on a face and 0.82 rho g V on a submerged box) the slab
    # leaves the floor but hovers 1.6 d above it (centre 0.027 m at 2 s), where the film fades
    # out: those walls cannot float a submerged body by pressure. Bounds: off the floor by at
    # least 2 d, not above afloat.
    z, afloat, zmin, _ = slab_on_floor(device, 50, pressure_model="dfsph", boundary_pressure="extrapolated")
    assert zmin > 0.005 + 2 * D, zmin
    assert 0.035 < z < afloat + 0.1 * D, (z, afloat)


@pytest.mark.parametrize("model", ["tait", "dfsph"])
def test_a_cube_in_a_shallow_puddle_stays_on_the_floor(device, model):
    # A 4-voxel cube on the floor in water 2 voxels deep: full pressure under it would give 0.5 of
    # rho g V, the weight is 0.917 of it, so it must stay. The head the film reads is the puddle's
    # own (measured 2026-12-18: level 0.0213 m with Tait, 0.0182 with dfsph, whose top layer
    # settles ~0.3 d; the puddle is 0.02). Before the head came from the water's height, dfsph's
    # pressure at the wall read 2-3 x rho g h and this cube rose half a voxel.
    sim = Simulation(tank_with(box("cube", "ice", (0.04, 0.04, 0.04), (0, 0, 0.02), 273.15), 2, pressure_model=model),
                     device=device)
    sim.step(25)
    z = float(sim.bodies()[0].center_of_mass_m[2])
    assert z == pytest.approx(0.02, abs=0.05 * D), z
    rb = sim.solver.rigid
    level = rb.contact_head_sum.numpy()[0] / rb.contact_head_weight.numpy()[0] / 9.81
    assert level == pytest.approx(0.02, abs=0.5 * D), level


def test_a_collider_under_a_wetted_face_takes_the_films_reaction(device):
    # A heavy slab (3000 kg/m^3, 4 x 4 x 1 voxels) rests under water on a kinematic plate. The film
    # pushes the slab up by rho g (z_level - z_face) A, about 0.6 N, and must push the plate down by
    # as much: then what the plate feels in all (contacts, film, water) is what it felt without the
    # film, the contact force having dropped by what the film carries. Measured 2026-12-18: 0.356 N
    # with the film, 0.334 without; 0.896 with the film's reaction left out. Bound: a third of the
    # film's force (the plate's reading is noisy by ~0.3 N a step; means over 40 steps).
    def plate_force(wetted):
        plate = {"name": "plate", "shape": {"type": "box", "size_m": [0.06, 0.06, 0.01]},
                 "pose": {"position_m": [0, 0, 0.015]}}
        sc = tank_with(box("slab", "ice", (0.04, 0.04, 0.01), (0, 0, 0.025), 273.15), 6, wetted)
        sc["colliders"] = [plate]
        sc["materials"]["ice"] = {"density_kg_m3": 3000.0}
        sim = Simulation(sc, device=device)
        sim.step(15)
        fz = []
        for _ in range(40):
            sim.step()
            fz.append(sim.colliders()[0].force_n[2])
        rb = sim.solver.rigid
        head = rb.contact_head_sum.numpy()[0] / max(rb.contact_head_weight.numpy()[0], 1e-30)
        assert sim.bodies()[0].center_of_mass_m[2] == pytest.approx(0.025, abs=0.1 * D)  # resting on the plate
        return np.mean(fz), head
    f_on, head = plate_force(True)
    f_off, _ = plate_force(False)
    film = 1000.0 * (head - 9.81 * 0.02) * 16 * D**2  # rho0 (phi + g . x_face) A, the face at z = 0.02
    assert film > 0.4, film
    assert abs(f_on - f_off) < film / 3, (f_on, f_off, film)


@pytest.mark.parametrize("model", ["tait", "dfsph"])
def test_surface_clear_of_solids_skips_its_query_and_changes_nothing(device, model):
    # wetted_contacts.rests_on: with per-body contacts their kept rows are in use, and a surface
    # particle whose last wide query found no foreign solid within CLEAR_REACH d skips the query
    # until the rows are listed again. The shallow-puddle cube (4 voxels, its top 4 d above the
    # floor's particles, its sides 4 d from the walls') with the skip and without, 25 steps: the
    # same positions and contact forces bit for bit on the CPU, and some particles skipped
    from conftest import assert_same_runs

    def make():
        s = tank_with(box("cube", "ice", (0.04, 0.04, 0.04), (0, 0, 0.02), 273.15), 2, pressure_model=model)
        s["contact"]["stiffness_scaling"] = "body"
        return s

    sims = [Simulation(make(), device=device) for _ in range(2)]
    sims[1].solver.skip_clear_films = False
    for _ in range(25):
        for sim in sims:
            sim.step()
        a, b = sims
        assert_same_runs([a.state.x.numpy(), a.solver.rigid.f_contact.numpy()],
                         [b.state.x.numpy(), b.solver.rigid.f_contact.numpy()], device)
    rb = a.solver.rigid
    assert rb.contact_head_weight.numpy()[0] > 0  # the puddle's head was read: the films ran
    n = a.state.n
    now = int(a.solver.touching.listings.numpy()[0])
    clear = (rb.rest_listing.numpy()[:n] == now) & (rb.rest_clear.numpy()[:n] == 1)
    ice = a.particles()["phase"] == 0
    assert 4 <= int(clear.sum()) < int(ice.sum()) - 16  # the top's middle is clear; the base rests on the floor
    assert float(a.bodies()[0].center_of_mass_m[2]) == pytest.approx(0.02, abs=0.05 * D)

"""Iso-surfaces (solver/surfaces.py): closed, enclosing the right volume, flat where the ice is
flat; carried by frames; in rerun; the colour map; the picture renderer."""

import math

import numpy as np
import pytest

from conftest import DEVICE
from ice_melt_sim.scene.schema import SurfaceSettings
from ice_melt_sim.solver import Simulation
from ice_melt_sim.solver.surfaces import SurfaceBuilder, lattice_sum

D = 0.01  # voxel [m]


def lattice_points(mask_fn, m):
    g = np.arange(-m, m) + 0.5
    p = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    return p[mask_fn(p)] * D


def ice_surface(points, **opts):
    b = SurfaceBuilder(SurfaceSettings(**opts), D, DEVICE)
    return b.build_from_host(points, np.zeros(len(points), np.int32), phases=("ice",))["ice"], b


def test_lattice_sum_normalises_a_full_block_to_one():
    # phi deep inside a block of particles is 1: the level 0.5 is then halfway to empty space
    p = lattice_points(lambda q: np.all(np.abs(q) < 6, axis=1), 6)
    b = SurfaceBuilder(SurfaceSettings(), D, DEVICE)
    b.build_from_host(p, np.zeros(len(p), np.int32), phases=("ice",))
    f = b._field.numpy()[0]
    g = b.last_grid
    axes = [g.origin_m[k] + g.cell_m * np.arange(g.shape[k]) for k in range(3)]
    inner = [np.abs(a) < 6 * D - b.h - D for a in axes]  # nodes whose support lies inside the block
    f_in = f[np.ix_(*inner)]
    # 1 at the particles, dipping between them by the kernel's ripple at h = 2 d (measured 0.974)
    assert f_in.max() == pytest.approx(1.0, abs=0.005) and f_in.min() > 0.96
    assert f[0, 0, 0] == 0.0  # the grid's corner is empty space (the padding)
    # the lattice sum is the kernel's integral over its ball, 4 pi h^3 16/315 in units of d^3, to 1 %
    assert lattice_sum(2.0) == pytest.approx(4 * np.pi * 2.0**3 * 16 / 315, rel=0.02)


def test_sphere_is_closed_and_encloses_its_volume():
    r = 8  # voxels
    p = lattice_points(lambda q: np.linalg.norm(q, axis=1) <= r, r + 2)
    mesh, _ = ice_surface(p)
    assert mesh.is_closed()
    v_true = 4.0 / 3.0 * math.pi * (r * D) ** 3
    # 3 %: the voxelised sphere itself holds 1.5 % more than the true one at r = 8 d, and the
    # smoothing (h = 2 d) pulls a convex surface in by about h^2 / (10 R); measured 0.991
    assert mesh.enclosed_volume_m3() == pytest.approx(v_true, rel=0.03)
    assert mesh.area_m2() == pytest.approx(4 * math.pi * (r * D) ** 2, rel=0.03)  # measured 1.006
    c = mesh.vertices.mean(axis=0)
    radial = mesh.vertices - c
    assert np.all(np.einsum("ij,ij->i", radial, mesh.normals) > 0)  # vertex normals point out
    v, t = mesh.vertices, mesh.triangles
    fn = np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]])
    assert np.all(np.einsum("ij,ij->i", fn, v[t].mean(axis=1) - c) > 0)  # counter-clockwise from outside
    r_v = np.linalg.norm(radial, axis=1)
    assert r_v.std() < 0.05 * r * D  # round, not faceted into a cube


def test_cube_gives_six_flat_faces_on_the_voxel_faces():
    n = 10  # voxels a side; the block spans [0, n d]^3
    g = np.arange(n) + 0.5
    p = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3) * D
    mesh, b = ice_surface(p)
    assert mesh.is_closed()
    v, t = mesh.vertices.astype(np.float64), mesh.triangles
    fn = np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]])
    area = 0.5 * np.linalg.norm(fn, axis=1)
    fn /= 2 * area[:, None]
    h = b.h
    for axis in range(3):
        for sign, plane in ((1, n * D), (-1, 0.0)):
            face = fn[:, axis] * sign > math.cos(math.radians(2.0))
            corners = v[t[face]][:, :, axis]
            # on the voxel face (level 0.5 of a flat side is exactly there): 5 % of a voxel
            assert np.abs(corners - plane).max() < 0.05 * D
            # the field is one-dimensional wherever the kernel does not reach an edge, so at least
            # the face less a band h wide along each edge is flat (measured 0.49 L^2 against 0.36)
            assert area[face].sum() >= (n * D - 2 * h) ** 2
    # edges and corners are rounded by the smoothing, not the faces: the volume is the block's less
    # that rounding (measured 0.958)
    assert mesh.enclosed_volume_m3() == pytest.approx((n * D) ** 3, rel=0.06)


def test_a_grid_over_max_cells_is_coarsened_and_still_closed():
    r = 6
    p = lattice_points(lambda q: np.linalg.norm(q, axis=1) <= r, r + 2)
    mesh, b = ice_surface(p, max_cells=4000)
    assert b.last_grid.coarsened and np.prod(b.last_grid.shape) <= 4000
    assert mesh.is_closed() and mesh.n_triangles > 0
    assert mesh.enclosed_volume_m3() == pytest.approx(4.0 / 3.0 * math.pi * (r * D) ** 3, rel=0.25)


def melt_scene():
    return {"name": "s", "voxel_size_m": D, "time_step_s": 0.01, "thermal_time_scale": 2000.0,
            "ambient": {"temperature_k": 320.0, "heat_transfer_coefficient_w_m2k": 50.0},
            "objects": [{"name": "floor", "material": "rigid", "temperature_k": 293.15,
                         "shape": {"type": "box", "size_m": [0.2, 0.2, 0.01]}, "pose": {"position_m": [0, 0, -0.005]}},
                        {"name": "hot", "material": "rigid", "temperature_k": 350.0, "thermal": {"mode": "fixed"},
                         "shape": {"type": "box", "size_m": [0.02, 0.02, 0.01]}, "pose": {"position_m": [0.08, 0, 0.005]}},
                        {"name": "cube", "material": "ice", "temperature_k": 272.0,
                         "shape": {"type": "box", "size_m": [0.06, 0.06, 0.06]}, "pose": {"position_m": [0, 0, 0.03]}}]}


def test_frames_carry_surfaces_of_ice_and_water_as_the_ice_melts():
    sim = Simulation(melt_scene(), device=DEVICE)
    f0 = sim.frame(particles=False, surfaces=True)
    assert set(f0.surfaces) == {"ice", "water"} and f0.surfaces["water"].n_triangles == 0
    ice0 = f0.surfaces["ice"]
    assert ice0.is_closed()
    # the 6 cm block (6 voxels a side, rounded edges): 10 % (the cube test's rounding, at 6 voxels)
    assert ice0.enclosed_volume_m3() == pytest.approx(0.06**3, rel=0.12)
    assert sim.frame(particles=False).surfaces is None  # only on request
    for _ in range(40):
        sim.step()
    f = sim.frame(particles=True, surfaces=True)
    n_water = int((f.particles["phase"] == 1).sum())
    assert n_water > 10
    water = f.surfaces["water"]
    assert water.n_triangles > 0
    # the water surface surrounds the water particles: every one is within a voxel of its hull box
    w = f.particles["position"][f.particles["phase"] == 1]
    assert np.all(w.min(axis=0) > water.vertices.min(axis=0) - D) and np.all(w.max(axis=0) < water.vertices.max(axis=0) + D)
    assert f.surfaces["ice"].enclosed_volume_m3() < ice0.enclosed_volume_m3()  # it melted
    # the fixed 350 K block is a heater, the 293 K floor is not
    roles = f.roles[f.particles["phase"] == 2]
    assert roles.sum() == 2 * 2 * 1 and f.roles.flags.writeable is False


def test_colour_map_reads_phase_before_temperature():
    from ice_melt_sim.solver.frame import ROLE_HEATER, ROLE_PLAIN
    from ice_melt_sim.viz import colors as C

    tm = 273.15
    phase = np.array([0, 0, 0, 1, 1, 1, 2, 2])
    t = np.array([tm - 30, tm - 15, tm, tm, tm + 60, tm + 200, 293.15, 350.0])
    roles = np.array([ROLE_PLAIN] * 7 + [ROLE_HEATER], np.uint8)
    c = C.phase_temperature_colors(phase, t, roles, tm).astype(int)
    assert (c[0] == C.ICE_COLD).all() and (c[2] == C.ICE_AT_MELT).all()
    assert (c[3] == C.WATER_AT_MELT).all() and (c[4] == C.WATER_WARM).all() and (c[5] == C.WATER_WARM).all()
    assert (c[1] == np.round(0.5 * (C.ICE_COLD + C.ICE_AT_MELT))).all()  # linear within the phase
    assert np.abs(c[2] - c[3]).sum() > 100  # ice and water at 0 degC look different
    assert (c[6] == C.RIGID_GREY).all()  # a 293 K tray is grey, not red
    assert (c[7] == C.HEATER_ORANGE).all()
    assert (C.particle_colors("phase", phase, t)[0] == C.PHASE_COLORS[0]).all()
    with pytest.raises(ValueError, match="phase_temperature"):
        C.particle_colors("rainbow", phase, t)
    from ice_melt_sim import cli

    assert cli.COLOR_MODES == C.COLOR_MODES  # (the CLI's choices are the map's modes)


def test_renderer_draws_translucent_water_over_what_is_behind():
    from ice_melt_sim.viz.render import Camera, Drawable, flat_normals, render

    sphere = lattice_points(lambda q: np.linalg.norm(q, axis=1) <= 5, 7)
    mesh, _ = ice_surface(sphere)
    box_v = np.array([[x, y, z] for x in (-0.2, 0.2) for y in (0.3, 0.32) for z in (-0.2, 0.2)], np.float32)
    box_t = np.array([[0, 4, 6], [0, 6, 2], [1, 3, 7], [1, 7, 5], [0, 1, 5], [0, 5, 4], [2, 6, 7], [2, 7, 3],
                      [0, 2, 3], [0, 3, 1], [4, 5, 7], [4, 7, 6]], np.int32)
    red = Drawable(box_v, box_t, flat_normals(box_v, box_t), (255, 0, 0, 255))
    cam = Camera((0.0, -0.5, 0.0), (0.0, 0.0, 0.0), fov_deg=30.0)
    alone = render([red], cam, 64, 48, device=DEVICE).astype(int)
    both = render([red, Drawable.of_mesh(mesh, (40, 100, 225, 150))], cam, 64, 48, device=DEVICE).astype(int)
    centre, corner = (24, 32), (0, 0)
    assert alone[centre][0] > 80 and alone[centre][2] < 20  # the box is red where nothing is in front
    assert both[centre][2] > both[centre][0] * 0.5 and both[centre][0] > 20  # blue over it, red showing through
    assert (both[corner] == alone[corner]).all() and both[corner][2] > 150  # the sky, untouched


def test_docs_index_keeps_each_first_sentence():
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location("make_figures", Path(__file__).parents[1] / "docs" / "make_figures.py")
    mf = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mf)
    s = mf.first_sentence("Paper Fig. 8: an ice figure (a bunny) melted from behind, e.g. by a heater; the back "
                          "stays frozen. Second sentence.")
    assert s == "Paper Fig. 8: an ice figure (a bunny) melted from behind, e.g. by a heater; the back stays frozen."


def test_a_lone_particle_is_a_drop_of_its_own_volume():
    # one particle alone peaks at 1/c ~ 0.19 of the field, below the level: it is drawn as a sphere
    p = np.vstack([lattice_points(lambda q: np.all(np.abs(q) < 4, axis=1), 4), [[0.2, 0.0, 0.0]]])
    phases = np.r_[np.zeros(len(p) - 1, np.int32), 1]
    b = SurfaceBuilder(SurfaceSettings(), D, DEVICE)
    s = b.build_from_host(p, phases)
    assert s["ice"].n_drops == 0 and s["water"].n_drops == 1 and s["water"].is_closed()
    v = s["water"].enclosed_volume_m3()
    assert v == pytest.approx(D**3, rel=1e-4)  # (float32 vertices)
    assert np.linalg.norm(s["water"].vertices.mean(axis=0) - [0.2, 0.0, 0.0]) < 1e-6

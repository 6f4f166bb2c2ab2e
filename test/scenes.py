"""Small scene builders for the tests (dicts in the scene schema)."""


def box(name, material, size, pos, temperature_k, **kw):
    o = {"name": name, "material": material, "shape": {"type": "box", "size_m": list(size)},
         "pose": {"position_m": list(pos)}, "temperature_k": temperature_k}
    o.update(kw)
    return o


def scene(objects, **kw):
    s = {"name": "test", "objects": objects}
    s.update(kw)
    return s


DOWN = [1.0, 0.0, 0.0, 0.0]  # a heat source's orientation (xyzw) facing -z


def lamp_cube_finger(name, thermal_time_scale, extra_objects=(), /, **kw):
    """A pinned 3 cm ice cube at 270 K under a lamp, a box collider ("finger") beside it, air at
    290 K: the small scene of the runtime and hostile-input tests (1 cm voxels, 10 ms steps)."""
    cube = {"name": "cube", "material": "ice", "temperature_k": 270.0, "pinned": True,
            "shape": {"type": "box", "size_m": [0.03, 0.03, 0.03]}}
    s = {"name": name, "voxel_size_m": 0.01, "time_step_s": 0.01, "thermal_time_scale": thermal_time_scale,
         "ambient": {"temperature_k": 290.0, "heat_transfer_coefficient_w_m2k": 20.0},
         "objects": [cube, *extra_objects],
         "heat_sources": [{"name": "lamp", "pose": {"position_m": [0, 0, 0.1], "orientation_xyzw": DOWN},
                           "radius_m": 0.02, "photons_per_step": 500}],
         "colliders": [{"name": "finger", "shape": {"type": "box", "size_m": [0.01, 0.03, 0.03]},
                        "pose": {"position_m": [0.05, 0, 0]}}]}
    s.update(kw)
    return s


FLOAT_D = 0.01  # voxel of the floating-block scene [m]


def floating_block(**kw):
    """A 4-voxel ice cube dropped into a tank of water 6 voxels deep, Eq. 4 off (buoyancy alone)."""
    tank = {"name": "tank", "material": "rigid", "temperature_k": 273.15,
            "shape": {"type": "open_box", "size_m": [0.12, 0.12, 0.14], "wall_thickness_m": 0.01},
            "pose": {"position_m": [0, 0, 0.06]}}
    water = box("water", "water", (0.10, 0.10, 0.06), (0, 0, 0.03), 273.15)
    ice = box("ice", "ice", (0.04, 0.04, 0.04), (0, 0, 0.085), 273.15)
    return scene([tank, water, ice], voxel_size_m=FLOAT_D, time_step_s=0.02,
                 ambient={"heat_transfer_coefficient_w_m2k": 0.0},
                 materials={"water": {"interfacial_k_water_n_m": 0.0, "interfacial_k_ice_n_m": 0.0}}, **kw)


def released_cube(z0, **kw):
    """A 4 cm ice cube (-10 degC, free) with its centre at z0 in a 12 x 12 cm tank of water 10 cm
    deep (floor z = 0.01 m, surface 0.11 m), d = 1 cm, no air. Afloat, its centre would sit at
    0.093 m."""
    tank = {"name": "tank", "material": "rigid", "temperature_k": 293.15, "thermal": {"mode": "insulated"},
            "shape": {"type": "open_box", "size_m": [0.14, 0.14, 0.14], "wall_thickness_m": 0.01},
            "pose": {"position_m": [0, 0, 0.07]}}
    ice = box("cube", "ice", (0.04, 0.04, 0.04), (0, 0, z0), 263.15)
    water = box("water", "water", (0.12, 0.12, 0.10), (0, 0, 0.06), 273.16)
    return scene([tank, ice, water], voxel_size_m=0.01, time_step_s=1 / 60,
                 ambient={"heat_transfer_coefficient_w_m2k": 0.0}, **kw)


def water_beside_block(sim):
    """Positions [m] of floating_block's water beside its 4 cm block (outside the block's column)."""
    import numpy as np

    p = sim.particles()
    xw = p["position"][p["phase"] == 1]
    return xw[(np.abs(xw[:, 0]) > 0.025) | (np.abs(xw[:, 1]) > 0.025)]


def submerged_fraction(sim, d=FLOAT_D):
    """(fraction of the floating block's height below the water level beside it, its bottom [m],
    its top [m]); the level is the top of the top layer of water voxels away from the block
    (floating_block's 4 cm block, at voxel size d)."""
    import numpy as np

    p = sim.particles()
    ice_z = p["position"][p["phase"] == 0][:, 2]
    level = np.percentile(water_beside_block(sim)[:, 2], 99) + d / 2
    bottom, top = ice_z.min() - d / 2, ice_z.max() + d / 2
    return (level - bottom) / (top - bottom), bottom, top


# Martin & Moyce (1952), Phil. Trans. R. Soc. A 244, 312-324, Fig. 3: the surge front of a collapsing
# column of water of width a and height 2 a (n^2 = 2, a = 2.25 in), Z/a against T = t sqrt(2 g / a),
# the points up to T = 3.4 as tabulated in PySPH's examples (db_exp_data.py)
MARTIN_MOYCE_T = (0.832, 1.219, 1.997, 2.547, 3.345)
MARTIN_MOYCE_Z = (1.217, 1.474, 2.292, 2.995, 4.134)
DAM_A_M = 0.05715  # the experiment's a: 2.25 in [m]


def water_above_surface(sim, d=FLOAT_D):
    """How far [d] the highest water particle beside floating_block's block sits above the
    surface: the median over the tank's columns (d x d) of each column's highest water particle.
    Water held on a wall above the surface reads as its height over that median."""
    import numpy as np

    w = water_beside_block(sim)
    col = np.floor(w[:, :2] / d).astype(np.int64)
    key = (col[:, 0] + 1000) * 10000 + col[:, 1] + 1000
    order = np.lexsort((w[:, 2], key))
    last = np.r_[key[order][1:] != key[order][:-1], True]  # each column's highest, sorted by height
    return (w[:, 2].max() - np.median(w[order][last][:, 2])) / d


def float_readings(sim, settle_steps, samples, every=3, d=FLOAT_D, above=None):
    """Step a floating_block scene (or one like it at voxel size d) settle_steps, then read it
    every `every` steps, samples times: (submerged fractions by the visible surface, by the
    water's volume, tilts [deg]). By volume: the water (n d^3) and the block below the level fill
    the tank's 10 x 10 cm inside from its floor (z = 0), so level (A - a) = n d^3 - a bottom:
    where the water's hydrostatic pressure extrapolates to zero, whatever its top layer does.
    above: a list that gets water_above_surface at each reading."""
    import numpy as np

    n_water = int((sim.particles()["phase"] == 1).sum())
    sim.step(settle_steps)
    frac, by_volume, tilt = [], [], []
    for _ in range(samples):
        sim.step(every)
        f, bottom, top = submerged_fraction(sim, d)
        frac.append(f)
        a_tank, a_block = (10 * FLOAT_D) ** 2, (top - bottom) ** 2
        level = (n_water * d**3 - a_block * bottom) / (a_tank - a_block)
        by_volume.append((level - bottom) / (top - bottom))
        qx, qy, _, _ = sim.bodies()[0].orientation_xyzw
        tilt.append(np.degrees(2 * np.arcsin(min(1.0, np.hypot(qx, qy)))))  # the body's z axis off vertical
        if above is not None:
            above.append(water_above_surface(sim, d))
    return frac, by_volume, tilt


def dam_break(a_over_d, width_voxels=4, side_wall_friction=None, **kw):
    """A column a wide and 2 a high at the closed end of a channel 5 a long and width_voxels wide
    (walls on both sides: a slice of the experiment's channel), 20 degC, Eq. 4 as default.
    side_wall_friction: the side walls' water_friction (0: free-slip, the symmetry planes of a slice
    of the experiment's wide channel), the channel then built of five boxes; None: one open box."""
    a = DAM_A_M
    d = a / a_over_d
    lx = 5 * a
    water = box("water", "water", (a, width_voxels * d, 2 * a), (a / 2, 0, a), 293.15)
    if side_wall_friction is None:
        tank = {"name": "channel", "material": "rigid", "temperature_k": 293.15, "thermal": {"mode": "insulated"},
                "shape": {"type": "open_box", "size_m": [lx + 2 * d, (width_voxels + 2) * d, 2.2 * a + d],
                          "wall_thickness_m": d},
                "pose": {"position_m": [lx / 2, 0, (2.2 * a + d) / 2 - d]}}
        return scene([tank, water], voxel_size_m=d, ambient={"heat_transfer_coefficient_w_m2k": 0.0}, **kw)
    wy = (width_voxels + 2) * d
    walls = [box("floor", "rigid", (lx + 2 * d, wy, d), (lx / 2, 0, -d / 2), 293.15),
             box("end_0", "rigid", (d, wy, 2.2 * a), (-d / 2, 0, 1.1 * a), 293.15),
             box("end_1", "rigid", (d, wy, 2.2 * a), (lx + d / 2, 0, 1.1 * a), 293.15)]
    walls += [box(f"side_{k}", "rigid", (lx, d, 2.2 * a), (lx / 2, sign * (width_voxels + 1) * d / 2, 1.1 * a), 293.15,
                  water_friction=side_wall_friction) for k, sign in enumerate((-1, 1))]
    return scene([*walls, water], voxel_size_m=d, ambient={"heat_transfer_coefficient_w_m2k": 0.0}, **kw)


def dam_break_fronts(sim):
    """Z/a of the surge front at Martin & Moyce's times (interpolated between steps). The front is
    the third-farthest water particle's leading face: a row, not one drop flung ahead."""
    import numpy as np

    a = DAM_A_M
    k = np.sqrt(2 * 9.81 / a)
    ts, zs = [0.0], [1.0]
    while sim.time_s * k < MARTIN_MOYCE_T[-1] + 0.05:
        sim.step()
        p = sim.particles()
        xw = p["position"][p["phase"] == 1][:, 0]
        ts.append(sim.time_s * k)
        zs.append((np.sort(xw)[-3] + sim.scene.voxel_size_m / 2) / a)
    return np.interp(MARTIN_MOYCE_T, ts, zs)

"""Constants shared by all kernels: phases, thermal modes, the parameter struct, smoothing kernels.

Smoothing kernels are those of Mueller et al. 2003 [MCG03], which the paper uses: poly6 for density,
spiky for the pressure gradient, the viscosity kernel for viscosity (and for the paper's form of
Eq. 1). Support radius h = r_e = c d (paper Sec. 3).
"""

from __future__ import annotations

import math

import numpy as np
import warp as wp

wp.set_module_options({"enable_backward": False})

ICE = wp.constant(0)
WATER = wp.constant(1)
RIGID = wp.constant(2)

THERMAL_INSULATED = wp.constant(0)
THERMAL_CONDUCTING = wp.constant(1)
THERMAL_FIXED = wp.constant(2)

HEAT_BROOKSHAW = wp.constant(0)
HEAT_PAPER = wp.constant(1)

AREA_FACE_COUNT = wp.constant(0)  # the paper's dA = (6 - n)/6 A
AREA_SURFACE_FIT = wp.constant(1)  # exposed faces weighted by the fitted surface's slope (exposed_area.py)


def hash_grid_dim(capacity: int) -> int:
    """Buckets per axis of a table of cells hashed into dim^3 (the solver's neighbour grid, of
    r_e-wide cells; heat's cell stamps round it up to a power of two): ~8 buckets per particle up
    to Warp's usual 128^3 (clearing 2M buckets every substep dominated small CPU scenes)."""
    return int(min(128, max(16, round(2 * capacity ** (1 / 3)))))



@wp.struct
class Params:
    d: float  # voxel size [m]
    support_radius_m: float  # SPH support radius r_e [m]
    r_contact: float  # touching-neighbour radius [m]
    # heat
    heat_op: int
    area_rule: int  # AREA_FACE_COUNT or AREA_SURFACE_FIT
    t_melt: float  # [K]
    latent: float  # [J/kg]
    c_ice: float  # [J/(kg K)]
    c_water: float
    k_ice: float  # [W/(m K)]
    k_water: float
    thermal_scale: float
    # fluid
    rho0: float  # water rest density [kg/m^3]
    eos_b: float  # [Pa]
    eos_gamma: float
    sound_speed: float  # [m/s]
    alpha_visc: float  # Monaghan alpha between water particles
    alpha_wall: float  # Monaghan alpha between water and boundary particles
    boundary_mirror: float  # 1: a boundary particle pushes with the water's pressure mirrored (p_b = p_i), 0: Akinci's
    boundary_hydrostatic: float  # 1: plus the hydrostatic step (sph.boundary_pressure), 0: without
    mu: float  # [Pa s]
    density_diffusion: float  # delta of the continuity density's diffusion term (sph.density_pressure)
    density_relaxation: float  # fraction per substep toward the summed density inside the water (same)
    w_norm: float  # lattice calibration of poly6 (dimensionless)
    surface_gradient: float  # |grad c| of the colour c = sum_j d^3 W_ij at a flat lattice surface's top layer [1/m]
    surface_w2_norm: float  # 1 / sum of (h^2 - r^2)^3 over a plane of lattice neighbours [1/m^6] (exposed_area.water_area)
    grad_norm: float  # lattice calibration of the spiky gradient (dimensionless)
    cubic_norm: float  # lattice calibration of the cubic spline (dimensionless; dfsph)
    k_w: float  # Eq. 4 [N m]
    k_ice_w: float  # Eq. 4 [N m]
    r_min: float  # Eq. 4 distance floor [m]
    force_fix: float  # fixed-point units of the water's reactions on boundaries per newton (add_reaction)
    gravity: wp.vec3
    domain_lo: wp.vec3
    domain_hi: wp.vec3
    open_faces: int  # the domain's faces water leaves through (drains.py): bits read by face_open


@wp.func
def lattice_axis(k: int) -> wp.vec3:
    """The outward normal of voxel face k = 0..5: +x, -x, +y, -y, +z, -z (face 2 a: +e_a, 2 a + 1:
    -e_a; the exposed-area fit's faces and the no-penetration pass's open faces)."""
    e = wp.vec3(0.0)
    e[k // 2] = 1.0 - 2.0 * float(k % 2)
    return e


# --- smoothing kernels [MCG03] --------------------------------------------------------------
@wp.func
def w_poly6(r2: float, h: float) -> float:
    h2 = h * h
    if r2 >= h2:
        return 0.0
    x = h2 - r2
    return 315.0 / (64.0 * wp.pi * wp.pow(h, 9.0)) * x * x * x


@wp.func
def grad_poly6(xij: wp.vec3, h: float) -> wp.vec3:
    """The gradient of w_poly6 at xij = x_i - x_j (0 beyond h)."""
    r2 = wp.dot(xij, xij)
    if r2 >= h * h:
        return wp.vec3(0.0)
    u = h * h - r2
    return (-6.0 * 315.0 / (64.0 * wp.pi * wp.pow(h, 9.0)) * u * u) * xij


@wp.func
def grad_spiky(rij: wp.vec3, r: float, h: float) -> wp.vec3:
    """Gradient w.r.t. x_i of the spiky kernel, rij = x_i - x_j (uncalibrated: see
    spiky_gradient_lattice_moment)."""
    if r >= h or r < 1.0e-9:
        return wp.vec3(0.0)
    x = h - r
    return (-45.0 / (wp.pi * wp.pow(h, 6.0)) * x * x / r) * rij


@wp.func
def w_cubic(r: float, h: float) -> float:
    """Cubic spline of support radius h (Monaghan 1992, as written in SPlisHSPlasH)."""
    q = r / h
    k = 8.0 / (wp.pi * h * h * h)
    if q >= 1.0:
        return 0.0
    if q <= 0.5:
        return k * (6.0 * q * q * q - 6.0 * q * q + 1.0)
    return k * 2.0 * (1.0 - q) * (1.0 - q) * (1.0 - q)


@wp.func
def grad_cubic(rij: wp.vec3, r: float, h: float) -> wp.vec3:
    """Gradient w.r.t. x_i of w_cubic, rij = x_i - x_j: the exact derivative of the density
    kernel, so that predicted and recomputed densities agree."""
    q = r / h
    if q >= 1.0 or r < 1.0e-9:
        return wp.vec3(0.0)
    k = 48.0 / (wp.pi * h * h * h)
    dwdq = float(0.0)
    if q <= 0.5:
        dwdq = k * q * (3.0 * q - 2.0)
    else:
        f = 1.0 - q
        dwdq = -k * f * f
    return (dwdq / (r * h)) * rij


@wp.func
def lap_viscosity(r: float, h: float) -> float:
    if r >= h:
        return 0.0
    return 45.0 / (wp.pi * wp.pow(h, 6.0)) * (h - r)


# --- host-side versions for calibration -----------------------------------------------------
def poly6_np(r2, h):
    return np.where(r2 < h * h, 315.0 / (64.0 * math.pi * h**9) * np.clip(h * h - r2, 0, None) ** 3, 0.0)


def spiky_slope_np(r, h):
    """dW/dr of the spiky kernel (grad_spiky's size, negative) at distances r < h."""
    return -45.0 / (math.pi * h**6) * (h - r) ** 2


def lattice_offsets(d: float, radius: float) -> np.ndarray:
    """Offsets (m) of the cubic-lattice neighbours within `radius`, self included."""
    n = int(math.ceil(radius / d)) + 1
    g = np.arange(-n, n + 1)
    o = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3) * d
    return o[np.einsum("ij,ij->i", o, o) < radius * radius]


def poly6_lattice_sum(d: float, h: float) -> float:
    """sum_j d^3 W(r_j) over a full lattice; 1 in the continuum limit. Dividing W by it makes a
    full block of particles exactly at rest density (MCG03's kernel alone is off by several %)."""
    o = lattice_offsets(d, h)
    return float(np.sum(poly6_np(np.einsum("ij,ij->i", o, o), h)) * d**3)


def poly6_surface_gradient(d: float, h: float) -> float:
    """|grad c| [1/m] at the top layer of a flat half-space of lattice particles, c = sum_j d^3 W_ij
    with W poly6 divided by its lattice sum (the colour a full block reads as 1): the water's
    exposed area (exposed_area.water_area) counts d^2 there."""
    o = lattice_offsets(d, h)
    below = o[o[:, 2] < 0.0]
    r2 = np.einsum("ij,ij->i", below, below)
    k = 315.0 / (64.0 * math.pi * h**9)
    g = np.sum(6.0 * k * (h * h - r2) ** 2 * (-below[:, 2])) * d**3
    return float(g / poly6_lattice_sum(d, h))


def plane_poly6_norm(d: float, h: float) -> float:
    """1 / sum_j (h^2 - r_j^2)^3 over the lattice neighbours in a plane (self included): the surface
    partition's 2D weight (exposed_area.water_area) sums to 1 over a flat lattice layer."""
    o = lattice_offsets(d, h)
    o = o[o[:, 2] == 0.0]
    r2 = np.einsum("ij,ij->i", o, o)
    return float(1.0 / np.sum((h * h - r2) ** 3))


def cubic_np(r, h):
    q = np.asarray(r) / h
    k = 8.0 / (math.pi * h**3)
    return np.where(q <= 0.5, k * (6 * q**3 - 6 * q**2 + 1), np.where(q < 1.0, 2 * k * np.clip(1 - q, 0, None) ** 3, 0.0))


def cubic_lattice_sum(d: float, h: float) -> float:
    """sum_j d^3 W(r_j) of the cubic spline over a full lattice (see poly6_lattice_sum)."""
    o = lattice_offsets(d, h)
    return float(np.sum(cubic_np(np.linalg.norm(o, axis=1), h)) * d**3)


def spiky_gradient_lattice_moment(d: float, h: float) -> float:
    """-sum_j d^3 x_j dW/dx_j over a full lattice (x_j the offset): 1 in the continuum limit, so
    that the SPH gradient of a linear field is exact. At h = 2d the spiky kernel gives ~0.85, and a
    resting column then balances gravity with a pressure gradient 18 % too steep; dividing the
    gradient by this moment makes the lattice exact (measured in test_sph.py::test_hydrostatics)."""
    o = lattice_offsets(d, h)
    r = np.linalg.norm(o, axis=1)
    ok = (r > 0) & (r < h)
    dw_dr = spiky_slope_np(r[ok], h)
    gx = dw_dr * o[ok, 0] / r[ok]
    return float(-np.sum(o[ok, 0] * gx) * d**3)


REACTION_LIMIT = wp.constant(9.0e15)  # (2^53: an int64 sum of many of them does not overflow)


@wp.func
def add_reaction(f_react: wp.array2d[wp.int64], j: int, f: wp.vec3, p: Params):
    """Add force f [N] to boundary particle j's reactions, in fixed point (p.force_fix units a
    newton): several water particles share a boundary particle, and an integer sum is the same
    whatever the order of the atomics (a float sum is not, on a GPU), so two runs of one scene
    give their bodies the same forces. sph.add_and_clear turns the sum into f_fluid."""
    for k in range(3):
        q = wp.clamp(f[k] * p.force_fix, -REACTION_LIMIT, REACTION_LIMIT)
        wp.atomic_add(f_react, j, k, wp.int64(q))


@wp.func
def face_open(p: Params, axis: int, high: int) -> bool:
    """Whether the domain's face on `axis` (its low face for high 0, its high face for 1) lets water
    through (domain.open_faces: Params.open_faces bit 2 axis + high)."""
    return (p.open_faces >> (2 * axis + high)) & 1 != 0

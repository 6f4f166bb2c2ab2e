"""Meltwater by SPH (paper Sec. 5, Eq. 2-3), with ice and rigid particles as boundaries.

Choices, and why:

* Pressure: the weakly compressible Tait equation p = B ((rho/rho0)^gamma - 1), B = rho0 c^2/gamma
  (Becker & Teschner 2007), by default. The paper's Mueller 2003 state equation p = k (rho - rho0)
  lets a water column compress by ~(g H / k) and drift; the Tait stiffness keeps density errors
  near (v/c)^2 at the same cost and keeps the pressure force explicit, so the force the water puts
  on each ice particle (Sec. 5: "considering an ice particle as if it were a water particle") is
  exactly the reaction of the force the ice puts on the water. ``pressure_model: muller`` keeps
  the paper's. Negative pressures are clamped to 0: cohesion comes from Eq. 4, not from tension
  in the state equation (which would clump particles).
* Density: summed, rho_i = sum_j m_j W_ij, by default; carried by the continuity equation with
  ``density: continuity``. A summed density reads the part of the kernel in the air as expansion,
  so the top 2-3 layers of a body of water carry no pressure whatever the head above them: the
  still test tank's noise decays slowly (RMS 1.24 % of sqrt(g H) at 1 s) and a floating block
  sits 0.873 of its height below the visible surface (Archimedes: 0.917). Carried, a particle's
  density changes only by the water's divergence (d rho_i/dt = sum_j m_j v_ij . grad W_ij,
  boundaries included), so the top layers read their compression: 0.17 % and 0.907. Two terms
  keep it tied to the particles: delta-SPH's diffusion (Molteni & Colagrossi 2009) less its
  hydrostatic part (Antuono et al. 2012), which removes noise without flattening the head; and,
  inside the water (summed density >= 0.97 rho0, where the sum is exact), a relaxation toward
  the summed density, without which the gaps between the water and a moving body are neutral (a
  released ice cube hung in the water at F = m g). Short of neighbours it is floored at rho0
  (an expansion there is tension; a nozzle's jet otherwise reached 490 kg/m^3). A particle that
  has just become water (melted, emitted) starts at max(summed, rho0). Not the default: drops
  and films on ice then carry the pressure of Eq. 4's pull, so a drop on an ice face drips more
  and drops landing on an ice spike bounce off before they freeze. Where a density says whether
  a water particle is inside the water or short of neighbours (wetted contacts' level), that is
  the summed one.
* Boundaries: ice and rigid particles are voxels of solid, so each enters the water's density
  with its voxel volume d^3 (mass rho0 d^3), and pushes with mirrored pressure, p_b = p_i
  (``boundary_pressure: mirrored``, the default here), or that plus the hydrostatic step,
  p_b = p_i + rho0 g . (x_b - x_i) (``extrapolated``, Adami et al. 2012; Band et al. 2018), or
  with p_i once (``akinci``, Akinci et al. 2012; dfsph's default). Why the step: a mirrored floor
  pushes a water particle with the pressure at the particle, not the higher one where the floor
  is; with Akinci's single p_i, with half what a water neighbour would give. Either way the water
  leans into every face and packs closer to it than a voxel, and a body displaces less water than
  its voxels (with dfsph a 4-voxel submerged box feels 0.82 rho g V with akinci, 1.02
  extrapolated; bench/RESULTS.md, 2026-12-18). With the lattice-calibrated kernel a water
  particle in a voxel next to a wall sees exactly rest density; one voxel of wall already fills the
  support for h = 2d. (Akinci's V_b = 1/sum_k W_bk was tried: on voxel walls it counts the solid
  twice, +25 % density at a floor.) The force on a boundary particle is minus the sum of what it
  does to the water, so momentum is conserved and ice feels buoyancy.
* Viscosity: Mueller's Laplacian form with the physical viscosity, plus Monaghan's artificial
  viscosity (alpha) against particle noise, also against boundaries (a no-penetration friction).
* Kernel calibration: poly6 divided by its sum over the voxel lattice, so a block of water on the
  lattice is exactly at rest density (the raw kernel is a few % off at h = 2 d), and the spiky
  gradient by its first moment, so the gradient of a linear pressure is exact (hydrostatics).
"""

from __future__ import annotations

import warp as wp

from .contact import in_face_cell, lattice_rotation
from .interfacial_tension import tension_term
from .neighbour_lanes import (DENSITY_BLOCKS_PER_SM, FORCES_THREADS_FROM, LANES, NEVER, block_count,
                              box_cells, cell_point, list_walk, query_box, row_walk, vec6)
from .params import ICE, RIGID, WATER, Params, add_reaction, face_open, grad_spiky, lap_viscosity, lattice_axis, w_poly6
from .water_neighbours import NEIGHBOUR_REACH2, WaterNeighbours, list_water_particle, listed_count, record_neighbour

wp.set_module_options({"enable_backward": False})


@wp.func
def is_boundary(phase: int) -> bool:
    return phase == ICE or phase == RIGID


@wp.func
def pressure_of(rho: float, p: Params) -> float:
    pr = p.eos_b * (wp.pow(rho / p.rho0, p.eos_gamma) - 1.0)
    return wp.max(pr, 0.0)


@wp.func
def artificial_viscosity(xij: wp.vec3, vij: wp.vec3, r: float, rho_i: float, rho_j: float, alpha: float,
                         p: Params) -> float:
    """Monaghan's Pi_ij [m^5/(kg s^2)]; nonzero only for approaching pairs."""
    vx = wp.dot(vij, xij)
    if vx >= 0.0:
        return 0.0
    nu = 2.0 * alpha * p.support_radius_m * p.sound_speed / (rho_i + rho_j)
    return -nu * vx / (r * r + 0.01 * p.support_radius_m * p.support_radius_m)


@wp.func
def boundary_mass(p: Params) -> float:
    """The mass a boundary (ice, rigid) voxel stands for in the water's sums: rho0 d^3 [kg]."""
    return p.rho0 * p.d * p.d * p.d


@wp.func
def density_mass(ph: int, m_j: float, p: Params) -> float:
    """What neighbour j weighs in a water particle's density and continuity sums [kg]: its own
    mass m_j if water, boundary_mass if ice or rigid."""
    if ph == WATER:
        return m_j
    if is_boundary(ph):
        return boundary_mass(p)
    return 0.0


FULL_NEIGHBOURHOOD = wp.constant(0.97)  # rho / rho0 above which a water particle counts as inside the water


@wp.func
def boundary_pressure(pr_i: float, p_implicit: wp.array[float], i: int, x_i: wp.vec3, x_b: wp.vec3,
                      p: Params) -> float:
    """The pressure [Pa] boundary particle b pushes water particle i with, beside i's own: pr_i
    mirrored (the equation of state's, 0 with dfsph; none with ``akinci``) plus, when extrapolated,
    the hydrostatic step rho0 g . (x_b - x_i).
    The step is limited so that the pair's pressure, p_i + p_b (p_i: pr_i, or p_implicit[i],
    dfsph's running mean), stays >= 0: a boundary above the water never pulls it up (no adhesion
    from the step; that is Eq. 4's). The bound bites only within the step's height of a free
    surface, where the extrapolation reaches into the air. It used to apply only to water short
    of neighbours (summed rho_i below FULL_NEIGHBOURHOOD rho0), but a surface particle pressed into
    a wall's dimple (0.75 d from the four wall particles around the gap between them) sums 0.976
    rho0 with them, and the whole step of the two above it held it on the wall: water hung 0.39 d
    above the surface beside a tank's walls, where the bound everywhere leaves at most 0.17 d
    (test_rigid_bodies.py's floating block, 2026-12-24). Without the step (the defaults with
    ``mirrored`` or ``akinci``) p_implicit is not read."""
    pb = p.boundary_mirror * pr_i
    if p.boundary_hydrostatic == 0.0:
        return pb
    step = wp.max(p.rho0 * wp.dot(p.gravity, x_b - x_i), -2.0 * (pr_i + p_implicit[i]))
    return pb + step


@wp.func
def mark_near_water(j: int, ph_j: int, dx: wp.vec3, p: Params, near_water: wp.array[wp.int32]):
    """A water particle's query marks its boundary neighbours within r_e (1 % over, against the
    rounding of |x|^2 against |x|): the wetted contacts' passes walk only the marked particles."""
    if is_boundary(ph_j):
        if wp.dot(dx, dx) < NEIGHBOUR_REACH2 * p.support_radius_m * p.support_radius_m:
            near_water[j] = 1


@wp.func
def continuity_terms(xij: wp.vec3, v_ij: wp.vec3, ph_j: int, m_j: float, r_i: float, r_j: float, p: Params) -> wp.vec2:
    """Neighbour j's part of a water particle's carried density change (sph.density_pressure):
    (m_j v_ij . grad_i W_ij [kg/(m^3 s)], its delta-SPH diffusion term 2 (rho_j - rho_i - the
    hydrostatic step) (x_ji . grad_i W_ij) / |x_ji|^2 m_j / rho_j [kg/(m^3 s) over r_e c])."""
    h = p.support_radius_m
    r2 = wp.dot(xij, xij)
    r = wp.sqrt(r2)
    if r >= h or r < 1.0e-9:
        return wp.vec2(0.0)
    g = p.grad_norm * grad_spiky(xij, r, h)
    if is_boundary(ph_j):
        return wp.vec2(boundary_mass(p) * wp.dot(v_ij, g), 0.0)
    if ph_j != WATER:
        return wp.vec2(0.0)
    if r_j == 0.0:  # new water: no carried density yet to diffuse
        return wp.vec2(m_j * wp.dot(v_ij, g), 0.0)
    # the density step hydrostatics puts between j and i, rho0 g . x_ji / c^2: diffused away, it
    # would flatten the head
    hyd = p.rho0 * wp.dot(p.gravity, -xij) / (p.sound_speed * p.sound_speed)
    diff = 2.0 * (r_j - r_i - hyd) * wp.dot(-xij, g) / (r2 + 0.01 * h * h) * m_j / r_j
    return wp.vec2(m_j * wp.dot(v_ij, g), diff)


@wp.kernel
def list_water(grid: wp.uint64, p: Params, carried: int, phase: wp.array[wp.int32], rho_sum: wp.array[float],
               rho: wp.array[float], pressure: wp.array[float], acc: wp.array[wp.vec3], f_fluid: wp.array[wp.vec3],
               nbr_count: wp.array[wp.int32], water_ids: wp.array[wp.int32], counts: wp.array[wp.int32]):
    """The water particles, in grid order, into the list the water's passes walk
    (neighbour_lanes), each with an empty row of neighbours (water_neighbours); every other
    particle gets the density and pressure the passes give it (rho0 summed, 0 carried: no history;
    no pressure); none has an acceleration or a fluid force yet."""
    tid = wp.tid()
    i = wp.hash_grid_point_id(grid, tid)
    acc[i] = wp.vec3(0.0)
    f_fluid[i] = wp.vec3(0.0)
    if phase[i] == WATER:
        list_water_particle(water_ids, counts, nbr_count, i)
    else:
        rho_sum[i] = p.rho0
        if carried != 0:
            rho[i] = 0.0
        pressure[i] = 0.0


@wp.kernel
def density_pressure(grid: wp.uint64, p: Params, dt: float, carried: int, x: wp.array[wp.vec3],
                     v: wp.array[wp.vec3], phase: wp.array[wp.int32], mass: wp.array[float],
                     rho_prev: wp.array[float], rho_sum: wp.array[float], rho: wp.array[float],
                     pressure: wp.array[float], near_water: wp.array[wp.int32], nbr_ids: wp.array2d[wp.int32],
                     nbr_count: wp.array[wp.int32], water_ids: wp.array[wp.int32],
                     counts: wp.array[wp.int32], blocks: int):
    """Each listed water particle's summed density rho_sum = sum_j m_j W_ij and its pressure: of
    rho_sum (carried 0: rho is rho_sum), or of the density carried from rho_prev (the last
    substep's rho, 0 where a particle was not yet water) by the continuity equation with
    delta-SPH's diffusion, and relaxed toward rho_sum inside the water (carried 1; module
    docstring). Lists the boundary particles within reach (mark_near_water), and each particle's
    neighbours in its row of the table (water_neighbours). The lanes of a block share one
    particle's cells (neighbour_lanes)."""
    b, lane = wp.tid()
    h = p.support_radius_m
    k = b
    while k < counts[0]:
        i = water_ids[k]
        xi = x[i]
        vi = v[i]
        r_i = float(0.0)
        if carried != 0:
            r_i = rho_prev[i]
        s = float(0.0)
        dr = wp.vec2(0.0)
        lo, nc = query_box(xi, h)
        c = lane
        while c < box_cells(nc):
            for j in wp.hash_grid_query(grid, cell_point(lo, nc, c, h), 0.0):
                dx = xi - x[j]
                ph_j = phase[j]
                mark_near_water(j, ph_j, dx, p, near_water)
                record_neighbour(nbr_ids, nbr_count, k, i, j, dx, h)
                s += density_mass(ph_j, mass[j], p) * w_poly6(wp.dot(dx, dx), h)
                if r_i > 0.0 and j != i:
                    r_j = float(0.0)
                    if ph_j == WATER:
                        r_j = rho_prev[j]
                    dr += continuity_terms(dx, vi - v[j], ph_j, mass[j], r_i, r_j, p)
            c += wp.block_dim()
        tot = wp.tile_sum(wp.tile(wp.vec3(s, dr[0], dr[1]), preserve_type=True))[0]
        if lane == 0:
            r_s = p.w_norm * tot[0]
            rho_sum[i] = r_s
            r = r_s
            if carried != 0:
                if r_i == 0.0:
                    r = wp.max(r_s, p.rho0)  # new water (melted, emitted): no history to carry
                else:
                    r = r_i + dt * (tot[1] + 0.5 * p.density_diffusion * h * p.sound_speed * tot[2])
                    if r_s >= FULL_NEIGHBOURHOOD * p.rho0:
                        r += p.density_relaxation * (r_s - r)
                    else:
                        # short of neighbours, not below rho0: an expansion there (a spreading jet, a
                        # splash) is tension, which the equation of state clamps anyway; carried, it
                        # left particles that rejoin the water short of density (a nozzle's jet
                        # reached 490 kg/m^3) and so without pressure
                        r = wp.max(r, p.rho0)
                rho[i] = r
            pressure[i] = pressure_of(r, p)
        k += blocks


@wp.func
def pair_acceleration(xi: wp.vec3, vi: wp.vec3, rho_i: float, pr_i: float,
                      xj: wp.vec3, vj: wp.vec3, mj: float, rho_j: float, pr_j: float, alpha: float,
                      p: Params) -> wp.vec3:
    """Acceleration of water particle i due to particle j (water, or a boundary particle given as
    mass rho0 V_b, density rho0 and mirrored pressure)."""
    xij = xi - xj
    r = wp.length(xij)
    if r >= p.support_radius_m or r < 1.0e-9:
        return wp.vec3(0.0)
    g = p.grad_norm * grad_spiky(xij, r, p.support_radius_m)
    vij = vi - vj
    a = -mj * (pr_i / (rho_i * rho_i) + pr_j / (rho_j * rho_j) +
               artificial_viscosity(xij, vij, r, rho_i, rho_j, alpha, p)) * g
    # Mueller 2003 viscosity: (mu / rho_i) sum m_j (v_j - v_i)/rho_j lap W
    a += (p.mu / rho_i) * mj / rho_j * lap_viscosity(r, p.support_radius_m) * (vj - vi)
    return a


@wp.func
def water_pair_forces(i: int, j: int, xi: wp.vec3, vi: wp.vec3, ph_i: int, rho_i: float, pr_i: float,
                      x: wp.array[wp.vec3], v: wp.array[wp.vec3], phase: wp.array[wp.int32], mass: wp.array[float],
                      rho: wp.array[float], pressure: wp.array[float],
                      p_implicit: wp.array[float], water_friction: wp.array[float], with_tension: int, h2: float,
                      mb: float, p: Params):
    """Neighbour j's part of water particle i's acceleration [m/s^2] and of its Eq. 4 force [N]."""
    ph_j = phase[j]
    a = wp.vec3(0.0)
    ft = wp.vec3(0.0)
    if with_tension != 0:
        ft = tension_term(xi, x[j], ph_i, ph_j, h2, p)
    if ph_j == WATER:
        a = pair_acceleration(xi, vi, rho_i, pr_i, x[j], v[j], mass[j], rho[j], pressure[j], p.alpha_visc, p)
    elif is_boundary(ph_j):
        xj = x[j]
        pb = boundary_pressure(pr_i, p_implicit, i, xi, xj, p)
        a = pair_acceleration(xi, vi, rho_i, pr_i, xj, v[j], mb, p.rho0, pb, p.alpha_wall * water_friction[j], p)
    return a, ft


@wp.func
def react_on_boundary(j: int, phase: wp.array[wp.int32], f_on_water: wp.vec3, f_react: wp.array2d[wp.int64],
                      p: Params):
    """Where j is a boundary particle, minus the force [N] of the pair on the water particle into
    j's reactions: the pair's action and reaction."""
    if is_boundary(phase[j]):
        add_reaction(f_react, j, -f_on_water, p)


@wp.func
def add_pair_forces(i: int, j: int, xi: wp.vec3, vi: wp.vec3, ph_i: int, rho_i: float, pr_i: float, mi: float,
                    x: wp.array[wp.vec3], v: wp.array[wp.vec3], phase: wp.array[wp.int32], mass: wp.array[float],
                    rho: wp.array[float], pressure: wp.array[float], p_implicit: wp.array[float],
                    water_friction: wp.array[float], with_tension: int, h2: float, mb: float, p: Params,
                    f_react: wp.array2d[wp.int64], a: wp.vec3, ft: wp.vec3):
    """(a, ft) with neighbour j's pair added (water_pair_forces), its reaction onto a boundary
    particle j (react_on_boundary): one pair of fluid_forces' walk."""
    aw, fw = water_pair_forces(i, j, xi, vi, ph_i, rho_i, pr_i, x, v, phase, mass, rho, pressure, p_implicit,
                               water_friction, with_tension, h2, mb, p)
    react_on_boundary(j, phase, mi * aw + fw, f_react, p)
    return a + aw, ft + fw


@wp.kernel
def fluid_forces(grid: wp.uint64, p: Params, x: wp.array[wp.vec3], v: wp.array[wp.vec3],
                 phase: wp.array[wp.int32], mass: wp.array[float],
                 rho: wp.array[float], pressure: wp.array[float],
                 p_implicit: wp.array[float], water_friction: wp.array[float],
                 with_tension: int, acc: wp.array[wp.vec3], f_react: wp.array2d[wp.int64],
                 threads_from: int, nbr_ids: wp.array2d[wp.int32], nbr_count: wp.array[wp.int32],
                 water_ids: wp.array[wp.int32], counts: wp.array[wp.int32],
                 blocks: int):
    """acc [m/s^2] of the listed water particles, and the force [N] the water exerts on the boundary
    particles: minus each pair's force on the water particle, added into the boundary particle
    (react_on_boundary, into f_react; apply_reactions adds them to f_fluid). The boundary list was walked for that
    with a grid query of its own per boundary particle, 27 cells each: the same pairs, now read
    from the water's rows, in another order (on the CPU in the water list's).
    with_tension = 1: Eq. 4 as well (interfacial_tension.py's pair terms), over the same neighbours
    in the same loop: what the separate interfacial_tension kernel would add after this one, bit
    for bit in the water's acceleration (the tension summed apart and added last, as that kernel
    adds it; the reactions on the ice come in another order), for one neighbour pass fewer a substep.
    rho: the density the forces use.
    The wall viscosity of a pair is p.alpha_wall times the boundary particle's water_friction.
    p_implicit [Pa]: the running mean of the pressure dfsph's solve applied to each water particle
    (zeros with the weakly compressible models), which bounds the hydrostatic step.
    A water particle walks its row of neighbours where the density pass made one (water_neighbours),
    else its cells; a warp a particle, or a thread a particle from threads_from listed on
    (WaterLists.threads_from: over deep water's slot-major table, as dfsph's iterations)."""
    b, lane = wp.tid()
    h = p.support_radius_m
    h2 = h * h
    mb = boundary_mass(p)
    n_listed = counts[0]
    by_threads = int(n_listed >= threads_from)
    k, k_step = list_walk(b, lane, blocks, by_threads)
    t0, t_step = row_walk(lane, by_threads)
    while k < n_listed:
        i = water_ids[k]
        ph_i = phase[i]
        xi = x[i]
        vi = v[i]
        mi = mass[i]
        rho_i = rho[i]
        pr_i = pressure[i]
        a = wp.vec3(0.0)
        ft = wp.vec3(0.0)  # Eq. 4 [N]
        n = listed_count(nbr_ids, nbr_count, k)
        if n >= 0 and by_threads != 0:
            # (a loop of stride 1 the compiler sees: dfsph.stiffness)
            for t in range(n):
                a, ft = add_pair_forces(i, nbr_ids[k, t], xi, vi, ph_i, rho_i, pr_i, mi, x, v, phase, mass, rho,
                                        pressure, p_implicit, water_friction, with_tension, h2, mb, p, f_react, a, ft)
        elif n >= 0:
            t = t0
            while t < n:
                a, ft = add_pair_forces(i, nbr_ids[k, t], xi, vi, ph_i, rho_i, pr_i, mi, x, v, phase, mass, rho,
                                        pressure, p_implicit, water_friction, with_tension, h2, mb, p, f_react, a, ft)
                t += t_step
        else:
            lo, nc = query_box(xi, h)
            c = t0
            while c < box_cells(nc):
                for j in wp.hash_grid_query(grid, cell_point(lo, nc, c, h), 0.0):
                    if j != i:
                        a, ft = add_pair_forces(i, j, xi, vi, ph_i, rho_i, pr_i, mi, x, v, phase, mass, rho, pressure,
                                                p_implicit, water_friction, with_tension, h2, mb, p, f_react, a, ft)
                c += t_step
        tot = vec6(a[0], a[1], a[2], ft[0], ft[1], ft[2])
        if by_threads == 0:
            tot = wp.tile_sum(wp.tile(tot, preserve_type=True))[0]
        if by_threads != 0 or lane == 0:
            acc[i] = wp.vec3(tot[0], tot[1], tot[2]) + wp.vec3(tot[3], tot[4], tot[5]) / mi
        k += k_step


@wp.func
def stop_at_domain(x: wp.vec3, v: wp.vec3, p: Params):
    """(x, v) of a water particle held inside the domain box: on a face it stays there and loses
    its velocity out of the box. An open face (domain.open_faces) lets it through: the substep's
    drain (drains.py) takes it out of the simulation."""
    for k in range(3):
        if x[k] < p.domain_lo[k] and not face_open(p, k, 0):
            x[k] = p.domain_lo[k]
            v[k] = wp.max(v[k], 0.0)
        if x[k] > p.domain_hi[k] and not face_open(p, k, 1):
            x[k] = p.domain_hi[k]
            v[k] = wp.min(v[k], 0.0)
    return x, v


@wp.kernel
def integrate_water(p: Params, dt: float, phase: wp.array[wp.int32], acc: wp.array[wp.vec3],
                    x_in: wp.array[wp.vec3], v_in: wp.array[wp.vec3],
                    x_out: wp.array[wp.vec3], v_out: wp.array[wp.vec3]):
    """Symplectic Euler for water; the domain box stops particles (normal velocity removed)."""
    i = wp.tid()
    x = x_in[i]
    v = v_in[i]
    if phase[i] == WATER:
        v = v + dt * (acc[i] + p.gravity)
        x, v = stop_at_domain(x + dt * v, v, p)
    x_out[i] = x
    v_out[i] = v


@wp.struct
class Faces:
    """The voxel faces of rigid objects, as the no-penetration pass sees them: open, a bit per
    open face of each rigid particle (model.open_faces, contact.rigid_open_faces; 0 for every
    other particle); collider_of, its collider (-1: none); rot_rel, each collider's rotation
    since it was voxelised (colliders.rot_rel)."""
    open: wp.array[wp.int32]
    collider_of: wp.array[wp.int32]
    rot_rel: wp.array[wp.quat]


@wp.func
def boundary_gap(xij: wp.vec3, open_faces: int, q: wp.quat, rc: float, d: float) -> wp.vec4:
    """(the unit normal from boundary particle j to water particle i, their gap along it) for
    xij = x_i - x_j; a gap of rc or more: j does not hold i off. A rigid particle (open_faces:
    its open voxel faces, in the lattice turned by q) holds off only the water over one of its
    open faces' cells (contact.in_face_cell, half-open, so one particle of a flat face for any
    point over it), along that face's normal (from j's centre out: past it, the face the water
    is least deep behind): to the water a rigid object is its voxels grown by r_c - d/2, with
    flat sides. Held off by the distance from each particle instead, water sank into the square
    gaps between four particles of a wall (0.75 d from each, 0.25 d behind its face) and was
    shot out of them: the fastest particles of a still tank, 0.4 and 0.6 m/s (2026-12-24).
    Ice (which melts and moves) by the distance between the centres."""
    if open_faces != 0:
        if wp.dot(xij, xij) >= rc * rc + 0.5 * d * d:
            return wp.vec4(0.0, 0.0, 0.0, rc)  # (beyond any face cell's reach: most pairs, no rotation)
        xl = wp.quat_rotate_inv(q, xij)
        best = float(-1.0)
        n_lat = wp.vec3(0.0)
        for f in range(6):
            if (open_faces >> f) & 1 != 0:
                nf = lattice_axis(f)
                s = wp.dot(xl, nf)
                if s > best and s > 0.0 and s < rc and in_face_cell(xl - s * nf, nf, d):
                    best = s
                    n_lat = nf
        if best < 0.0:
            return wp.vec4(0.0, 0.0, 0.0, rc)
        n = wp.quat_rotate(q, n_lat)
        return wp.vec4(n[0], n[1], n[2], best)
    r = wp.length(xij)
    if r < 1.0e-9:
        return wp.vec4(0.0, 0.0, 0.0, rc)  # (at it: no direction)
    return wp.vec4(xij[0] / r, xij[1] / r, xij[2] / r, r)


@wp.func
def gap_to(j: int, xi: wp.vec3, rc: float, phase: wp.array[wp.int32], x: wp.array[wp.vec3], faces: Faces,
           p: Params) -> wp.vec4:
    """boundary_gap of water at xi from particle j; rc (none) where j is not a boundary particle,
    or lies beyond any face cell's reach (boundary_gap's own first test; for ice far past rc, and
    no caller reads a gap of rc or more): tested first, so that most candidates' faces, collider
    and rotation are not read."""
    if is_boundary(phase[j]):
        xij = xi - x[j]
        if wp.dot(xij, xij) < rc * rc + 0.5 * p.d * p.d:
            return boundary_gap(xij, faces.open[j], lattice_rotation(faces.collider_of[j], faces.rot_rel), rc, p.d)
    return wp.vec4(0.0, 0.0, 0.0, rc)


@wp.func
def project_from(i: int, j: int, g: wp.vec4, rc: float, vi: wp.vec3, dt: float, mass: wp.array[float],
                 v: wp.array[wp.vec3], f_react: wp.array2d[wp.int64], p: Params):
    """Water particle i at gap g[3] < r_c from boundary particle j along g's normal: (the shift that
    puts it back at r_c, its velocity with the part towards j removed); the momentum taken goes to
    f_react[j]."""
    n = wp.vec3(g[0], g[1], g[2])
    vn = wp.dot(vi - v[j], n)
    if vn < 0.0:
        vi = vi - vn * n
        add_reaction(f_react, j, (mass[i] * vn / dt) * n, p)
    return (rc - g[3]) * n, vi


@wp.func
def closer_than(j: int, xi: wp.vec3, rc: float, phase: wp.array[wp.int32], x: wp.array[wp.vec3], faces: Faces,
                p: Params) -> bool:
    """Whether j is a boundary particle that holds water at xi off (its gap below rc)."""
    return gap_to(j, xi, rc, phase, x, faces, p)[3] < rc


@wp.func
def project_step(i: int, j: int, xi: wp.vec3, vi: wp.vec3, dx: wp.vec3, rc: float, dt: float,
                 phase: wp.array[wp.int32], mass: wp.array[float], x: wp.array[wp.vec3], v: wp.array[wp.vec3],
                 f_react: wp.array2d[wp.int64], faces: Faces, p: Params):
    """One candidate j of a projection of water particle i (first at xi): (the shifts so far, its
    velocity) after j, where j is a boundary particle closer than rc (boundary_gap) at xi, and
    still is where the shifts so far have put it (xi + dx): each projection starts where the one
    before left the particle, so two that hold it off along one normal (a point on the border of
    two face cells, which rounding can give to both) move it once, not twice. (Candidates are
    those close at xi, as the listed pass marks them.)"""
    g = gap_to(j, xi, rc, phase, x, faces, p)
    if g[3] < rc:
        if wp.length_sq(dx) > 0.0:  # (moved by a projection before: the gap where it is now)
            g = gap_to(j, xi + dx, rc, phase, x, faces, p)
        if g[3] < rc:
            shift, vi = project_from(i, j, g, rc, vi, dt, mass, v, f_react, p)
            dx += shift
    return dx, vi


@wp.func
def project_out(grid: wp.uint64, i: int, xi: wp.vec3, vi: wp.vec3, p: Params, dt: float, phase: wp.array[wp.int32],
                mass: wp.array[float], x: wp.array[wp.vec3], v: wp.array[wp.vec3], f_react: wp.array2d[wp.int64],
                faces: Faces):
    """(x, v) of water particle i moved back to r_c = 0.75 d (boundary_gap) from every boundary
    particle closer than that, its velocity towards each removed in turn (in the grid's order: each
    projection sees the position and velocity the one before left); the momentum taken goes to
    f_react of that boundary particle."""
    rc = 0.75 * p.d
    dx = wp.vec3(0.0)
    for j in wp.hash_grid_query(grid, xi, p.support_radius_m):
        dx, vi = project_step(i, j, xi, vi, dx, rc, dt, phase, mass, x, v, f_react, faces, p)
    return xi + dx, vi


@wp.func
def project_out_cells(grid: wp.uint64, i: int, xi: wp.vec3, vi: wp.vec3, lo: wp.vec3i, nc: wp.vec3i, marked: int,
                      p: Params, dt: float, phase: wp.array[wp.int32], mass: wp.array[float], x: wp.array[wp.vec3],
                      v: wp.array[wp.vec3], f_react: wp.array2d[wp.int64], faces: Faces):
    """project_out over only the cells of the query's box whose bit is set in `marked` (those that
    hold a boundary particle closer than r_c), in the query's cell order: the same projections in
    the same order, so the same (x, v) bit for bit, without walking the cells that hold none."""
    rc = 0.75 * p.d
    h = p.support_radius_m
    dx = wp.vec3(0.0)
    for c in range(box_cells(nc)):
        if (marked >> c) & 1 != 0:
            for j in wp.hash_grid_query(grid, cell_point(lo, nc, c, h), 0.0):
                dx, vi = project_step(i, j, xi, vi, dx, rc, dt, phase, mass, x, v, f_react, faces, p)
    return xi + dx, vi


@wp.func
def close_in_cells(grid: wp.uint64, xi: wp.vec3, lo: wp.vec3i, nc: wp.vec3i, lane: int, rc: float, h: float,
                   phase: wp.array[wp.int32], x: wp.array[wp.vec3], faces: Faces, p: Params):
    """This lane's share of the boundary particles closer than rc to xi, over its cells of the
    query's box: (how many, the last one, a bit per cell that holds one)."""
    mine = int(0)
    jc = int(-1)
    cells = int(0)  # bit c: cell c of the box holds one (a box has at most 27 cells)
    c = lane
    while c < box_cells(nc):
        for j in wp.hash_grid_query(grid, cell_point(lo, nc, c, h), 0.0):
            if closer_than(j, xi, rc, phase, x, faces, p):
                mine += 1
                jc = j
                cells = cells | (1 << c)
        c += wp.block_dim()
    return mine, jc, cells


# a water particle that moved less than this [d] in the substep finds its close boundary particles in
# its row of the table (made at the substep's start within 1.01 r_e = 2.02 d): a boundary particle
# within 0.75 d now was within 0.75 + 0.4 + 0.64 = 1.79 d then, boundaries moving at most 0.4 r_e /
# 1.25 a substep (the adaptive CFL counts ice; colliders 0.2 d; Tait's step, the sound speed's)
ROW_MOVE_MAX_OVER_D = wp.constant(0.4)


@wp.kernel
def keep_out_of_boundaries(grid: wp.uint64, p: Params, dt: float, phase: wp.array[wp.int32], mass: wp.array[float],
                           x: wp.array[wp.vec3], v: wp.array[wp.vec3], f_react: wp.array2d[wp.int64], faces: Faces,
                           nbr_ids: wp.array2d[wp.int32], nbr_count: wp.array[wp.int32],
                           water_ids: wp.array[wp.int32], counts: wp.array[wp.int32], blocks: int):
    """No-penetration: a water particle closer than r_c = 0.75 d to a boundary particle is moved
    back to r_c and loses its velocity towards it (relative to the boundary particle's).

    The mirrored pressure vanishes where the water's pressure is clamped to 0 (a thin film, the top
    of a column), and nothing else would stop a particle slipping through the square gap between
    four particles of a one-voxel wall (0.71 d from each). A projection, unlike a penalty force,
    adds no energy: water next to a neighbour that has just frozen is nudged aside, not shot off.
    The grid holds the positions from the start of the substep; boundary particles have not moved
    since (water has, by < 0.4 h, which the query radius h covers).

    The momentum the projection takes from the water goes to the boundary particle (f_react,
    added to f_fluid in the next substep): without it the water leaning on a wall would push it
    with less than its weight (a tank's floor carried 0.86 of the water with dfsph).

    Over the listed water, a block's lanes sharing its row of neighbours, or its cells where it
    moved ROW_MOVE_MAX_OVER_D or more this substep (or has no row): they count the boundary
    particles closer than r_c. None (most water): nothing moves. One: the lane that found it
    projects, which is project_out's result exactly. More (a particle in a wall's square gap, a
    corner, water resting in a hollow of an ice lattice): lane 0 projects in the query's order, as a
    particle's own query would, so each removal sees the one before's velocity, walking only the
    cells the lanes marked as holding one (project_out_cells: lane 0 walking all 27 cells alone was
    the pass's cost, 50-150 us a launch on an H200/H100 wherever water rests on ice); the same
    result bit for bit in all three cases. Counting over the row (35-40 neighbours) instead of the
    27 cells (some 200 candidates) is the same count: the row holds every boundary particle that can
    be that close. (In place: x and v are only read at boundary particles, which this pass does not
    move.)"""
    b, lane = wp.tid()
    rc = 0.75 * p.d
    h = p.support_radius_m
    lim = ROW_MOVE_MAX_OVER_D * p.d
    k = b
    while k < counts[0]:
        i = water_ids[k]
        xi = x[i]
        vi = v[i]
        lo, nc = query_box(xi, h)
        n = listed_count(nbr_ids, nbr_count, k)
        by_row = n >= 0 and dt * dt * wp.dot(vi, vi) < lim * lim
        mine = int(0)
        jc = int(-1)
        cells = int(0)
        if by_row:
            t = lane
            while t < n:
                j = nbr_ids[k, t]
                if closer_than(j, xi, rc, phase, x, faces, p):
                    mine += 1
                    jc = j
                t += wp.block_dim()
        else:
            mine, jc, cells = close_in_cells(grid, xi, lo, nc, lane, rc, h, phase, x, faces, p)
        close = wp.tile_sum(wp.tile(mine))[0]  # (read by every lane: the read synchronises the block)
        if close == 1 and mine == 1:
            g = gap_to(jc, xi, rc, phase, x, faces, p)
            shift, vo = project_from(i, jc, g, rc, vi, dt, mass, v, f_react, p)
            x[i] = xi + shift
            v[i] = vo
        elif close > 1:
            # (every lane takes this branch: close is the block's) the cells are marked by a walk of
            # the box (the row does not say which cell of the grid holds a particle); the lanes'
            # cells are disjoint, so the sum of their bits is the union
            if by_row:
                _m, _j, cells = close_in_cells(grid, xi, lo, nc, lane, rc, h, phase, x, faces, p)
            marked = wp.tile_sum(wp.tile(cells))[0]
            if lane == 0:
                xo, vo = project_out_cells(grid, i, xi, vi, lo, nc, marked, p, dt, phase, mass, x, v, f_react,
                                           faces)
                x[i] = xo
                v[i] = vo
        k += blocks


class WaterLists:
    """The particles the water's passes walk this substep (neighbour_lanes): the water
    (water_ids[:counts[0]]), listed before its density pass. Every listed kernel takes these three
    last. (A list of the boundary particles within the water's reach was walked by the passes of
    the water's force on them until 2026-12-24: those forces are now the reactions of the water's
    own pairs, sph.react_on_boundary and dfsph.push_on_boundary.)
    neighbours: each listed water particle's neighbours, found by its density pass
    (water_neighbours; ``table`` the two arrays the kernels take)."""

    def __init__(self, capacity: int, device, smoothing_factor: float):
        self.neighbours = WaterNeighbours(capacity, smoothing_factor, device)
        self.water_ids = wp.zeros(max(capacity, 1), dtype=wp.int32, device=device)
        self.counts = wp.zeros(1, dtype=wp.int32, device=device)
        self.blocks = block_count(capacity, device)
        # blocks of dfsph's density pass (DENSITY_BLOCKS_PER_SM; bench_ab.py's density_blocks), and
        # the list length from which the fluid forces take a thread a particle (threads_from;
        # bench_ab.py's water_threads)
        self.density_blocks = block_count(capacity, device, DENSITY_BLOCKS_PER_SM)
        self.forces_threads_from = FORCES_THREADS_FROM

    @property
    def table(self) -> tuple[wp.array, wp.array]:
        return self.neighbours.arrays()

    def threads_from(self, n: int) -> int:
        """The list length from which a listed pass takes a thread a particle (list_walk): n where
        the table is stored slot-major (water_neighbours.arrange: deep water, dfsph), never where
        it is row-major (a thread a particle reading row-major rows was slower than the lanes:
        bench/bench_water_rows.py)."""
        return n if self.neighbours.slot_major else NEVER

    def launch(self, kernel, device, inputs, blocks: int | None = None) -> None:
        """kernel(*inputs, water_ids, counts, blocks) over blocks of LANES threads (self.blocks
        unless given), which stride over the list."""
        blocks = self.blocks if blocks is None else blocks
        wp.launch_tiled(kernel, dim=[blocks], device=device,
                        inputs=[*inputs, self.water_ids, self.counts, blocks], block_dim=LANES)


def eval_density_pressure(model, state, grid: wp.HashGrid, rho: wp.array, pressure: wp.array,
                          near_water: wp.array, lists: WaterLists, acc: wp.array, dt: float = 0.0,
                          rho_sum: wp.array | None = None, rho_prev: wp.array | None = None) -> None:
    """Lists the water (lists, cleared here) and the boundary particles within r_e of it (marked
    in near_water, zeroed by the caller); the SPH density of the water and its pressure (the
    equation of state); acc and f_fluid cleared for fluid_forces. With rho_prev (scratch for the
    last substep's rho, copied here), rho is carried over dt by the continuity equation and rho_sum
    is the summed density; without (rho_sum None or rho itself), rho is summed."""
    carried = rho_prev is not None
    if carried:
        wp.copy(rho_prev, rho, count=state.n_sim)
    r_sum = rho_sum if carried else rho
    lists.counts.zero_()
    wp.launch(list_water, dim=state.n_sim, device=model.device, inputs=[
        grid.id, model.params, int(carried), state.phase, r_sum, rho, pressure, acc, state.f_fluid,
        lists.table[1], lists.water_ids, lists.counts])
    lists.launch(density_pressure, model.device, [
        grid.id, model.params, dt, int(carried), state.x, state.v, state.phase, model.mass,
        rho_prev if carried else rho, r_sum, rho, pressure, near_water, *lists.table])


def eval_fluid_forces(model, state, grid: wp.HashGrid, rho: wp.array, pressure: wp.array, p_implicit: wp.array,
                      lists: WaterLists, acc: wp.array, f_react: wp.array, with_tension: bool = False) -> None:
    """Pressure and viscosity: the listed water's accelerations (acc, cleared by the density
    pass) and its reactions on the boundary particles (f_react, fixed point: add_reaction). with_tension: Eq. 4
    too, in the same pass."""
    lists.launch(fluid_forces, model.device, [
        grid.id, model.params, state.x, state.v, state.phase, model.mass, rho, pressure, p_implicit, model.water_friction,
        int(with_tension), acc, f_react, lists.threads_from(lists.forces_threads_from), *lists.table])


def eval_integrate_water(model, state, acc: wp.array, dt: float) -> None:
    """Symplectic Euler for the water particles (gravity added here)."""
    wp.launch(integrate_water, dim=state.n_sim, device=model.device, inputs=[
        model.params, dt, state.phase, acc, state.x, state.v], outputs=[state.x, state.v])


def faces_of(model, rot_rel: wp.array) -> Faces:
    """The rigid objects' voxel faces (Faces) for the no-penetration pass: rot_rel, the colliders'
    rotations since voxelised (colliders.rot_rel: at least one entry)."""
    f = Faces()
    f.open, f.collider_of, f.rot_rel = model.open_faces, model.collider_of, rot_rel
    return f


def eval_keep_out_of_boundaries(model, state, grid: wp.HashGrid, dt: float, f_react: wp.array,
                                lists: WaterLists, faces: Faces) -> None:
    """Project the listed water that came closer than the no-penetration distance to a boundary
    particle (boundary_gap: off a rigid particle's open voxel faces, along their normals); the momentum
    it took is added to f_react of the boundary particles (see apply_reactions)."""
    lists.launch(keep_out_of_boundaries, model.device, [
        grid.id, model.params, dt, state.phase, model.mass, state.x, state.v, f_react, faces, *lists.table])


@wp.kernel
def add_and_clear(p: Params, f_react: wp.array2d[wp.int64], f_fluid: wp.array[wp.vec3]):
    i = wp.tid()
    f = wp.vec3(float(f_react[i, 0]), float(f_react[i, 1]), float(f_react[i, 2])) / p.force_fix
    f_fluid[i] = f_fluid[i] + f
    for k in range(3):
        f_react[i, k] = wp.int64(0)


def apply_reactions(model, state, f_react: wp.array) -> None:
    """The water's reactions on boundary particles (this substep's pairs, the previous substep's
    projections) into their fluid force, and clear."""
    wp.launch(add_and_clear, dim=state.n_sim, device=model.device, inputs=[model.params, f_react, state.f_fluid])

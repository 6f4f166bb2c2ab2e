"""Incompressible pressure for the meltwater: divergence-free SPH (Bender & Koschier 2015, 2017).

Why: weakly compressible SPH (sph.py, ``pressure_model: tait``) keeps density only to ~(v/c)^2
with a numerical sound speed c of a few m/s. A tank of still water then never comes to rest
(acoustic noise of ~5 % of sqrt(g H)), and the substep is bound by the sound speed. DFSPH solves
for the pressure that makes the velocity field divergence-free (once per substep, on v) and the
predicted density equal to the rest density (on the velocity after the other forces), by Jacobi
iterations with the per-particle factor

    alpha_i = 1 / ( (g_w + c g_b) . (g_w + g_b) + sum_{j water} m_i m_j |grad W_ij|^2 ),
    g_w = sum_{j water} m_j grad W_ij,  g_b = sum_{b boundary} m_b grad W_ib

(Bender & Koschier 2017, Eq. 8, in terms of K_i = p_i / rho_i^2, with the boundary's share
weighted by c as in the velocity update below). One iteration:

    density:     rho*_i = rho_i + dt sum_j m_j (v_i - v_j) . grad W_ij,   K_i = max(rho*_i - rho0, 0) alpha_i / dt^2
    divergence:  drho_i = sum_j m_j (v_i - v_j) . grad W_ij,              K_i = max(drho_i, 0) alpha_i / dt
    velocity:    v_i -= dt [ sum_{j water} m_j (K_i + K_j) grad W_ij + sum_{b boundary} m_b c K_i grad W_ib ]

Only compression is resisted (the max): a free surface has a density deficit and no pressure.
Boundaries (ice, rigid) are voxels of volume d^3, mass m_b = rho0 d^3, moving with their own
velocity (as in sph.py). By default (``boundary_pressure: akinci``, Akinci et al. 2012) they
push with K_i once, c = 1; ``mirrored`` and ``extrapolated`` mirror it, K_b = K_i (Band et al.
2018), c = 2, and ``extrapolated`` adds the hydrostatic step as an explicit force
(sph.boundary_pressure, applied with the viscosity before the density solve). With c = 1 the
water leans into every face with half the push a water neighbour would give: a submerged 4-voxel
box feels 0.82 rho g V (extrapolated: 1.03; mirrored alone: 1.36). The force on a boundary
particle is minus the momentum the water took from it, f_b = sum_i m_i m_b c K_i grad W_ib summed
over every iteration of both solves (kept in ``k_sum``): the same action and reaction as the
weakly compressible solver, so ice floats by the pressure of the water on it.

The iterations stop when the mean density error (or divergence error times dt) over the water is
below the tolerance, checked on the device, which ends the loop (wp.capture_while). Gradients
and densities come from one kernel, the lattice-calibrated cubic spline (w_density, grad_w).
"""

from __future__ import annotations

import warp as wp

from .params import ICE, WATER, Params, add_reaction, grad_cubic, w_cubic
from .neighbour_lanes import (DENSITY_THREADS_FROM, THREADS_FROM, box_cells, cell_point, list_walk, query_box, row_walk,
                              tiled_blocks, vec8)
from .sph import (FULL_NEIGHBOURHOOD, WaterLists, boundary_mass, density_mass, is_boundary, mark_near_water,
                  stop_at_domain)
from .water_neighbours import NEIGHBOUR_REACH2, list_water_particle, listed_count, record_neighbour, record_own_neighbour

wp.set_module_options({"enable_backward": False})

# the solve's state on the device: the iterations applied as this iteration's passes read them
# and as its decision left them (the host reads the latter), the mean error of the last decision,
# the Chebyshev weight omega likewise (1 without the acceleration), and the stiffness passes made
# so far, over every solve (likewise; never reset), whose parity picks which of two sets of
# partial sums a pass adds its error into: a pass adds into one set and clears the other for the
# next pass, so each set is clean when its pass comes, in a solve's first iteration too, and no
# solve's start clears them (one thread clearing them all in the pass before a solve made that
# pass up to 0.25 ms slower a launch: the statue, NVIDIA H100, 2026-12-25). The decision
# (converged? the next omega) is taken by every thread of the passes after the stiffness pass from
# slots no thread of that launch writes, and written by one thread into slots none of them reads:
# no pass of one iteration reads what it writes, so no launch of its own is needed (a one-thread
# check_converged launch per iteration was the most frequent node of a step)
ITERATIONS, ITERATIONS_NEXT, LAST_ERROR, OMEGA, OMEGA_NEXT, PASSES, PASSES_NEXT = 0, 1, 2, 3, 4, 5, 6
# the stiffness pass's blocks add their error into ERR_SPREAD partial sums by block (b %
# ERR_SPREAD), not one: some 2,000 blocks of one warp ending together on two addresses queued their
# atomic adds (the pass cost 25 us a launch where the application, with none, cost 15: the heater,
# NVIDIA H100, 2026-12-24). The water counted is the list's length (every listed particle adds one
# error), so no count is summed
ERR_SPREAD = wp.constant(32)
ERR_PART = wp.constant(7)
ERR_SLOTS = ERR_PART + 2 * ERR_SPREAD
WARM_STAYS_FROM = wp.constant(2)  # a warm density solve of this many iterations keeps the next warm (keep_warm)
IMPLICIT_PRESSURE_MEMORY = wp.constant(10.0)  # substeps over which p_implicit averages (pressure_on_boundaries)


@wp.func
def boundary_share(p: Params) -> float:
    """c: how many times a boundary particle's push counts K_i (1: akinci, 2: mirrored), in the
    velocity update, the boundary forces and alpha alike (see the module)."""
    return 1.0 + p.boundary_mirror


@wp.func
def grad_w(xij: wp.vec3, p: Params) -> wp.vec3:
    """Gradient of w_density: its exact derivative (same kernel, same calibration), so that the
    density a solve predicts, rho + dt sum m (v_i - v_j) . grad W, is the density the next substep
    computes at the moved positions. With poly6 densities and spiky gradients (sph.py's pair) the
    two disagreed and every solve corrected a mismatch: a tank of still water with no artificial
    viscosity kept an RMS speed of 15 % of sqrt(g H); with this pair, 3.7 % and falling."""
    return p.cubic_norm * grad_cubic(xij, wp.length(xij), p.support_radius_m)


@wp.func
def w_density(xij: wp.vec3, p: Params) -> float:
    """Cubic spline of support r_e (as in Bender & Koschier's own code), divided by its sum over
    the voxel lattice (0.99997 at r_e = 2 d) so that a full block is at rest density exactly."""
    return p.cubic_norm * w_cubic(wp.length(xij), p.support_radius_m)


@wp.kernel
def list_water(grid: wp.uint64, p: Params, phase: wp.array[wp.int32], rho: wp.array[float], alpha: wp.array[float],
               k: wp.array[float], k_sum: wp.array[float], k_warm: wp.array[float], acc: wp.array[wp.vec3],
               f_fluid: wp.array[wp.vec3], nbr_count: wp.array[wp.int32], water_ids: wp.array[wp.int32],
               counts: wp.array[wp.int32]):
    """The water particles, in grid order, into the list the passes walk (neighbour_lanes), each
    with an empty row of neighbours (water_neighbours); the
    others at rest density with no factor, no stiffness and no warm start (keep_warm leaves them
    none either: set here too, so that a substep with no water, whose solves are skipped
    (Solver.skip_dry_water), leaves what a solve would); no pressure applied, acceleration or
    fluid force yet."""
    tid = wp.tid()
    i = wp.hash_grid_point_id(grid, tid)
    k_sum[i] = 0.0
    acc[i] = wp.vec3(0.0)
    f_fluid[i] = wp.vec3(0.0)
    if phase[i] == WATER:
        list_water_particle(water_ids, counts, nbr_count, i)
    else:
        rho[i] = p.rho0
        alpha[i] = 0.0
        k[i] = 0.0
        k_warm[i] = 0.0


@wp.kernel
def density_alpha(grid: wp.uint64, p: Params, x: wp.array[wp.vec3], phase: wp.array[wp.int32],
                  mass: wp.array[float], rho: wp.array[float], alpha: wp.array[float],
                  near_water: wp.array[wp.int32], err: wp.array[float], running: wp.array[wp.int32],
                  threads_from: int, terms: wp.array2d[wp.vec4], nbr_ids: wp.array2d[wp.int32],
                  nbr_count: wp.array[wp.int32], water_ids: wp.array[wp.int32], counts: wp.array[wp.int32],
                  blocks: int):
    """SPH density of the listed water (boundaries counted with their voxel volume) and the DFSPH
    factor; the lanes of a block share one particle's cells (neighbour_lanes), or from threads_from
    listed particles on (PressureSolver.density_threads_from) a thread takes one (list_walk, as the
    iterations do: the pour's 59k water had a warp take ~28 particles in turn). Each neighbour
    within reach goes into the particle's row of the table (water_neighbours): a thread that owns
    its row counts its slots itself, without the atomic adds lanes sharing a row need. Its first
    thread resets the solve state for the divergence solve (reset_solve: a launch of its own
    saved)."""
    b, lane = wp.tid()
    if b == 0 and lane == 0:
        reset_solve(err, running)
    h = p.support_radius_m
    n_listed = counts[0]
    by_threads = int(n_listed >= threads_from)
    q, q_step = list_walk(b, lane, blocks, by_threads)
    c0, c_step = row_walk(lane, by_threads)
    while q < n_listed:
        i = water_ids[q]
        xi = x[i]
        mi = mass[i]
        s = float(0.0)
        g_w = wp.vec3(0.0)
        g_b = wp.vec3(0.0)
        g2 = float(0.0)
        listed = int(0)  # (a thread's own count of its row)
        lo, nc = query_box(xi, h)
        c = c0
        while c < box_cells(nc):
            for j in wp.hash_grid_query(grid, cell_point(lo, nc, c, h), 0.0):
                dx = xi - x[j]
                # ~6 in 7 of the 27 cells' candidates lie beyond reach, where every term below is
                # exactly zero (w and grad W vanish from r_e on, and nothing is marked or listed
                # past NEIGHBOUR_REACH2): their phase and mass are not loaded (the same sums, bit
                # for bit)
                if wp.dot(dx, dx) < NEIGHBOUR_REACH2 * h * h:
                    ph = phase[j]
                    mj = density_mass(ph, mass[j], p)
                    mark_near_water(j, ph, dx, p, near_water)
                    s += mj * w_density(dx, p)
                    slot = int(-1)
                    if by_threads != 0:
                        slot, listed = record_own_neighbour(nbr_ids, q, i, j, dx, h, listed)
                    else:
                        slot = record_neighbour(nbr_ids, nbr_count, q, i, j, dx, h)
                    if slot >= 0 and q < terms.shape[0]:
                        terms[q, slot] = pair_term(ph, mj, dx, p)
                    if j != i and mj > 0.0:
                        g = mj * grad_w(dx, p)
                        if ph == WATER:
                            g_w += g
                            g2 += mi / mj * wp.dot(g, g)
                        else:
                            g_b += g
            c += c_step
        tot = vec8(s, g_w[0], g_w[1], g_w[2], g_b[0], g_b[1], g_b[2], g2)
        if by_threads != 0:
            if q < nbr_count.shape[0]:
                nbr_count[q] = listed
        else:
            tot = wp.tile_sum(wp.tile(tot, preserve_type=True))[0]
        if by_threads != 0 or lane == 0:
            rho[i] = tot[0]
            gw = wp.vec3(tot[1], tot[2], tot[3])
            gb = wp.vec3(tot[4], tot[5], tot[6])
            # d rho*_i / d K_i over dt^2: the boundary's push is (1 + mirror) K_i; never below the
            # water's own term (g_w and g_b nearly cancel in a full neighbourhood)
            den = wp.max(wp.dot(gw + boundary_share(p) * gb, gw + gb), 0.0) + tot[7]
            a = float(0.0)
            if den > 1.0e-12 * mi * mi / (p.d * p.d * p.d * p.d * p.d * p.d * p.d * p.d):
                a = 1.0 / den
            alpha[i] = a
        q += q_step


@wp.func
def reset_solve(err: wp.array[float], running: wp.array[wp.int32]):
    """A solve's state at its start: no iterations, omega 1, the loop running (the passes' count
    and the partial sums go on)."""
    err[ITERATIONS] = 0.0
    err[ITERATIONS_NEXT] = 0.0
    err[LAST_ERROR] = 0.0
    err[OMEGA] = 1.0
    err[OMEGA_NEXT] = 1.0
    running[0] = 1


@wp.kernel
def begin_solve(err: wp.array[float], running: wp.array[wp.int32]):
    """reset_solve on its own (the substep's passes before a solve do it in their first thread)."""
    reset_solve(err, running)


@wp.func
def pair_term(ph: int, mj: float, dx: wp.vec3, p: Params) -> wp.vec4:
    """What a pair contributes to the solves' iterations that stands while the positions do
    (dx = x_i - x_j; mj = density_mass): grad W_ij, and in w the neighbour's mass in the rate,
    negative for a boundary (whose push is m_b c K_i, without K_j), 0 for a particle that neither
    weighs nor pushes. Kept in the table beside j (WaterNeighbours.terms), so that an iteration
    reads it in the row's order instead of gathering x_j, its phase and mass and evaluating the
    kernel's gradient again; rate_term_kept and push_term_kept give the same floats as
    rate_term and push_term."""
    g = grad_w(dx, p)
    w = mj
    if is_boundary(ph):
        w = -mj
    return wp.vec4(g[0], g[1], g[2], w)


@wp.func
def rate_term_kept(t: wp.vec4, vi: wp.vec3, vj: wp.vec3) -> float:
    """rate_term from a kept pair term."""
    return wp.abs(t[3]) * wp.dot(vi - vj, wp.vec3(t[0], t[1], t[2]))


@wp.func
def push_term_kept(j: int, t: wp.vec4, ki: float, dt: float, k: wp.array[float], p: Params) -> wp.vec3:
    """push_term from a kept pair term (K_j read only for water)."""
    w = t[3]
    g = wp.vec3(t[0], t[1], t[2])
    # both coefficients, then a select: no branch, so the lanes of a warp whose slot s holds water
    # for some and a boundary for others do not take both paths in turn, and K_j (a boundary's or
    # an inert particle's is 0 and unused) is loaded unconditionally, in flight with the row's
    # next loads; the same floats as the branches (each product evaluated as before, then times g;
    # an inert neighbour's exactly 0)
    c_water = dt * w * (ki + k[j])
    c_boundary = dt * (-w) * boundary_share(p) * ki
    return wp.where(w != 0.0, wp.where(w > 0.0, c_water, c_boundary) * g, wp.vec3(0.0))


@wp.func
def rate_term(j: int, xi: wp.vec3, vi: wp.vec3, x: wp.array[wp.vec3], v: wp.array[wp.vec3],
              phase: wp.array[wp.int32], mass: wp.array[float], p: Params) -> float:
    """Neighbour j's part of D rho_i / Dt [kg/(m^3 s)]."""
    return density_mass(phase[j], mass[j], p) * wp.dot(vi - v[j], grad_w(xi - x[j], p))


@wp.kernel
def stiffness(grid: wp.uint64, p: Params, dt: float, divergence: int, x: wp.array[wp.vec3], v: wp.array[wp.vec3],
              phase: wp.array[wp.int32], mass: wp.array[float], rho: wp.array[float], alpha: wp.array[float],
              err: wp.array[float], k: wp.array[float], rho_cheb: float, cheb_start: int, k_eff: wp.array[float],
              threads_from: int, terms: wp.array2d[wp.vec4], nbr_ids: wp.array2d[wp.int32],
              nbr_count: wp.array[wp.int32], water_ids: wp.array[wp.int32], counts: wp.array[wp.int32], blocks: int):
    """K_i of one Jacobi iteration from the current velocities, for the listed water, from
    D rho_i / Dt = sum_j m_j (v_i - v_j) . grad W_ij [kg/(m^3 s)] (boundaries at their velocity),
    over the particle's row of neighbours (or its cells where it has none); the error summed in err,
    once a block (a block's sum, in list order: one atomic add per block, not per particle, where
    36k particles adding into one slot cost 0.1 ms an iteration on an H100). A warp a particle
    while the list is shorter than threads_from, a thread a particle from there on
    (neighbour_lanes.list_walk). With rho_cheb > 0, K is Chebyshev's K~ (chebyshev_step; k_eff:
    the last K~)."""
    b, lane = wp.tid()
    h = p.support_radius_m
    par = int(err[PASSES_NEXT]) % 2
    # this iteration's omega, from the last decision (the _NEXT slots: block 0 copies them below)
    w = chebyshev_weight(int(err[ITERATIONS_NEXT]) + 1, err[OMEGA_NEXT], rho_cheb, cheb_start)
    if b == 0:
        # the last decision becomes what this iteration's passes read; the other set is cleared
        # for the next pass (the last one read it)
        if lane == 0:
            err[ITERATIONS] = err[ITERATIONS_NEXT]
            err[OMEGA] = err[OMEGA_NEXT]
            err[PASSES] = err[PASSES_NEXT]
        c = lane
        while c < ERR_SPREAD:
            err[ERR_PART + (1 - par) * ERR_SPREAD + c] = 0.0
            c += wp.block_dim()
    n_listed = counts[0]
    by_threads = int(n_listed >= threads_from)
    q, q_step = list_walk(b, lane, blocks, by_threads)
    first = q - lane * by_threads  # (the block's first entry)
    s0, s_step = row_walk(lane, by_threads)
    e_sum = float(0.0)
    while q < n_listed:
        i = water_ids[q]
        vi = v[i]
        r = float(0.0)
        n = listed_count(nbr_ids, nbr_count, q)
        if n >= 0 and q < terms.shape[0] and by_threads != 0:
            # (a loop of stride 1 the compiler sees, not row_walk's stride known only at run time:
            # bench_water_rows.py's thread_slot against while_slot)
            for s in range(n):
                r += rate_term_kept(terms[q, s], vi, v[nbr_ids[q, s]])
        elif n >= 0 and q < terms.shape[0]:
            s = s0
            while s < n:
                r += rate_term_kept(terms[q, s], vi, v[nbr_ids[q, s]])
                s += s_step
        elif n >= 0:
            xi = x[i]  # (loaded only where the terms are computed again)
            s = s0
            while s < n:
                r += rate_term(nbr_ids[q, s], xi, vi, x, v, phase, mass, p)
                s += s_step
        else:
            xi = x[i]
            lo, nc = query_box(xi, h)
            c = s0
            while c < box_cells(nc):
                for j in wp.hash_grid_query(grid, cell_point(lo, nc, c, h), 0.0):
                    if j != i:
                        r += rate_term(j, xi, vi, x, v, phase, mass, p)
                c += s_step
        rate = r
        if by_threads == 0:
            rate = wp.tile_sum(wp.tile(r))[0]
        if by_threads != 0 or lane == 0:
            kk = float(0.0)
            e = float(0.0)
            if divergence != 0:
                # a particle short of neighbours (free surface, a drop) is left alone: its density
                # deficit is no compression, and pushing it would blow a surface apart
                if rho[i] >= p.rho0:
                    e = wp.max(rate, 0.0)
                    kk = e * alpha[i] / dt
                e = e * dt
            else:
                e = wp.max(rho[i] + dt * rate - p.rho0, 0.0)
                kk = e * alpha[i] / (dt * dt)
            if rho_cheb > 0.0:
                kk = chebyshev_step(i, kk, w, k_eff)
            k[i] = kk
            e_sum += e / p.rho0
        q += q_step
    if by_threads != 0:
        e_sum = wp.tile_sum(wp.tile(e_sum))[0]
    if lane == 0 and first < n_listed:
        wp.atomic_add(err, ERR_PART + par * ERR_SPREAD + b % ERR_SPREAD, e_sum)


@wp.func
def error_sum_part(err: wp.array[float], lane: int, lanes: int) -> float:
    """Lane's share of this iteration's error sum (its partial sums lane, lane + lanes, ...): the
    shares of lanes 0 .. lanes - 1 add up to the whole (a tile_sum in a tiled pass; lane 0 of 1
    takes all)."""
    par = int(err[PASSES]) % 2
    e = float(0.0)
    c = lane
    while c < ERR_SPREAD:
        e += err[ERR_PART + par * ERR_SPREAD + c]
        c += lanes
    return e


@wp.func
def chebyshev_weight(it: int, w_prev: float, rho_cheb: float, cheb_start: int) -> float:
    """omega of the it-th iteration (w_prev: the one before's) of Chebyshev's semi-iteration
    (Golub & Varga 1961; for position-based solvers Wang 2015): omega_1 = 1, omega_2 =
    2 / (2 - rho^2), omega_{k+1} = 4 / (4 - rho^2 omega_k), counted from iteration cheb_start on
    (solver.pressure_chebyshev_start_iteration): a solve that needs only a few (shallow water)
    stays plain Jacobi. 1 with rho_cheb 0. A function of the iteration count alone, so the
    stiffness pass applies it as it computes K (chebyshev_step) and decide records it."""
    w = float(1.0)
    if rho_cheb > 0.0:
        n_it = it - cheb_start
        if n_it == 2:
            w = 2.0 / (2.0 - rho_cheb * rho_cheb)
        elif n_it > 2:
            w = 4.0 / (4.0 - rho_cheb * rho_cheb * w_prev)
    return w


@wp.func
def decide(err: wp.array[float], e_sum: float, n_water: int, tolerance: float, min_iterations: int,
           max_iterations: int, rho_cheb: float, cheb_start: int):
    """This iteration's decision from its stiffness pass's error (e_sum, summed from the slots no
    pass after it writes: error_sum_part) over the n_water listed: (converged, the mean error, the
    iterations applied after it, whether the loop stops, omega). The error is that of the velocities
    before this iteration's correction: below the tolerance (after the minimum number of
    corrections), the correction is not applied and the solve ends; otherwise this iteration's
    correction is applied, and it is the last one at max_iterations."""
    it = int(err[ITERATIONS])
    e = float(0.0)
    if n_water > 0:
        e = e_sum / float(n_water)
    w = err[OMEGA]
    if it >= min_iterations and e <= tolerance:
        return True, e, it, True, w
    it += 1
    w = chebyshev_weight(it, w, rho_cheb, cheb_start)
    return False, e, it, it >= max_iterations, w


@wp.func
def record_decision(err: wp.array[float], running: wp.array[wp.int32], e: float, it: int, stop: bool, w: float):
    """The decision into the slots the next stiffness pass (and the host) read."""
    err[LAST_ERROR] = e
    err[ITERATIONS_NEXT] = float(it)
    err[OMEGA_NEXT] = w
    err[PASSES_NEXT] = wp.float32(int(err[PASSES] + 1.0) % 2)
    if stop:
        running[0] = 0


@wp.func
def chebyshev_step(i: int, kk: float, w: float, k_eff: wp.array[float]) -> float:
    """Chebyshev's step on the stiffness: K~_k = omega K_k + (omega - 1) K~_{k-1}, into k_eff. The
    velocity update is linear in K with the positions fixed, so applying K~ is the semi-iteration
    v_{k+1} = omega (v_k + dv(K_k) - v_{k-1}) + v_{k-1} exactly, and k_sum, summed from K~, stays
    the momentum the water took from the boundaries. K~ >= 0 (omega >= 1 and K >= 0): it only
    pushes, as plain Jacobi does. Taken in the stiffness pass as it sets K (a pass of its own
    over every particle was one launch more an iteration, even where omega is still 1); where the
    application then finds the solve converged, K and K~ are not applied. A solve's first
    iterations have omega 1 (chebyshev_weight), where K~ is K whatever k_eff held (finite: 0 times
    it adds nothing), so no solve clears k_eff first."""
    kt = w * kk + (w - 1.0) * k_eff[i]
    k_eff[i] = kt
    return kt


@wp.func
def push_term(j: int, xi: wp.vec3, ki: float, dt: float, x: wp.array[wp.vec3], phase: wp.array[wp.int32],
              mass: wp.array[float], k: wp.array[float], p: Params) -> wp.vec3:
    """What neighbour j takes from v_i in one iteration: dt m_j (K_i + K_j) grad W_ij, or for a
    boundary dt m_b c K_i grad W_ib [m/s]."""
    ph = phase[j]
    if ph == WATER:
        return dt * mass[j] * (ki + k[j]) * grad_w(xi - x[j], p)
    if is_boundary(ph):
        return dt * boundary_mass(p) * boundary_share(p) * ki * grad_w(xi - x[j], p)
    return wp.vec3(0.0)


@wp.kernel
def apply_stiffness(grid: wp.uint64, p: Params, dt: float, x: wp.array[wp.vec3], phase: wp.array[wp.int32],
                    mass: wp.array[float], k: wp.array[float], err: wp.array[float], check: int, tolerance: float,
                    min_iterations: int, max_iterations: int, rho_cheb: float, cheb_start: int,
                    running: wp.array[wp.int32],
                    v: wp.array[wp.vec3], k_sum: wp.array[float], warm_on: wp.array[wp.int32], threads_from: int,
                    terms: wp.array2d[wp.vec4],
                    nbr_ids: wp.array2d[wp.int32], nbr_count: wp.array[wp.int32], water_ids: wp.array[wp.int32],
                    counts: wp.array[wp.int32], blocks: int):
    """v_i -= dt sum_j m_j (K_i + K_j) grad W_ij (boundaries: m_b (1 + mirror) K_i) for the listed
    water, over its row of neighbours (or its cells); K_i is added to k_sum (the boundary forces).
    check: 1 in a solve's loop, where this iteration's decision (decide) is taken here and its
    first thread records it; 0 applies K without one (the warm start's application, which returns
    at once where the solve starts cold: warm_on 0). A warp or a thread a particle as in stiffness."""
    b, lane = wp.tid()
    if check == 0 and warm_on[0] == 0:
        return
    if check != 0:
        e_sum = wp.tile_sum(wp.tile(error_sum_part(err, lane, wp.block_dim())))[0]
        done, e, it, stop, w = decide(err, e_sum, counts[0], tolerance, min_iterations, max_iterations, rho_cheb,
                                      cheb_start)
        if b == 0 and lane == 0:
            record_decision(err, running, e, it, stop, w)
        if done:
            return
    h = p.support_radius_m
    n_listed = counts[0]
    by_threads = int(n_listed >= threads_from)
    q, q_step = list_walk(b, lane, blocks, by_threads)
    s0, s_step = row_walk(lane, by_threads)
    while q < n_listed:
        i = water_ids[q]
        ki = k[i]
        dv = wp.vec3(0.0)
        n = listed_count(nbr_ids, nbr_count, q)
        if n >= 0 and q < terms.shape[0] and by_threads != 0:
            for s in range(n):  # (as in stiffness)
                dv -= push_term_kept(nbr_ids[q, s], terms[q, s], ki, dt, k, p)
        elif n >= 0 and q < terms.shape[0]:
            s = s0
            while s < n:
                dv -= push_term_kept(nbr_ids[q, s], terms[q, s], ki, dt, k, p)
                s += s_step
        elif n >= 0:
            xi = x[i]  # (as in stiffness)
            s = s0
            while s < n:
                dv -= push_term(nbr_ids[q, s], xi, ki, dt, x, phase, mass, k, p)
                s += s_step
        else:
            xi = x[i]
            lo, nc = query_box(xi, h)
            c = s0
            while c < box_cells(nc):
                for j in wp.hash_grid_query(grid, cell_point(lo, nc, c, h), 0.0):
                    if j != i:
                        dv -= push_term(j, xi, ki, dt, x, phase, mass, k, p)
                c += s_step
        tot = dv
        if by_threads == 0:
            tot = wp.tile_sum(wp.tile(dv, preserve_type=True))[0]
        if by_threads != 0 or lane == 0:
            k_sum[i] = k_sum[i] + ki
            v[i] = v[i] + tot
        q += q_step


@wp.func
def warm_start(i: int, p: Params, phase: wp.array[wp.int32], rho: wp.array[float], warm_on: wp.array[wp.int32],
               k_warm: wp.array[float], k_sum: wp.array[float], k_before: wp.array[float], k: wp.array[float]):
    """The density solve starts from half the pressure the previous substep's solve applied (warm
    start, Bender & Koschier 2017): water at rest needs the same hydrostatic impulse every substep,
    which Jacobi iterations would otherwise rebuild from nothing, a column's depth at a time. Half:
    the iterations only add pressure (compression is resisted, expansion is not), so a full warm
    start could never come down again (a tank blew up); with half, a pressure that is no longer
    needed fades by half each substep, and one that is needed is topped up. Only inside the
    water (summed density at least FULL_NEIGHBOURHOOD rho0), where a column's weight is: a film,
    a drop or a free surface starts cold, as its pressure is an impact's or a splash's, gone by
    the next substep (warm there too, the heater's films, NVIDIA H100, 2026-12-25, ran faster and
    took 40 substeps a step instead of 32). And only once the last density solve took at least
    pressure_warm_start_from_iterations (warm_on, keep_warm): where water is shallow a cold solve
    needs a few iterations anyway, and the warm start still sped the films up a little (the heater
    warm inside the water only: 40 substeps, 18.3 ms a step; cold 32, 16.7; NVIDIA H200,
    2026-12-25)."""
    k_before[i] = k_sum[i]
    kk = float(0.0)
    if warm_on[0] != 0 and phase[i] == WATER and rho[i] >= FULL_NEIGHBOURHOOD * p.rho0:
        kk = 0.5 * k_warm[i]
    k[i] = kk


@wp.func
def keep_warm(i: int, err: wp.array[float], from_iterations: int, k_sum: wp.array[float], k_before: wp.array[float],
              k_warm: wp.array[float], warm_on: wp.array[wp.int32]):
    """What this substep's density solve applied in all (warm start and iterations), for the next;
    and whether the next starts warm: this one took at least from_iterations, or, started warm,
    at least WARM_STAYS_FROM (2). The warm start itself lowers the count it is judged by, so the
    margin to go cold is wide: with a quarter of from_iterations (3), the 10 x 10 x 10 test tank,
    whose cold solves take ~7 and now and then 10 or more, went warm and cold in turn, took as many
    iterations as cold (140 a step) and was noisier than either (RMS at most 0.56 % of sqrt(g H)
    after 1 s; cold 0.45 %, warm throughout 0.46 %; CPU, 2026-12-25); with a half (5), the 20-voxel
    tank went cold every few substeps. A solve that ends at its first iteration is shallow water
    again (a drained pool, films), where the warm start sped the films up."""
    if i == 0:
        it = int(err[ITERATIONS_NEXT])
        on = it >= from_iterations or (warm_on[0] != 0 and it >= WARM_STAYS_FROM)
        warm_on[0] = wp.where(on, 1, 0)
    k_warm[i] = k_sum[i] - k_before[i]


@wp.func
def implicit_pressure(p: Params, i: int, k_sum: wp.array[float], p_implicit: wp.array[float]):
    """A water particle keeps a running mean of the pressure applied to it, rho0^2 sum K, in
    p_implicit [Pa], over about IMPLICIT_PRESSURE_MEMORY substeps (sph.boundary_pressure bounds the
    hydrostatic step with it): one substep's sum is a noisy estimate, zero whenever a solve had
    nothing to correct, and a bound that dropped to zero then let the step vanish for a substep and
    kicked the water (a submerged box felt a sideways force of 0.4 rho g V)."""
    p_implicit[i] = p_implicit[i] + (p.rho0 * p.rho0 * k_sum[i] - p_implicit[i]) / IMPLICIT_PRESSURE_MEMORY


@wp.func
def push_on_boundary(j: int, xi: wp.vec3, mki: float, x: wp.array[wp.vec3], phase: wp.array[wp.int32], p: Params,
                     f_react: wp.array2d[wp.int64]):
    """Where j is a boundary particle, what water particle i's pressure does to it [N],
    m_i m_b (1 + mirror) K_i grad W_ij (mki = m_i K_i, K summed over the substep's iterations), into
    j's reactions (params.add_reaction: several water particles share a boundary particle)."""
    if is_boundary(phase[j]):
        add_reaction(f_react, j, mki * boundary_mass(p) * boundary_share(p) * grad_w(xi - x[j], p), p)


@wp.kernel
def pressure_on_boundaries(grid: wp.uint64, p: Params, x: wp.array[wp.vec3], phase: wp.array[wp.int32],
                           mass: wp.array[float], k_sum: wp.array[float], f_react: wp.array2d[wp.int64],
                           threads_from: int, nbr_ids: wp.array2d[wp.int32], nbr_count: wp.array[wp.int32],
                           water_ids: wp.array[wp.int32],
                           counts: wp.array[wp.int32], blocks: int):
    """f_b += sum_i m_i m_b (1 + mirror) K_i grad W_ib: what the pressure of the water does to the
    boundary particles [N] (minus the momentum per second the boundary gave the water), from each
    listed water particle's row of neighbours (or its cells), the reaction of the push its velocity
    took (push_term). The boundary list was walked for it, a grid query of 27 cells per boundary
    particle: the same pairs, now in another order (on the CPU the water list's). A warp a
    particle, or a thread a particle from threads_from listed on (WaterLists.threads_from); the
    reactions are fixed point, so their sums do not depend on the order either way."""
    b, lane = wp.tid()
    h = p.support_radius_m
    n_listed = counts[0]
    by_threads = int(n_listed >= threads_from)
    q, q_step = list_walk(b, lane, blocks, by_threads)
    s0, s_step = row_walk(lane, by_threads)
    while q < n_listed:
        i = water_ids[q]
        mki = mass[i] * k_sum[i]
        if mki != 0.0:
            xi = x[i]
            n = listed_count(nbr_ids, nbr_count, q)
            if n >= 0:
                s = s0
                while s < n:
                    push_on_boundary(nbr_ids[q, s], xi, mki, x, phase, p, f_react)
                    s += s_step
            else:
                lo, nc = query_box(xi, h)
                c = s0
                while c < box_cells(nc):
                    for j in wp.hash_grid_query(grid, cell_point(lo, nc, c, h), 0.0):
                        if j != i:
                            push_on_boundary(j, xi, mki, x, phase, p, f_react)
                    c += s_step
        q += q_step


@wp.kernel
def advance_velocity(p: Params, dt: float, phase: wp.array[wp.int32], acc: wp.array[wp.vec3], v: wp.array[wp.vec3],
                     err: wp.array[float], running: wp.array[wp.int32], warm: int, rho: wp.array[float],
                     warm_on: wp.array[wp.int32], k_warm: wp.array[float], k_sum: wp.array[float],
                     k_before: wp.array[float], k: wp.array[float]):
    """v* = v + dt (a_non-pressure + g) for the water; the first thread resets the solve state for
    the density solve that follows (reset_solve); with the warm start (warm), its stiffness
    (warm_start: in this pass, not a launch of its own)."""
    i = wp.tid()
    if i == 0:
        reset_solve(err, running)
    if warm != 0:
        warm_start(i, p, phase, rho, warm_on, k_warm, k_sum, k_before, k)
    if phase[i] == WATER:
        v[i] = v[i] + dt * (acc[i] + p.gravity)


@wp.kernel
def advance_position(p: Params, dt: float, phase: wp.array[wp.int32], x: wp.array[wp.vec3], v: wp.array[wp.vec3],
                     k_sum: wp.array[float], p_implicit: wp.array[float], warm: int, err: wp.array[float],
                     from_iterations: int, k_before: wp.array[float], k_warm: wp.array[float],
                     warm_on: wp.array[wp.int32]):
    """x += dt v for the water; the domain box stops particles (normal velocity removed). The
    substep's applied pressure into p_implicit's running mean (implicit_pressure) in the same pass,
    and with the warm start (warm) what the density solve applied, for the next (keep_warm)."""
    i = wp.tid()
    if warm != 0:
        keep_warm(i, err, from_iterations, k_sum, k_before, k_warm, warm_on)
    if phase[i] != WATER:
        return
    implicit_pressure(p, i, k_sum, p_implicit)
    vi = v[i]
    xi, vi = stop_at_domain(x[i] + dt * vi, vi, p)
    x[i] = xi
    v[i] = vi


class PressureSolver:
    """DFSPH's work arrays and the two solves (the Solver calls them in this order each substep:
    density_alpha, divergence, [other forces], advance_velocity, density, boundary forces,
    advance_position)."""

    def __init__(self, model):
        dev, cap = model.device, model.capacity
        sv = model.scene.solver
        self.model = model
        self.alpha = wp.zeros(cap, dtype=float, device=dev)  # DFSPH factor [m^8/kg^2], see the module
        self.k = wp.zeros(cap, dtype=float, device=dev)  # K_i = p_i / rho_i^2 of this iteration [m^5/(kg s^2)]
        self.k_sum = wp.zeros(cap, dtype=float, device=dev)  # sum of K_i over this substep's iterations
        self.err = wp.zeros(ERR_SLOTS, dtype=float, device=dev)
        self.running = wp.zeros(1, dtype=wp.int32, device=dev)  # 1 while a solve iterates (capture_while)
        self.k_warm = wp.zeros(cap, dtype=float, device=dev)  # the last density solve's sum of K (warm start)
        self.k_before = wp.zeros(cap, dtype=float, device=dev)
        self.max_iterations = sv.pressure_max_iterations
        self.tolerance = sv.density_tolerance
        self.divergence_tolerance = sv.divergence_tolerance
        self.divergence = sv.divergence_solve
        self.warm_start = sv.pressure_warm_start
        self.warm_from_iterations = sv.pressure_warm_start_from_iterations
        # 1 while the density solve starts warm (keep_warm decides it from the last solve's iterations)
        self.warm_on = wp.full(1, 1 if self.warm_from_iterations == 0 else 0, dtype=wp.int32, device=dev)
        self.chebyshev_rho = sv.pressure_chebyshev_rho  # 0: plain Jacobi
        self.chebyshev_start = sv.pressure_chebyshev_start_iteration
        # the last K~ (Chebyshev's; none without it)
        self.k_eff = wp.zeros(cap if self.chebyshev_rho > 0.0 else 0, dtype=float, device=dev)
        self.lists: WaterLists | None = None  # this substep's (eval_density_alpha)
        # the list's length from which an iteration and the pressure on the boundaries take a thread
        # a particle (neighbour_lanes.list_walk), over a slot-major table only (WaterLists.threads_from)
        self.threads_from = THREADS_FROM
        self.density_threads_from = DENSITY_THREADS_FROM  # (the density pass's)

    def last_solve(self) -> tuple[int, float]:
        """(iterations applied, mean error at the end) of the last solve: a host copy, for
        diagnostics and tests."""
        e = self.err.numpy()
        return int(e[ITERATIONS_NEXT]), float(e[LAST_ERROR])

    def eval_density_alpha(self, state, grid: wp.HashGrid, rho: wp.array, near_water: wp.array, lists: WaterLists,
                           acc: wp.array) -> None:
        """Lists the water (lists, cleared here) and the boundary particles within its reach (marked
        in near_water, sph.mark_near_water); densities and DFSPH factors; acc, f_fluid and k_sum
        cleared."""
        m = self.model
        self.lists = lists
        lists.counts.zero_()
        wp.launch(list_water, dim=state.n_sim, device=m.device, inputs=[
            grid.id, m.params, state.phase, rho, self.alpha, self.k, self.k_sum, self.k_warm, acc, state.f_fluid,
            lists.table[1], lists.water_ids, lists.counts])
        lists.launch(density_alpha, m.device, [grid.id, m.params, state.x, state.phase, m.mass, rho, self.alpha,
                                               near_water, self.err, self.running,
                                               lists.threads_from(self.density_threads_from),
                                               lists.neighbours.pair_terms(), *lists.table],
                    blocks=lists.density_blocks)

    def _solve(self, state, grid, rho, dt, divergence: bool, tolerance: float, min_iterations: int) -> None:
        """Jacobi iterations until the tolerance or max_iterations, as a device-side loop
        (wp.capture_while: a conditional node in a CUDA graph, a host loop reading the flag when not
        captured). Launching max_iterations fixed iterations that return at once after convergence
        cost more than the solve itself: every such launch still spans all particles. The pass
        before a solve has reset its state (reset_solve: density_alpha for the divergence solve,
        advance_velocity for the density solve)."""
        if self.warm_start and not divergence:
            # (its stiffness set by advance_velocity; kept for the next by advance_position)
            self._apply(state, grid, dt, 0, tolerance, min_iterations)
        wp.capture_while(self.running, self._iteration, state=state, grid=grid, rho=rho, dt=dt,
                         divergence=int(divergence), tolerance=tolerance, min_iterations=min_iterations)

    def _apply(self, state, grid, dt, check: int, tolerance: float, min_iterations: int) -> None:
        m = self.model
        self.lists.launch(apply_stiffness, m.device, [
            grid.id, m.params, dt, state.x, state.phase, m.mass, self.k, self.err, check, tolerance, min_iterations,
            self.max_iterations, self.chebyshev_rho, self.chebyshev_start, self.running, state.v, self.k_sum,
            self.warm_on, self.lists.threads_from(self.threads_from), self.lists.neighbours.pair_terms(),
            *self.lists.table])

    def _iteration(self, state, grid, rho, dt, divergence, tolerance, min_iterations) -> None:
        """One Jacobi iteration: the stiffness pass (its error summed; Chebyshev's step in it), the
        application, which decides on the error whether it applies and whether the loop goes on."""
        m = self.model
        self.lists.launch(stiffness, m.device, [
            grid.id, m.params, dt, divergence, state.x, state.v, state.phase, m.mass, rho, self.alpha, self.err, self.k,
            self.chebyshev_rho, self.chebyshev_start, self.k_eff, self.lists.threads_from(self.threads_from),
            self.lists.neighbours.pair_terms(), *self.lists.table])
        self._apply(state, grid, dt, 1, tolerance, min_iterations)

    def eval_divergence_solve(self, state, grid, rho, dt: float) -> None:
        """Make the water's velocity field divergence-free (where it is compressing)."""
        if self.divergence:
            self._solve(state, grid, rho, dt, True, self.divergence_tolerance, 0)

    def eval_density_solve(self, state, grid, rho, dt: float) -> None:
        """Correct the predicted velocities so the water ends the substep at rest density."""
        self._solve(state, grid, rho, dt, False, self.tolerance, 1)

    def eval_boundary_forces(self, state, grid, f_react: wp.array) -> None:
        """The water's pressure on the boundary particles within its reach (into f_react:
        params.add_reaction)."""
        m = self.model
        self.lists.launch(pressure_on_boundaries, m.device, [
            grid.id, m.params, state.x, state.phase, m.mass, self.k_sum, f_react,
            self.lists.threads_from(self.threads_from), *self.lists.table])

    def eval_advance_velocity(self, state, acc, dt: float, rho: wp.array) -> None:
        """v* for the water, the density solve's state reset (its first thread) and its warm start."""
        m = self.model
        wp.launch(advance_velocity, dim=state.n_sim, device=m.device, inputs=[
            m.params, dt, state.phase, acc, state.v, self.err, self.running, int(self.warm_start), rho,
            self.warm_on, self.k_warm, self.k_sum, self.k_before, self.k])

    def eval_advance_position(self, state, dt: float, p_implicit: wp.array) -> None:
        """Positions of the water, each water particle's applied pressure [Pa] (p_implicit), and the
        pressure kept for the warm start."""
        m = self.model
        wp.launch(advance_position, dim=state.n_sim, device=m.device, inputs=[
            m.params, dt, state.phase, state.x, state.v, self.k_sum, p_implicit, int(self.warm_start), self.err,
            self.warm_from_iterations, self.k_before, self.k_warm, self.warm_on])


SPEED_BLOCK = 256  # threads a block of fastest_speed takes the largest of (one on the CPU)


@wp.kernel
def fastest_speed(v: wp.array(dtype=wp.vec3), phase: wp.array(dtype=int), n: int, out: wp.array(dtype=float)):
    """The largest speed [m/s] of ice and water particles (solver.adaptive_cfl: the CFL limit from
    what moves, read once a step), into out[0] (zeroed by the caller): each block's largest
    (wp.tile_max), then one atomic per block; one per particle into the one slot cost 1.0 ms a
    step for Fig. 5's 338k particles on an H100 (a maximum is exact in any order)."""
    b, lane = wp.tid()
    i = b * wp.block_dim() + lane
    s = float(0.0)
    if i < n:
        if phase[i] == WATER or phase[i] == ICE:
            s = wp.length(v[i])
    top = wp.tile_max(wp.tile(s))
    if lane == 0:
        wp.atomic_max(out, 0, top[0])


def eval_fastest_speed(state, out: wp.array, device) -> None:
    """out[0] = the largest speed of ice and water [m/s] (out zeroed here)."""
    out.zero_()
    n = state.n
    wp.launch_tiled(fastest_speed, dim=[tiled_blocks(n, SPEED_BLOCK, device)], device=device,
                    inputs=[state.v, state.phase, n, out], block_dim=SPEED_BLOCK)


# substep counts an adaptive plan rounds up to (each at most 1.25 x the one before), so that a step's count
# repeats from step to step and its captured graph is replayed rather than captured again
_NICE = sorted({int(round(b * 2**e)) for e in range(0, 20) for b in (1.0, 1.25, 1.5, 1.75)} | {1, 2, 3})


def nice_substeps(n: int) -> int:
    """The smallest of the rounded counts (1, 2, 3, 4, 5, 6, 7, 8, 10, 12, 14, 16, 20, ...) >= n."""
    for k in _NICE:
        if k >= n:
            return k
    return n

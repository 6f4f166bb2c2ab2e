"""The water's pressure in the contacts it reaches: an ice body resting on a solid under water.

Why: SPH water pushes a body only where its particles are. An ice slab lying flat on a submerged
floor touches the floor voxel to voxel; no water particle fits under it, so its underside feels no
pressure, the water on its top pushes it down, and it never floats up (issue 11). Real contacts
are rough: water reaches into them, and its pressure acts on the whole face (the effective-stress
principle of soil mechanics). Here, for each body, the level of the water at the edges of its
contacts is read from the water particles there and applied to the faces it rests on.

What, each substep, after the contacts (contact.py):

1. The head. Every surface particle of a free body that has a foreign solid (a rigid particle,
   ice of another body, a face of the domain box) within FILM_GAP voxels of its face, and water
   within r_e, is an edge of a wetted contact. From the nearest water particle it marches up
   (against g) to the top of the water column there (water_level) and adds that level to its
   body's mean: the head phi = |g| z_level.
2. The film. Every surface particle of a body with a head that has a foreign solid within
   FILM_GAP voxels of its face, and no water particle between the two, gets the hydrostatic
   pressure of that head at its face, p = rho0 max(phi + g . x_face, 0) = rho0 |g| (z_level -
   z_face), over the face's area d^2, along the contact normal (a flat rigid face's normal, else
   the weighted mean direction from the solids near it): f = p d^2 n.

The film applies in full up to a gap of FILM_FULL_GAP voxels and fades out at FILM_GAP. Why that
wide: a water particle keeps 0.75 d from every boundary particle (sph.py), so the first layer of
water fits under a face at a gap of ~0.5 d, and a layer one particle thick carries less than the
hydrostatic pressure (dfsph resists only compression, and the layer is under-dense until it
closes up): with a film ending at one voxel a slab stalled 1.2 d above the floor. Faces with water
in front of them get no film (that water pushes them itself; counting both lifted a cube in a
puddle).

Why the water's height and not its pressure: dfsph's pressure beside a wall is no hydrostatic
pressure (with akinci's walls it read 2-3 x rho g h there, the water leaning on the wall), and
the height is what every pressure model agrees on for water at rest. Hydrostatic, so it is right
to the extent that the water near the contact is at rest. A body wetted only by a drop at its
top gets no film (only particles at a contact read the head); a body in a puddle gets the
puddle's depth, not more (a test keeps a cube in a shallow puddle on the floor). The film's
reaction goes to a collider the face rests on (what a collider receives is minus what it gives);
static objects take none; a body resting on another body feels its own head, the other its own
(both read the same water, so the pair's forces cancel to within the heads' difference).
"""

from __future__ import annotations

import warp as wp

from .contact import in_face_cell, is_interior, lattice_rotation
from .neighbour_lanes import LANES, append, box_cells, cell_point, query_box, query_box_in
from .params import ICE, RIGID, WATER, Params
from .sph import FULL_NEIGHBOURHOOD

wp.set_module_options({"enable_backward": False})

FILM_FULL_GAP = wp.constant(1.5)  # gap between the faces [voxels] up to which the film applies in full
FILM_GAP = wp.constant(2.0)  # gap [voxels] at which the film is gone: water under the face pushes it


@wp.func
def free_body(i: int, phase: wp.array[wp.int32], slot: wp.array[wp.int32], pinned: wp.array[wp.int32]) -> int:
    """The body slot of ice particle i if its body is free to move, else -1."""
    if phase[i] != ICE:
        return -1
    s = slot[i]
    if s < 0:
        return -1
    if pinned[s] != 0:
        return -1
    return s


@wp.func
def inside_body(i: int, xi: wp.vec3, s_i: int, grid: wp.uint64, p: Params, x: wp.array[wp.vec3],
                phase: wp.array[wp.int32], slot: wp.array[wp.int32]) -> bool:
    """All six faces of i covered by its own body (six own neighbours one voxel away, whatever the
    body's rotation): no face of i can rest on anything. A small query that spares the interior of
    a large body the wide one of foreign_solids."""
    own = int(0)
    for j in wp.hash_grid_query(grid, xi, 1.05 * p.d):
        if j != i and phase[j] == ICE and slot[j] == s_i:
            if wp.length(x[j] - xi) < 1.05 * p.d:
                own += 1
    return own >= 6


@wp.func
def covered(i: int, xi: wp.vec3, s_i: int, grid: wp.uint64, p: Params, x: wp.array[wp.vec3],
            phase: wp.array[wp.int32], slot: wp.array[wp.int32], interior_nbr: wp.array2d[wp.int32],
            listed: int) -> bool:
    """Whether all six faces of i are covered by its own body. listed: read it from the contacts'
    interior list (contact.is_interior: the six face neighbours of i's body found at the last
    relabelling, all still ice), the same six inside_body finds (a rigid body keeps its lattice;
    r_contact and 1.05 d both hold exactly the face neighbours), without a query; else (the
    contacts' interior skip off, the tests' comparison) by inside_body's query."""
    if listed != 0:
        return is_interior(i, phase, interior_nbr)
    return inside_body(i, xi, s_i, grid, p, x, phase, slot)


@wp.func
def domain_faces(xi: wp.vec3, p: Params):
    """(sum of the inward normals of the domain box's faces within FILM_GAP voxels of i's faces,
    the smallest of their gaps [m]; 1e30 where none): a face a half-particle beyond each
    (contact.wall_contact)."""
    d = p.d
    n_sum = wp.vec3(0.0)
    gap = float(1.0e30)
    for k in range(3):
        e = wp.vec3(0.0)
        e[k] = 1.0
        g_lo = xi[k] - p.domain_lo[k] - 0.5 * d
        if g_lo < FILM_GAP * d:
            n_sum += e
            gap = wp.min(gap, g_lo)
        g_hi = p.domain_hi[k] - xi[k] - 0.5 * d
        if g_hi < FILM_GAP * d:
            n_sum -= e
            gap = wp.min(gap, g_hi)
    return n_sum, gap


@wp.func
def foreign_solid(i: int, j: int, s_i: int, phase: wp.array[wp.int32], slot: wp.array[wp.int32]) -> bool:
    """Whether j is a solid i may rest on: not water, not i's own body (solid_term, the clear test)."""
    ph = phase[j]
    return j != i and ph != WATER and not (ph == ICE and slot[j] == s_i)


@wp.func
def solid_term(i: int, j: int, xi: wp.vec3, s_i: int, p: Params, x: wp.array[wp.vec3], phase: wp.array[wp.int32],
               slot: wp.array[wp.int32], face_normal: wp.array[wp.vec3], collider_of: wp.array[wp.int32],
               coll_rot_rel: wp.array[wp.quat]):
    """Candidate j as a solid i may rest on: (its direction toward i, weighted, the gap between the
    faces [m], 1e30 where it is none, whether it counts). A flat rigid face (contact.rigid_normal_force's
    rule, contact.in_face_cell) counts along its normal, for the one ice particle over each of its
    face cells; other solids as spheres of diameter d, weighted so that a face-on neighbour counts 1
    and one a gap away counts 0. Water and i's own body are no solids to it."""
    d = p.d
    reach = (1.0 + FILM_GAP) * d
    if not foreign_solid(i, j, s_i, phase, slot):
        return wp.vec3(0.0), float(1.0e30), False
    ph = phase[j]
    xij = xi - x[j]
    n_lat = face_normal[j]
    if ph == RIGID and wp.dot(n_lat, n_lat) > 0.5:
        q = lattice_rotation(collider_of[j], coll_rot_rel)
        xl = wp.quat_rotate_inv(q, xij)
        sn = wp.dot(xl, n_lat)
        if sn > 0.0 and sn < reach and in_face_cell(xl - sn * n_lat, n_lat, d):
            return wp.quat_rotate(q, n_lat), sn - d, True
        return wp.vec3(0.0), float(1.0e30), False
    r = wp.length(xij)
    if r < reach and r > 1.0e-9:
        return wp.clamp((reach - r) / (FILM_GAP * d), 0.0, 1.0) * (xij / r), r - d, True
    return wp.vec3(0.0), float(1.0e30), False


@wp.func
def first_of_min(mine: float, cell: int, j: int, lo_value: float):
    """Across the block's lanes: (the smallest of their `mine`, the j of the lane that found it
    first in the query's order: the lowest cell; -1 where no lane's is below lo_value). Each cell
    belongs to one lane and a lane keeps the first of equal values in its cells, so this is the
    first the query would meet, as a strict `<` in one walk keeps it."""
    best = wp.tile_min(wp.tile(mine))[0]
    cand = int(2147483647)
    if mine == best and j >= 0:
        cand = cell
    first = wp.tile_min(wp.tile(cand))[0]
    pick = int(-1)
    if mine == best and j >= 0 and cell == first:
        pick = j
    found = wp.tile_max(wp.tile(pick))[0]
    if not (best < lo_value):
        found = -1
    return best, found


# [d] how far resting_face's clear test (look_clear) looks for any foreign solid, to say a particle is clear
# of them: a solid solid_term can count now lies within sqrt((1 + FILM_GAP)^2 + 1/2) = 3.08 d (a
# flat face's slab and cell), and while the contacts' kept rows stay listed no ice particle moves
# more than half their skin from where it was listed, so a pair closes by at most two skins
# (0.5 d) from any substep of the listing to any later one
CLEAR_REACH = wp.constant(3.6)


@wp.func
def resting_face(i: int, xi: wp.vec3, s_i: int, grid: wp.uint64, p: Params, x: wp.array[wp.vec3],
                 phase: wp.array[wp.int32], slot: wp.array[wp.int32], face_normal: wp.array[wp.vec3],
                 collider_of: wp.array[wp.int32], coll_rot_rel: wp.array[wp.quat], lane: int, look_clear: bool):
    """What surface particle i of body s_i rests on: (the weighted sum of the directions from the
    solids within FILM_GAP voxels of its faces toward it, the smallest gap between faces [m], the
    nearest solid particle or -1 for a domain face, with look_clear whether no foreign solid lies
    within CLEAR_REACH d, else False), the query's cells shared out among the block's lanes (neighbour_lanes). The
    domain's faces come first, then the solids in the query's order, a strictly smaller gap
    taking the nearest: on the CPU (one lane) the walk itself; on a GPU the direction is summed in
    another order. (look_clear walks a second box, CLEAR_REACH d wide, twice the cells, for that
    alone: the terms keep the films' own box, and so their lanes and their order on a GPU too.)"""
    h = p.support_radius_m
    n_dom, g_dom = domain_faces(xi, p)
    part = wp.vec3(0.0)
    if lane == 0:
        part = n_dom
    best = float(1.0e30)
    best_c = int(-1)
    best_j = int(-1)
    lo, nc = query_box_in(xi, (1.0 + FILM_GAP) * p.d, h)
    c = lane
    while c < box_cells(nc):
        for j in wp.hash_grid_query(grid, cell_point(lo, nc, c, h), 0.0):
            t, g, hit = solid_term(i, j, xi, s_i, p, x, phase, slot, face_normal, collider_of, coll_rot_rel)
            if hit:
                part += t
            if g < best:
                best = g
                best_c = c
                best_j = j
        c += wp.block_dim()
    n_sum = wp.tile_sum(wp.tile(part, preserve_type=True))[0]
    g_min, nearest = first_of_min(best, best_c, best_j, g_dom)
    near = int(0)
    if look_clear:
        reach = CLEAR_REACH * p.d
        lo_c, nc_c = query_box_in(xi, reach, h)
        c = lane
        while c < box_cells(nc_c) and near == 0:
            for j in wp.hash_grid_query(grid, cell_point(lo_c, nc_c, c, h), 0.0):
                if foreign_solid(i, j, s_i, phase, slot) and wp.length(x[j] - xi) < reach:
                    near = 1
            c += wp.block_dim()
    clear = look_clear and wp.tile_max(wp.tile(near))[0] == 0
    return n_sum, wp.min(g_dom, g_min), nearest, clear


@wp.func
def rests_on(i: int, xi: wp.vec3, s_i: int, grid: wp.uint64, p: Params, x: wp.array[wp.vec3],
             phase: wp.array[wp.int32], slot: wp.array[wp.int32], face_normal: wp.array[wp.vec3],
             collider_of: wp.array[wp.int32], coll_rot_rel: wp.array[wp.quat], listing: wp.array[wp.int32],
             rest_clear: wp.array[wp.int32], rest_listing: wp.array[wp.int32], lane: int):
    """resting_face, or without its query where the last one found i clear of foreign solids and
    the contacts' kept rows have not been listed again since (listing[0], contact.ContactLists:
    nothing has moved half their skin, no phase has changed): then no solid can be within its
    reach, and what resting_face would return is the domain's faces alone, the same numbers. Most
    of a large body's surface is clear (the dragon of Fig. 5 in its puddle: ~24k surface particles,
    the query 64 cells each, every substep). listing: a one-entry array of -1 where the kept
    rows are not in use (colliders, or the particle scaling): every call queries."""
    now = listing[0]
    known = now >= 0 and rest_listing[i] == now
    if known and rest_clear[i] != 0:
        n_dom, g_dom = domain_faces(xi, p)
        return n_dom, g_dom, int(-1)
    # (once a listing, the wider box says whether i is clear; a particle found near a solid then
    # queries the films' own box until the next listing)
    look = now >= 0 and not known
    n_sum, gap, nearest, clear = resting_face(i, xi, s_i, grid, p, x, phase, slot, face_normal, collider_of,
                                              coll_rot_rel, lane, look)
    if lane == 0 and look:
        rest_clear[i] = wp.where(clear, 1, 0)
        rest_listing[i] = now
    return n_sum, gap, nearest


@wp.func
def nearest_water(i: int, xi: wp.vec3, grid: wp.uint64, p: Params, x: wp.array[wp.vec3],
                  phase: wp.array[wp.int32], lane: int) -> int:
    """The nearest water particle within r_e of i (the first in the query's order of equals), or -1;
    the cells shared out among the lanes."""
    h = p.support_radius_m
    best = float(h)
    best_c = int(-1)
    best_j = int(-1)
    lo, nc = query_box(xi, h)
    c = lane
    while c < box_cells(nc):
        for j in wp.hash_grid_query(grid, cell_point(lo, nc, c, h), 0.0):
            # (the distance first: most candidates are beyond reach, and then their phase is not read)
            r = wp.length(x[j] - xi)
            if r < best:
                if phase[j] == WATER:
                    best = r
                    best_c = c
                    best_j = j
        c += wp.block_dim()
    _r, found = first_of_min(best, best_c, best_j, h)
    return found


@wp.func
def water_in_gap(xi: wp.vec3, n: wp.vec3, gap: float, grid: wp.uint64, p: Params, x: wp.array[wp.vec3],
                 phase: wp.array[wp.int32], lane: int) -> bool:
    """A water particle between i's face and the solid it rests on (in front of the face along -n,
    within half a voxel of its axis): then that water's own pressure acts on the face, and a film
    beside it would count the pressure twice. (Any lane's find: the cells shared out.)"""
    d = p.d
    h = p.support_radius_m
    lo, nc = query_box_in(xi, (1.0 + FILM_GAP) * d, h)
    wet = int(0)
    c = lane
    while c < box_cells(nc):
        for j in wp.hash_grid_query(grid, cell_point(lo, nc, c, h), 0.0):
            r = x[j] - xi
            a = -wp.dot(r, n)
            if a > 0.0 and a < gap + d and wp.length(r + a * n) < 0.5 * d:
                if phase[j] == WATER:
                    wet = 1
        c += wp.block_dim()
    return wp.tile_max(wp.tile(wet))[0] > 0


MAX_LEVEL_STEPS = wp.constant(100000)  # voxels a water column may rise (a bound on the march, not a limit in practice)


@wp.func
def water_level(x0: wp.vec3, up: wp.vec3, grid: wp.uint64, p: Params, x: wp.array[wp.vec3],
                phase: wp.array[wp.int32], rho: wp.array[float], lane: int) -> float:
    """The height (along up, from the origin) of the top of the water column over water at x0: a
    march up in steps of one voxel while a water particle inside the water (rho >= FULL_NEIGHBOURHOOD
    rho0) lies within 0.75 d of the probe; the top particle found, the surface layer's included,
    plus d / 2. A jet or drops falling onto the pool are short of neighbours and end the march: a
    stream poured into a glass is no column of water at rest (counting it lifted the ice in the
    glass with the nozzle's height of head). DFSPH's pressure is no hydrostatic pressure at the walls (with
    akinci's walls it reads 2-3 times rho g h beside them: the water leans on the wall), so the
    head comes from the water's height; hydrostatic to the extent that the water is at rest.

    The march is shared out among the block's lanes: each chunk probes block_dim steps at once
    (lane l the chunk's step l, its probe reached by the same repeated additions as one march's),
    the chunk's first step with no water inside ends it, and the top is the highest water found up
    to and including that step: a maximum, the same number in any order."""
    d = p.d
    lanes = wp.block_dim()
    top = wp.dot(x0, up)
    start = x0  # the probe before this chunk's first step
    steps = int(0)
    while steps < MAX_LEVEL_STEPS:
        probe = start
        for _k in range(lane + 1):
            probe = probe + d * up
        mine = float(-1.0e30)
        inside = bool(False)
        if steps + lane < MAX_LEVEL_STEPS:
            for j in wp.hash_grid_query(grid, probe, 0.75 * d):
                xj = x[j]
                # (the distance first: a probe's few cells hold ~40 candidates, one or two near it)
                if wp.length(xj - probe) < 0.75 * d:
                    if phase[j] == WATER:
                        mine = wp.max(mine, wp.dot(xj, up))
                        if rho[j] >= FULL_NEIGHBOURHOOD * p.rho0:
                            inside = True
        fail = lanes
        if not inside:
            fail = lane
        first = wp.tile_min(wp.tile(fail))[0]
        counted = float(-1.0e30)
        if lane <= first:
            counted = mine
        top = wp.max(top, wp.tile_max(wp.tile(counted))[0])
        if first < lanes:
            break
        for _k in range(lanes):
            start = start + d * up
        steps += lanes
    return top + 0.5 * d


@wp.kernel
def list_surfaces(grid: wp.uint64, p: Params, x: wp.array[wp.vec3], phase: wp.array[wp.int32],
                  slot: wp.array[wp.int32], pinned: wp.array[wp.int32], near_water: wp.array[wp.int32],
                  interior_nbr: wp.array2d[wp.int32], listed: int, surface_ids: wp.array[wp.int32],
                  wet_ids: wp.array[wp.int32], counts: wp.array[wp.int32]):
    """The surface particles of the free bodies (surface_ids[:counts[0]]), and those of them with
    water within reach (wet_ids[:counts[1]]): the two passes below walk these."""
    i = wp.hash_grid_point_id(grid, wp.tid())
    s = free_body(i, phase, slot, pinned)
    if s < 0:
        return
    if covered(i, x[i], s, grid, p, x, phase, slot, interior_nbr, listed):
        return  # no face of it can rest on anything
    append(surface_ids, counts, 0, i)
    if near_water[i] != 0:
        append(wet_ids, counts, 1, i)


@wp.kernel
def contact_heads(grid: wp.uint64, p: Params, x: wp.array[wp.vec3], phase: wp.array[wp.int32],
                  slot: wp.array[wp.int32], rho: wp.array[float], face_normal: wp.array[wp.vec3],
                  collider_of: wp.array[wp.int32], coll_rot_rel: wp.array[wp.quat], wet_ids: wp.array[wp.int32],
                  counts: wp.array[wp.int32], blocks: int, listing: wp.array[wp.int32], rest_clear: wp.array[wp.int32],
                  rest_listing: wp.array[wp.int32], head_sum: wp.array[wp.float64],
                  head_weight: wp.array[wp.float64], rest_normal: wp.array[wp.vec3], rest_gap: wp.array[float],
                  rest_nearest: wp.array[wp.int32]):
    """Step 1: the water's head at the edges of each body's contacts, summed per body; a block of
    lanes per listed wet surface particle. What each rests on is kept (rest_*) for contact_films,
    which would find the same."""
    b, lane = wp.tid()
    g = wp.length(p.gravity)
    k = b
    while k < counts[1]:
        i = wet_ids[k]
        xi = x[i]
        s = slot[i]
        n_sum, gap, nearest = rests_on(i, xi, s, grid, p, x, phase, slot, face_normal, collider_of, coll_rot_rel,
                                       listing, rest_clear, rest_listing, lane)
        if lane == 0:
            rest_normal[i] = n_sum
            rest_gap[i] = gap
            rest_nearest[i] = nearest
        # resting on something: the nearest water particle within r_e, then the top of the water above it
        if wp.length(n_sum) >= 1.0e-6:
            jw = nearest_water(i, xi, grid, p, x, phase, lane)
            if jw >= 0 and g >= 1.0e-6:  # (no weight, no hydrostatic pressure)
                level = water_level(x[jw], -p.gravity / g, grid, p, x, phase, rho, lane)
                if lane == 0:
                    wp.atomic_add(head_sum, s, wp.float64(g * level))
                    wp.atomic_add(head_weight, s, wp.float64(1.0))
        k += blocks


@wp.kernel
def contact_films(grid: wp.uint64, p: Params, x: wp.array[wp.vec3], phase: wp.array[wp.int32],
                  slot: wp.array[wp.int32], face_normal: wp.array[wp.vec3], collider_of: wp.array[wp.int32],
                  coll_pos: wp.array[wp.vec3], coll_rot_rel: wp.array[wp.quat], near_water: wp.array[wp.int32],
                  rest_normal: wp.array[wp.vec3], rest_gap: wp.array[float], rest_nearest: wp.array[wp.int32],
                  surface_ids: wp.array[wp.int32], counts: wp.array[wp.int32], blocks: int, listing: wp.array[wp.int32],
                  rest_clear: wp.array[wp.int32], rest_listing: wp.array[wp.int32],
                  head_sum: wp.array[wp.float64], head_weight: wp.array[wp.float64], f_contact: wp.array[wp.vec3],
                  coll_force: wp.array[wp.vec3d], coll_torque: wp.array[wp.vec3d]):
    """Step 2: the head's pressure on every face of a wet body that rests on a foreign solid,
    added to the particle's contact force; a block of lanes per listed surface particle."""
    b, lane = wp.tid()
    d = p.d
    k = b
    while k < counts[0]:
        i = surface_ids[k]
        s = slot[i]
        if head_weight[s] > wp.float64(0.0):
            xi = x[i]
            n_sum = wp.vec3(0.0)
            gap = float(0.0)
            nearest = int(-1)
            if near_water[i] != 0:  # contact_heads found it (nothing has moved since)
                n_sum = rest_normal[i]
                gap = rest_gap[i]
                nearest = rest_nearest[i]
            else:
                n_sum, gap, nearest = rests_on(i, xi, s, grid, p, x, phase, slot, face_normal, collider_of,
                                               coll_rot_rel, listing, rest_clear, rest_listing, lane)
            if wp.length(n_sum) >= 1.0e-6:  # (else resting on nothing)
                n = wp.normalize(n_sum)
                # water under the face pushes it itself
                if not water_in_gap(xi, n, gap, grid, p, x, phase, lane) and lane == 0:
                    fade = wp.clamp((FILM_GAP * d - gap) / ((FILM_GAP - FILM_FULL_GAP) * d), 0.0, 1.0)
                    phi = float(head_sum[s] / head_weight[s])
                    pr = p.rho0 * wp.max(phi + wp.dot(p.gravity, xi - 0.5 * d * n), 0.0)
                    f = (fade * pr * d * d) * n
                    f_contact[i] = f_contact[i] + f
                    if nearest >= 0 and phase[nearest] == RIGID:
                        cj = collider_of[nearest]
                        if cj >= 0:
                            wp.atomic_add(coll_force, cj, wp.vec3d(-f))
                            wp.atomic_add(coll_torque, cj, wp.vec3d(wp.cross(x[nearest] - coll_pos[cj], -f)))
        k += blocks


def eval_contact_films(model, state, grid: wp.HashGrid, bodies, near_water: wp.array, rho: wp.array, colliders,
                       interior_nbr: wp.array, listed: bool, listing: wp.array) -> None:
    """Add the water's pressure in wetted contacts to bodies.f_contact (after contact.eval_ice_contacts).
    rho: the water particles' SPH density this substep [kg/m^3]. interior_nbr, listed: the
    contacts' interior list (contact.find_interior), read for which particles are inside their body
    where listed (the contacts skip the interior); else a query finds them. listing: the count
    of the contacts' kept listings (contact.ContactLists.listings) where they are in use this
    substep, else an entry of -1 (rests_on).

    Few particles query here (a body's surface, in water), each a wide query (FILM_GAP voxels
    beyond its faces) and a march up a column: one per thread, the slowest set the passes' length.
    So the surface is listed, and a block of lanes shares each listed particle's cells
    (neighbour_lanes); on the CPU one lane walks them in order, the per-particle walk bit for bit."""
    if bodies.count == 0:
        return
    head_sum, head_weight = bodies.contact_head_sum, bodies.contact_head_weight
    head_sum.zero_()
    head_weight.zero_()
    counts = bodies.surface_counts
    counts.zero_()
    wp.launch(list_surfaces, dim=state.n_sim, device=model.device, inputs=[
        grid.id, model.params, state.x, state.phase, bodies.slot, bodies.pinned, near_water, interior_nbr,
        int(bool(listed)), bodies.surface_ids, bodies.wet_ids, counts])
    blocks = bodies.surface_blocks
    wp.launch_tiled(contact_heads, dim=[blocks], device=model.device, block_dim=LANES, inputs=[
        grid.id, model.params, state.x, state.phase, bodies.slot, rho, model.face_normal, model.collider_of,
        colliders.rot_rel, bodies.wet_ids, counts, blocks, listing, bodies.rest_clear, bodies.rest_listing, head_sum,
        head_weight, bodies.rest_normal, bodies.rest_gap, bodies.rest_nearest])
    wp.launch_tiled(contact_films, dim=[blocks], device=model.device, block_dim=LANES, inputs=[
        grid.id, model.params, state.x, state.phase, bodies.slot, model.face_normal, model.collider_of, colliders.pos,
        colliders.rot_rel, near_water, bodies.rest_normal, bodies.rest_gap, bodies.rest_nearest, bodies.surface_ids,
        counts, blocks, listing, bodies.rest_clear, bodies.rest_listing, head_sum, head_weight, bodies.f_contact,
        colliders.force, colliders.torque])

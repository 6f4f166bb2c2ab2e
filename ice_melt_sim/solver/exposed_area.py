"""The area of each ice particle in the air, for Newton cooling (paper Sec. 4), from the surface's
orientation rather than the count of covered faces.

The paper's rule, dA = (6 - n)/6 * 6 d^2, counts the exposed voxel faces. On a flat side aligned
with the lattice that is the true area; on a curved or slanted side the faces form a staircase
whose area is |n_x| + |n_y| + |n_z| times the true one (n the surface's unit normal): 1.5 on
average over a sphere, however fine the voxels.

``surface_fit`` (the default; ``solver.exposed_area``) weights each exposed face by 1/|n|_1 of the
local surface. The normal comes from the faces themselves: for an exposed face of direction +-e_a
at particle i, the centres of the exposed faces of the same direction at i and its ice neighbours
of the same body within FIT_RADIUS_VOXELS (in the body's lattice frame, where they sit exactly
on the lattice) are fitted by a plane w = alpha u + beta v + gamma (u, v the two other lattice
axes, w along e_a, least squares with a small ridge so that a lone face keeps slope 0). Then
n ~ (-alpha, -beta, 1) and the face stands for

    dA_face = d^2 sqrt(1 + alpha^2 + beta^2) / (1 + |alpha| + |beta|).

A flat side is exact, edges and corners included (its faces of one direction are coplanar: slope
0), so a box keeps the paper's area; a voxelised sphere of radius 4 d or 8 d comes within 2 % of
4 pi r^2 (test_exposed_area.py). A face counts as covered, as in the paper's rule, by any particle
(ice, water, rigid) touching it: within the contact radius, on the face it faces most. With lattice
neighbours this is the paper's count exactly; with water around (not on the lattice) the paper's
n counts particles, so two water particles on one face cover two faces there, one here.
Water and rigid particles keep the paper's rule (they are not on a lattice of their own, or are
containers whose sides are flat).
"""

from __future__ import annotations

import warp as wp

from .neighbour_lanes import LANES, append, block_count, box_cells, cell_point, query_box_in
from .params import ICE, WATER, Params, grad_poly6, lattice_axis, w_poly6

wp.set_module_options({"enable_backward": False})

FIT_RADIUS_VOXELS = 2.5  # the plane fit's neighbourhood (2.0 leaves a sphere of 8 d 4 % high, 2.5: 2 %)
RIDGE = 0.1  # [voxels^2] on the slope terms: a fit of one face, or of a row, keeps slope 0 across


@wp.func
def body_rotation(slot: int, q: wp.array[wp.quat]) -> wp.quat:
    if slot >= 0:
        return q[slot]
    return wp.quat_identity()


# below this fraction of a flat surface's colour gradient a water particle counts as inside the
# water: the bulk's disorder alone reads 0.07 of it at the median, 0.26 at the 90th percentile
# (a settled tank, Tait, d = 1 cm), its top layer 0.53-0.80
WATER_SURFACE_MIN = wp.constant(0.2)
WATER_PROBE_MAX = wp.constant(0.5)  # the colour a voxel out along the normal may read at a surface


@wp.func
def water_surface(grid: wp.uint64, i: int, xi: wp.vec3, x: wp.array[wp.vec3], phase: wp.array[wp.int32],
                  p: Params) -> wp.vec3:
    """s n: the outward normal n of the water's surface at water particle i and its weight s =
    |grad c| / |grad c|_flat, of the colour c = sum_j d^3 W_ij of every particle (water, ice, rigid:
    each stands for a voxel); zero inside the water (s < WATER_SURFACE_MIN) and where the solid
    fills the kernel (water against a wall or ice)."""
    h = p.support_radius_m
    g = wp.vec3(0.0)
    for j in wp.hash_grid_query(grid, xi, h):
        if j != i:
            g += grad_poly6(xi - x[j], h)
    g = (p.w_norm * p.d * p.d * p.d) * g
    s = wp.length(g) / p.surface_gradient
    if s < WATER_SURFACE_MIN:
        return wp.vec3(0.0)
    n = -wp.normalize(g)  # (grad c points into the water)
    # a voxel out along n is the air where this is the surface: no solid particle within 0.6 d of it
    # (ice resting on the water covers it; a wall or ice beside the surface, whose voxel faces hold
    # the water off, does not), and the water's colour there 0.19 over a flat lattice surface, ~0.27 over a squeezed
    # one, where under a squeezed top layer the second layer's gradient points up and a voxel below it
    # is the water (~1). (The water's colour only: the wall beside fills part of the kernel.)
    probe = xi + p.d * n
    c = float(0.0)
    for j in wp.hash_grid_query(grid, probe, h):
        dx = probe - x[j]
        r2 = wp.dot(dx, dx)
        if phase[j] == WATER:
            c += w_poly6(r2, h)
        elif r2 < 0.36 * p.d * p.d:
            return wp.vec3(0.0)
    if c * p.w_norm * p.d * p.d * p.d >= WATER_PROBE_MAX:
        return wp.vec3(0.0)
    return s * n


@wp.kernel
def water_area(grid: wp.uint64, p: Params, x: wp.array[wp.vec3], phase: wp.array[wp.int32],
               surface: wp.array[wp.vec3], area: wp.array[float]):
    """A water particle's area in the air [m^2]: its weight s_i over the weights of the surface
    particles around it facing the same way, spread over the surface's plane,
    dA_i = d^2 s_i / max(1, sum_j s_j max(0, n_i . n_j) w2(|x_ij| across n_i)), w2 the 2D poly6
    summing to 1 over a flat lattice layer: a partition of the surface among its particles, so a flat lattice
    layer counts d^2 a particle, a squeezed surface layer (summed densities pack the top layer 1.4
    to a d^2) or one two layers deep no more than its area, and a film on ice its top only.
    Why not the face count (6 - n) d^2: water is not on a lattice, and a settled pool has 7-11
    neighbours within 1.4 d everywhere, so the count finds it covered (no air at all). The heat pass
    takes this where the count finds no open face, the count elsewhere (on the lattice it is exact,
    and a lone drop, no gradient, keeps its six faces)."""
    tid = wp.tid()
    i = wp.hash_grid_point_id(grid, tid)
    if phase[i] != WATER:
        return
    wi = surface[i]
    si = wp.length(wi)
    if si <= 0.0:
        area[i] = 0.0
        return
    ni = wi / si
    xi = x[i]
    h = p.support_radius_m
    sigma = float(0.0)
    for j in wp.hash_grid_query(grid, xi, h):
        if phase[j] == WATER:
            wj = surface[j]
            facing = wp.dot(ni, wj)  # s_j n_i . n_j
            if facing > 0.0:
                dx = x[j] - xi
                across = dx - wp.dot(dx, ni) * ni
                r2 = wp.dot(across, across)
                if r2 < h * h:
                    u = h * h - r2
                    sigma += facing * p.surface_w2_norm * u * u * u
    # (at most d^2 s_i: a lone surface particle, or one flagged by the bulk's disorder, is no
    # patch of the kernel's width)
    area[i] = p.d * p.d * si / wp.max(sigma, 1.0)


@wp.kernel
def exposed_faces(grid: wp.uint64, p: Params, x: wp.array[wp.vec3], phase: wp.array[wp.int32],
                  slot: wp.array[wp.int32], q: wp.array[wp.quat], mask: wp.array[wp.int32],
                  area: wp.array[float], surface_ids: wp.array[wp.int32], surface_count: wp.array[wp.int32],
                  water_n: wp.array[wp.vec3]):
    """Bit k of mask[i]: face k of ice particle i (in its body's lattice frame) is in the air.
    Ice with a face in the air is listed for fitted_area; water gets its surface's weighted
    normal (water_surface, for water_area); every particle's area is zeroed."""
    tid = wp.tid()
    i = wp.hash_grid_point_id(grid, tid)
    area[i] = 0.0
    if phase[i] != ICE:
        mask[i] = 0
        if phase[i] == WATER:
            water_n[i] = water_surface(grid, i, x[i], x, phase, p)
        return
    xi = x[i]
    rot = body_rotation(slot[i], q)
    m = int(63)
    for j in wp.hash_grid_query(grid, xi, p.r_contact):
        if j != i:
            dx = x[j] - xi
            r = wp.length(dx)
            if r < p.r_contact and r > 0.0:
                # it covers the face it faces most (a lattice neighbour: the face between them)
                u = wp.quat_rotate_inv(rot, dx) / r
                best = int(0)
                best_dot = float(-2.0)
                for k in range(6):
                    c = wp.dot(u, lattice_axis(k))
                    if c > best_dot:
                        best_dot = c
                        best = k
                m = m & ~(1 << best)
    mask[i] = m
    if m != 0:
        append(surface_ids, surface_count, 0, i)


@wp.func
def lattice_offset(i: int, j: int, slot_i: int, x: wp.array[wp.vec3], r_body: wp.array[wp.vec3]) -> wp.vec3:
    """x_j - x_i in i's lattice frame [m]: the body-frame offsets where i is in a body."""
    if slot_i >= 0:
        return r_body[j] - r_body[i]
    return x[j] - x[i]


@wp.func
def face_area(alpha: float, beta: float) -> float:
    """Area of one exposed face over d^2 on a surface of slopes (alpha, beta) against it."""
    return wp.sqrt(1.0 + alpha * alpha + beta * beta) / (1.0 + wp.abs(alpha) + wp.abs(beta))


SUMS = 9  # the normal equations' sums of one face: uu, vv, uv, u, v, count, uw, vw, w
vec54 = wp.types.vector(length=6 * SUMS, dtype=float)  # the sums of a particle's six faces


@wp.func
def add_face_terms(acc: vec54, both: int, o: wp.vec3) -> vec54:
    """Neighbour offset o [voxels] into the sums of every face in the bit mask `both`: for face k
    along axis a = k // 2, u, v, w are o's components along (a + 1, a + 2, a) % 3."""
    for k in range(6):
        if (both >> k) & 1 == 1:
            a = k // 2
            u = o[(a + 1) % 3]
            v = o[(a + 2) % 3]
            w = o[a]
            f = SUMS * k
            acc[f + 0] += u * u
            acc[f + 1] += v * v
            acc[f + 2] += u * v
            acc[f + 3] += u
            acc[f + 4] += v
            acc[f + 5] += 1.0
            acc[f + 6] += u * w
            acc[f + 7] += v * w
            acc[f + 8] += w
    return acc


@wp.func
def own_terms() -> vec54:
    """What the particle itself puts in every face's sums: the ridge on the slope terms and its
    own face centre (offset 0: a count of 1)."""
    acc = vec54(0.0)
    for k in range(6):
        acc[SUMS * k + 0] = RIDGE
        acc[SUMS * k + 1] = RIDGE
        acc[SUMS * k + 5] = 1.0
    return acc


@wp.kernel
def fitted_area(grid: wp.uint64, p: Params, x: wp.array[wp.vec3], phase: wp.array[wp.int32],
                slot: wp.array[wp.int32], r_body: wp.array[wp.vec3], mask: wp.array[wp.int32],
                fit_radius: float, surface_ids: wp.array[wp.int32], surface_count: wp.array[wp.int32],
                blocks: int, area: wp.array[float]):
    """dA of each listed ice particle [m^2]: its exposed faces, each weighted by face_area of the
    plane fitted through the same-direction exposed faces around it (see the module's docstring).

    One walk of the particle's cells serves all six faces: each neighbour adds to the sums of every
    face exposed at both. The lanes of a block share the cells (neighbour_lanes; lane 0 starts from
    the particle's own terms, the others from zero) and their sums are added before lane 0 solves.
    Only a few % of the particles are at the surface, so one thread each walking its cells left
    the GPU mostly idle, waiting on loads: a walk per exposed face took 2.1 ms of an H100 step at
    Fig. 5's and Fig. 8's scale. On the CPU one lane walks the cells in the query's order, so each
    face's sums take the same terms in the same order as a query per face: bit for bit."""
    b, lane = wp.tid()
    h = p.support_radius_m
    inv_d = 1.0 / p.d
    r = fit_radius * p.d
    q = b
    while q < surface_count[0]:
        i = surface_ids[q]
        mi = mask[i]
        si = slot[i]
        xi = x[i]
        acc = vec54(0.0)
        if lane == 0:
            acc = own_terms()
        lo, nc = query_box_in(xi, r, h)
        c = lane
        while c < box_cells(nc):
            for j in wp.hash_grid_query(grid, cell_point(lo, nc, c, h), 0.0):
                both = mi & mask[j]
                if j != i and both != 0 and phase[j] == ICE and slot[j] == si:
                    o = lattice_offset(i, j, si, x, r_body) * inv_d
                    if wp.length(o) <= fit_radius:
                        acc = add_face_terms(acc, both, o)
            c += wp.block_dim()
        tot = wp.tile_sum(wp.tile(acc, preserve_type=True))[0]
        if lane == 0:
            total = float(0.0)
            for k in range(6):
                if (mi >> k) & 1 == 1:
                    f = SUMS * k
                    mat = wp.mat33(tot[f + 0], tot[f + 2], tot[f + 3], tot[f + 2], tot[f + 1], tot[f + 4],
                                   tot[f + 3], tot[f + 4], tot[f + 5])
                    coef = wp.inverse(mat) * wp.vec3(tot[f + 6], tot[f + 7], tot[f + 8])
                    total += face_area(coef[0], coef[1])
            area[i] = total * p.d * p.d
        q += blocks


class SurfaceList:
    """The ice particles with a face in the air (exposed_faces lists them for fitted_area); the
    count stays on the device, so a captured step needs no read of it."""

    def __init__(self, capacity: int, device):
        self.ids = wp.zeros(max(capacity, 1), dtype=wp.int32, device=device)
        self.count = wp.zeros(1, dtype=wp.int32, device=device)
        self.blocks = block_count(capacity, device)
        self.water_n = wp.zeros(max(capacity, 1), dtype=wp.vec3, device=device)  # (water_surface's s n)


def eval_exposed_area(model, state, grid: wp.HashGrid, rigid, mask: wp.array, area: wp.array,
                      surface: SurfaceList) -> None:
    """area[i]: dA of every ice particle by the surface-fit rule, of every water particle by the
    surface's partition (water_area) [m^2], 0 elsewhere, this step."""
    p = model.params
    surface.count.zero_()
    wp.launch(exposed_faces, dim=state.n, device=model.device,
              inputs=[grid.id, p, state.x, state.phase, rigid.slot, rigid.q, mask, area, surface.ids, surface.count,
                      surface.water_n])
    wp.launch_tiled(fitted_area, dim=[surface.blocks], block_dim=LANES, device=model.device,
                    inputs=[grid.id, p, state.x, state.phase, rigid.slot, rigid.r_body, mask, FIT_RADIUS_VOXELS,
                            surface.ids, surface.count, surface.blocks, area])
    wp.launch(water_area, dim=state.n, device=model.device, inputs=[grid.id, p, state.x, state.phase, surface.water_n,
                                                                    area])

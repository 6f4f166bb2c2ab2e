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

from .params import ICE, Params

wp.set_module_options({"enable_backward": False})

FIT_RADIUS_VOXELS = 2.5  # the plane fit's neighbourhood (2.0 leaves a sphere of 8 d 4 % high, 2.5: 2 %)
RIDGE = 0.1  # [voxels^2] on the slope terms: a fit of one face, or of a row, keeps slope 0 across


@wp.func
def lattice_axis(k: int) -> wp.vec3:
    """Face k = 0..5: +x, -x, +y, -y, +z, -z."""
    a = k // 2
    s = 1.0 - 2.0 * float(k % 2)
    e = wp.vec3(0.0)
    e[a] = s
    return e


@wp.func
def body_rotation(slot: int, q: wp.array[wp.quat]) -> wp.quat:
    if slot >= 0:
        return q[slot]
    return wp.quat_identity()


@wp.kernel
def exposed_faces(grid: wp.uint64, p: Params, x: wp.array[wp.vec3], phase: wp.array[wp.int32],
                  slot: wp.array[wp.int32], q: wp.array[wp.quat], mask: wp.array[wp.int32]):
    """Bit k of mask[i]: face k of ice particle i (in its body's lattice frame) is in the air."""
    tid = wp.tid()
    i = wp.hash_grid_point_id(grid, tid)
    if phase[i] != ICE:
        mask[i] = 0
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


vec6 = wp.types.vector(length=6, dtype=float)  # one sum for each of a particle's six faces


@wp.kernel
def fitted_area(grid: wp.uint64, p: Params, x: wp.array[wp.vec3], phase: wp.array[wp.int32],
                slot: wp.array[wp.int32], r_body: wp.array[wp.vec3], mask: wp.array[wp.int32],
                fit_radius: float, area: wp.array[float]):
    """dA of each ice particle [m^2]: its exposed faces, each weighted by face_area of the plane
    fitted through the same-direction exposed faces around it (see the module's docstring).

    One grid query serves all six faces: each neighbour adds to the sums of every face exposed at
    both (each face's sums take the neighbours in the query's order, as one query per face did:
    bit for bit on the CPU). A query per exposed face took 2.1 ms of an H100 step at Fig. 5's and
    Fig. 8's scale."""
    tid = wp.tid()
    i = wp.hash_grid_point_id(grid, tid)
    mi = mask[i]
    if phase[i] != ICE or mi == 0:
        area[i] = 0.0
        return
    si = slot[i]
    inv_d = 1.0 / p.d
    # normal equations of w = alpha u + beta v + gamma for each face k (in voxels, i itself
    # included): u, v, w are the offset's components along (a+1, a+2, a) % 3, a = k // 2
    suu = vec6(RIDGE)
    svv = vec6(RIDGE)
    suv = vec6(0.0)
    su = vec6(0.0)
    sv = vec6(0.0)
    n = vec6(1.0)
    suw = vec6(0.0)
    svw = vec6(0.0)
    sw = vec6(0.0)
    for j in wp.hash_grid_query(grid, x[i], fit_radius * p.d):
        both = mi & mask[j]
        if j != i and both != 0 and phase[j] == ICE and slot[j] == si:
            o = lattice_offset(i, j, si, x, r_body) * inv_d
            if wp.length(o) <= fit_radius:
                for k in range(6):
                    if (both >> k) & 1 == 1:
                        a = k // 2
                        u = o[(a + 1) % 3]
                        v = o[(a + 2) % 3]
                        w = o[a]
                        suu[k] += u * u
                        svv[k] += v * v
                        suv[k] += u * v
                        su[k] += u
                        sv[k] += v
                        n[k] += 1.0
                        suw[k] += u * w
                        svw[k] += v * w
                        sw[k] += w
    total = float(0.0)
    for k in range(6):
        if (mi >> k) & 1 == 1:
            mat = wp.mat33(suu[k], suv[k], su[k], suv[k], svv[k], sv[k], su[k], sv[k], n[k])
            coef = wp.inverse(mat) * wp.vec3(suw[k], svw[k], sw[k])
            total += face_area(coef[0], coef[1])
    area[i] = total * p.d * p.d


def eval_exposed_area(model, state, grid: wp.HashGrid, rigid, mask: wp.array, area: wp.array) -> None:
    """area[i]: dA of every ice particle by the surface-fit rule [m^2] (0 elsewhere), this substep."""
    p = model.params
    wp.launch(exposed_faces, dim=state.n, device=model.device,
              inputs=[grid.id, p, state.x, state.phase, rigid.slot, rigid.q, mask])
    wp.launch(fitted_area, dim=state.n, device=model.device,
              inputs=[grid.id, p, state.x, state.phase, rigid.slot, rigid.r_body, mask, FIT_RADIUS_VOXELS, area])

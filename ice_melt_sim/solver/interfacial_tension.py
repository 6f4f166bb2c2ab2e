"""Interfacial tension between water-water and water-ice pairs, the paper's Eq. 4:

    f_i = sum_{j in water} k_w (x_j - x_i)/|x_j - x_i|^2 + sum_{j in ice} k_ice (x_j - x_i)/|x_j - x_i|^2

over neighbours within r_e. In the bulk the terms cancel; at a free surface they pull a water
particle inwards (drops form), near ice they pull it onto the ice (a film runs along the surface).
k_ice > k_w makes water wet ice. Every pair force has its reaction on the other particle, so ice
particles feel the pull of the water on them (needed by the ice bodies: momentum is conserved).

|x_j - x_i|^2 is floored at r_min^2 (half a voxel) so two particles pushed together by a splash do
not get an unbounded pull; the SPH pressure keeps them apart long before that in normal flow.
"""

from __future__ import annotations

import warp as wp

from .neighbour_lanes import box_cells, cell_point, query_box
from .params import ICE, WATER, Params, add_reaction

wp.set_module_options({"enable_backward": False})


@wp.func
def tension_coefficient(ph_i: int, ph_j: int, p: Params) -> float:
    if ph_i == WATER and ph_j == WATER:
        return p.k_w
    if (ph_i == WATER and ph_j == ICE) or (ph_i == ICE and ph_j == WATER):
        return p.k_ice_w
    return 0.0


@wp.func
def tension_pair(xij_to_j: wp.vec3, k: float, p: Params) -> wp.vec3:
    """Eq. 4 term: k (x_j - x_i)/|x_j - x_i|^2 [N]."""
    r2 = wp.dot(xij_to_j, xij_to_j)
    return k / wp.max(r2, p.r_min * p.r_min) * xij_to_j


@wp.func
def tension_term(xi: wp.vec3, xj: wp.vec3, ph_i: int, ph_j: int, h2: float, p: Params) -> wp.vec3:
    """The pair's Eq. 4 term on i [N]: zero beyond r_e (h2 = r_e^2) and between pairs it does not act
    on. This kernel's sum and sph.fluid_forces' (where Eq. 4 is fused into the fluid forces)."""
    dx = xj - xi
    out = wp.vec3(0.0)
    if wp.dot(dx, dx) < h2:
        k = tension_coefficient(ph_i, ph_j, p)
        if k > 0.0:
            out = tension_pair(dx, k, p)
    return out


@wp.kernel
def interfacial_tension(grid: wp.uint64, p: Params, x: wp.array[wp.vec3], phase: wp.array[wp.int32],
                        mass: wp.array[float], acc: wp.array[wp.vec3], f_react: wp.array2d[wp.int64],
                        water_ids: wp.array[wp.int32], counts: wp.array[wp.int32],
                        blocks: int):
    """Adds Eq. 4 to the listed water's acceleration and, as reaction, to the fluid force on the
    ice within r_e of it (each pair's term on the water particle, subtracted from the ice
    particle's: as sph.fluid_forces gives the reactions, in the same order on the CPU, added
    after that pass's). Walked over the lists' lanes (neighbour_lanes)."""
    b, lane = wp.tid()
    h = p.support_radius_m
    h2 = h * h
    k = b
    while k < counts[0]:
        i = water_ids[k]
        xi = x[i]
        f = wp.vec3(0.0)
        lo, nc = query_box(xi, h)
        c = lane
        while c < box_cells(nc):
            for j in wp.hash_grid_query(grid, cell_point(lo, nc, c, h), 0.0):
                if j != i:
                    ph_j = phase[j]
                    fj = tension_term(xi, x[j], WATER, ph_j, h2, p)
                    if ph_j == ICE:
                        add_reaction(f_react, j, -fj, p)
                    f += fj
            c += wp.block_dim()
        tot = wp.tile_sum(wp.tile(f, preserve_type=True))[0]
        if lane == 0:
            acc[i] = acc[i] + tot / mass[i]
        k += blocks


def eval_interfacial_tension(model, state, grid: wp.HashGrid, lists, acc: wp.array, f_react: wp.array) -> None:
    """Eq. 4 between water-water and water-ice pairs: added to acc, reactions to f_react.
    lists: this substep's sph.WaterLists."""
    lists.launch(interfacial_tension, model.device, [
        grid.id, model.params, state.x, state.phase, model.mass, acc, f_react])

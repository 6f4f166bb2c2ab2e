"""Neighbour queries shared out by cell among the lanes of a block, over a list of the particles
that query.

Why: one particle's query walks the 27 hash-grid cells around it, some 200 candidates, and each
step waits on a load (the candidate's id, then its position). Where few particles query (a few
drops among 300k ice particles: the paper's melting scenes) a kernel lasts as long as one such
walk, however little it does: on an H200 a fluid-force pass over 102 water particles took 173 us
(ice_spike, bench/RESULTS.md), against 7 us for a pass without queries. Launched over all particles,
the others also cost a thread each to say they have nothing to do.

Here a block of LANES threads takes one listed particle at a time: lane l walks cells l, l + LANES,
... of the query's box (one cell each: 27 cells, 32 lanes), and the lanes' sums are added
(wp.tile_sum over a tile of the partial sums, a warp shuffle for one warp) before lane 0 writes
them. Every lane reads the sum (tile element access synchronises the block), then lane 0 alone
writes. The blocks stride over the list, whose length stays on the device (a captured graph
replays it as the water grows).

On the CPU a block has one lane (Warp's CPU tile semantics), which walks the cells in the order
wp.hash_grid_query walks them (x fastest, then y, then z) and each cell's particles in grid order:
the same candidates in the same order, so a sum comes out bit for bit as a per-particle query's.
"""

from __future__ import annotations

import warp as wp

wp.set_module_options({"enable_backward": False})

LANES = 32  # threads per block: one warp, so the lanes' sum needs no block-wide barrier beyond it
BLOCKS_PER_SM = 16  # blocks in flight per multiprocessor (the list is strided over SMs x this)
# dfsph's density pass: 16 one-warp blocks on an H100's or H200's 132 multiprocessors are 67.6k
# threads, two particles a thread once the water passes that (the pour at the paper's scale from
# about its 37th step) where the pass takes a thread a particle; at 32 each thread has one: the
# pour's pass at 120k water 53.8 -> 48.1 ms a step (64: 48.2), the statue's lanes 7.06 -> 6.99
# (NVIDIA H200, 2026-12-25, bench_ab.py --switch density_blocks). The iterations gained nothing
# from more blocks at 120k (64 us a launch at 16, 32 and 64), so they keep BLOCKS_PER_SM
DENSITY_BLOCKS_PER_SM = 32
# from this many listed particles on, dfsph's iterations take a thread a particle (list_walk); below,
# a warp a particle, whose 32 lanes share a row, keeps more lanes busy than there are particles
THREADS_FROM = 8192
# dfsph's density pass likewise (it walks 27 cells a particle, not a row): a thread a particle took
# the statue's (36.7k water) 7.1 -> 9.1 ms a step and the pour's (58.8k) 35.1 -> 29.5 (NVIDIA H200,
# 2026-12-25), so it takes one only over longer lists
DENSITY_THREADS_FROM = 49152
# the fluid forces (sph.fluid_forces: heavier pairs, more registers) likewise: a thread a particle cost
# the statue's (36.9k water) 2.10 -> 2.31 ms a step and saved the pour's (120k) 16.9 -> 14.0 (NVIDIA
# H200, 2026-12-25, bench_ab.py --switch water_threads)
FORCES_THREADS_FROM = 49152
NEVER = 2**31 - 1  # a list length no list reaches (a *_FROM threshold switched off)

vec6 = wp.types.vector(length=6, dtype=float)  # the lanes' partial sums, added in one tile_sum
vec8 = wp.types.vector(length=8, dtype=float)


@wp.func
def query_box_in(xi: wp.vec3, r: float, cell: float):
    """(first cell, cells per axis) of the box wp.hash_grid_query(grid, xi, r) walks on a grid built
    with cell width `cell`: the same float arithmetic as Warp's (hashgrid.h), so the same cells.
    (A box more cells wide than the grid's dimension would wrap: the grids here are far wider than
    a query.)"""
    inv = 1.0 / cell
    lo = wp.vec3i(int(wp.floor((xi[0] - r) * inv)), int(wp.floor((xi[1] - r) * inv)), int(wp.floor((xi[2] - r) * inv)))
    hi = wp.vec3i(int(wp.floor((xi[0] + r) * inv)), int(wp.floor((xi[1] + r) * inv)), int(wp.floor((xi[2] + r) * inv)))
    return lo, hi - lo + wp.vec3i(1, 1, 1)


@wp.func
def query_box(xi: wp.vec3, r: float):
    """query_box_in on a grid built with cell width r (the water's passes: radius r_e, cells r_e)."""
    return query_box_in(xi, r, r)


@wp.func
def cell_point(lo: wp.vec3i, nc: wp.vec3i, c: int, r: float) -> wp.vec3:
    """The centre of the box's cell c (x fastest): a query there of radius 0 walks that one cell."""
    ix = c % nc[0]
    iy = (c / nc[0]) % nc[1]
    iz = c / (nc[0] * nc[1])
    return wp.vec3((float(lo[0] + ix) + 0.5) * r, (float(lo[1] + iy) + 0.5) * r, (float(lo[2] + iz) + 0.5) * r)


@wp.func
def box_cells(nc: wp.vec3i) -> int:
    return nc[0] * nc[1] * nc[2]


@wp.func
def lane_run(xi: wp.vec3, r: float, cell: float, lane: int):
    """(first cell, cells per axis) of the box wp.hash_grid_query(grid, xi, r) walks (query_box_in)
    and lane's run [c0, c1) of its cells: consecutive runs in lane order, so what the lanes find,
    in lane order, is what the query finds in its order (the rows searched by lanes: heat's pairs,
    the contacts' candidates). On the CPU the one lane's run is every cell."""
    lo, nc = query_box_in(xi, r, cell)
    cells = box_cells(nc)
    per = (cells + wp.block_dim() - 1) / wp.block_dim()
    c0 = lane * per
    return lo, nc, c0, wp.min(c0 + per, cells)


@wp.func
def list_walk(b: int, lane: int, blocks: int, by_threads: int):
    """(first entry, stride) of block b's lane over a list (the water's: WaterLists): with
    by_threads 0 the block's lanes share entry b, b + blocks, ... (a warp a particle, as above);
    otherwise each lane takes its own, b * LANES + lane, striding over every lane of the launch
    (a thread a particle: dfsph's passes over deep water's long list, where a warp taking some
    17 particles in turn is a chain of loads 17 long; see water_neighbours). On the CPU (one lane,
    one block) either walks the whole list in order."""
    if by_threads != 0:
        return b * wp.block_dim() + lane, blocks * wp.block_dim()
    return b, blocks


@wp.func
def row_walk(lane: int, by_threads: int):
    """(first, stride) of lane's share of one particle's row or cells: every one in turn where a
    thread takes a particle (by_threads), else lane, lane + LANES, ... (list_walk)."""
    if by_threads != 0:
        return 0, 1
    return lane, wp.block_dim()


@wp.func
def append(lst: wp.array[wp.int32], counts: wp.array[wp.int32], slot: int, i: int):
    """i onto the list lst whose length is counts[slot]."""
    k = wp.atomic_add(counts, slot, 1)
    lst[k] = i


def tiled_blocks(n: int, block_dim: int, device) -> int:
    """Blocks a tiled launch over n items takes, one item a thread: n / block_dim rounded up on a
    GPU; on the CPU (where Warp runs a block as one thread) n, at least 1."""
    if wp.get_device(device).is_cuda:
        return max(1, (n + block_dim - 1) // block_dim)
    return max(n, 1)


def block_count(capacity: int, device, per_sm: int = BLOCKS_PER_SM) -> int:
    """Blocks of LANES threads a listed pass launches: enough to fill the GPU (per_sm a
    multiprocessor), each striding over the list; on the CPU one, which walks the whole list in
    order (a deterministic sum order)."""
    dev = wp.get_device(device)
    return max(1, min(max(capacity, 1), dev.sm_count * per_sm)) if dev.is_cuda else 1

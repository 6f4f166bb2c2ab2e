"""Heat transfer between particles (Eq. 1) and from the air (Newton cooling over dA), paper Sec. 4.

State variable: each particle's enthalpy H [J], relative to ice at the melting point (ice at T_m has
H = 0; water at T_m has H = m L). Temperatures follow from H and the phase (phase_change.py). Heat
moves in pairs with a symmetric conductance C_ij [W/K], so what i gains j loses, bit for bit
(T_j - T_i == -(T_i - T_j) in floating point), and total energy is conserved by construction.

Operators (``solver.heat_operator``):

* ``brookshaw`` (default): Brookshaw (1985) / Cleary & Monaghan (1999),
      dQ_i/dt = sum_j 2 kbar_ij V_i V_j (T_j - T_i) |grad W_ij| / r_ij,  kbar = 2 k_i k_j / (k_i + k_j),
  with a compact kernel of radius r_c = contact_radius_factor * d < sqrt(2) d, normalised so that it
  is exact for quadratics on the voxel lattice. On the lattice only face neighbours fall within r_c
  and the operator is the 7-point finite-volume Laplacian: pair conductance kbar * d (= k A / dx),
  consistent in the bulk and with the exact zero-flux condition at a free surface. The harmonic
  mean is the series conductance of the two half voxels (ice against a hot plate, water on ice).
* ``paper``: Eq. 1 as printed, dT_i/dt = c_d sum_j m_j/rho_j (T_j - T_i) lap W_visc(r_ij, r_e), with
  c_d = k/(rho c) and kbar in place of k so that it still conserves energy. On the voxel lattice
  with r_e = 2 d its discrete sum overestimates the diffusivity (see test_heat.py and README).

Air (Sec. 4): Q_i = h (T_air - T_i) dA. The paper's rule (``solver.exposed_area: face_count``):
dA = max(6 - n_i, 0)/6 * A with A = 6 d^2 and n_i the number of touching particles of any kind
within r_c (a face on a floor is not in the air either). By default (``surface_fit``) an ice
particle's dA is its exposed faces weighted by the slope of the surface (exposed_area.py), which
removes the staircase's excess on curved ice; water and rigid particles keep the paper's rule.
Fixed-temperature rigid particles are unlimited sources: their H never changes and the heat they
give is booked in ``e_fixed``. Every rate is multiplied by ``thermal_scale``.
"""

from __future__ import annotations

import math

import warp as wp

from .neighbour_lanes import LANES, append, block_count, cell_point, lane_run, tiled_blocks
from .params import (AREA_SURFACE_FIT, HEAT_PAPER, ICE, RIGID, THERMAL_CONDUCTING, THERMAL_FIXED, THERMAL_INSULATED, WATER,
                     Params, hash_grid_dim, lap_viscosity)
from .phase_change import eval_phase_change, settle_phase, temperature_of

wp.set_module_options({"enable_backward": False})


@wp.func
def conductivity(phase: int, rigid_k: float, p: Params) -> float:
    if phase == ICE:
        return p.k_ice
    if phase == WATER:
        return p.k_water
    return rigid_k


@wp.func
def harmonic_mean(a: float, b: float) -> float:
    s = a + b
    if s <= 0.0:
        return 0.0
    return 2.0 * a * b / s


@wp.func
def compact_weight(r: float, p: Params) -> float:
    """s(r) of the compact kernel: |grad W|/r proportional to s^2 = (1 - (r/rc)^2)^2, scaled to
    s = 1 at r = d; 0 from r_c on."""
    rc = p.r_contact
    if r >= rc:
        return 0.0
    qd = p.d / rc
    return (1.0 - (r / rc) * (r / rc)) / (1.0 - qd * qd)


@wp.func
def compact_conductance(s: float, kbar: float, p: Params) -> float:
    """C_ij [W/K] of the default operator from the pair's compact weight s."""
    return kbar * p.d * s * s


@wp.func
def pair_conductance(r: float, kbar: float, p: Params) -> float:
    """C_ij [W/K] of a pair at distance r."""
    if p.heat_op == HEAT_PAPER:
        d3 = p.d * p.d * p.d
        return kbar * d3 * d3 * lap_viscosity(r, p.support_radius_m)
    return compact_conductance(compact_weight(r, p), kbar, p)


@wp.func
def exposed_area(n_touching: int, p: Params) -> float:
    """dA = (6 - n_i)/6 * 6 d^2, clamped at 0 (paper Sec. 4)."""
    return float(wp.max(6 - n_touching, 0)) * p.d * p.d


@wp.func
def query_heat_rate(grid: wp.uint64, i: int, xi: wp.vec3, ki: float, ti: float, radius: float, p: Params,
                    x: wp.array[wp.vec3], phase: wp.array[wp.int32], thermal_mode: wp.array[wp.int32],
                    rigid_k: wp.array[float], temp: wp.array[float]):
    """(heat rate into conducting particle i from the particles within radius [W], its touching
    neighbours), found by querying the grid."""
    n_touch = int(0)
    q = wp.float64(0.0)
    for j in wp.hash_grid_query(grid, xi, radius):
        if j != i:
            r = wp.length(x[j] - xi)
            if r < p.r_contact:
                n_touch += 1
            if thermal_mode[j] != THERMAL_INSULATED:
                kbar = harmonic_mean(ki, conductivity(phase[j], rigid_k[j], p))
                c = pair_conductance(r, kbar, p)
                if c > 0.0:
                    q += wp.float64(c) * (wp.float64(temp[j]) - wp.float64(ti))
    return q, n_touch


@wp.func
def air_heat_rate(i: int, ph_i: int, ti: float, n_touch: int, t_air: float, air_htc_w_m2k: float, p: Params,
                  area_fit: wp.array[float]) -> wp.float64:
    """Newton cooling into conducting particle i [W]: h (T_air - T_i) dA, dA by the scene's rule."""
    d_a = exposed_area(n_touch, p)
    if p.area_rule == AREA_SURFACE_FIT:
        if ph_i == ICE:
            d_a = area_fit[i]
        elif ph_i == WATER and d_a == 0.0:
            # (exposed_area.water_area: where the face count finds every face covered, as it does
            # everywhere in a settled pool, the surface's partition; where it finds one open, on the
            # lattice or in spray, the count)
            d_a = area_fit[i]
    return wp.float64(air_htc_w_m2k * d_a) * (wp.float64(t_air) - wp.float64(ti))


@wp.func
def book_heat(
    i: int,
    mode_i: int,
    ph_i: int,
    ti: float,
    n_touch: int,
    q: wp.float64,  # heat rate from the other particles [W]
    scale: wp.float64,  # dt * thermal_scale [s]
    t_air: float,
    air_htc_w_m2k: float,
    p: Params,
    area_fit: wp.array[float],
    h_in: wp.array[wp.float64],
    e_air_in: wp.array[wp.float64],
    e_fixed_in: wp.array[wp.float64],
    h_out: wp.array[wp.float64],
    e_air_out: wp.array[wp.float64],
    e_fixed_out: wp.array[wp.float64],
):
    """Apply a substep's heat to particle i and book what came from the air and the fixed sources."""
    if mode_i == THERMAL_INSULATED:
        h_out[i] = h_in[i]
        e_air_out[i] = e_air_in[i]
        e_fixed_out[i] = e_fixed_in[i]
    elif mode_i == THERMAL_FIXED:
        # an unlimited reservoir: what flows into the scene from it is booked, its H stays
        h_out[i] = h_in[i]
        e_air_out[i] = e_air_in[i]
        e_fixed_out[i] = e_fixed_in[i] - q * scale
    else:
        q_air = air_heat_rate(i, ph_i, ti, n_touch, t_air, air_htc_w_m2k, p, area_fit)
        h_out[i] = h_in[i] + (q + q_air) * scale
        e_air_out[i] = e_air_in[i] + q_air * scale
        e_fixed_out[i] = e_fixed_in[i]


@wp.kernel
def heat_transfer(
    grid: wp.uint64,
    p: Params,
    ambient: wp.array[float],  # (2,): air temperature [K], Newton coefficient air_htc [W/(m^2 K)]
    dt: float,
    x: wp.array[wp.vec3],
    phase: wp.array[wp.int32],
    thermal_mode: wp.array[wp.int32],
    rigid_k: wp.array[float],
    temp: wp.array[float],
    h_in: wp.array[wp.float64],
    e_air_in: wp.array[wp.float64],
    e_fixed_in: wp.array[wp.float64],
    area_fit: wp.array[float],  # ice particles' dA by the surface-fit rule [m^2] (read with that rule only)
    # outputs (may alias the inputs: each thread writes only its own particle)
    h_out: wp.array[wp.float64],
    e_air_out: wp.array[wp.float64],
    e_fixed_out: wp.array[wp.float64],
    n_touch_out: wp.array[wp.int32],
):
    tid = wp.tid()
    i = wp.hash_grid_point_id(grid, tid)
    # read from the device, so a captured graph follows live changes without being recaptured
    t_air = ambient[0]
    air_htc_w_m2k = ambient[1]
    mode_i = thermal_mode[i]
    xi = x[i]
    ti = temp[i]
    ph_i = phase[i]
    ki = conductivity(ph_i, rigid_k[i], p)
    radius = p.r_contact
    if p.heat_op == HEAT_PAPER:
        radius = wp.max(p.support_radius_m, p.r_contact)
    q = wp.float64(0.0)
    n_touch = int(0)
    # an insulated particle neither conducts nor meets the air: no query (n_touch only serves dA),
    # which is most of a scene with a large insulated rigid part (the icicle's roof)
    if mode_i != THERMAL_INSULATED:
        q, n_touch = query_heat_rate(grid, i, xi, ki, ti, radius, p, x, phase, thermal_mode, rigid_k, temp)
    n_touch_out[i] = n_touch
    book_heat(i, mode_i, ph_i, ti, n_touch, q, wp.float64(dt * p.thermal_scale), t_air, air_htc_w_m2k, p, area_fit,
              h_in, e_air_in, e_fixed_in, h_out, e_air_out, e_fixed_out)


def eval_heat_transfer(model, state, ambient: wp.array, grid: wp.HashGrid, dt: float, n_touch: wp.array,
                       area_fit: wp.array) -> None:
    """Eq. 1 between particles and Newton cooling from the air, one substep of dt [s] (in place).
    ambient: (2,) device array, the Control's air temperature [K] and coefficient [W/(m^2 K)].
    n_touch: per particle, the touching neighbours counted on the way (the paper's exposed-area rule).
    area_fit: ice particles' dA by the surface-fit rule (exposed_area.py), used with that rule."""
    p = model.params
    wp.launch(heat_transfer, dim=state.n_sim, device=model.device, inputs=[
        grid.id, p, ambient, dt,
        state.x, state.phase, model.thermal_mode, model.rigid_k, state.temperature, state.enthalpy_j,
        state.e_air, state.e_fixed, area_fit], outputs=[state.enthalpy_j, state.e_air, state.e_fixed, n_touch])


# --- the pair list: heat's sub-cycles without neighbour queries ---------------------------------
#
# Heat is sub-cycled within a substep (simulation.substep_plan: explicit heat scaled by
# thermal_time_scale may need ten times the water's substeps). Positions are those of the
# substep's neighbour grid in every cycle, so the pairs within r_c and their compact weights are
# the same each cycle: ``HeatPairs.build`` finds them once a substep, and each cycle then reads
# its few pairs (six on the lattice) from a list instead of searching the grid's cells. The
# conductances are still formed each cycle from the phases of that cycle, in the order the grid
# query gives, so a cycle's result is bit for bit the direct kernel's (test_heat.py).

# A row of the list holds PAIR_SLOT_MARGIN times the mean count of pairs within r_c at rest density,
# (4/3) pi (r_c / d)^3 (11.5 at r_c = 1.4 d: 24 slots), in multiples of 8; a particle with more
# pairs queries the grid (listed_heat_rate: the same sum). Rows of 16 overflowed where water froze
# off the lattice (the ice spike at the paper's scale: 14 rows of up to 18 pairs after 45 steps,
# CPU, 2026-12-24) and in dense water, and one thread that queries the grid holds up its whole
# launch on a GPU (the spike's heat_cycle_pairs went from 0.013 ms a launch dry to 0.146 ms after
# 45 steps, NVIDIA H100 80GB HBM3, 2026-12-24)
PAIR_SLOT_MARGIN = 1.5


def pair_slots(contact_radius_factor: float) -> int:
    """Slots a row of the pair list holds for r_c = contact_radius_factor d."""
    mean = 4.0 / 3.0 * math.pi * contact_radius_factor**3
    return max(8, int(8 * math.ceil(PAIR_SLOT_MARGIN * mean / 8.0)))

# Rows kept where nothing moved. Most of a paper-scale scene stands still between substeps (a pinned
# block, a glass, a heater, ice bodies at rest), and its rows would come out of the query exactly as
# they are: the same pairs, weights, order (a bucket's points by index) and touching count. Each
# build first stamps, for every particle that moved since the last build (or is new), the cell it
# left and the one it entered together with their 26 neighbours, in a table of cells 1.05 r_c wide
# (STAMP_CELL_OVER_RC) of its own; a row is searched again only where its own cell carries this
# build's stamp. A pair within r_c has its two ends in the same or adjacent cells, so every row a
# move can change is stamped (a 4.4 d cube around each place), and a kept row is bit for bit what
# the query would give. The test per row is one read (its cell's stamp, shared with the threads
# beside it); the work of stamping is 27 writes per cell a mover touched. (Without kept rows the
# build was the largest kernel of the heater scene on an H200: 0.12 ms of a 0.72 ms substep. A
# first form tested, per row, every cell within r_c + 0.05 d for a stamp, 8-27 hashed reads with
# an integer modulo each: on an H200 that cost more than the query it saves wherever water moved,
# the spike's build 0.12 -> 0.37 ms, bench/RESULTS.md.)


STAMP_CELL_OVER_RC = 1.05  # the stamp table's cells over r_c
LANE_ROWS_PER_BLOCK = 4  # rows a build's blocks search at most each, else one thread a row (see mark_heat_rows)
SEARCH_BLOCKS_PER_SM = 32  # one-warp blocks of search_rows_by_lanes a multiprocessor (Hopper holds 32)
LANE_ROW = wp.constant(16)  # pairs a lane keeps from its walk (a cell r_e wide holds 8 on the lattice)
LaneRow = wp.types.vector(length=16, dtype=wp.int32)
LaneDist = wp.types.vector(length=16, dtype=float)


@wp.func
def table_slot(c: wp.vec3i, dim: int) -> int:
    """The slot of integer cell c in the dim^3 table, dim a power of two (each coordinate wrapped
    into 0..dim-1 by a mask: two's complement wraps negative ones too)."""
    m = dim - 1
    return ((c[0] & m) * dim + (c[1] & m)) * dim + (c[2] & m)


@wp.func
def cell_of(x: wp.vec3, w_inv: float) -> wp.vec3i:
    """The stamp table's cell holding x (a coordinate that is not finite maps to 0: it is still stamped
    somewhere, and its own row is searched, see mark_heat_rows)."""
    c = wp.vec3i(0)
    for a in range(3):
        f = wp.floor(x[a] * w_inv)
        if f > -1.0e9 and f < 1.0e9:
            c[a] = int(f)
    return c


@wp.func
def stamp_around(c: wp.vec3i, now: int, dim: int, cell_stamp: wp.array[wp.int32]):
    """Stamp cell c and its 26 neighbours."""
    for dx in range(-1, 2):
        for dy in range(-1, 2):
            for dz in range(-1, 2):
                cell_stamp[table_slot(wp.vec3i(c[0] + dx, c[1] + dy, c[2] + dz), dim)] = now


# the pair list's book on the device (HeatPairs.book): [this build's stamp, 1 if this build searches
# every row, a search of every row asked for (invalidate), the last build's stamp, the particles at
# the last build]. stamp_moved's first thread opens a build (the stamp one past the last, the
# asked-for search taken, every row searched where particles vanished) and mark_heat_rows' closes
# it (its stamp and count the last ones): each kernel's threads read only what no thread of the
# same launch writes, so the build needs no launch of its own to open it. (On the device, not the
# host, so that a captured substep's graph, replayed many times, reads the last build's count.)
# The last slot: 1 where the last build that stamped searched more than 7/8 of the rows (everything
# moves: large_melt's dragon on its contact springs, 235,735 of 235,735 rows at the paper's scale).
# There the stamps buy nearly nothing and cost 27 writes a mover (3.4 ms of a 31 ms step, H200,
# 2026-12-24, where the search of every row took 6.1: a row's search ~1.8 movers' stamps, so the
# few rows a skip searches in vain cost less than the stamps it saves above ~2/3), so a build
# searches every row without stamping, but for every STAMP_MEASURE_EVERY-th, which stamps to see
# whether that still holds. Either way a row is the query's.
STAMP_NOW, REBUILD_ALL, REBUILD_ASKED, STAMP_LAST, N_LAST, MOSTLY_MOVED = 0, 1, 2, 3, 4, 5
STAMP_MEASURE_EVERY = wp.constant(8)


@wp.func
def skips_stamps(now: int, book: wp.array[wp.int32]) -> bool:
    """Whether the build `now` searches every row without stamping (see the book above)."""
    return book[MOSTLY_MOVED] != 0 and now % STAMP_MEASURE_EVERY != 0


@wp.kernel
def stamp_moved(
    x: wp.array[wp.vec3],
    n: int,  # particles now (book[N_LAST]: at the last build; those beyond are new, stamped where they are)
    w_inv: float,
    dim: int,
    book: wp.array[wp.int32],
    x_last: wp.array[wp.vec3],  # positions at the last build, updated here
    cell_stamp: wp.array[wp.int32],
    search_count: wp.array[wp.int32],  # (1,): the rows to search, emptied here for mark_heat_rows
):
    i = wp.tid()
    xi = x[i]
    now = book[STAMP_LAST] + 1
    n_last = book[N_LAST]
    skip = skips_stamps(now, book)
    if i == 0:
        book[STAMP_NOW] = now
        book[REBUILD_ALL] = book[REBUILD_ASKED]
        if n < n_last or skip:
            book[REBUILD_ALL] = 1  # (particles vanished: their rows' partners are gone; or no stamps)
        book[REBUILD_ASKED] = 0
        search_count[0] = 0
    if skip:
        x_last[i] = xi  # (every row is searched: only the positions for the next build that stamps)
        return
    c_new = cell_of(xi, w_inv)
    if i < n_last:
        xo = x_last[i]
        if xo[0] == xi[0] and xo[1] == xi[1] and xo[2] == xi[2]:
            return
        c_old = cell_of(xo, w_inv)
        if c_old[0] != c_new[0] or c_old[1] != c_new[1] or c_old[2] != c_new[2]:
            stamp_around(c_old, now, dim, cell_stamp)
    stamp_around(c_new, now, dim, cell_stamp)
    x_last[i] = xi


# The rows to search. mark_heat_rows lists them (no query; insulated rows are emptied, kept rows
# left), and one of two kernels searches them, chosen on the device by how many there are
# (HeatPairs.lane_rows): where water moves over pinned ice, a few thousand rows of 450k are
# searched a build, and a kernel with one thread a row lasts as long as its slowest walk of 27
# cells, some 200 dependent loads (on the wet spike at the paper's scale 134 us a launch, more than
# a pass over every particle costs; NVIDIA H200, 2026-12-24). There search_rows_by_lanes gives each
# row a block: lane l walks a run of consecutive cells of the query's box, counts its pairs, and an
# exclusive scan of the counts over the lanes says where its pairs go in the row. Where many rows
# are searched (the wet icicle's and heater's tens of thousands) the blocks take them a few at a
# time and one thread a row is faster (search_rows_by_threads). Either way a row is the query's,
# entry for entry: the lanes' runs, in lane order, are the query's cells in its order, and a cell's
# particles come in grid order (on the CPU one lane walks every cell, as the query does).


@wp.kernel
def mark_heat_rows(
    grid: wp.uint64,
    x: wp.array[wp.vec3],
    thermal_mode: wp.array[wp.int32],
    n_pairs_out: wp.array[wp.int32],
    n_touch_out: wp.array[wp.int32],
    book: wp.array[wp.int32],  # (stamp_moved opened this build)
    cell_stamp: wp.array[wp.int32],  # (stamp_moved)
    w_inv: float,
    dim: int,
    search_ids: wp.array[wp.int32],  # the rows to search (stamp_moved emptied the list)
    search_count: wp.array[wp.int32],
    n: int,  # (the launch's width: the particles at this build, for the next)
):
    tid = wp.tid()
    if tid == 0:
        book[STAMP_LAST] = book[STAMP_NOW]
        book[N_LAST] = n
    i = wp.hash_grid_point_id(grid, tid)
    if thermal_mode[i] == THERMAL_INSULATED:  # (as in heat_transfer: no pairs, no query)
        n_touch_out[i] = 0
        n_pairs_out[i] = 0
        return
    xi = x[i]
    if book[REBUILD_ALL] == 0 and wp.isfinite(xi):
        if cell_stamp[table_slot(cell_of(xi, w_inv), dim)] != book[STAMP_NOW]:
            return  # nothing within r_c moved: the row, its count and n_touch are what the query gives
    append(search_ids, search_count, 0, i)


@wp.func
def pair_in_reach(i: int, j: int, xi: wp.vec3, x: wp.array[wp.vec3], rc: float) -> float:
    """|x_j - x_i| where j (not i) lies within r_c of particle i, else -1."""
    if j == i:
        return -1.0
    r = wp.length(x[j] - xi)
    if r < rc:
        return r
    return -1.0


@wp.func
def keep_pair(pair_j: wp.array2d[wp.int32], pair_s: wp.array2d[float], i: int, k: int, j: int, r: float, p: Params):
    """Pair k of row i (j at distance r) into the row, where the row has room for it."""
    if k < pair_j.shape[1]:
        pair_j[i, k] = j
        pair_s[i, k] = compact_weight(r, p)


@wp.kernel
def search_rows_by_threads(
    grid: wp.uint64,
    p: Params,
    x: wp.array[wp.vec3],
    thermal_mode: wp.array[wp.int32],
    search_ids: wp.array[wp.int32],
    search_count: wp.array[wp.int32],
    lane_rows: int,  # (more listed rows than this: these threads search them)
    book: wp.array[wp.int32],
    skip_stamps: int,  # (0: builds always stamp; HeatPairs.skip_stamps)
    n_pairs_out: wp.array[wp.int32],  # pairs found (may exceed the row: then the cycle queries the grid)
    pair_j: wp.array2d[wp.int32],  # (capacity, row): a particle's first `row` pairs
    pair_s: wp.array2d[float],  # their compact weights s
    n_touch_out: wp.array[wp.int32],
):
    q = wp.tid()
    if q == 0 and book[REBUILD_ALL] == 0 and skip_stamps != 0:
        # (a build that stamped: did more than 7/8 of the rows need searching? mark_heat_rows set
        # the count of this build in N_LAST)
        book[MOSTLY_MOVED] = int(8 * search_count[0] > 7 * book[N_LAST])
    if search_count[0] <= lane_rows or q >= search_count[0]:
        return
    i = search_ids[q]
    xi = x[i]
    n_touch = int(0)
    k = int(0)
    for j in wp.hash_grid_query(grid, xi, p.r_contact):
        r = pair_in_reach(i, j, xi, x, p.r_contact)
        if r >= 0.0:
            n_touch += 1
            if thermal_mode[j] != THERMAL_INSULATED:
                keep_pair(pair_j, pair_s, i, k, j, r, p)
                k += 1
    n_touch_out[i] = n_touch
    n_pairs_out[i] = k


@wp.kernel
def search_rows_by_lanes(
    grid: wp.uint64,
    p: Params,
    x: wp.array[wp.vec3],
    thermal_mode: wp.array[wp.int32],
    search_ids: wp.array[wp.int32],
    search_count: wp.array[wp.int32],
    lane_rows: int,  # (at most this many listed rows: these blocks search them)
    blocks: int,
    n_pairs_out: wp.array[wp.int32],
    pair_j: wp.array2d[wp.int32],
    pair_s: wp.array2d[float],
    n_touch_out: wp.array[wp.int32],
):
    b, lane = wp.tid()
    if search_count[0] > lane_rows:
        return
    h = p.support_radius_m
    rc = p.r_contact
    width = pair_j.shape[1]
    q = b
    while q < search_count[0]:
        i = search_ids[q]
        xi = x[i]
        lo, nc, c0, c1 = lane_run(xi, rc, h, lane)
        n_touch = int(0)
        n_pairs = int(0)
        found_j = LaneRow()  # (the lane's first LANE_ROW pairs, kept for the writes: no second walk)
        found_r = LaneDist()
        for c in range(c0, c1):
            for j in wp.hash_grid_query(grid, cell_point(lo, nc, c, h), 0.0):
                r = pair_in_reach(i, j, xi, x, rc)
                if r >= 0.0:
                    n_touch += 1
                    if thermal_mode[j] != THERMAL_INSULATED:
                        if n_pairs < LANE_ROW:
                            found_j[n_pairs] = j
                            found_r[n_pairs] = r
                        n_pairs += 1
        first = wp.untile(wp.tile_scan_exclusive(wp.tile(n_pairs)))
        total_pairs = wp.tile_sum(wp.tile(n_pairs))[0]
        total_touch = wp.tile_sum(wp.tile(n_touch))[0]
        if n_pairs <= LANE_ROW:
            for m in range(wp.min(n_pairs, width - first)):
                pair_j[i, first + m] = found_j[m]
                pair_s[i, first + m] = compact_weight(found_r[m], p)
        elif first < width:
            # (more than the lane kept: the CPU's one lane, or a cell packed off the lattice) walked again
            k = first
            for c in range(c0, c1):
                for j in wp.hash_grid_query(grid, cell_point(lo, nc, c, h), 0.0):
                    r = pair_in_reach(i, j, xi, x, rc)
                    if r >= 0.0 and thermal_mode[j] != THERMAL_INSULATED:
                        keep_pair(pair_j, pair_s, i, k, j, r, p)
                        k += 1
        if lane == 0:
            n_touch_out[i] = total_touch
            n_pairs_out[i] = total_pairs
        q += blocks


@wp.func
def listed_heat_rate(grid: wp.uint64, i: int, ph: int, ti: float, p: Params, x: wp.array[wp.vec3],
                     phase: wp.array[wp.int32], thermal_mode: wp.array[wp.int32], rigid_k: wp.array[float],
                     temp: wp.array[float], n_pairs: wp.array[wp.int32], pair_j: wp.array2d[wp.int32],
                     pair_s: wp.array2d[float]) -> wp.float64:
    """Heat rate into conducting particle i [W] over its listed pairs, at temperatures `temp`."""
    ki = conductivity(ph, rigid_k[i], p)
    q = wp.float64(0.0)
    n = n_pairs[i]
    if n <= pair_j.shape[1]:
        for k in range(n):
            j = pair_j[i, k]
            kbar = harmonic_mean(ki, conductivity(phase[j], rigid_k[j], p))
            c = compact_conductance(pair_s[i, k], kbar, p)
            if c > 0.0:
                q += wp.float64(c) * (wp.float64(temp[j]) - wp.float64(ti))
    else:
        # more pairs than a row holds: the same sum, found as the direct kernel finds it
        q, _n = query_heat_rate(grid, i, x[i], ki, ti, p.r_contact, p, x, phase, thermal_mode, rigid_k, temp)
    return q


@wp.kernel
def heat_cycle_pairs(
    grid: wp.uint64,
    p: Params,
    ambient: wp.array[float],  # (2,): air temperature [K], Newton coefficient air_htc [W/(m^2 K)]
    dt: float,
    x: wp.array[wp.vec3],
    mass: wp.array[float],
    rigid_c: wp.array[float],
    thermal_mode: wp.array[wp.int32],
    rigid_k: wp.array[float],
    phase_in: wp.array[wp.int32],  # the last cycle's phases and temperatures
    temp_in: wp.array[float],
    n_pairs: wp.array[wp.int32],
    pair_j: wp.array2d[wp.int32],
    pair_s: wp.array2d[float],
    n_touch: wp.array[wp.int32],
    area_fit: wp.array[float],
    # updated in place (each thread writes only its own particle)
    h: wp.array[wp.float64],
    e_air: wp.array[wp.float64],
    e_fixed: wp.array[wp.float64],
    v: wp.array[wp.vec3],
    # this cycle's phases and temperatures (the other buffer: neighbours still read the last cycle's)
    phase_out: wp.array[wp.int32],
    temp_out: wp.array[float],
    n_changed: wp.array[wp.int32],
):
    """One heat cycle (Eq. 1, Newton cooling) and the phase change it causes (phase_change.py),
    in one pass over the pair list."""
    tid = wp.tid()
    i = wp.hash_grid_point_id(grid, tid)
    mode_i = thermal_mode[i]
    ph = phase_in[i]
    ti = temp_in[i]
    if mode_i != THERMAL_INSULATED:
        q = listed_heat_rate(grid, i, ph, ti, p, x, phase_in, thermal_mode, rigid_k, temp_in, n_pairs, pair_j, pair_s)
        book_heat(i, mode_i, ph, ti, n_touch[i], q, wp.float64(dt * p.thermal_scale), ambient[0], ambient[1], p,
                  area_fit, h, e_air, e_fixed, h, e_air, e_fixed)
    # the phase change of phase_change.change_phase, for this particle
    if ph == RIGID and mode_i != THERMAL_CONDUCTING:
        phase_out[i] = ph
        temp_out[i] = ti  # insulated or fixed: the temperature stays what it was set to
        return
    new_ph, t = settle_phase(i, ph, h[i], mass[i], rigid_c[i], p, v, n_changed)
    phase_out[i] = new_ph
    temp_out[i] = t


@wp.kernel
def fastest_pair_speed(v: wp.array[wp.vec3], n_pairs: wp.array[wp.int32], pair_j: wp.array2d[wp.int32], n: int,
                       out: wp.array[float], slot: int):
    """The largest relative speed |v_i - v_j| [m/s] over the pairs the last build listed (heat's
    pairs: what conducts), into out[slot] (zeroed by the caller): each block's largest, then one
    atomic a block (a maximum is exact in any order). solver.heat_interval: contacts."""
    b, lane = wp.tid()
    i = b * wp.block_dim() + lane
    s = float(0.0)
    if i < n:
        vi = v[i]
        m = wp.min(n_pairs[i], pair_j.shape[1])
        for k in range(m):
            s = wp.max(s, wp.length(vi - v[pair_j[i, k]]))
    top = wp.tile_max(wp.tile(s))
    if lane == 0:
        wp.atomic_max(out, slot, top[0])


PAIR_SPEED_BLOCK = 256  # threads a block of fastest_pair_speed takes the largest of


class HeatPairs:
    """The substep's conducting pairs within r_c (default operator only), for the heat sub-cycles,
    and a second buffer of phases and temperatures (a cycle reads one and writes the other)."""

    def __init__(self, model, row: int | None = None):
        """For the model's capacity, device and r_c; rows of `row` slots (pair_slots of r_c by
        default; tests and bench_ab.py set others)."""
        capacity, device = model.capacity, model.device
        if row is None:
            row = pair_slots(model.scene.solver.contact_radius_factor)
        self.n_pairs = wp.zeros(capacity, dtype=wp.int32, device=device)
        self.pair_j = wp.zeros((capacity, row), dtype=wp.int32, device=device)
        self.pair_s = wp.zeros((capacity, row), dtype=float, device=device)
        self.phase_b = wp.zeros(capacity, dtype=wp.int32, device=device)
        self.temp_b = wp.zeros(capacity, dtype=float, device=device)
        # rows kept where nothing moved (see the rows kept above); keep_unchanged_rows=False rebuilds every
        # row every build (tests compare the two)
        self.keep_unchanged_rows = True
        self.skip_stamps = True  # (while everything moves, see the book above; False: every build stamps)
        self.stamp_dim = 1 << (hash_grid_dim(capacity) - 1).bit_length()  # (a power of two: table_slot masks)
        self.cell_stamp = wp.zeros(self.stamp_dim**3, dtype=wp.int32, device=device)
        self.x_last = wp.zeros(capacity, dtype=wp.vec3, device=device)
        self.book = wp.array([0, 0, 1, 0, 0, 0], dtype=wp.int32, device=device)  # the first build rebuilds all
        # the rows a build searches (mark_heat_rows), by the lanes of a block where there are at most
        # lane_rows of them, else one thread a row (see above; bench_ab.py heat_search compares them)
        self.blocks = block_count(capacity, device, SEARCH_BLOCKS_PER_SM)
        self.lane_rows = LANE_ROWS_PER_BLOCK * self.blocks
        self.search_ids = wp.zeros(capacity, dtype=wp.int32, device=device)
        self.search_count = wp.zeros(1, dtype=wp.int32, device=device)

    def invalidate(self) -> None:
        """Rebuild every row at the next build: n_touch was written by another pass (the direct
        kernel), or particles vanished. A device-side fill, so a captured graph replays it too."""
        self.book[REBUILD_ASKED:REBUILD_ASKED + 1].fill_(1)

    def build(self, model, state, grid: wp.HashGrid, n_touch: wp.array) -> None:
        """Find the pairs at the substep's positions (the grid must be built on them); counts the
        touching neighbours into n_touch on the way, as the direct kernel does. Rows whose
        particles within r_c stood still since the last build are kept as they are, and so are
        their entries of n_touch: pass the same n_touch every build (the solver's)."""
        n, p, dev = state.n_sim, model.params, model.device
        if not self.keep_unchanged_rows:
            self.invalidate()
        # cells 1.05 r_c wide: the ends of a pair within r_c then lie in the same or adjacent cells,
        # with float32 rounding of the two cell coordinates to spare
        w_inv = 1.0 / (STAMP_CELL_OVER_RC * p.r_contact)
        wp.launch(stamp_moved, dim=n, device=dev, inputs=[state.x, n, w_inv, self.stamp_dim, self.book],
                  outputs=[self.x_last, self.cell_stamp, self.search_count])
        wp.launch(mark_heat_rows, dim=n, device=dev, inputs=[
            grid.id, state.x, model.thermal_mode, self.n_pairs, n_touch, self.book, self.cell_stamp, w_inv,
            self.stamp_dim, self.search_ids, self.search_count, n])
        rows = [self.search_ids, self.search_count, self.lane_rows]
        out = [self.n_pairs, self.pair_j, self.pair_s, n_touch]
        wp.launch(search_rows_by_threads, dim=n, device=dev, inputs=[grid.id, p, state.x, model.thermal_mode, *rows,
                                                                      self.book, int(self.skip_stamps), *out])
        wp.launch_tiled(search_rows_by_lanes, dim=[self.blocks], block_dim=LANES, device=dev,
                        inputs=[grid.id, p, state.x, model.thermal_mode, *rows, self.blocks, *out])

    def eval_fastest_pair_speed(self, state, out: wp.array, slot: int) -> None:
        """out[slot] = the largest relative speed over the listed pairs [m/s] (0 before a first
        build); out[slot] is zeroed here."""
        out[slot:slot + 1].zero_()
        n = state.n
        wp.launch_tiled(fastest_pair_speed, dim=[tiled_blocks(n, PAIR_SPEED_BLOCK, state.x.device)],
                        device=state.x.device, inputs=[state.v, self.n_pairs, self.pair_j, n, out, slot],
                        block_dim=PAIR_SPEED_BLOCK)

    def eval_heat_cycles(self, model, state, ambient: wp.array, grid: wp.HashGrid, dt: float, cycles: int,
                         n_touch: wp.array, area_fit: wp.array, n_changed: wp.array) -> None:
        """`cycles` heat cycles of dt [s] each, with their phase changes: the same as as many
        eval_heat_transfer + phase_change.eval_phase_change pairs. Results end in the state."""
        bufs = ((state.phase, state.temperature), (self.phase_b, self.temp_b))
        for c in range(cycles):
            (ph_in, t_in), (ph_out, t_out) = bufs[c % 2], bufs[(c + 1) % 2]
            wp.launch(heat_cycle_pairs, dim=state.n_sim, device=model.device, inputs=[
                grid.id, model.params, ambient, dt, state.x, model.mass, model.rigid_c, model.thermal_mode,
                model.rigid_k, ph_in, t_in, self.n_pairs, self.pair_j, self.pair_s, n_touch, area_fit],
                outputs=[state.enthalpy_j, state.e_air, state.e_fixed, state.v, ph_out, t_out, n_changed])
        if cycles % 2:
            wp.copy(state.phase, self.phase_b, count=state.n_sim)
            wp.copy(state.temperature, self.temp_b, count=state.n_sim)


# --- super-time-stepping: RKL1 stages instead of explicit cycles -------------------------------
#
# Explicit heat needs cycles of at most dt_h (the monotone limit, half the forward-Euler one) and
# scenes sped up by thermal_time_scale need ten to a hundred of them a substep, each a pass over
# every particle. The first-order Runge-Kutta-Legendre method (Meyer, Balsara & Aslam 2014,
# "RKL1") covers a substep tau <= dt_h (s^2 + s) / 2 in s stages, each one evaluation of the same
# heat rates (Eq. 1, Newton cooling) at the last stage's temperatures:
#     Y_1 = Y_0 + w tau L(Y_0),   w = 2 / (s^2 + s)
#     Y_j = Y_{j-1} + nu_j (Y_{j-2} - Y_{j-1}) + mu_j w tau L(Y_{j-1}),  mu_j = (2j - 1)/j, nu_j = (1 - j)/j
# (mu_j + nu_j = 1: the form Y_{j-1} + nu_j (Y_{j-2} - Y_{j-1}) leaves an enthalpy that does not
# change, a fixed source's, exactly as it was). Its stability polynomial is a shifted Legendre
# polynomial, bounded by 1 on the whole interval, so the stages are stable at dt_h (s^2 + s)/2
# with a factor 2 to spare. Y holds the enthalpies and both books: every stage is an affine
# combination of states whose rates conserve energy pair by pair and book what the air and the
# fixed sources give, so the books stay exact (to float64 rounding). Labels are those of the
# substep's start during the stages (temperatures from enthalpy with them: phase_change.
# temperature_of, flat at T_m through the latent heat); the phase change settles once, after the
# last stage. Not monotone: the sharpest modes come out damped but of the other sign (down to
# -0.41 of their amplitude), where explicit cycles at dt_h damp them without a change of sign.


def rkl1_stages(cycles: int) -> int:
    """Fewest RKL1 stages s that cover `cycles` explicit heat cycles: s (s + 1) / 2 >= cycles."""
    s = 1
    while s * (s + 1) // 2 < cycles:
        s += 1
    return s


@wp.kernel
def heat_stage_pairs(
    grid: wp.uint64,
    p: Params,
    ambient: wp.array[float],  # (2,): air temperature [K], Newton coefficient air_htc [W/(m^2 K)]
    x: wp.array[wp.vec3],
    mass: wp.array[float],
    rigid_c: wp.array[float],
    thermal_mode: wp.array[wp.int32],
    rigid_k: wp.array[float],
    phase: wp.array[wp.int32],  # the substep's labels (fixed through the stages)
    temp_in: wp.array[float],  # T(Y_{j-1})
    n_pairs: wp.array[wp.int32],
    pair_j: wp.array2d[wp.int32],
    pair_s: wp.array2d[float],
    n_touch: wp.array[wp.int32],
    area_fit: wp.array[float],
    nu: wp.float64,
    rate_scale: wp.float64,  # mu_j w tau thermal_scale [s]
    h1: wp.array[wp.float64],  # Y_{j-1}
    e_air1: wp.array[wp.float64],
    e_fixed1: wp.array[wp.float64],
    h2: wp.array[wp.float64],  # Y_{j-2}
    e_air2: wp.array[wp.float64],
    e_fixed2: wp.array[wp.float64],
    h_out: wp.array[wp.float64],  # Y_j
    e_air_out: wp.array[wp.float64],
    e_fixed_out: wp.array[wp.float64],
    temp_out: wp.array[float],
):
    """One RKL1 stage: Eq. 1 and Newton cooling at the last stage's temperatures.

    An insulated particle (a rigid object's default; the icicle's roof, 176,200 of its 277,692
    particles) is skipped: no pair lists it and its rate is zero, so every stage's combination
    leaves its enthalpy, books and temperature what they were in all three buffers (h1 + nu (h2 -
    h1) with h1 = h2), and the last stage writes the state's, which already holds them. Nothing reads
    its entries of the other buffers."""
    tid = wp.tid()
    i = wp.hash_grid_point_id(grid, tid)
    mode_i = thermal_mode[i]
    if mode_i == THERMAL_INSULATED:
        return
    ph = phase[i]
    ti = temp_in[i]
    q = wp.float64(0.0)
    q_air = wp.float64(0.0)
    if mode_i != THERMAL_INSULATED:
        q = listed_heat_rate(grid, i, ph, ti, p, x, phase, thermal_mode, rigid_k, temp_in, n_pairs, pair_j, pair_s)
    h = h1[i] + nu * (h2[i] - h1[i])
    e_air = e_air1[i] + nu * (e_air2[i] - e_air1[i])
    e_fixed = e_fixed1[i] + nu * (e_fixed2[i] - e_fixed1[i])
    if mode_i == THERMAL_FIXED:
        # an unlimited reservoir: what flows into the scene from it is booked, its H stays
        e_fixed = e_fixed - q * rate_scale
    elif mode_i != THERMAL_INSULATED:
        q_air = air_heat_rate(i, ph, ti, n_touch[i], ambient[0], ambient[1], p, area_fit)
        h = h + (q + q_air) * rate_scale
        e_air = e_air + q_air * rate_scale
    h_out[i] = h
    e_air_out[i] = e_air
    e_fixed_out[i] = e_fixed
    if ph == RIGID and mode_i != THERMAL_CONDUCTING:
        temp_out[i] = ti  # insulated or fixed: the temperature stays what it was set to
    else:
        temp_out[i] = temperature_of(ph, h, mass[i], rigid_c[i], p)


class HeatStages:
    """The extra buffers of RKL1 (two more sets of enthalpies and books, one of temperatures)."""

    def __init__(self, capacity: int, device):
        z = lambda dt: wp.zeros(capacity, dtype=dt, device=device)  # noqa: E731
        self.h = (z(wp.float64), z(wp.float64))
        self.e_air = (z(wp.float64), z(wp.float64))
        self.e_fixed = (z(wp.float64), z(wp.float64))
        self.temp_b = z(float)

    def eval_heat_stages(self, model, state, ambient: wp.array, grid: wp.HashGrid, pairs: HeatPairs, tau: float,
                         stages: int, n_touch: wp.array, area_fit: wp.array, n_changed: wp.array) -> None:
        """Heat over a substep of tau [s] in `stages` RKL1 stages (pairs built on these positions),
        then the phase change. Results end in the state."""
        p = model.params
        n = state.n_sim
        s = int(stages)
        w = 2.0 / (s * s + s)
        hs = (state.enthalpy_j, *self.h)
        ea = (state.e_air, *self.e_air)
        ef = (state.e_fixed, *self.e_fixed)
        ts = (state.temperature, self.temp_b)
        # which buffer holds Y_j: the state's (0) first and last, 1 and 2 alternating between, so
        # that no stage overwrites Y_{j-1} and the result needs no copy back (a stage may write over
        # Y_{j-2}: each thread reads its own entry of it before writing its own)
        seq = [0] + [1 if j % 2 else 2 for j in range(1, s)] + [0]
        for j in range(1, s + 1):
            # (at j = 1: mu = 1, nu = 0, and Y_{j-2} is not read: Y_0 stands in)
            a, b, o = seq[j - 1], seq[max(j - 2, 0)], seq[j]
            mu, nu = (2.0 * j - 1.0) / j, (1.0 - j) / j
            wp.launch(heat_stage_pairs, dim=n, device=model.device, inputs=[
                grid.id, p, ambient, state.x, model.mass, model.rigid_c, model.thermal_mode, model.rigid_k,
                state.phase, ts[(j - 1) % 2], pairs.n_pairs, pairs.pair_j, pairs.pair_s, n_touch, area_fit,
                wp.float64(nu), wp.float64(mu * w * tau * p.thermal_scale), hs[a], ea[a], ef[a], hs[b], ea[b], ef[b]],
                outputs=[hs[o], ea[o], ef[o], ts[j % 2]])
        # the labels settle once, from the final enthalpies (temperatures with them)
        eval_phase_change(model, state, n_changed)

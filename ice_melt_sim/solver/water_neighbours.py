"""Each listed water particle's neighbours, found once a substep by the water's density pass and
walked by the passes after it at the same positions: every Jacobi iteration of dfsph's two solves,
and the fluid forces (viscosity, Eq. 4, the boundary pressure) of either pressure model.

Why: positions do not move between the water's density pass and the end of dfsph's density
solve, so every iteration walks the same neighbours. Walking them through the hash grid costs
each iteration the grid's 27 cells, some 200 candidates of which ~35 are within r_e, and a load
chain per cell. Deep water takes many iterations a substep (Fig. 9's tank ~70), and there the
two passes of an iteration were 97 % of the step (bench/RESULTS.md, 2026-12-21: 0.38 ms an
iteration for 37k water particles on an H200; with the table, 2026-12-23, an H100: the statue's
step 566.7 -> 311.0 ms).

Row q of the table belongs to entry q of the water list (WaterLists.water_ids). The density pass
(dfsph's, or the weakly compressible one's) appends each neighbour j != i within reach (r_e, 1 %
more: NEIGHBOUR_REACH2) to row q; its count is count[q]; kernels read slot s of row q as
ids[q, s]. Where the water is deep (THREADS_FROM listed or more at a step's start, with
hysteresis: arrange) the table is stored slot-major, ids a transposed view of a slots x rows
array, so that where a thread takes a particle (dfsph's passes, neighbour_lanes.list_walk)
the 32 particles of a warp read their slot s in one transaction; elsewhere row-major, so that
the lanes of a block that share one particle read its row in one or two. An iteration over 36k
water (bench/bench_water_rows.py, NVIDIA H200, 2026-12-25) cost 22 us a thread a particle over a
slot-major table, 53 us over a row-major one, and 44 us by the lanes over a row-major one; by
the lanes over a slot-major one it cost 7 % more than row-major at 1.3k water, 30 % at 5.8k.
A strided view costs a kernel nothing (every index goes through the array's strides). On the
CPU one lane appends in the grid query's order and walks the row in that order, so every sum
comes out bit for bit as the query's (test_water_neighbours.py), in either layout.

A row that overflows (count > slots: a squeezed neighbourhood), and water listed beyond the rows
reserved (water that melted or poured within the step, past what reserve() made room for), are
walked through the grid instead, exactly as before: the table only saves work, never changes
what is summed.
"""

from __future__ import annotations

import math

import warp as wp

from .neighbour_lanes import THREADS_FROM

wp.set_module_options({"enable_backward": False})

# a neighbour is listed within r_e and 1 % more (in radius): what a pair's terms test against r_e,
# |x|^2 < r_e^2 or |x| < r_e, rounds either way near r_e, and the lattice puts many pairs at exactly
# 2 d; a pair listed beyond r_e adds exactly zero
NEIGHBOUR_REACH2 = wp.constant(1.0201)  # (sph.mark_near_water marks boundaries within the same reach)
# rows reserved at least (reserve grows the table to 4 x the water once the water fills half)
MIN_ROWS = 4096
# slots a row holds, over the mean neighbour count (4/3) pi (r_e/d)^3 of water at rest density
# (33.5 at r_e = 2 d; rows at rest held up to 38 in the tests' tanks)
SLOT_MARGIN = 1.5


@wp.func
def record_neighbour(ids: wp.array2d[wp.int32], count: wp.array[wp.int32], q: int, i: int, j: int, dx: wp.vec3,
                     h: float):
    """j onto row q of particle i if j is another particle within reach (dx = x_i - x_j, h = r_e),
    and if the table has that row (ids: rows x slots); slots past the row's width are counted, not
    kept. Returns the slot j was kept in, or -1."""
    if j != i and wp.dot(dx, dx) < NEIGHBOUR_REACH2 * h * h and q < ids.shape[0]:
        s = wp.atomic_add(count, q, 1)
        if s < ids.shape[1]:
            ids[q, s] = j
            return s
    return -1


@wp.func
def record_own_neighbour(ids: wp.array2d[wp.int32], q: int, i: int, j: int, dx: wp.vec3, h: float, listed: int):
    """record_neighbour for a thread that owns row q (counted in listed, written to the row's count
    by the caller): (the slot j was kept in or -1, listed after j). The same slots in the same
    order as record_neighbour's appends from one thread."""
    if j != i and wp.dot(dx, dx) < NEIGHBOUR_REACH2 * h * h and q < ids.shape[0]:
        s = listed
        if s < ids.shape[1]:
            ids[q, s] = j
            return s, listed + 1
        return -1, listed + 1
    return -1, listed


@wp.func
def listed_count(ids: wp.array2d[wp.int32], count: wp.array[wp.int32], q: int) -> int:
    """The neighbours row q lists, or -1 where the grid must be walked (no row, or it overflowed)."""
    if q < ids.shape[0]:
        n = count[q]
        if n <= ids.shape[1]:
            return n
    return -1


@wp.func
def list_water_particle(water_ids: wp.array[wp.int32], counts: wp.array[wp.int32], count: wp.array[wp.int32], i: int):
    """Water particle i onto the water list (its length counts[0]), with an empty row."""
    q = wp.atomic_add(counts, 0, 1)
    water_ids[q] = i
    if q < count.shape[0]:
        count[q] = 0


def slots_for(smoothing_factor: float) -> int:
    """Slots a row holds for r_e = smoothing_factor d, in multiples of 8."""
    mean = 4.0 / 3.0 * math.pi * smoothing_factor**3
    return int(8 * math.ceil(SLOT_MARGIN * mean / 8.0))


class WaterNeighbours:
    """The table (ids: rows x slots int32, stored row- or slot-major: arrange; count: rows),
    reserved for 2-4 times the water there is; Simulation.step reserves and arranges before a
    step's substeps (a new table invalidates its graphs: Simulation._graph_signature). With pair
    terms kept (keep_terms, dfsph's solves), each slot also holds what its pair contributes that
    does not change while the positions stand (``terms``: rows x slots vec4, dfsph.pair_term)."""

    def __init__(self, capacity: int, smoothing_factor: float, device):
        self.device = device
        self.capacity = max(int(capacity), 1)
        self.slots = slots_for(smoothing_factor)
        self.enabled = True  # False: every iteration walks the grid (tests compare the two)
        self.ids = self.count = self.terms = None
        self._keep_terms = False
        # with the table off, no row at all
        self._off = wp.zeros((0, self.slots), dtype=wp.int32, device=device)
        self._off_count = wp.zeros(0, dtype=wp.int32, device=device)
        self._off_terms = wp.zeros((0, self.slots), dtype=wp.vec4, device=device)
        # stored slot-major (deep water: arrange); slot_major_from: the water a step starts with
        # from which it is (THREADS_FROM; Solver.iterate_by_threads False: never)
        self.slot_major = False
        self.slot_major_from = THREADS_FROM
        # counts the tables allocated: what a captured graph was captured with (an id() of a freed
        # table could come back for the next one)
        self.generation = 0
        self._allocate(min(self.capacity, MIN_ROWS))

    def _allocate(self, rows: int) -> None:
        self.generation += 1
        self.ids = self._stored(rows, wp.int32)
        self.count = wp.zeros(rows, dtype=wp.int32, device=self.device)  # rows past `rows` are absent
        self.terms = self._stored(rows, wp.vec4) if self._keep_terms else None

    def _stored(self, rows: int, dtype) -> wp.array:
        """A rows x slots array, stored slot-major (a transposed view of slots x rows, which it
        keeps alive) or row-major."""
        if self.slot_major:
            return wp.zeros((self.slots, rows), dtype=dtype, device=self.device).transpose()
        return wp.zeros((rows, self.slots), dtype=dtype, device=self.device)

    def arrange(self, n_water: int) -> bool:
        """The table slot-major once a step starts with slot_major_from water or more, row-major
        again below three quarters of that (so that water near the count does not switch every
        step: each switch is a new table, its graphs captured again); True if it was stored
        again. The rows are filled anew every substep, so nothing is copied."""
        on = n_water >= (0.75 if self.slot_major else 1.0) * self.slot_major_from
        if on == self.slot_major:
            return False
        self.slot_major = on
        self._allocate(self.rows)
        return True

    @property
    def keep_terms(self) -> bool:
        return self._keep_terms

    @keep_terms.setter
    def keep_terms(self, on: bool) -> None:
        """Keep each pair's terms beside its id (a new table: set it before the first step)."""
        if bool(on) != self._keep_terms:
            self._keep_terms = bool(on)
            self._allocate(self.rows)

    @property
    def rows(self) -> int:
        return self.ids.shape[0]

    def reserve(self, n_water: int) -> bool:
        """Room for 4 x n_water (up to the capacity) once n_water passes half the rows; True if
        the table was reallocated. Coarse, because each new table is a graph captured again (a
        pour at the paper's rate, ~1,400 water particles a step, reallocates at 2k, 8k, 33k...),
        and with room to spare, because water melted or poured within a step walks the grid past
        the rows."""
        if n_water <= 0.5 * self.rows or self.rows >= self.capacity:
            return False
        self._allocate(min(self.capacity, max(MIN_ROWS, 4 * int(n_water))))
        return True

    def arrays(self) -> tuple[wp.array, wp.array]:
        """(ids, count) the kernels take: empty ones with the table off, so that every row walks the grid."""
        return (self.ids, self.count) if self.enabled else (self._off, self._off_count)

    def pair_terms(self) -> wp.array:
        """The kept pair terms the kernels take: an empty array where none are kept (every row's
        terms are then computed from the positions, as without a table)."""
        return self.terms if self.enabled and self._keep_terms else self._off_terms

"""The speed an adaptive substep plan's CFL condition counts (``solver.adaptive_cfl`` with
``solver.cfl_speed: meeting``): the relative speed of what can come within reach of each other
within the step, instead of the fastest particle there is.

Why: the CFL condition (dfsph.py's substep, 0.4 r_e a substep) keeps what a particle's neighbours
see from changing by more than a fraction of the support radius between two evaluations. That is
a matter of the motion of interacting particles relative to each other. A drop falling free, with
nothing within reach of its path over the step, interacts only with its own drop, so its speed
need not set every particle's substep: the icicle's drops (Fig. 6) fall 2.6-9 cm at up to
1.4 m/s beside and below the cone, and set 80 substeps a step at the paper's scale, while the
meltwater running on the ice moves at a few cm/s.

How, once a step (Simulation._plan_adaptive, before the substeps): ``bin_cells`` puts every
particle inside the domain into a coarse grid (cells at least 2 r_e wide), keeping four boxes a
cell, one of its particles at most ``SLOW_M_S`` fast and one for each of three bands of the
faster ones (``box_of``): each a bounding box of positions and a box of velocities
(per-component minima and maxima, atomics: exact in any order). It lists the fast boxes. Then
``meeting_speed`` takes each ice or water particle:

- at most ``SLOW_M_S``: its own speed counts (as the absolute rule would count it);
- faster: its path over 1.25 steps (the plan's margin on speed) is tested against every listed
  fast box and the slow box of every cell near the path (within the reach plus what a
  slow particle can move). A box threatens the particle where some time in the horizon brings
  the particle within the reach r of the box of positions, moving with any velocity of its
  velocity box widened by what gravity alone can add to a relative velocity over the horizon
  (one of the two falling, the other held). Exact for linear motion, per axis (so the reach is a
  cube: more boxes threaten than a sphere would let). Each threatening box counts the largest
  speed of the particle relative to its velocities; a closed face of the domain
  (sph.stop_at_domain: a wall) within reach of the path counts the particle's whole speed.

The particle's own fast box always threatens it (it lies in it): a drop counts the spread of its
own velocities; water on ice (within reach of the cell's slow box) its whole speed. More than
``MAX_FAST_BOXES`` fast boxes (a whole pool in motion), more than ``MAX_FAST_PARTICLES`` fast
particles or more than ``MAX_TESTS`` tests of the one against the other, and every particle
counts its whole speed (the absolute rule): the pairs' tests would cost more than they can save.
The largest count goes into one slot, the step's one device read with the rest (a maximum is
exact in any order).
"""

from __future__ import annotations

import numpy as np
import warp as wp

from .neighbour_lanes import LANES, block_count, tiled_blocks
from .params import ICE, WATER, Params
from .sph import face_open

SLOW_M_S = 0.1  # [m/s] at most this fast, a particle counts its own speed and goes into its cell's slow box
MAX_FAST_BOXES = 4096  # beyond this many fast boxes (box_of) listed, the absolute rule
# beyond this many tests of a fast particle against a fast box (their counts' product), the absolute
# rule: the pour's 58.8k water, most of it fast, cost 0.93 ms a step at 1,024 fast cells (one box a
# cell then; NVIDIA H100, 2026-12-25) and gained nothing; the icicle's drops at 2.5 s, ~3k fast
# particles in ~930 fast cells (1,230 with 2 mm cells), take 2.9-3.8M
MAX_TESTS = 1 << 24
MAX_CELLS = 1 << 20  # the coarse grid's cells at most (208 bytes a cell)
EMPTY = 1.0e30  # a box's bounds before anything is binned (lo = EMPTY > hi = -EMPTY: empty)
HORIZON_STEPS = 1.25  # the horizon, in steps: the plan's margin on the speed (1.25 x)
BIN_BLOCK = 256  # threads a block of bin_cells takes the largest slow speed of (one on the CPU)
MAX_FAST_PARTICLES = 65536  # beyond this many fast ice and water particles, the absolute rule
OVERFLOW = 1.0e30  # [m/s] a list overflowed: the plan's smaller of this and the fastest speed is the fastest


@wp.struct
class CoarseGrid:
    origin: wp.vec3  # [m] the low corner of cell (0, 0, 0)
    cell: float  # [m] a cell's width
    dims: wp.vec3i


@wp.func
def cell_coords(g: CoarseGrid, x: wp.vec3) -> wp.vec3i:
    q = (x - g.origin) / g.cell
    return wp.vec3i(int(wp.floor(q[0])), int(wp.floor(q[1])), int(wp.floor(q[2])))


@wp.func
def inside(g: CoarseGrid, c: wp.vec3i) -> bool:
    return c[0] >= 0 and c[1] >= 0 and c[2] >= 0 and c[0] < g.dims[0] and c[1] < g.dims[1] and c[2] < g.dims[2]


@wp.func
def flat(g: CoarseGrid, c: wp.vec3i) -> int:
    return (c[2] * g.dims[1] + c[1]) * g.dims[0] + c[0]


BOXES = wp.constant(4)  # boxes a cell (box_of)
# the fast particles' speed bands [m/s] above SLOW_M_S. Kept apart, a fast drop passing a cell of
# ice, or of slower water, is tested against where that is and how fast, not against one box
# spanning the drop as well (which counts its whole speed wherever it passes): the paper-scale
# icicle's drops after 100-150 steps (CPU states) count 0.52-0.60 m/s with these four boxes a
# cell, 0.57-0.64 with two (slow, fast), 0.64-0.68 with one; per particle, exactly, 0.43
BAND_1_M_S = 0.3
BAND_2_M_S = 0.6


@wp.func
def box_of(k: int, speed: float) -> int:
    """Cell k's box for a particle of this speed: the slow one (at most SLOW_M_S), then one for
    each band up to BAND_1_M_S, up to BAND_2_M_S, and beyond."""
    band = int(0)
    if speed > SLOW_M_S:
        band = 1
    if speed > BAND_1_M_S:
        band = 2
    if speed > BAND_2_M_S:
        band = 3
    return BOXES * k + band


@wp.func
def slow_box(k: int) -> int:
    """Cell k's box of its particles at most SLOW_M_S fast (box_of)."""
    return BOXES * k


@wp.kernel
def bin_cells(g: CoarseGrid, x: wp.array[wp.vec3], v: wp.array[wp.vec3], phase: wp.array[wp.int32], n: int,
              pos_lo: wp.array[wp.vec3], pos_hi: wp.array[wp.vec3], vel_lo: wp.array[wp.vec3],
              vel_hi: wp.array[wp.vec3], fast: wp.array[wp.int32], fast_boxes: wp.array[wp.int32],
              n_fast: wp.array[wp.int32], fast_ids: wp.array[wp.int32], out: wp.array[float], slot: int):
    """Every particle inside the grid (parked, reserve and drained particles lie outside) into
    its cell's box for its speed (box_of); a fast box listed once (n_fast[0]) when its first
    particle enters it, and a fast particle of ice or water listed (n_fast[1]); the slow ice and water
    count their own speed (each block's largest, wp.tile_max, then one atomic a block)."""
    b, lane = wp.tid()
    i = b * wp.block_dim() + lane
    s = float(0.0)
    if i < n:
        xi = x[i]
        c = cell_coords(g, xi)
        if inside(g, c):
            k = flat(g, c)
            vi = v[i]
            speed = wp.length(vi)
            box = box_of(k, speed)
            wp.atomic_min(pos_lo, box, xi)
            wp.atomic_max(pos_hi, box, xi)
            wp.atomic_min(vel_lo, box, vi)
            wp.atomic_max(vel_hi, box, vi)
            ph = phase[i]
            moves = ph == WATER or ph == ICE
            if box != slow_box(k):
                if wp.atomic_add(fast, box, 1) == 0:
                    m = wp.atomic_add(n_fast, 0, 1)
                    if m < fast_boxes.shape[0]:
                        fast_boxes[m] = box
                if moves:
                    m = wp.atomic_add(n_fast, 1, 1)
                    if m < fast_ids.shape[0]:
                        fast_ids[m] = i
            elif moves:
                s = speed
    top = wp.tile_max(wp.tile(s))
    if lane == 0:
        wp.atomic_max(out, slot, top[0])


@wp.kernel
def clear_cells(g: CoarseGrid, x: wp.array[wp.vec3], v: wp.array[wp.vec3], n: int, pos_lo: wp.array[wp.vec3],
                pos_hi: wp.array[wp.vec3], vel_lo: wp.array[wp.vec3], vel_hi: wp.array[wp.vec3],
                fast: wp.array[wp.int32]):
    """The boxes bin_cells filled back to empty: each particle's own (the same positions and
    velocities: the grid is filled once, at allocation, and only what a step touched is cleared)."""
    i = wp.tid()
    if i >= n:
        return
    xi = x[i]
    c = cell_coords(g, xi)
    if inside(g, c):
        box = box_of(flat(g, c), wp.length(v[i]))
        pos_lo[box] = wp.vec3(EMPTY)
        pos_hi[box] = wp.vec3(-EMPTY)
        vel_lo[box] = wp.vec3(EMPTY)
        vel_hi[box] = wp.vec3(-EMPTY)
        fast[box] = 0


@wp.func
def later_than(a: float, b: float, r: float, t0: float, t1: float) -> wp.vec2:
    """[t0, t1] cut to the times t at which a + b t <= r (t1 < t0: none)."""
    lo = t0
    hi = t1
    if b > 0.0:
        hi = wp.min(hi, (r - a) / b)
    elif b < 0.0:
        lo = wp.max(lo, (r - a) / b)
    elif a > r:
        hi = lo - 1.0  # (never)
    return wp.vec2(lo, hi)


@wp.func
def could_meet(xi: wp.vec3, vi: wp.vec3, plo: wp.vec3, phi: wp.vec3, wlo: wp.vec3, whi: wp.vec3, widen: wp.vec3,
               r: float, horizon: float) -> bool:
    """Whether a particle at xi moving at vi comes within r (per axis) of some point of the box
    [plo, phi] moving at some velocity of [wlo - widen, whi + widen], at a time in [0, horizon]:
    per axis, the gap's interval [xi - phi + (vi - whi - widen) t, xi - plo + (vi - wlo + widen) t]
    meets [-r, r] over an interval of t; the three intervals and [0, horizon] must overlap."""
    t = wp.vec2(0.0, horizon)
    for k in range(3):
        t = later_than(xi[k] - phi[k], vi[k] - whi[k] - widen[k], r, t[0], t[1])
        t = later_than(plo[k] - xi[k], wlo[k] - widen[k] - vi[k], r, t[0], t[1])
    return t[0] <= t[1]


@wp.func
def relative_speed(vi: wp.vec3, wlo: wp.vec3, whi: wp.vec3) -> float:
    """The largest |vi - w| over the velocity box [wlo, whi]."""
    s = float(0.0)
    for k in range(3):
        e = wp.max(wp.abs(vi[k] - wlo[k]), wp.abs(vi[k] - whi[k]))
        s += e * e
    return wp.sqrt(s)


@wp.func
def threat(xi: wp.vec3, vi: wp.vec3, k: int, pos_lo: wp.array[wp.vec3], pos_hi: wp.array[wp.vec3],
           vel_lo: wp.array[wp.vec3], vel_hi: wp.array[wp.vec3], widen: wp.vec3, r: float, horizon: float) -> float:
    """Box k's count for the particle: its largest speed relative to the box's velocities where
    the two can come within reach in the horizon, else 0 (an empty box: 0)."""
    plo = pos_lo[k]
    if plo[0] > 0.5 * EMPTY:
        return 0.0
    phi = pos_hi[k]
    wlo = vel_lo[k]
    whi = vel_hi[k]
    if could_meet(xi, vi, plo, phi, wlo, whi, widen, r, horizon):
        return relative_speed(vi, wlo, whi)
    return 0.0


@wp.func
def near_closed_face(p: Params, xi: wp.vec3, vi: wp.vec3, widen: wp.vec3, r: float, horizon: float) -> bool:
    """Whether the path comes within r of a closed face of the domain box in the horizon (the
    faces are walls: sph.stop_at_domain)."""
    near = False
    for k in range(3):
        lo = xi[k] + wp.min(0.0, (vi[k] - widen[k]) * horizon)
        hi = xi[k] + wp.max(0.0, (vi[k] + widen[k]) * horizon)
        if lo <= p.domain_lo[k] + r and not face_open(p, k, 0):
            near = True
        if hi >= p.domain_hi[k] - r and not face_open(p, k, 1):
            near = True
    return near


@wp.func
def path_count(p: Params, g: CoarseGrid, xi: wp.vec3, vi: wp.vec3, pos_lo: wp.array[wp.vec3],
               pos_hi: wp.array[wp.vec3], vel_lo: wp.array[wp.vec3], vel_hi: wp.array[wp.vec3],
               fast_boxes: wp.array[wp.int32], n_fast: int, widen: wp.vec3, r: float, horizon: float,
               lane: int) -> float:
    """A fast particle's count, lane's share of it (every block_dim-th cell tested; module
    docstring): the largest of its threats."""
    s = wp.length(vi)
    if near_closed_face(p, xi, vi, widen, r, horizon):
        return s
    lanes = wp.block_dim()
    best = float(0.0)
    m = lane
    while m < n_fast:
        best = wp.max(best, threat(xi, vi, fast_boxes[m], pos_lo, pos_hi, vel_lo, vel_hi, widen, r, horizon))
        m += lanes
    # the slow boxes near the path: the path in pieces no longer than a cell, each piece's box
    # grown by what can reach it (r, and a slow particle's motion over the horizon)
    reach = r + (SLOW_M_S + wp.length(widen)) * horizon
    pieces = int(wp.ceil(s * horizon / g.cell)) + 1
    dt = horizon / float(pieces)
    for q in range(pieces):
        a = xi + vi * (float(q) * dt)
        b = xi + vi * (float(q + 1) * dt)
        lo = wp.max(cell_coords(g, wp.min(a, b) - wp.vec3(reach)), wp.vec3i(0, 0, 0))
        hi = wp.min(cell_coords(g, wp.max(a, b) + wp.vec3(reach)), g.dims - wp.vec3i(1, 1, 1))
        nc = hi - lo + wp.vec3i(1, 1, 1)
        if nc[0] > 0 and nc[1] > 0 and nc[2] > 0:
            c = lane
            while c < nc[0] * nc[1] * nc[2]:
                cc = lo + wp.vec3i(c % nc[0], (c / nc[0]) % nc[1], c / (nc[0] * nc[1]))
                best = wp.max(best, threat(xi, vi, slow_box(flat(g, cc)), pos_lo, pos_hi, vel_lo, vel_hi, widen, r,
                                           horizon))
                c += lanes
    return best


@wp.kernel
def meeting_speed(p: Params, g: CoarseGrid, x: wp.array[wp.vec3], v: wp.array[wp.vec3], pos_lo: wp.array[wp.vec3],
                  pos_hi: wp.array[wp.vec3], vel_lo: wp.array[wp.vec3], vel_hi: wp.array[wp.vec3],
                  fast_boxes: wp.array[wp.int32], n_fast: wp.array[wp.int32], fast_ids: wp.array[wp.int32],
                  widen: wp.vec3, r: float, horizon: float, blocks: int, max_tests: int, out: wp.array[float],
                  slot: int, counts: wp.array[float]):
    """out[slot] = max(out[slot], the listed fast particles' counts): a block takes one listed
    particle at a time, its lanes share the cells (neighbour_lanes' pattern: a few fast drops
    among many particles), and the lanes' largest (wp.tile_max) goes in with one atomic. Where
    either list overflowed, or their tests would pass max_tests (MAX_TESTS): OVERFLOW (the caller
    takes the smaller of it and the fastest speed). The cost of the slow boxes' visits, which
    grows with each path's length, is not capped."""
    b, lane = wp.tid()
    cells = n_fast[0]
    listed = n_fast[1]
    if cells > fast_boxes.shape[0] or listed > fast_ids.shape[0] or cells * listed > max_tests:
        if b == 0 and lane == 0:
            wp.atomic_max(out, slot, OVERFLOW)
        return
    q = b
    while q < listed:
        i = fast_ids[q]
        s = path_count(p, g, x[i], v[i], pos_lo, pos_hi, vel_lo, vel_hi, fast_boxes, cells, widen, r, horizon, lane)
        top = wp.tile_max(wp.tile(s))
        if lane == 0:
            wp.atomic_max(out, slot, top[0])
            counts[q] = top[0]  # (what each listed particle counted: MeetingSpeed.fast_counts)
        q += blocks


def grid_for(lo: np.ndarray, hi: np.ndarray, reach_m: float) -> CoarseGrid:
    """The coarse grid over the box [lo, hi] (the domain): cells at least 2 r_e wide, at most
    MAX_CELLS of them, with one cell of margin on every side."""
    ext = np.maximum(np.asarray(hi, dtype=np.float64) - np.asarray(lo, dtype=np.float64), reach_m)
    cell = max(2.0 * reach_m, (float(np.prod(ext + 4.0 * reach_m)) / MAX_CELLS) ** (1.0 / 3.0))
    dims = np.ceil(ext / cell).astype(int) + 2
    while int(np.prod(dims)) > MAX_CELLS:  # (the margin's cells: grow the cell until they fit)
        cell *= 1.05
        dims = np.ceil(ext / cell).astype(int) + 2
    g = CoarseGrid()
    g.origin = wp.vec3(*(np.asarray(lo, dtype=np.float64) - cell))
    g.cell = float(cell)
    g.dims = wp.vec3i(*(int(k) for k in dims))
    return g


class MeetingSpeed:
    """The coarse grid and its boxes for a model's domain (allocated once, empty between steps),
    and the launches that put the step's meeting speed into a slot of a device array."""

    def __init__(self, model, max_fast_boxes: int = MAX_FAST_BOXES, max_fast_particles: int = MAX_FAST_PARTICLES,
                 max_tests: int = MAX_TESTS):
        p = model.params
        dev = model.device
        self.device = dev
        self.params = p
        self.reach_m = max(1.01 * p.support_radius_m, p.r_contact)  # the water's neighbours (water_neighbours), contacts
        self.grid = grid_for(model.domain_lo, model.domain_hi, self.reach_m)
        self.n_cells = n_cells = int(self.grid.dims[0]) * int(self.grid.dims[1]) * int(self.grid.dims[2])
        # BOXES boxes a cell (box_of): its slow particles', then its fast ones' by speed band
        self.pos_lo = wp.full(int(BOXES) * n_cells, wp.vec3(EMPTY), dtype=wp.vec3, device=dev)
        self.pos_hi = wp.full(int(BOXES) * n_cells, wp.vec3(-EMPTY), dtype=wp.vec3, device=dev)
        self.vel_lo = wp.full(int(BOXES) * n_cells, wp.vec3(EMPTY), dtype=wp.vec3, device=dev)
        self.vel_hi = wp.full(int(BOXES) * n_cells, wp.vec3(-EMPTY), dtype=wp.vec3, device=dev)
        self.fast = wp.zeros(int(BOXES) * n_cells, dtype=wp.int32, device=dev)
        self.fast_boxes = wp.zeros(max_fast_boxes, dtype=wp.int32, device=dev)
        self.fast_ids = wp.zeros(max_fast_particles, dtype=wp.int32, device=dev)
        self.n_fast = wp.zeros(2, dtype=wp.int32, device=dev)  # (fast boxes, fast ice and water particles)
        self.counts = wp.zeros(max_fast_particles, dtype=float, device=dev)  # [m/s] each listed particle's count
        self.blocks = block_count(max_fast_particles, dev)
        self.max_tests = int(max_tests)

    def eval(self, state, step_s: float, out: wp.array, slot: int) -> None:
        """out[slot] = max(out[slot], the step's meeting speed [m/s]) for a step of step_s seconds,
        or OVERFLOW where a list overflowed (the caller takes the smaller of it and the fastest)."""
        dev = self.device
        n = state.n
        self.n_fast.zero_()
        cells = [self.pos_lo, self.pos_hi, self.vel_lo, self.vel_hi, self.fast]
        wp.launch_tiled(bin_cells, dim=[tiled_blocks(n, BIN_BLOCK, dev)], device=dev, inputs=[
            self.grid, state.x, state.v, state.phase, n, *cells, self.fast_boxes, self.n_fast, self.fast_ids, out,
            slot], block_dim=BIN_BLOCK)
        horizon = HORIZON_STEPS * step_s
        g = np.abs(np.asarray(self.params.gravity, dtype=np.float64))
        # one of a pair falling and the other held: their relative velocity changes by up to g t,
        # and g t^2 / 2 <= (g T / 2) t over the horizon T: a velocity box widened by g T / 2
        widen = wp.vec3(*(0.5 * g * horizon))
        wp.launch_tiled(meeting_speed, dim=[self.blocks], device=dev, inputs=[
            self.params, self.grid, state.x, state.v, *cells[:4], self.fast_boxes, self.n_fast, self.fast_ids,
            widen, float(self.reach_m), float(horizon), self.blocks, self.max_tests, out, slot, self.counts],
            block_dim=LANES)
        wp.launch(clear_cells, dim=n, device=dev, inputs=[self.grid, state.x, state.v, n, *cells])

    def fast_counts(self) -> tuple[np.ndarray, np.ndarray]:
        """(particle ids, counts [m/s]) of the fast particles the last evaluation listed: which
        of them set the plan (a diagnostic: host copies)."""
        n = min(int(self.n_fast.numpy()[1]), self.fast_ids.shape[0])
        return self.fast_ids.numpy()[:n], self.counts.numpy()[:n]


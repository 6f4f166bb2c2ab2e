"""Connected components of the ice (paper Sec. 6, Fig. 4).

Two ways to the same labels: each component ends labelled by its largest particle index, -1 off
ice. Two ice particles touch when closer than the radius; they connect when their `group` (the
body they were in) is equal or either is -1 (new ice): touching is not fusing, two bodies join only
through ice that froze onto both.

``union_find`` (the default, ``ConnectedComponents.method``): one pass over the touching pairs
links their trees, each link hanging the smaller root under the larger with a compare-and-swap
(a root only ever points to a larger index, so no cycle can form and the concurrent links of a
GPU end in one tree per component, rooted at its largest index); a second pass points every
particle at its root. Two launches, whatever the components' shapes, and no host read: the
sweeps below need one read every SWEEPS_PER_CHECK sweeps, and 12-28 sweeps at the paper's scale
(1.0 ms of a relabelling of Fig. 10's spike on an H100, issue 12).

``sweeps`` (the paper's scheme): each ice particle starts with its own index as label.
Repeatedly, every particle takes the maximum of its label, its touching ice neighbours' labels,
and the label of the particle its label refers to (the particle whose initial index equals the
label: a pointer jump, which is what makes the paper's scheme converge in far fewer sweeps than
plain propagation). Labels only grow and are bounded by the largest index in the component, so
the sweep stops when nothing changes. Sweeps are Jacobi (read one buffer, write the other), so
the result does not depend on thread order.

Both give the largest index of each component, a function of the components alone, so they agree
exactly (test_rigid_bodies.py compares them).
"""

from __future__ import annotations

import numpy as np
import warp as wp

from .params import ICE

wp.set_module_options({"enable_backward": False})

# Sweeps between two host checks for convergence: the check is a device-to-host copy of one int.
SWEEPS_PER_CHECK = 4


@wp.kernel
def init_labels(phase: wp.array[wp.int32], label: wp.array[wp.int32]):
    i = wp.tid()
    label[i] = wp.where(phase[i] == ICE, i, -1)


@wp.func
def connects(i: int, j: int, xi: wp.vec3, x: wp.array[wp.vec3], phase: wp.array[wp.int32],
             group: wp.array[wp.int32], gi: int, radius: float) -> bool:
    """Whether ice particle i and particle j are joined: j is ice, touching, and of i's group
    (or either is new ice)."""
    if j == i or phase[j] != ICE or wp.length(x[j] - xi) >= radius:
        return False
    gj = group[j]
    return gi == gj or gi < 0 or gj < 0


@wp.kernel
def sweep_labels(grid: wp.uint64, radius: float, x: wp.array[wp.vec3], phase: wp.array[wp.int32],
                 group: wp.array[wp.int32], label_in: wp.array[wp.int32], label_out: wp.array[wp.int32],
                 changed: wp.array[wp.int32]):
    tid = wp.tid()
    i = wp.hash_grid_point_id(grid, tid)
    li = label_in[i]
    if li < 0:
        label_out[i] = li
        return
    m = wp.max(li, label_in[li])  # jump through the particle the label refers to
    xi = x[i]
    gi = group[i]
    for j in wp.hash_grid_query(grid, xi, radius):
        lj = label_in[j]
        if lj > m and connects(i, j, xi, x, phase, group, gi, radius):
            m = lj
    label_out[i] = m
    if m != li:
        changed[0] = 1


@wp.func
def find_root(parent: wp.array[wp.int32], i: int) -> int:
    """i's root, halving the path on the way (each particle passed points on to its grandparent:
    still an ancestor, so a concurrent find or link sees a valid tree). Without it a body linked
    in the grid's order grows chains as long as the body."""
    r = i
    while parent[r] != r:
        g = parent[parent[r]]
        parent[r] = g
        r = g
    return r


@wp.kernel
def link_touching(grid: wp.uint64, radius: float, x: wp.array[wp.vec3], phase: wp.array[wp.int32],
                  group: wp.array[wp.int32], parent: wp.array[wp.int32]):
    """Union of every joined pair (i < j, found from i): the smaller of the two roots is hung
    under the larger, by a compare-and-swap that fails if another thread moved it first. Then
    the find goes on from the parent the swap returned (read where the swap is, in L2, not from a
    cache line another multiprocessor may have left stale), so each retry starts from a larger
    index and the loop ends, whatever the reads see."""
    tid = wp.tid()
    i = wp.hash_grid_point_id(grid, tid)
    if phase[i] != ICE:
        return
    xi = x[i]
    gi = group[i]
    for j in wp.hash_grid_query(grid, xi, radius):
        if j > i and connects(i, j, xi, x, phase, group, gi, radius):
            ri = find_root(parent, i)
            rj = find_root(parent, j)
            while ri != rj:
                lo = wp.min(ri, rj)
                hi = wp.max(ri, rj)
                old = wp.atomic_cas(parent, lo, lo, hi)
                if old == lo:
                    rj = ri  # linked
                else:
                    # lo is no longer a root: its root is at or above old (> lo)
                    ri = find_root(parent, old)
                    rj = hi


@wp.kernel
def point_at_roots(phase: wp.array[wp.int32], parent: wp.array[wp.int32], label: wp.array[wp.int32]):
    i = wp.tid()
    if phase[i] == ICE:
        label[i] = find_root(parent, i)
    else:
        label[i] = -1


@wp.kernel
def count_roots(label: wp.array[wp.int32], count: wp.array[wp.int32]):
    i = wp.tid()
    if label[i] == i:
        wp.atomic_add(count, 0, 1)


class ConnectedComponents:
    """Reusable buffers for labelling up to `capacity` particles."""

    def __init__(self, capacity: int, device):
        self.device = device
        self.a = wp.zeros(capacity, dtype=wp.int32, device=device)
        self.b = wp.zeros(capacity, dtype=wp.int32, device=device)
        self.changed = wp.zeros(1, dtype=wp.int32, device=device)
        self.count = wp.zeros(1, dtype=wp.int32, device=device)
        self.last_sweeps = 0
        self.method = "union_find"  # or "sweeps", the paper's (see the module's docstring)

    def label(self, grid: wp.HashGrid, x: wp.array, phase: wp.array, group: wp.array, n: int, radius: float,
              max_sweeps: int = 100_000) -> wp.array:
        """Labels (device array, first n valid): -1 for non-ice, else the component's max index.
        `grid` must have been built over x[:n] with a cell size >= radius. Touching particles
        connect when their `group` (the body they were in) is equal or either is -1 (new ice)."""
        dev = self.device
        wp.launch(init_labels, dim=n, inputs=[phase, self.a], device=dev)  # (union-find: ice its own root)
        if self.method == "union_find":
            wp.launch(link_touching, dim=n, inputs=[grid.id, radius, x, phase, group, self.a], device=dev)
            wp.launch(point_at_roots, dim=n, inputs=[phase, self.a, self.b], device=dev)
            self.last_sweeps = 0
            return self.b
        src, dst = self.a, self.b
        sweeps = 0
        while sweeps < max_sweeps:
            self.changed.zero_()
            for _ in range(SWEEPS_PER_CHECK):
                wp.launch(sweep_labels, dim=n, inputs=[grid.id, radius, x, phase, group, src, dst, self.changed],
                          device=dev)
                src, dst = dst, src
                sweeps += 1
            if int(self.changed.numpy()[0]) == 0:
                break
        self.last_sweeps = sweeps
        return src

    def count_components(self, label: wp.array, n: int) -> int:
        self.count.zero_()
        wp.launch(count_roots, dim=n, inputs=[label, self.count], device=self.device)
        return int(self.count.numpy()[0])


def connected_components(positions: np.ndarray, radius: float, device=None) -> np.ndarray:
    """Stand-alone labelling: points closer than `radius` are connected. Returns one label per point,
    0..k-1 in order of first appearance."""
    device = wp.get_device(device)
    pts = np.ascontiguousarray(positions, dtype=np.float32).reshape(-1, 3)
    n = len(pts)
    if n == 0:
        return np.zeros(0, dtype=np.int32)
    x = wp.array(pts, dtype=wp.vec3, device=device)
    phase = wp.zeros(n, dtype=wp.int32, device=device)  # all ICE (0), all in one group
    grid = wp.HashGrid(128, 128, 128, device=device)
    grid.build(x, float(radius))
    cc = ConnectedComponents(n, device)
    lab = cc.label(grid, x, phase, phase, n, float(radius)).numpy()[:n]
    _, first, inv = np.unique(lab, return_index=True, return_inverse=True)
    order = np.argsort(np.argsort(first))
    return order[inv].astype(np.int32)

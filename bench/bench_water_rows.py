"""How dfsph's Jacobi iteration should walk the water's table of neighbours on a GPU: a micro-benchmark.

The solver's water passes gave each listed particle a block of 32 lanes (one warp,
neighbour_lanes), which share its row and add their sums with a tile_sum; the blocks (16 a
multiprocessor) stride over the list. That was built for the grid walk (27 cells a particle);
since 2026-12-25 dfsph's iterations (dfsph.stiffness, dfsph.apply_stiffness) take a thread a
particle over deep water instead, as this measured. With the row and its pair terms kept (water_neighbours), a row is ~35
slots: this times, on one synthetic block of water at rest spacing, one iteration (the stiffness
pass, then the application) done these ways:

    lanes           a warp a particle (the solver's below THREADS_FROM), rows row-major (ids[q, s])
    lanes_slot      the same over a slot-major table (ids[s, q])
    thread_row      a thread a particle over its row, row-major
    thread_slot     a thread a particle, the table slot-major (a warp's 32 particles read slot s in
                    one transaction), blocks of --block threads, one a particle
    thread_slot_32  the same in one-warp blocks striding over the list (the solver's from THREADS_FROM)
    while_slot      thread_slot_32 with its row walked by a while loop of a stride known at run time
    unrolled_slot   thread_slot_32 with 4 slots an iteration (guarded)
    groupL          L lanes a particle (2, 4, 8: GPU only), their sums by a segmented scan or a
                    reshaped tile

Each variant's sums are checked against the others (the same floats up to summation order), then
its iterations are captured in a graph and replayed. Not a test; GPU only in earnest (the CPU runs
it for a check of the sums).

    python3 bench/bench_water_rows.py --device cuda:0 --n 1500,6000,36000 [--shuffle] [--variants lanes,thread_slot_32]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import warp as wp

wp.set_module_options({"enable_backward": False})

LANES = 32


@wp.func
def rate(t: wp.vec4, vi: wp.vec3, vj: wp.vec3) -> float:
    return t[3] * wp.dot(vi - vj, wp.vec3(t[0], t[1], t[2]))


@wp.func
def push(t: wp.vec4, ki: float, kj: float, dt: float) -> wp.vec3:
    return dt * t[3] * (ki + kj) * wp.vec3(t[0], t[1], t[2])


@wp.func
def cell(q: int, s: int, slot_major: int, terms: wp.array2d[wp.vec4], ids: wp.array2d[wp.int32]):
    if slot_major != 0:
        return terms[s, q], ids[s, q]
    return terms[q, s], ids[q, s]


@wp.kernel
def lanes_stiffness(v: wp.array[wp.vec3], terms: wp.array2d[wp.vec4], ids: wp.array2d[wp.int32],
                    count: wp.array[wp.int32], order: wp.array[wp.int32], n: int, blocks: int, slot_major: int,
                    dt: float, k: wp.array[float], err: wp.array[float]):
    b, lane = wp.tid()
    e = float(0.0)
    q = b
    while q < n:
        i = order[q]
        vi = v[i]
        r = float(0.0)
        s = lane
        while s < count[q]:
            t, j = cell(q, s, slot_major, terms, ids)
            r += rate(t, vi, v[j])
            s += wp.block_dim()
        tot = wp.tile_sum(wp.tile(r))[0]
        if lane == 0:
            k[i] = wp.max(tot, 0.0) * dt
            e += wp.abs(tot)
        q += blocks
    if lane == 0:
        wp.atomic_add(err, b % 32, e)


@wp.kernel
def lanes_apply(k: wp.array[float], terms: wp.array2d[wp.vec4], ids: wp.array2d[wp.int32], count: wp.array[wp.int32],
                order: wp.array[wp.int32], n: int, blocks: int, slot_major: int, dt: float, v: wp.array[wp.vec3]):
    b, lane = wp.tid()
    q = b
    while q < n:
        i = order[q]
        ki = k[i]
        dv = wp.vec3(0.0)
        s = lane
        while s < count[q]:
            t, j = cell(q, s, slot_major, terms, ids)
            dv -= push(t, ki, k[j], dt)
            s += wp.block_dim()
        tot = wp.tile_sum(wp.tile(dv, preserve_type=True))[0]
        if lane == 0:
            v[i] = v[i] + tot
        q += blocks


@wp.kernel
def thread_stiffness(v: wp.array[wp.vec3], terms: wp.array2d[wp.vec4], ids: wp.array2d[wp.int32],
                     count: wp.array[wp.int32], order: wp.array[wp.int32], n: int, blocks: int, slot_major: int,
                     dt: float, k: wp.array[float], err: wp.array[float]):
    b, lane = wp.tid()
    q = b * wp.block_dim() + lane
    e = float(0.0)
    while q < n:
        i = order[q]
        vi = v[i]
        r = float(0.0)
        for s in range(count[q]):
            t, j = cell(q, s, slot_major, terms, ids)
            r += rate(t, vi, v[j])
        k[i] = wp.max(r, 0.0) * dt
        e += wp.abs(r)
        q += blocks * wp.block_dim()
    tot = wp.tile_sum(wp.tile(e))[0]
    if lane == 0:
        wp.atomic_add(err, b % 32, tot)


@wp.kernel
def thread_apply(k: wp.array[float], terms: wp.array2d[wp.vec4], ids: wp.array2d[wp.int32], count: wp.array[wp.int32],
                 order: wp.array[wp.int32], n: int, blocks: int, slot_major: int, dt: float, v: wp.array[wp.vec3]):
    b, lane = wp.tid()
    q = b * wp.block_dim() + lane
    while q < n:
        i = order[q]
        ki = k[i]
        dv = wp.vec3(0.0)
        for s in range(count[q]):
            t, j = cell(q, s, slot_major, terms, ids)
            dv -= push(t, ki, k[j], dt)
        v[i] = v[i] + dv
        q += blocks * wp.block_dim()


@wp.kernel
def while_stiffness(v: wp.array[wp.vec3], terms: wp.array2d[wp.vec4], ids: wp.array2d[wp.int32],
                    count: wp.array[wp.int32], order: wp.array[wp.int32], n: int, blocks: int, s0: int, s_step: int,
                    dt: float, k: wp.array[float], err: wp.array[float]):
    """thread_stiffness, slot-major, its row walked by a while loop of a stride known only at run
    time (what a kernel that takes a warp or a thread a particle, as one code, walks)."""
    b, lane = wp.tid()
    q = b * wp.block_dim() + lane
    e = float(0.0)
    while q < n:
        i = order[q]
        vi = v[i]
        r = float(0.0)
        s = s0
        while s < count[q]:
            r += rate(terms[s, q], vi, v[ids[s, q]])
            s += s_step
        k[i] = wp.max(r, 0.0) * dt
        e += wp.abs(r)
        q += blocks * wp.block_dim()
    tot = wp.tile_sum(wp.tile(e))[0]
    if lane == 0:
        wp.atomic_add(err, b % 32, tot)


@wp.kernel
def while_apply(k: wp.array[float], terms: wp.array2d[wp.vec4], ids: wp.array2d[wp.int32], count: wp.array[wp.int32],
                order: wp.array[wp.int32], n: int, blocks: int, s0: int, s_step: int, dt: float, v: wp.array[wp.vec3]):
    b, lane = wp.tid()
    q = b * wp.block_dim() + lane
    while q < n:
        i = order[q]
        ki = k[i]
        dv = wp.vec3(0.0)
        s = s0
        while s < count[q]:
            dv -= push(terms[s, q], ki, k[ids[s, q]], dt)
            s += s_step
        v[i] = v[i] + dv
        q += blocks * wp.block_dim()


@wp.kernel
def unrolled_stiffness(v: wp.array[wp.vec3], terms: wp.array2d[wp.vec4], ids: wp.array2d[wp.int32],
                       count: wp.array[wp.int32], order: wp.array[wp.int32], n: int, blocks: int,
                       dt: float, k: wp.array[float], err: wp.array[float]):
    """thread_stiffness, slot-major, four slots an iteration (their loads independent, in flight together)."""
    b, lane = wp.tid()
    q = b * wp.block_dim() + lane
    e = float(0.0)
    while q < n:
        i = order[q]
        vi = v[i]
        m = count[q]
        r0 = float(0.0)
        r1 = float(0.0)
        r2 = float(0.0)
        r3 = float(0.0)
        for s in range(0, m, 4):
            r0 += rate(terms[s, q], vi, v[ids[s, q]])
            if s + 1 < m:
                r1 += rate(terms[s + 1, q], vi, v[ids[s + 1, q]])
            if s + 2 < m:
                r2 += rate(terms[s + 2, q], vi, v[ids[s + 2, q]])
            if s + 3 < m:
                r3 += rate(terms[s + 3, q], vi, v[ids[s + 3, q]])
        r = (r0 + r1) + (r2 + r3)
        k[i] = wp.max(r, 0.0) * dt
        e += wp.abs(r)
        q += blocks * wp.block_dim()
    tot = wp.tile_sum(wp.tile(e))[0]
    if lane == 0:
        wp.atomic_add(err, b % 32, tot)


@wp.kernel
def unrolled_apply(k: wp.array[float], terms: wp.array2d[wp.vec4], ids: wp.array2d[wp.int32],
                   count: wp.array[wp.int32], order: wp.array[wp.int32], n: int, blocks: int, dt: float,
                   v: wp.array[wp.vec3]):
    b, lane = wp.tid()
    q = b * wp.block_dim() + lane
    while q < n:
        i = order[q]
        ki = k[i]
        m = count[q]
        d0 = wp.vec3(0.0)
        d1 = wp.vec3(0.0)
        for s in range(0, m, 2):
            d0 -= push(terms[s, q], ki, k[ids[s, q]], dt)
            if s + 1 < m:
                d1 -= push(terms[s + 1, q], ki, k[ids[s + 1, q]], dt)
        v[i] = v[i] + (d0 + d1)
        q += blocks * wp.block_dim()


def group_kernels(lanes_per: int):
    """A stiffness pass and an application where lanes_per lanes share a particle (32 / lanes_per
    particles a warp at a time), their sums added by a segmented scan over the block's tile
    (what a code that also runs on the CPU's one-lane blocks can use; tile_reshape's shapes are
    fixed at compile time)."""
    per = LANES // lanes_per

    @wp.kernel(module="unique")
    def g_stiffness(v: wp.array[wp.vec3], terms: wp.array2d[wp.vec4], ids: wp.array2d[wp.int32],
                    count: wp.array[wp.int32], order: wp.array[wp.int32], n: int, blocks: int, dt: float,
                    k: wp.array[float], err: wp.array[float]):
        b, lane = wp.tid()
        g = lane // lanes_per
        l_ = lane - g * lanes_per
        e = float(0.0)
        base = b * per
        while base < n:
            q = base + g
            r = float(0.0)
            i = int(-1)
            if q < n:
                i = order[q]
                vi = v[i]
                for s in range(l_, count[q], lanes_per):
                    r += rate(terms[s, q], vi, v[ids[s, q]])
            sc = wp.tile_scan_inclusive(wp.tile(r))
            last = g * lanes_per + lanes_per - 1
            tot = sc[last]
            if g > 0:
                tot = tot - sc[g * lanes_per - 1]
            if l_ == 0 and q < n:
                k[i] = wp.max(tot, 0.0) * dt
                e += wp.abs(tot)
            base += blocks * per
        t = wp.tile_sum(wp.tile(e))[0]
        if lane == 0:
            wp.atomic_add(err, b % 32, t)

    @wp.kernel(module="unique")
    def g_apply(k: wp.array[float], terms: wp.array2d[wp.vec4], ids: wp.array2d[wp.int32],
                count: wp.array[wp.int32], order: wp.array[wp.int32], n: int, blocks: int, dt: float,
                v: wp.array[wp.vec3]):
        b, lane = wp.tid()
        g = lane // lanes_per
        l_ = lane - g * lanes_per
        base = b * per
        while base < n:
            q = base + g
            dv = wp.vec3(0.0)
            i = int(-1)
            if q < n:
                i = order[q]
                ki = k[i]
                for s in range(l_, count[q], lanes_per):
                    dv -= push(terms[s, q], ki, k[ids[s, q]], dt)
            t = wp.tile_reshape(wp.tile(dv, preserve_type=True), shape=(per, lanes_per))
            sums = wp.tile_sum(t, axis=1)
            if l_ == 0 and q < n:
                v[i] = v[i] + sums[g]
            base += blocks * per

    return g_stiffness, g_apply


def water_block(n: int, seed: int = 0):
    """Positions on a jittered lattice of spacing 1 (about n of them), neighbours within 2 (a
    row of up to 56 slots, as the solver's at r_e = 2 d), and each pair's grad W-like term."""
    side = int(round(n ** (1.0 / 3.0)))
    g = np.stack(np.meshgrid(*[np.arange(side)] * 3, indexing="ij"), -1).reshape(-1, 3).astype(np.float32)
    rng = np.random.default_rng(seed)
    x = g + rng.uniform(-0.05, 0.05, g.shape).astype(np.float32)
    slots = 56
    ids = np.zeros((len(x), slots), np.int32)
    count = np.zeros(len(x), np.int32)
    terms = np.zeros((len(x), slots, 4), np.float32)
    cells = {}
    for i, c in enumerate(np.floor(x / 2.0).astype(int)):
        cells.setdefault(tuple(c), []).append(i)
    for i, xi in enumerate(x):
        c = np.floor(xi / 2.0).astype(int)
        cand = [j for dx in (-1, 0, 1) for dy in (-1, 0, 1) for dz in (-1, 0, 1)
                for j in cells.get((c[0] + dx, c[1] + dy, c[2] + dz), ())]
        cand = np.array(cand)
        d = xi - x[cand]
        r2 = (d * d).sum(1)
        keep = (r2 < 4.0) & (cand != i)
        j, d, r = cand[keep][:slots], d[keep][:slots], np.sqrt(r2[keep][:slots])
        count[i] = len(j)
        ids[i, :len(j)] = j
        terms[i, :len(j), :3] = -d * ((1.0 - r / 2.0) ** 2 / np.maximum(r, 1e-6))[:, None]
        terms[i, :len(j), 3] = 1.0
    v = rng.normal(0.0, 1e-2, x.shape).astype(np.float32)
    return v, ids, count, terms


def one_size(n_about: int, a, dev) -> dict:
    """Every variant on a block of about n_about particles."""
    v0, ids, count, terms = water_block(n_about)
    n = len(v0)
    order = np.arange(n, dtype=np.int32)
    if a.shuffle:
        order = np.random.default_rng(1).permutation(n).astype(np.int32)
    # row q belongs to particle order[q]
    ids, count, terms = ids[order], count[order], terms[order]
    d_rows = (wp.array(ids, dtype=wp.int32, device=dev), wp.array(terms, dtype=wp.vec4, device=dev))
    d_slots = (wp.array(np.ascontiguousarray(ids.T), dtype=wp.int32, device=dev),
               wp.array(np.ascontiguousarray(terms.transpose(1, 0, 2)), dtype=wp.vec4, device=dev))
    d_count = wp.array(count, dtype=wp.int32, device=dev)
    d_order = wp.array(order, dtype=wp.int32, device=dev)
    dt = 1e-3
    blocks_lanes = max(1, dev.sm_count * 16) if dev.is_cuda else 1
    blocks_thread = (n + a.block - 1) // a.block if dev.is_cuda else n
    bd = a.block if dev.is_cuda else 1

    groups = {}  # (groupL: L lanes a particle, GPU only)

    def variant(name, v, k, err):
        if name.startswith("lanes"):
            sm = int(name == "lanes_slot")
            ids_, terms_ = d_slots if sm else d_rows
            wp.launch_tiled(lanes_stiffness, dim=[blocks_lanes], block_dim=LANES, device=dev,
                            inputs=[v, terms_, ids_, d_count, d_order, n, blocks_lanes, sm, dt, k, err])
            wp.launch_tiled(lanes_apply, dim=[blocks_lanes], block_dim=LANES, device=dev,
                            inputs=[k, terms_, ids_, d_count, d_order, n, blocks_lanes, sm, dt, v])
        elif name.startswith("group"):
            if name not in groups:
                groups[name] = group_kernels(int(name[5:]))
            gs, ga = groups[name]
            wp.launch_tiled(gs, dim=[blocks_lanes], block_dim=LANES, device=dev,
                            inputs=[v, d_slots[1], d_slots[0], d_count, d_order, n, blocks_lanes, dt, k, err])
            wp.launch_tiled(ga, dim=[blocks_lanes], block_dim=LANES, device=dev,
                            inputs=[k, d_slots[1], d_slots[0], d_count, d_order, n, blocks_lanes, dt, v])
        elif name == "while_slot":
            b_, bd_ = blocks_lanes, (LANES if dev.is_cuda else 1)
            wp.launch_tiled(while_stiffness, dim=[b_], block_dim=bd_, device=dev,
                            inputs=[v, d_slots[1], d_slots[0], d_count, d_order, n, b_, 0, 1, dt, k, err])
            wp.launch_tiled(while_apply, dim=[b_], block_dim=bd_, device=dev,
                            inputs=[k, d_slots[1], d_slots[0], d_count, d_order, n, b_, 0, 1, dt, v])
        elif name == "unrolled_slot":
            b_, bd_ = blocks_lanes, (LANES if dev.is_cuda else 1)
            wp.launch_tiled(unrolled_stiffness, dim=[b_], block_dim=bd_, device=dev,
                            inputs=[v, d_slots[1], d_slots[0], d_count, d_order, n, b_, dt, k, err])
            wp.launch_tiled(unrolled_apply, dim=[b_], block_dim=bd_, device=dev,
                            inputs=[k, d_slots[1], d_slots[0], d_count, d_order, n, b_, dt, v])
        else:
            sm = int(name.startswith("thread_slot"))
            ids_, terms_ = d_slots if sm else d_rows
            # thread_slot_32: one-warp blocks, as many as the lanes' (SMs x 16), striding over the list
            b_, bd_ = blocks_thread, bd
            if name == "thread_slot_32":
                b_, bd_ = blocks_lanes, (LANES if dev.is_cuda else 1)
            wp.launch_tiled(thread_stiffness, dim=[b_], block_dim=bd_, device=dev,
                            inputs=[v, terms_, ids_, d_count, d_order, n, b_, sm, dt, k, err])
            wp.launch_tiled(thread_apply, dim=[b_], block_dim=bd_, device=dev,
                            inputs=[k, terms_, ids_, d_count, d_order, n, b_, sm, dt, v])

    out = {"device": dev.name, "n": n, "mean_neighbours": float(count.mean()), "shuffle": a.shuffle,
           "block": a.block, "variants": {}}
    ref = None
    for name in a.variants.split(","):
        v = wp.array(v0, dtype=wp.vec3, device=dev)
        k = wp.zeros(n, dtype=float, device=dev)
        err = wp.zeros(32, dtype=float, device=dev)
        for _ in range(3):
            variant(name, v, k, err)
        got = v.numpy()
        if ref is None:
            ref = got
        dev_ = float(np.abs(got - ref).max() / max(np.abs(ref).max(), 1e-30))
        row = {"max_rel_diff_vs_lanes": dev_}
        if dev.is_cuda:
            with wp.ScopedCapture(device=dev) as cap:
                for _ in range(a.iterations):
                    variant(name, v, k, err)
            wp.capture_launch(cap.graph)
            wp.synchronize_device(dev)
            times = []
            for _ in range(a.replays):
                t0 = time.perf_counter()
                wp.capture_launch(cap.graph)
                wp.synchronize_device(dev)
                times.append((time.perf_counter() - t0) / a.iterations * 1e6)
            row["us_per_iteration_median"] = float(np.median(times))
        out["variants"][name] = row
        print(n, name, row, flush=True)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--n", default="36000", help="water particles (about; a cube of them), comma-separated sizes")
    ap.add_argument("--iterations", type=int, default=50, help="iterations a captured graph holds")
    ap.add_argument("--replays", type=int, default=5)
    ap.add_argument("--block", type=int, default=128, help="threads a block of the thread variants")
    ap.add_argument("--shuffle", action="store_true", help="the list in random order (as atomics may list it)")
    ap.add_argument("--variants", default="lanes,lanes_slot,thread_row,thread_slot,thread_slot_32,while_slot,unrolled_slot",
                    help="which to time (the first is the reference of the sums)")
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    wp.init()
    dev = wp.get_device(a.device)
    results = [one_size(int(n), a, dev) for n in a.n.split(",")]
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"device": dev.name, "sizes": results}, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""What a step's relabelling costs, and where (issue 12: large_melt's nearest lever to real time).

    python bench/profile_relabel.py --device cuda:0 [--scene large_melt] [--run-in 45] [--steps 10] [--fast]

Runs the scene (its paper-scale preset, --fast's options by default), then times, over --steps steps:
the whole step as the node steps it; then counts the relabellings of as many steps; then times the
relabelling's parts, each with a device synchronisation (the grid build, the connected components,
RigidBodies.relabel's device work and host reads, and within it each launch, copy and new array,
each timed alone, and the sort, the run-length encoding, the scan and the host's decisions; the
interior list). (A step with the relabelling
skipped is no measure of its cost: melted particles stay in the body and the steps after differ.)
Not a test.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import warp as wp

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--device", default="cuda:0")
    ap.add_argument("--scene", default="large_melt")
    ap.add_argument("--run-in", type=int, default=45)
    ap.add_argument("--steps", type=int, default=10)
    ap.add_argument("--no-fast", action="store_true")
    ap.add_argument("--set", action="append", default=[])
    a = ap.parse_args()
    from ice_melt_sim.scene.fast import fast_overrides
    from ice_melt_sim.scene.paper_scale import paper_overrides
    from ice_melt_sim.solver import Simulation

    ov = [*paper_overrides(a.scene), *([] if a.no_fast else fast_overrides()), *a.set]
    sim = Simulation(a.scene, overrides=ov, device=a.device)
    for _ in range(a.run_in):
        sim.step()
    dev = sim.device

    def timed_steps(k):
        out = []
        for _ in range(k):
            wp.synchronize_device(dev)
            t0 = time.perf_counter()
            sim.step()
            wp.synchronize_device(dev)
            out.append((time.perf_counter() - t0) * 1e3)
        return out

    with_relabel = timed_steps(a.steps)
    relabels = []
    label = sim._label_bodies

    def counting(*args, **kw):
        relabels.append(1)
        return label(*args, **kw)
    sim._label_bodies = counting
    timed_steps(a.steps)
    n_relabels = len(relabels)
    sim._label_bodies = label

    # the parts, synchronised (only inside the relabelling: the substeps' graphs must not sync)
    parts: dict[str, list[float]] = {}

    def add(key, t0):
        wp.synchronize_device(dev)
        parts.setdefault(key, []).append((time.perf_counter() - t0) * 1e3)
        return time.perf_counter()

    def wrapped(fn, key):
        def w(*args, **kw):
            wp.synchronize_device(dev)
            t0 = time.perf_counter()
            r = fn(*args, **kw)
            add(key, t0)
            return r
        return w

    rigid = sim.solver.rigid
    originals = {k: getattr(wp.utils, k) for k in ("radix_sort_pairs", "runlength_encode", "array_scan")}
    import ice_melt_sim.solver.rigid_bodies as rb_mod

    class TimedWarp:
        """rigid_bodies' `wp`, with each launch, copy, fill and new array inside RigidBodies.relabel
        timed by a synchronisation after it (each launch under its kernel's name)."""

        def __getattr__(self, name):
            f = getattr(wp, name)
            if name in ("launch", "launch_tiled"):
                def timed_launch(kernel, *args, **kw):
                    wp.synchronize_device(dev)
                    t0 = time.perf_counter()
                    f(kernel, *args, **kw)
                    add("    launch " + kernel.key, t0)
                return timed_launch
            if name in ("array", "clone", "copy", "zeros"):
                return wrapped(f, "    wp." + name)
            return f
    real_wp = rb_mod.wp

    def label_timed(first=False, in_place=False):
        st = sim.state
        if st.n == 0:
            return 0
        for k, f in originals.items():
            setattr(wp.utils, k, wrapped(f, "  of which " + k))
        decide = rigid._decide
        rigid._decide = wrapped(decide, "  of which _decide (host)")
        wp.synchronize_device(dev)
        t0 = t_all = time.perf_counter()
        sim.solver.build_grid(st.x, st.n)
        t0 = add("grid build", t0)
        group = sim.model.body_group if first else rigid.slot
        labels = sim.cc.label(sim.solver.grid, st.x, st.phase, group, st.n, sim.model.params.r_contact)
        t0 = add("connected components", t0)
        rb_mod.wp = TimedWarp()
        try:
            if in_place and not first:  # (Simulation._label_bodies' two ways; the in-place one's outcome is read after)
                rigid.relabel_in_place(st, labels)
                sim._pending_labels = labels
            else:
                rigid.relabel(st, labels, first)
        finally:
            rb_mod.wp = real_wp
        t0 = add("RigidBodies.relabel_in_place" if in_place else "RigidBodies.relabel", t0)
        sim.solver.update_interior(st)
        add("interior list", t0)
        add("relabelling, whole", t_all)
        for k, f in originals.items():
            setattr(wp.utils, k, f)
        rigid._decide = decide
        return rigid.count
    sim._label_bodies = label_timed
    for _ in range(a.steps):
        sim.step()
    print(f"relabellings in place: {sim.relabels_in_place}, of which not held (then the full one): "
          f"{sim.relabels_in_place_missed}")
    s = sim.last_stats
    print(f"{a.scene} on {wp.get_device(dev).name}: ice {s.n_ice}, water {s.n_water}, rigid {s.n_rigid}, "
          f"bodies {s.n_bodies}, substeps {sim.substeps}")
    print(f"step median {statistics.median(with_relabel):.2f} ms ({n_relabels} of the next {a.steps} steps relabelled)")
    for k, v in parts.items():
        print(f"  {k:32s} median {statistics.median(v):7.3f} ms over {len(v)} calls")


if __name__ == "__main__":
    main()

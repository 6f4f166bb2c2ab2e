"""Where a step's wall time goes on the host (issue 12): each part of Simulation.step timed as the
node steps it, with no synchronisation added, beside the GPU time of the kernels each part launches.

    python bench/profile_step_host.py --device cuda:0 [--scenes icicle,heater_behind_object] [--run-in 45] [--steps 10]

A step launches its once-a-step passes from Python, replays the substeps' graphs, then reads the
device twice (whether a phase changed; the statistics), so the host waits there for the GPU. A part
whose host time is far above its kernels' GPU time, after such a wait, is time the GPU stands
idle: launch cost a captured graph would take away. Parts: plan (the adaptive CFL's speeds, one
read), radiation, exposed area, the substeps (graph launches: the host runs ahead of the GPU), the
changed-phase read (the wait for the substeps; none where the relabelling is a captured graph),
the relabelling, the statistics (a read). Medians
over --steps steps, per part: host ms; then one more step with CUDA activity timing, the GPU ms of
what each part launched. Not a test.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import warp as wp

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

RUN_IN = {"statue_in_hot_water": 20, "pour_into_glass": 30}


def instrument(sim, times: dict):
    """Wrap the step's parts so each call's host time is added to times[part] (no syncs)."""
    def wrap(obj, name, part):
        fn = getattr(obj, name)

        def w(*a, **k):
            t0 = time.perf_counter()
            r = fn(*a, **k)
            times.setdefault(part, []).append((time.perf_counter() - t0) * 1e3)
            return r
        setattr(obj, name, w)
    wrap(sim, "_plan_adaptive", "plan")
    wrap(sim.radiation, "step", "radiation")
    wrap(sim.solver, "update_exposed_area", "exposed_area")
    wrap(sim, "_substeps", "substeps")
    # (the relabelling: Simulation._relabel, a captured graph's replay where it exists; before it,
    # the launched _label_bodies)
    wrap(sim, "_relabel" if hasattr(sim, "_relabel") else "_label_bodies", "relabel")
    wrap(sim, "_stats", "stats")
    n_changed = sim.solver.n_changed

    class Counted:  # the changed-phase read: a sync, the wait for the substeps
        def __getattr__(self, k):
            return getattr(n_changed, k)

        def numpy(self):
            t0 = time.perf_counter()
            r = n_changed.numpy()
            times.setdefault("changed_read", []).append((time.perf_counter() - t0) * 1e3)
            return r

        def zero_(self):
            return n_changed.zero_()
    sim.solver.n_changed = Counted()


def gpu_by_part(sim) -> dict:
    """One more step with CUDA activity timing, each part under its own window (a sync before it):
    the GPU ms of the kernels, copies, fills and graphs it launched, and how many."""
    parts = ("_plan_adaptive", "_substeps", "_relabel" if hasattr(sim, "_relabel") else "_label_bodies", "_stats")
    saved = {name: getattr(sim, name) for name in parts}
    out = {}
    for name, fn in saved.items():
        def timed(*a, _fn=fn, _name=name, **k):
            wp.synchronize_device(sim.device)
            wp.timing_begin(cuda_filter=wp.TIMING_KERNEL | wp.TIMING_KERNEL_BUILTIN | wp.TIMING_MEMCPY
                            | wp.TIMING_MEMSET | wp.TIMING_GRAPH)
            r = _fn(*a, **k)
            res = wp.timing_end()
            out[_name] = (round(sum(x.elapsed for x in res), 3), len(res))
            return r
        setattr(sim, name, timed)
    sim.step()
    for name, fn in saved.items():
        setattr(sim, name, fn)
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--device", default="cuda:0")
    ap.add_argument("--scenes", default="icicle,heater_behind_object,large_melt,ice_spike")
    ap.add_argument("--run-in", type=int, default=45)
    ap.add_argument("--steps", type=int, default=10)
    ap.add_argument("--set", action="append", default=[])
    ap.add_argument("--json")
    a = ap.parse_args()
    from ice_melt_sim.scene.fast import fast_overrides
    from ice_melt_sim.scene.paper_scale import paper_overrides
    from ice_melt_sim.solver import Simulation

    rows = []
    for scene in a.scenes.split(","):
        sim = Simulation(scene, overrides=[*paper_overrides(scene), *fast_overrides(), *a.set], device=a.device)
        for _ in range(RUN_IN.get(scene, a.run_in)):
            sim.step()
        wp.synchronize_device(sim.device)
        times: dict = {}
        instrument(sim, times)
        walls = []
        for _ in range(a.steps):
            t0 = time.perf_counter()
            sim.step()
            walls.append((time.perf_counter() - t0) * 1e3)
        gpu = gpu_by_part(sim)
        host = {k: round(statistics.median(v), 3) for k, v in times.items()}
        row = {"scene": scene, "substeps": sim.substeps, "step_ms": round(statistics.median(walls), 3),
               "host_ms": host, "calls": {k: len(v) for k, v in times.items()}, "gpu_ms_one_step": gpu}
        rows.append(row)
        print(json.dumps(row), flush=True)
    if a.json:
        Path(a.json).write_text(json.dumps({"device": wp.get_device(a.device).name, "rows": rows}, indent=1))


if __name__ == "__main__":
    main()

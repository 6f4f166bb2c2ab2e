"""The paper's six scenes at the paper's scale (scene/paper_scale.py; issue 12's benchmark, not a test).

    python bench/bench_paper.py --device cuda:0 [--steps 5] [--scenes icicle,...] [--json OUT.json]

For each scene: particles by phase, substeps per step, ms per whole step (Simulation.step as the
node steps it: emitters, radiation, the substeps as one captured graph, relabelling, statistics),
x real time at its 1/60 s steps, the split of a step (radiation / substeps: heat, fluid, contacts,
... / relabel / stats) from one more step with a device synchronisation after each phase, the
paper's time per step (GeForce GTX 470) and Warp's example_sph per substep at the same particle
count, in the same process. Steps are timed after a short run-in (graph capture, the first
melting), the median of --steps; beside it their mean, the steps a relabelling or a new substep
count made launched or captured included (what a node stepping the scene sees over a run).
"""

from __future__ import annotations

import argparse
import json
import re
import statistics
import sys
import time
from pathlib import Path

import warp as wp

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def timed(obj, name: str, into: dict, key: str, device):
    """Wrap obj.name so that each call adds its synchronised wall time [ms] to into[key]."""
    fn = getattr(obj, name)

    def wrapper(*a, **k):
        wp.synchronize_device(device)
        t0 = time.perf_counter()
        out = fn(*a, **k)
        wp.synchronize_device(device)
        into[key] = into.get(key, 0.0) + (time.perf_counter() - t0) * 1e3
        return out
    setattr(obj, name, wrapper)


def bench_scene(name: str, device: str, steps: int, run_in: int, extra=(), heat_direct: bool = False,
                all_contacts: bool = False, separate_tension: bool = False, all_force_sums: bool = False,
                graph: str = "substep", switches: dict | None = None) -> dict:
    from ice_melt_sim.scene.paper_scale import PAPER_SCALE, paper_overrides
    from ice_melt_sim.solver import Simulation

    paper = PAPER_SCALE[name]
    sim = Simulation(name, overrides=[*paper_overrides(name), *extra], device=device, graph=graph)
    sim.solver.use_heat_pairs = not heat_direct
    sim.solver.skip_interior_contacts = not all_contacts
    sim.solver.fuse_interfacial_tension = not separate_tension
    sim.solver.rigid.skip_zero_forces = not all_force_sums
    for k, v in (switches or {}).items():
        # (sim.NAME: a switch of the Simulation's, relabel_in_place; else the Solver's)
        target, name = (sim, k[4:]) if k.startswith("sim.") else (sim.solver, k)
        if not hasattr(target, name):
            raise SystemExit(f"--switch {k}: the {type(target).__name__} has no such switch")
        setattr(target, name, v)
    for _ in range(run_in):
        sim.step()
    wp.synchronize_device(sim.device)
    t = []
    replayed = []
    captured = []
    listings0 = int(sim.solver.touching.listings.numpy()[0])
    for _ in range(steps):
        n_captures = sim.graph_captures
        t0 = time.perf_counter()
        sim.step()
        wp.synchronize_device(sim.device)
        t.append((time.perf_counter() - t0) * 1e3)
        replayed.append(sim.replayed)
        captured.append(sim.graph_captures > n_captures)
    ms = statistics.median(t)
    # the median is a replayed step's cost; the mean is what a node stepping the scene sees, the
    # steps launched kernel by kernel or captured (after a relabelling that changes what a graph
    # bakes in, a new substep count) included
    mean = statistics.fmean(t)
    s = sim.last_stats
    # a step whose particles changed since the last (an emission) is not replayed: its substeps are
    # launched one by one from Python (Simulation._substeps), and the host may set the pace
    row = {"scene": name, "figure": paper.figure, "overrides": [*paper.overrides, *extra], "ice": s.n_ice,
           "water": s.n_water, "rigid": s.n_rigid, "substeps": sim.substeps, "heat_cycles": getattr(sim, "heat_cycles", 1),
           "heat_every": getattr(sim, "heat_every", 1),
           "limits_s": {k: float(v) for k, v in sim.model.substep_limits_s.items()},
           # (what bounded the last timed step's plan: the adaptive plan drops or adds limits)
           "plan_limits_s": {k: float(v) for k, v in getattr(sim, "plan_limits_s", {}).items()},
           "ms_per_step": ms, "x_real_time": sim.scene.time_step_s * 1e3 / ms, "mean_ms_per_step": mean,
           "x_real_time_mean": sim.scene.time_step_s * 1e3 / mean, "paper_ms_per_step": paper.paper_ms_per_step,
           "paper_particles": paper.particles, "graph_replayed": all(replayed),
           "step_ms": [round(x, 3) for x in t], "steps_replayed": replayed, "steps_captured": captured,
           # the kept contact candidates' listings a timed step (contact.ContactLists; 0 where not kept)
           "contact_listings_per_step": (int(sim.solver.touching.listings.numpy()[0]) - listings0) / max(steps, 1),
           # the step's own captured graphs (the plan's speeds, the relabelling; SettledGraph) over the whole run,
           # and what the simulation warned of (a graph that failed and fell back to launching)
           "settled_graphs": {g: {"captures": sg.captures, "replays": sg.replays, "disabled": sg.disabled}
                              for g, sg in (("speeds", getattr(sim, "_speeds_graph", None)),
                                            ("relabel", getattr(sim, "_relabel_graph", None))) if sg is not None},
           "warnings": [str(w) for w in getattr(sim, "warnings", [])]}
    # the split: one more step, graph off, every phase synchronised
    split: dict = {}
    sim.graph = False
    sim.solver.profile = True
    sim.solver.timings_ms = {}
    timed(sim.radiation, "step", split, "radiation", sim.device)
    timed(sim, "_label_bodies", split, "relabel", sim.device)
    timed(sim, "_stats", split, "stats", sim.device)
    timed(sim.emitters, "emit", split, "emitters", sim.device)
    sim.step()
    for phase, times in sim.solver.timings_ms.items():
        split[phase] = split.get(phase, 0.0) + sum(times)
    row["split_ms"] = split
    if wp.get_device(sim.device).is_cuda:
        row.update(kernel_times(sim))
    return row


def kernel_times(sim) -> dict:
    """One more step, graph off and no synchronisation: each kernel's, copy's and fill's own GPU
    time (CUDA activity timing), summed by name. Their total against the timed (replayed) step says
    how much of a step is work and how much launch gaps; the names say which passes do the work."""
    sim.graph = False
    sim.solver.profile = False
    wp.timing_begin(cuda_filter=wp.TIMING_KERNEL | wp.TIMING_KERNEL_BUILTIN | wp.TIMING_MEMCPY | wp.TIMING_MEMSET)
    sim.step()
    results = wp.timing_end()
    by: dict = {}
    for r in results:
        # (builtin kernels: the hash grid's own, its radix sort's)
        name = re.sub(r"_[0-9a-f]{6,}$", "", r.name.removeprefix("forward kernel ").removeprefix("builtin kernel ").split(" ")[0])
        ms, count = by.get(name, (0.0, 0))
        by[name] = (ms + r.elapsed, count + 1)
    top = sorted(by.items(), key=lambda kv: -kv[1][0])
    return {"gpu_busy_ms": sum(ms for ms, _ in by.values()), "launches": sum(c for _, c in by.values()),
            "kernels_ms": {k: [round(ms, 3), c] for k, (ms, c) in top[:24]}, "grid_build_ms": grid_build_ms(sim)}


def grid_build_ms(sim, builds: int = 20, replays: int = 5) -> float:
    """One rebuild of the substeps' hash grid over the step's positions (what each substep begins
    with), timed as a captured graph of `builds` rebuilds replayed: median ms a rebuild."""
    s, solver = sim.state, sim.solver
    with wp.ScopedCapture(device=sim.device) as cap:
        for _ in range(builds):
            solver.build_grid(s.x, s.n_sim)
    wp.capture_launch(cap.graph)
    t = []
    for _ in range(replays):
        wp.synchronize_device(sim.device)
        t0 = time.perf_counter()
        wp.capture_launch(cap.graph)
        wp.synchronize_device(sim.device)
        t.append((time.perf_counter() - t0) * 1e3 / builds)
    return round(statistics.median(t), 4)


def main(argv=None) -> int:
    from ice_melt_sim.scene.paper_scale import PAPER_SCALE
    from ice_melt_sim.solver.warp_init import init_warp

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--device", default="cuda:0")
    ap.add_argument("--steps", type=int, default=5)
    ap.add_argument("--run-in", type=int, default=3)
    ap.add_argument("--scenes", default=",".join(PAPER_SCALE))
    ap.add_argument("--no-example-sph", action="store_true")
    ap.add_argument("--json", default=None)
    ap.add_argument("--heat-direct", action="store_true", help="heat's sub-cycles query the grid each cycle "
                    "(the code before heat's pair list), for a before/after in one run")
    ap.add_argument("--all-contacts", action="store_true", help="the contact passes compute every body particle "
                    "(the code before the interior skip), for a before/after in one run")
    ap.add_argument("--separate-tension", action="store_true", help="Eq. 4 in a pass of its own after the fluid "
                    "forces (the code before the fusion), for a before/after in one run")
    ap.add_argument("--all-force-sums", action="store_true", help="every body particle adds its force to its "
                    "body's sums, zeros included (the code before that skip), for a before/after in one run")
    ap.add_argument("--graph", choices=("substep", "step"), default="substep", help="the substeps replayed from "
                    "a substep's graphs (the default) or a whole step's (the code before 2026-12-24's twenty-seventh "
                    "session), for a before/after in one run")
    ap.add_argument("--switch", action="append", default=[], help="a Solver switch for a before/after in one run, "
                    "NAME=0 or NAME=1 (e.g. keep_contact_lists=0: the contact candidates queried every substep), "
                    "or the Simulation's, sim.NAME (sim.relabel_in_place=0: the full relabelling every time)")
    ap.add_argument("--set", action="append", default=[], help="a scene override for every scene (KEY=VALUE), "
                    "after the paper-scale ones: e.g. solver.pressure_model=dfsph")
    ap.add_argument("--fast", action="store_true", help="the fast option set (scene/fast.py, the CLI's --fast) "
                    "before the --set overrides")
    a = ap.parse_args(argv)
    if a.fast:
        from ice_melt_sim.scene.fast import fast_overrides

        a.set = fast_overrides() + a.set
    init_warp()
    from bench_solver import time_warp_example_sph

    switches = {k: bool(int(v)) for k, v in (x.split("=", 1) for x in a.switch)}
    rows = []
    for name in [x for x in a.scenes.split(",") if x]:
        r = bench_scene(name, a.device, a.steps, a.run_in, a.set, a.heat_direct, a.all_contacts, a.separate_tension,
                        a.all_force_sums, a.graph, switches)
        r.update(heat_direct=a.heat_direct, all_contacts=a.all_contacts, separate_tension=a.separate_tension,
                 all_force_sums=a.all_force_sums, graph=a.graph, switches=switches)
        if not a.no_example_sph:
            r["example_sph"] = time_warp_example_sph(a.device, r["ice"] + r["water"] + r["rigid"], 40)
        rows.append(r)
        print(json.dumps(r), file=sys.stderr, flush=True)
    print("| scene (paper figure) | ice / water / rigid | substeps (x heat cycles [every k substeps]) | ms/step | x real time | "
          "split of a step [ms] | paper, GTX 470 [ms] | ours per substep [ms] | example_sph per substep [ms] (N) |")
    print("|---|---|---|---|---|---|---|---|---|")
    tag = " ".join([*a.set, *(["heat direct"] if a.heat_direct else []), *(["all contacts"] if a.all_contacts else []),
                    *(["separate tension"] if a.separate_tension else []),
                    *(["all force sums"] if a.all_force_sums else []),
                    *(["a step's graph"] if a.graph == "step" else []), *a.switch])
    for r in rows:
        split = ", ".join(f"{k} {v:.1f}" for k, v in sorted(r["split_ms"].items(), key=lambda kv: -kv[1]) if v >= 0.05)
        e = r.get("example_sph", {})
        print(f"| {r['scene']} (Fig. {r['figure']}){' ' + tag if tag else ''} | {r['ice']:,} / {r['water']:,} / {r['rigid']:,} | "
              f"{r['substeps']} (x{r.get('heat_cycles', 1)}"
              f"{' every ' + str(r['heat_every']) if r.get('heat_every', 1) > 1 else ''}) | "
              f"{r['ms_per_step']:.1f}{'' if r.get('graph_replayed', True) else ' (launched, no graph)'} "
              f"(mean {r['mean_ms_per_step']:.1f}) | {r['x_real_time']:.3f} (mean {r['x_real_time_mean']:.3f}) | "
              f"{split} | {r['paper_ms_per_step']} | "
              f"{r['ms_per_step'] / r['substeps']:.2f} | {e.get('substep_ms', float('nan')):.2f} ({e.get('particles', 0):,}) |")
    for r in rows:
        if "kernels_ms" in r:
            top = ", ".join(f"{k} {ms:.2f} (x{c})" for k, (ms, c) in r["kernels_ms"].items())
            print(f"{r['scene']}: GPU busy {r['gpu_busy_ms']:.1f} ms in {r['launches']} launches, unsynchronised and "
                  f"not replayed (a timed step: {r['ms_per_step']:.1f} ms); a grid rebuild {r['grid_build_ms']:.3f} ms "
                  f"(replayed); by kernel: {top}")
    if a.json:
        Path(a.json).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Solver switches against each other on the same run (a benchmark, not a test).

    python bench/bench_ab.py --device cuda:0 [--switch heat_rows] [--scenes ice_spike,...] [--run-in 20]

Where bench_paper.py's before/after pairs run two trees one after the other, the two runs of a
scene drift apart (rounding on a GPU, a plan that differs early on), and a scene whose cost
follows its state (water reaching the floor, a drip) then compares two different states. Here one
simulation of each paper scene (at the paper's scale, --fast's options) is stepped with the
switch's settings in turn, a few replayed steps each, the graphs captured again at each change, the
order reversed every other round: both settings see the same state, to within the steps between them. Prints each setting's
median ms per step and, from one unsynchronised step each, the largest kernels.

Switches (each a solver attribute the graphs bake in):
- heat_rows: heat's pair list keeps the rows where nothing moved (heat.HeatPairs.keep_unchanged_rows),
  with its builds searching every row unstamped while everything moves (heat.HeatPairs.skip_stamps,
  the default since 2026-12-24's twenty-seventh session) and stamping always, against every row
  searched again each build.
- heat_row_width: heat's pair list with rows of heat.pair_slots (24 at r_c = 1.4 d) against rows
  of 16 (the width before 2026-12-24; a row that overflows queries the grid every cycle).
- heat_search: the rows heat's pair list searches, always by one thread a row (the build before
  2026-12-24's twenty-sixth session), always by the lanes of a block (heat.search_rows_by_lanes),
  and by the lanes where there are at most 4 or 8 a block (heat.HeatPairs.lane_rows).
- contact_search: count_contacts (stiffness_scaling: body) by one thread a listed particle always,
  by the lanes of a block always, and by the lanes where there are at most 4 or 8 a block (8: the default,
  contact.ContactLists.lane_rows).
- graph_granularity: the substeps replayed from a substep's graphs, one launch a substep (the
  default since 2026-12-24's twenty-seventh session), against one graph a step (its replays, not
  its captures: bench_paper.py's mean shows those).
- lane_blocks: the water's listed passes over 16 (neighbour_lanes.BLOCKS_PER_SM), 32 and 64 blocks
  of one warp a multiprocessor (16 one-warp blocks are a quarter of an H100 SM's 64 warps: the
  grid walks of a block are dependent reads, and more warps in flight may hide them).
- density_blocks: the same for dfsph's density pass alone (its 27 cells a particle).
- density_threads: dfsph's density pass a thread a particle from 8,192 or from 49,152 (the
  default) listed water particles on.
- water_threads: the fluid forces a thread a particle over deep water's slot-major table from
  8,192 or 49,152 listed water particles on, or by the lanes always.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import warp as wp

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def _heat_rows(sim, keep: bool, skip_stamps: bool = True) -> None:
    pairs = sim.solver.heat_pairs
    pairs.keep_unchanged_rows = keep
    pairs.skip_stamps = skip_stamps
    pairs.book[5:6].fill_(0)  # (heat.MOSTLY_MOVED: measured again under this setting)


def _heat_row_width(sim, row: int | None) -> None:
    """The solver's pair list swapped for one whose rows hold `row` pairs (None: the solver's own,
    heat.pair_slots), each kept for the run; the one swapped in searches every row at its next
    build (its rows are of an older state)."""
    from ice_melt_sim.solver import heat

    lists = sim.__dict__.setdefault("_ab_heat_pairs", {None: sim.solver._heat_pairs})
    if row not in lists:
        lists[row] = heat.HeatPairs(sim.model, row=row)
    lists[row].invalidate()
    sim.solver._heat_pairs = lists[row]


def _heat_search(sim, per_block: int | None) -> None:
    """Rows searched by lanes where at most per_block a block (None: always; 0: never)."""
    pairs = sim.solver.heat_pairs
    pairs.lane_rows = sim.model.capacity if per_block is None else per_block * pairs.blocks - (per_block == 0)


def _contact_search(sim, per_block: int | None) -> None:
    """count_contacts by lanes where at most per_block rows a block (None: always; 0: never)."""
    lists = sim.solver.touching
    lists.lane_rows = lists.ids.shape[0] if per_block is None else per_block * lists.blocks - (per_block == 0)


def _graph_granularity(sim, granularity: str) -> None:
    """The substeps replayed from a substep's graphs (the default) or from a whole step's."""
    sim.graph_granularity = granularity


def _lane_blocks(sim, per_sm: int) -> None:
    """The water's listed passes (sph.WaterLists) launched over per_sm blocks of LANES threads per
    multiprocessor (neighbour_lanes.BLOCKS_PER_SM: 16), each block striding over the list."""
    from ice_melt_sim.solver.neighbour_lanes import block_count

    lists = sim.solver.water_lists
    lists.blocks = lists.density_blocks = block_count(sim.model.capacity, sim.device, per_sm)


def _density_blocks(sim, per_sm: int) -> None:
    """dfsph's density pass alone (sph.WaterLists.density_blocks) over per_sm one-warp blocks a
    multiprocessor."""
    from ice_melt_sim.solver.neighbour_lanes import block_count

    sim.solver.water_lists.density_blocks = block_count(sim.model.capacity, sim.device, per_sm)


def _density_threads(sim, threads_from: int) -> None:
    """dfsph's density pass a thread a particle from threads_from listed water on, over a
    slot-major table (dfsph.PressureSolver.density_threads_from)."""
    sim.solver.dfsph.density_threads_from = threads_from


def _water_threads(sim, threads_from: int) -> None:
    """The fluid forces (sph.fluid_forces) a thread a particle from threads_from listed water on,
    over a slot-major table (sph.WaterLists.forces_threads_from)."""
    sim.solver.water_lists.forces_threads_from = threads_from


SWITCHES = {"heat_rows": (("rows kept", lambda sim: _heat_rows(sim, True)),
                          ("rows kept, always stamped", lambda sim: _heat_rows(sim, True, False)),
                          ("rows searched", lambda sim: _heat_rows(sim, False))),
            "heat_row_width": (("rows of pair_slots", lambda sim: _heat_row_width(sim, None)),
                               ("rows of 16", lambda sim: _heat_row_width(sim, 16))),
            "heat_search": (("a thread a row", lambda sim: _heat_search(sim, 0)),
                            ("lanes always", lambda sim: _heat_search(sim, None)),
                            *((f"lanes to {k} a block", lambda sim, k=k: _heat_search(sim, k)) for k in (4, 8))),
            "contact_search": (("a thread a row", lambda sim: _contact_search(sim, 0)),
                               ("lanes always", lambda sim: _contact_search(sim, None)),
                               ("lanes to 4 a block", lambda sim: _contact_search(sim, 4)),
                               ("lanes to 8 a block", lambda sim: _contact_search(sim, 8))),
            "graph_granularity": (("substep graphs", lambda sim: _graph_granularity(sim, "substep")),
                                  ("a step's graph", lambda sim: _graph_granularity(sim, "step"))),
            "lane_blocks": tuple((f"{k} blocks a multiprocessor", lambda sim, k=k: _lane_blocks(sim, k))
                                 for k in (16, 32, 64)),
            "density_blocks": tuple((f"{k} blocks a multiprocessor", lambda sim, k=k: _density_blocks(sim, k))
                                    for k in (16, 32, 64)),
            "density_threads": tuple((label, lambda sim, k=k: _density_threads(sim, k))
                                     for label, k in (("density pass a thread a particle from 8192", 8192),
                                                      ("from 49152", 49152))),
            "water_threads": tuple((label, lambda sim, k=k: _water_threads(sim, k))
                                   for label, k in (("fluid forces a thread a particle from 8192", 8192),
                                                    ("from 49152", 49152), ("lanes", 2**31 - 1)))}


def bench_scene(name: str, device: str, switch: str, run_in: int, reps: int, steps: int, extra) -> dict:
    from bench_paper import kernel_times
    from ice_melt_sim.scene.paper_scale import paper_overrides
    from ice_melt_sim.solver import Simulation

    sim = Simulation(name, overrides=[*paper_overrides(name), *extra], device=device)
    for _ in range(run_in):
        sim.step()
    settings = SWITCHES[switch]
    times: dict = {label: [] for label, _ in settings}
    for rep in range(reps):
        # (the order turns round every round: a scene whose cost grows as it runs, water gathering,
        # would otherwise favour the setting that comes first)
        for label, apply in (settings if rep % 2 == 0 else settings[::-1]):
            apply(sim)
            sim._graphs, sim._graph_key = {}, None  # (captured again under this setting)
            sim.step()
            for _ in range(steps):
                wp.synchronize_device(sim.device)
                t0 = time.perf_counter()
                sim.step()
                wp.synchronize_device(sim.device)
                if sim.replayed:
                    times[label].append((time.perf_counter() - t0) * 1e3)
    pairs = sim.solver.heat_pairs
    row = {"scene": name, "switch": switch, "substeps": sim.substeps,
           "heat_rows_searched_last": int(pairs.search_count.numpy()[0]) if pairs is not None else None,
           "contact_rows_last": int(sim.solver.touching.count.numpy()[0]),
           "ice": sim.last_stats.n_ice,
           "water": sim.last_stats.n_water, "rigid": sim.last_stats.n_rigid,
           "ms_per_step": {k: (statistics.median(v) if v else None) for k, v in times.items()},
           "step_ms": {k: [round(x, 3) for x in v] for k, v in times.items()}}
    if wp.get_device(sim.device).is_cuda:
        row["kernels"] = {}
        for label, apply in settings:
            apply(sim)
            row["kernels"][label] = kernel_times(sim)
            sim.graph = True
    return row


def main(argv=None) -> int:
    from ice_melt_sim.scene.fast import fast_overrides
    from ice_melt_sim.scene.paper_scale import PAPER_SCALE
    from ice_melt_sim.solver.warp_init import init_warp

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--device", default="cuda:0")
    ap.add_argument("--switch", default="heat_rows", choices=sorted(SWITCHES))
    ap.add_argument("--scenes", default=",".join(PAPER_SCALE))
    ap.add_argument("--run-in", type=int, default=20)
    ap.add_argument("--reps", type=int, default=4, help="rounds of the settings in turn (the order reversed every other)")
    ap.add_argument("--steps", type=int, default=3, help="timed steps of a setting in a round (after its capture)")
    ap.add_argument("--set", action="append", default=[], help="a scene override after --fast's (KEY=VALUE)")
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    init_warp()
    rows = []
    for name in [x for x in a.scenes.split(",") if x]:
        r = bench_scene(name, a.device, a.switch, a.run_in, a.reps, a.steps, [*fast_overrides(), *a.set])
        rows.append(r)
        print(json.dumps(r), file=sys.stderr, flush=True)
        ms = ", ".join(f"{k} {v:.2f}" if v is not None else f"{k} (none replayed)" for k, v in r["ms_per_step"].items())
        print(f"{name} ({r['substeps']} substeps; {r['ice']:,} / {r['water']:,} / {r['rigid']:,}; heat rows searched at "
              f"the last build {r['heat_rows_searched_last']}; contact rows {r['contact_rows_last']}): {ms} ms a step")
        for label, k in r.get("kernels", {}).items():
            top = ", ".join(f"{n} {t:.2f} (x{c})" for n, (t, c) in list(k["kernels_ms"].items())[:8])
            print(f"  {label}: GPU busy {k['gpu_busy_ms']:.1f} ms, {k['launches']} launches: {top}")
    if a.json:
        Path(a.json).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())

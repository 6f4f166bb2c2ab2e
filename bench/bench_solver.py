"""Solver benchmark: ms per substep split by phase, for a small and a large scene, next to Warp's own
example_sph at the same particle count.

    .venv/bin/python bench/bench_solver.py --device cuda:0 --sizes 10000,240000
    .venv/bin/python bench/bench_solver.py --device cpu --sizes 10000 --substeps 20

The scene: an ice cube melting in a tank of warm water (every process active: conduction, air,
melting, SPH, Eq. 4). Timings synchronise the device after each phase (Solver(profile=True)), after
a warm-up, and report the median over steps. example_sph runs with its smoothing length chosen so
that it has the same particle count; its substep is density + forces + integration, comparable to
our "neighbours + sph + integrate" columns (it has no heat, phase change or Eq. 4).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time

import numpy as np
import warp as wp


def bench_scene(n_target: int) -> dict:
    # tank 0.2 x 0.2 (inner), water 0.1 deep, a 0.08 ice cube in the middle: volume ~4e-3 m^3
    vol = 0.2 * 0.2 * 0.1 + 0.08**3 * 0.4
    d = (vol / n_target) ** (1 / 3)
    wall = d
    return {
        "name": "bench", "voxel_size_m": d, "time_step_s": 1.0 / 60.0, "thermal_time_scale": 100.0,
        "ambient": {"temperature_k": 293.15, "heat_transfer_coefficient_w_m2k": 10.0},
        "objects": [
            {"name": "tank", "material": "rigid", "temperature_k": 293.15,
             "shape": {"type": "open_box", "size_m": [0.2 + 2 * wall, 0.2 + 2 * wall, 0.16], "wall_thickness_m": wall},
             "pose": {"position_m": [0, 0, 0.08 - wall]}},
            {"name": "ice", "material": "ice", "temperature_k": 268.15,
             "shape": {"type": "box", "size_m": [0.08, 0.08, 0.08]}, "pose": {"position_m": [0, 0, 0.06]}},
            {"name": "water", "material": "water", "temperature_k": 303.15,
             "shape": {"type": "box", "size_m": [0.2, 0.2, 0.1]}, "pose": {"position_m": [0, 0, 0.05]}},
        ],
    }


def time_solver(device: str, n_target: int, substeps: int) -> dict:
    from ice_melt_sim.solver import Simulation
    from ice_melt_sim.solver.solver import PHASES

    sim = Simulation(bench_scene(n_target), device=device, profile=True)
    solver = sim.solver
    st = sim.state
    for _ in range(3):  # warm-up (kernel load, first grid build)
        solver.step(st, st, sim.control, sim.dt_sub, sim.heat_cycles)
    wp.synchronize_device(device)
    per_phase = {k: [] for k in PHASES}
    totals = []
    for _ in range(substeps):
        solver.timings_ms.clear()
        wp.synchronize_device(device)
        t0 = time.perf_counter()
        solver.step(st, st, sim.control, sim.dt_sub, sim.heat_cycles)
        wp.synchronize_device(device)
        totals.append((time.perf_counter() - t0) * 1e3)
        for k in PHASES:
            per_phase[k].append(sum(solver.timings_ms.get(k, ())))
    # unprofiled throughput (no synchronisation between phases): what a real step costs
    plain = Simulation(bench_scene(n_target), device=device, profile=False)
    plain.step(2)
    wp.synchronize_device(device)
    t0 = time.perf_counter()
    for _ in range(substeps):
        plain.solver.step(plain.state, plain.state, plain.control, plain.dt_sub, plain.heat_cycles)
    wp.synchronize_device(device)
    unprofiled = (time.perf_counter() - t0) * 1e3 / substeps
    # whole steps (substeps + labels + stats), launched kernel by kernel and replayed as a graph
    whole = {g: time_steps(Simulation(bench_scene(n_target), device=device, graph=g), max(5, substeps // 10))
             for g in (False, True)}
    return {
        "particles": st.n, "water": int(np.sum(sim.particles()["phase"] == 1)),
        "voxel_size_m": sim.scene.voxel_size_m, "substeps_per_step": sim.substeps,
        "phases_ms": {k: statistics.median(v) for k, v in per_phase.items()},
        "substep_ms_profiled": statistics.median(totals), "substep_ms": unprofiled,
        "step_ms": unprofiled * sim.substeps,
        "whole_step_ms_no_graph": whole[False], "whole_step_ms_graph": whole[True],
    }


def time_steps(sim, steps: int, before=None) -> float:
    """Median ms of sim.step() (after two warm-up steps: kernel load, graph capture)."""
    dev = sim.device
    for _ in range(3):
        if before is not None:
            before()
        sim.step()
    wp.synchronize_device(dev)
    t = []
    for _ in range(steps):
        if before is not None:
            before()
        t0 = time.perf_counter()
        sim.step()
        wp.synchronize_device(dev)
        t.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(t)


def time_warp_example_sph(device: str, n_target: int, substeps: int) -> dict:
    import contextlib
    import io

    from warp.examples.core import example_sph

    # example_sph: n = 32000 / smoothing_length^3 (its box of 80 x 20 x 20 units)
    sl = (32000.0 / n_target) ** (1 / 3)

    class Sized(example_sph.Example):
        @property
        def smoothing_length(self):
            return sl

        @smoothing_length.setter
        def smoothing_length(self, value):  # the example sets 0.8; keep ours
            pass

    with wp.ScopedDevice(device), contextlib.redirect_stdout(io.StringIO()):
        ex = Sized(stage_path=None)
        ratio = ex.sim_step_to_frame_ratio
        ex.step()  # warm-up: compiles/loads, builds the grid
        wp.synchronize_device(device)
        frames = max(1, substeps // ratio)
        t0 = time.perf_counter()
        for _ in range(frames):
            ex.step()
        wp.synchronize_device(device)
        dt = (time.perf_counter() - t0) * 1e3 / (frames * ratio)
    return {"particles": ex.n, "substep_ms": dt}


def time_radiation(device: str, n_particles: int, photons: list[int], steps: int) -> list[dict]:
    """Radiation alone (occupancy grid + tracing + deposit) on an ice ball the size of the paper's
    bunny (Fig. 8, 141k particles), lit by a disc heater at 0.15 m."""
    from ice_melt_sim.solver import Simulation

    d = 0.0025
    r = (3 * n_particles / (4 * np.pi)) ** (1 / 3) * d
    out = []
    for n in photons:
        sc = {"name": "bench_rad", "voxel_size_m": d, "time_step_s": 1.0 / 60.0, "fluid_enabled": False,
              "gravity_m_s2": [0, 0, 0], "domain": {"margin_m": 0.05},
              "objects": [{"name": "ball", "material": "ice", "temperature_k": 260.0,
                           "shape": {"type": "sphere", "radius_m": r}}],
              "heat_sources": [{"name": "heater", "pose": {"position_m": [0.0, 0.0, r + 0.04],
                                                            "orientation_xyzw": [1.0, 0.0, 0.0, 0.0]},
                                "radius_m": 0.05, "temperature_k": 900.0, "photons_per_step": n}]}
        sim = Simulation(sc, device=device)
        rad = sim.radiation
        rad.step(sim.state, sim.control.heat_sources, 0)  # warm-up
        wp.synchronize_device(device)
        times = []
        for k in range(steps):
            t0 = time.perf_counter()
            rad.step(sim.state, sim.control.heat_sources, k + 1)
            wp.synchronize_device(device)
            times.append((time.perf_counter() - t0) * 1e3)
        out.append({"particles": sim.state.n, "photons": n, "grid_cells": rad.ncell,
                    "ms_per_step": statistics.median(times)})
    return out


def time_bodies(device: str, n_particles: int, steps: int) -> dict:
    """Connected components + ice bodies on a pile of ice: a 'statue' (a tall block) on a pedestal
    slab, beside 7 x 7 cubes on a floor, all free; N particles of ice in all (fluid off: the solid
    phases alone)."""
    from ice_melt_sim.solver import Simulation

    d = 0.0025
    n_cube = n_particles // 2 // 49
    side = max(2, round(n_cube ** (1 / 3)))
    statue = n_particles // 2
    h = max(4, round((statue / 4) ** (1 / 3)))
    pitch = (side + 2) * d
    width = 7 * pitch
    x_statue = -(h * d) / 2 - 2 * d
    floor_x = (x_statue - h * d / 2 - 2 * d, width + 2 * d)
    objs = [{"name": "floor", "material": "rigid", "temperature_k": 273.15,
             "shape": {"type": "box", "size_m": [floor_x[1] - floor_x[0], max(width, h * d) + 4 * d, 2 * d]},
             "pose": {"position_m": [(floor_x[0] + floor_x[1]) / 2, 0, -d]}},
            {"name": "statue", "material": "ice", "temperature_k": 270.0,
             "shape": {"type": "box", "size_m": [h * d, h * d, 4 * h * d]},
             "pose": {"position_m": [x_statue, 0, 2 * h * d + d]}}]
    for i in range(7):
        for j in range(7):
            objs.append({"name": f"c{i}{j}", "material": "ice", "temperature_k": 270.0,
                         "shape": {"type": "box", "size_m": [side * d] * 3},
                         "pose": {"position_m": [(i + 0.5) * pitch, (j - 3) * pitch, side * d / 2 + d]}})
    sc = {"name": "bench_bodies", "voxel_size_m": d, "time_step_s": 1.0 / 60.0, "fluid_enabled": False,
          "ambient": {"heat_transfer_coefficient_w_m2k": 0.0}, "domain": {"margin_m": 0.05}, "objects": objs}
    sim = Simulation(sc, device=device, profile=True)
    st = sim.state
    for _ in range(3):
        sim.solver.step(st, st, sim.control, sim.dt_sub, sim.heat_cycles)
    wp.synchronize_device(device)
    label_ms, sweeps = [], []
    for _ in range(max(3, steps // 10)):
        t0 = time.perf_counter()
        sim._label_bodies()  # what a step with a phase change pays: labels, ids, body frames
        wp.synchronize_device(device)
        label_ms.append((time.perf_counter() - t0) * 1e3)
        sweeps.append(sim.cc.last_sweeps)
    sim.solver.timings_ms.clear()
    for _ in range(steps):
        sim.solver.step(st, st, sim.control, sim.dt_sub, sim.heat_cycles)
    ph = {k: sum(v) / steps for k, v in sim.solver.timings_ms.items()}
    ice = int(np.sum(sim.particles()["phase"] == 0))
    return {"particles": st.n, "ice": ice, "bodies": sim.solver.rigid.count,
            "label_and_relabel_ms": statistics.median(label_ms), "label_sweeps": int(statistics.median(sweeps)),
            "label_method": sim.cc.method,
            "contacts_ms": ph.get("contacts", 0.0), "rigid_bodies_ms": ph.get("rigid_bodies", 0.0),
            "neighbours_ms": ph.get("neighbours", 0.0)}


def time_gripper(device: str, voxel_size_m: float, steps: int) -> dict:
    """The gripper demo (gripper_lift: two finger colliders, a cube, a table, meltwater) driven by
    its plan through the close and the lift: ms per step launched kernel by kernel and replayed as
    a graph, then phases per substep (profiled)."""
    from ice_melt_sim.demos.gripper_driver import drive_headless
    from ice_melt_sim.solver import Simulation

    ov = [f"voxel_size_m={voxel_size_m}"]
    out = {}
    for graph in (False, True):
        sim = Simulation("gripper_lift", overrides=ov, device=device, graph=graph)
        ms = time_steps(sim, steps, drive_headless(sim))
        out["step_ms_graph" if graph else "step_ms"] = ms
        out.update(particles=sim.state.n, collider_particles=sim.model.n_collider_particles,
                   substeps_per_step=sim.substeps)
        out["real_time_factor_graph" if graph else "real_time_factor"] = sim.scene.time_step_s / (ms * 1e-3)
    sim = Simulation("gripper_lift", overrides=ov, device=device, profile=True)
    time_steps(sim, max(3, steps // 4), drive_headless(sim))
    sim.solver.timings_ms.clear()
    drive = drive_headless(sim)
    for _ in range(max(3, steps // 4)):
        drive()
        sim.step()
    out["phases_ms"] = {k: sum(v) / (max(3, steps // 4) * sim.substeps) for k, v in sim.solver.timings_ms.items()}
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--sizes", default="10000", help="comma-separated target particle counts")
    ap.add_argument("--substeps", type=int, default=50)
    ap.add_argument("--no-example-sph", action="store_true")
    ap.add_argument("--json", default=None, help="also write the results here")
    ap.add_argument("--radiation", default="", help="photon counts to time radiation with, e.g. 100000,1000000")
    ap.add_argument("--radiation-particles", type=int, default=140_000)
    ap.add_argument("--bodies", default="", help="ice particle counts for the bodies benchmark, e.g. 60000,1000000")
    ap.add_argument("--gripper", default="", help="voxel sizes [m] to run the gripper demo at, e.g. 0.005,0.0025")
    args = ap.parse_args(argv)
    from ice_melt_sim.solver.warp_init import init_warp

    init_warp()  # (errors only, no CUDA notice on a CPU-only machine)
    dev = wp.get_device(args.device)
    rows = []
    for n in (int(s) for s in args.sizes.split(",") if s):
        r = {"device": str(dev), "device_name": dev.name, "target": n, "ours": time_solver(args.device, n, args.substeps)}
        if not args.no_example_sph:  # at our scene's particle count (water, ice and tank)
            r["example_sph"] = time_warp_example_sph(args.device, r["ours"]["particles"], args.substeps)
        rows.append(r)
        print(json.dumps(r), file=sys.stderr, flush=True)
    from ice_melt_sim.solver.solver import PHASES

    head = ["device", "particles", "substeps/step"] + list(PHASES) + ["substep", "step", "whole step", "whole step (graph)",
                                                                      "example_sph (N)", "example_sph substep"]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for r in rows:
        o = r["ours"]
        e = r.get("example_sph", {})
        cells = [r["device_name"], str(o["particles"]), str(o["substeps_per_step"])]
        cells += [f"{o['phases_ms'][k]:.3f}" for k in PHASES]
        cells += [f"{o['substep_ms']:.3f}", f"{o['step_ms']:.1f}", f"{o['whole_step_ms_no_graph']:.1f}",
                  f"{o['whole_step_ms_graph']:.1f}", str(e.get("particles", "-")), f"{e['substep_ms']:.3f}" if e else "-"]
        print("| " + " | ".join(cells) + " |")
    print("(ms; phases are medians with a device sync after each phase; 'substep' and 'step' unprofiled; "
          "'whole step' = sim.step(): substeps + labels + stats, kernel by kernel or replayed as a graph)")
    rad_rows = []
    if args.radiation:
        rad_rows = time_radiation(args.device, args.radiation_particles,
                                  [int(x) for x in args.radiation.split(",")], max(3, args.substeps // 5))
        print()
        print("| device | particles | grid voxels | photons/step | radiation ms/step |")
        print("|---|---|---|---|---|")
        for r in rad_rows:
            print(f"| {dev.name} | {r['particles']} | {r['grid_cells']} | {r['photons']} | {r['ms_per_step']:.2f} |")
    body_rows = []
    if args.bodies:
        print()
        print("| device | particles (ice) | bodies | label sweeps | labels + ids ms | neighbours ms/substep | "
              "contacts ms/substep | rigid bodies ms/substep |")
        print("|---|---|---|---|---|---|---|---|")
        for n in (int(x) for x in args.bodies.split(",")):
            r = time_bodies(args.device, n, max(5, args.substeps // 2))
            body_rows.append(r)
            labels = r["label_sweeps"] if r["label_method"] == "sweeps" else "union-find"
            print(f"| {dev.name} | {r['particles']} ({r['ice']}) | {r['bodies']} | {labels} | "
                  f"{r['label_and_relabel_ms']:.2f} | {r['neighbours_ms']:.3f} | {r['contacts_ms']:.3f} | "
                  f"{r['rigid_bodies_ms']:.3f} |", flush=True)
    grip_rows = []
    if args.gripper:
        print()
        print("| device | voxel m | particles (collider) | substeps/step | ms/step | x real time | ms/step (graph) | "
              "x real time (graph) | contacts ms/substep | colliders ms/substep |")
        print("|---|---|---|---|---|---|---|---|---|---|")
        for v in (float(x) for x in args.gripper.split(",")):
            r = time_gripper(args.device, v, max(10, args.substeps // 2))
            r["voxel_size_m"] = v
            grip_rows.append(r)
            print(f"| {dev.name} | {v:g} | {r['particles']} ({r['collider_particles']}) | {r['substeps_per_step']} | "
                  f"{r['step_ms']:.1f} | {r['real_time_factor']:.2f} | {r['step_ms_graph']:.1f} | "
                  f"{r['real_time_factor_graph']:.2f} | {r['phases_ms'].get('contacts', 0):.3f} | "
                  f"{r['phases_ms'].get('colliders', 0):.3f} |", flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"solver": rows, "radiation": rad_rows, "bodies": body_rows, "gripper": grip_rows}, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""What the iso-surfaces cost (solver/surfaces.py), and the README's picture.

    python bench/bench_surfaces.py --device cuda:0 --out OUT      (on the GPU machine)
    python bench/bench_surfaces.py --device cpu --scene ice_cube_in_tray --picture none

1. Surfaces of a scene (default large_melt as shipped: 236k ice particles, the paper's Fig. 5
   count): the whole Simulation.surfaces() call (bounds, field, marching cubes for ice and water,
   normals, drops, copy to the host), median of --repeat after a warm-up, and the grid and triangle
   counts. The mesh is saved (OUT/surface_<scene>.npz) so that the host-side costs of publishing
   it (the MarkerArray, rerun's Mesh3D) can be timed on a machine with rclpy (--messages NPZ).
2. The picture: a paper scene at the paper's count run for --picture-s of simulated time, drawn at
   the start and the end by viz/render.py (OUT/picture_<k>.npy, RGB; made PNG where Pillow is).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def time_surfaces(scene, overrides, device, repeat, out):
    import warp as wp

    from ice_melt_sim.solver import Simulation

    sim = Simulation(scene, overrides=overrides, device=device)
    sim.step()  # (one step: a real state, and its kernels compiled)
    sim.surfaces()  # warm-up: compiles the surface kernels
    wp.synchronize_device(sim.device)
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        s = sim.surfaces()
        wp.synchronize_device(sim.device)
        times.append((time.perf_counter() - t0) * 1e3)
    g = sim.surface_builder().last_grid
    ice = s["ice"]
    row = {"scene": scene, "overrides": overrides, "device": str(sim.device), "particles": int(sim.state.n),
           "ice": int(sim.last_stats.n_ice), "water": int(sim.last_stats.n_water),
           "grid_nodes": int(np.prod(g.shape)), "grid": list(g.shape), "coarsened": g.coarsened,
           "ice_triangles": ice.n_triangles, "water_triangles": s["water"].n_triangles,
           "drops": ice.n_drops + s["water"].n_drops, "ms_median": float(np.median(times)),
           "ms_min": float(np.min(times))}
    if out:
        np.savez_compressed(Path(out) / f"surface_{scene}.npz", vertices=ice.vertices, triangles=ice.triangles,
                            normals=ice.normals)
    return row


def time_messages(npz, repeat=3):
    """Host-side cost of publishing one surface: the MarkerArray and a rerun Mesh3D."""
    from ice_melt_sim.ros import conversions as cv
    from ice_melt_sim.solver.surfaces import Mesh

    z = np.load(npz)
    mesh = Mesh("ice", z["vertices"], z["triangles"], z["normals"])
    t = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        cv.surfaces_msg({"ice": mesh}, 0.0, "world")
        t.append((time.perf_counter() - t0) * 1e3)
    import rerun as rr

    rec = rr.RecordingStream("bench_surfaces")
    rec.memory_recording()
    t2 = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        rr.log("s", rr.Mesh3D(vertex_positions=mesh.vertices, triangle_indices=mesh.triangles,
                              vertex_normals=mesh.normals), recording=rec)
        t2.append((time.perf_counter() - t0) * 1e3)
    return {"triangles": mesh.n_triangles, "marker_ms": float(np.median(t)), "rerun_mesh3d_ms": float(np.median(t2))}


def picture(scene, overrides, device, seconds, out, size=(960, 720), direction=(0.15, -1.0, 0.4)):
    from ice_melt_sim.solver import Simulation
    from ice_melt_sim.viz.render import Camera, render_scene, scene_drawables

    sim = Simulation(scene, overrides=overrides, device=device)
    _, lo, hi = scene_drawables(sim)
    cam = Camera.framing(lo, hi, direction, margin=0.95)
    shots = []
    steps = int(round(seconds / sim.scene.time_step_s))
    t0 = time.perf_counter()
    for k in (0, steps):
        while sim.state.step < k:
            sim.step()
        t1 = time.perf_counter()
        img = render_scene(sim, cam, *size, device=device)
        render_s = time.perf_counter() - t1
        np.save(Path(out) / f"picture_{len(shots)}.npy", img)
        shots.append({"time_s": sim.time_s, "render_s": render_s, "ice": int(sim.last_stats.n_ice),
                      "water": int(sim.last_stats.n_water)})
    return {"scene": scene, "overrides": overrides, "particles": int(sim.state.n), "shots": shots,
            "wall_s": time.perf_counter() - t0}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--device", default="cuda:0")
    ap.add_argument("--scene", default="large_melt")
    ap.add_argument("--set", action="append", default=[])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--picture", default="heater_behind_object", help="scene for the picture; none: no picture")
    ap.add_argument("--picture-set", action="append", default=None, help="default: voxel_size_m=0.001 (paper count)")
    ap.add_argument("--picture-s", type=float, default=6.0)
    ap.add_argument("--messages", default=None, help="time publishing this saved surface (needs rclpy, rerun)")
    ap.add_argument("--out", default=".")
    a = ap.parse_args()
    from ice_melt_sim.solver.warp_init import init_warp

    init_warp()
    result = {}
    if a.messages:
        result["messages"] = time_messages(a.messages)
    else:
        result["surfaces"] = time_surfaces(a.scene, a.set, a.device, a.repeat, a.out)
        print(json.dumps(result["surfaces"]), flush=True)
        if a.picture != "none":
            result["picture"] = picture(a.picture, a.picture_set or ["voxel_size_m=0.001"], a.device, a.picture_s, a.out)
    print(json.dumps(result, indent=1))
    (Path(a.out) / "bench_surfaces.json").write_text(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())

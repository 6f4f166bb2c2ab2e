"""Regenerate docs/: for each built-in scene, snapshots of the scene itself and its melt curve, run
small on the CPU, its page (docs/scenes/<scene>.md) and the index (docs/README.md).

    bash scripts/figures.sh [SCENE ...]     (installs docs/requirements.txt, then runs this; ~10 min on 2 cores)

Snapshots are drawn by ice_melt_sim/viz/render.py (a ray caster in Warp over the iso-surfaces of
solver/surfaces.py: ice translucent light blue, water deeper blue, rigid objects grey, heaters and
heat sources orange), with a camera chosen per scene. gripper_lift gets an animated GIF of the
grip, lift and slip, and a plot of what the fingers feel, driven by the demo plan.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
SCENES = HERE / "scenes"
SIZE = (400, 300)  # snapshot pixels

# scene -> (overrides, plotted duration [s], camera direction, what the picture should show).
# Coarse settings so every scene runs in about a minute on a CPU; the curves show the shape.
RUNS = {
    "ice_cube_in_tray": (["voxel_size_m=0.008"], 6.0, (1.0, -1.3, 0.9)),
    "icicle": (["voxel_size_m=0.006", "thermal_time_scale=2000.0", "ambient.temperature_k=300.0"], 2.0,
               (1.0, -1.6, 0.25)),
    "pour_on_ice": (["voxel_size_m=0.01"], 6.0, (1.0, -1.3, 1.0)),
    "pour_into_glass": (["voxel_size_m=0.01"], 6.0, (1.0, -1.3, 0.9)),
    "heater_behind_object": (["voxel_size_m=0.008", "heat_sources.0.photons_per_step=20000"], 4.0,
                             (-1.0, -1.2, 0.6)),
    "statue_in_hot_water": (["voxel_size_m=0.007"], 3.0, (1.0, -1.3, 0.8)),
    "ice_spike": (["voxel_size_m=0.01"], 6.0, (1.0, -1.3, 0.6)),
    "large_melt": (["voxel_size_m=0.01"], 4.0, (1.0, -1.3, 0.9)),
}
SNAPSHOTS = 4  # evenly over the plotted time, first and last included


def first_sentence(text: str) -> str:
    """The first sentence of a description: up to a full stop followed by a capital, not after an
    abbreviation (Fig., e.g., i.e., approx.)."""
    text = " ".join(text.split())
    for m in re.finditer(r"\.(\s+)(?=[A-Z`])", text):
        before = text[:m.start()]
        if re.search(r"(\bFig|\be\.g|\bi\.e|\bapprox|\bvs|\bEq)$", before):
            continue
        return before + "."
    return text


def scene_camera(sim, direction):
    """One camera for the whole run, framing the scene at the start and its emitters' nozzles
    (a splash later does not zoom the view out)."""
    from ice_melt_sim.viz.render import Camera, scene_drawables

    _, lo, hi = scene_drawables(sim)
    for e in sim.scene.emitters:
        lo, hi = np.minimum(lo, e.position_m), np.maximum(hi, e.position_m)
    return Camera.framing(lo, hi, direction, margin=0.95)


def melt_plot(plt, name, overrides, t, ice, water, bodies, path):
    from matplotlib.ticker import MaxNLocator

    fig, ax = plt.subplots(figsize=(5.4, 3.3), dpi=100)
    w0 = water[0]
    h1 = ax.plot(t, ice, label="ice [g]", color="#4aa3df")
    # water as what it gained since t = 0 (melt, and what is poured), on the ice's scale: a scene
    # in a tank of water otherwise squashes the ice curve flat
    h2 = ax.plot(t, np.asarray(water) - w0, label=f"water gained since t = 0 [g] (started at {w0:.0f} g)",
                 color="#1f3fbf")
    ax.set_xlabel("simulated time [s]")
    ax.set_ylabel("mass [g]")
    ax2 = ax.twinx()
    h3 = ax2.step(t, bodies, where="post", color="#888888", lw=1, label="ice bodies")
    ax2.set_ylabel("ice bodies")
    ax2.yaxis.set_major_locator(MaxNLocator(integer=True))
    ax2.set_ylim(0, max(max(bodies), 1) + 1)
    ax.legend(handles=h1 + h2 + h3, loc="center right", fontsize=7)
    ax.set_title(f"{name} ({', '.join(overrides)})", fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def strip(plt, images, times, path, title):
    fig, axes = plt.subplots(2, (len(images) + 1) // 2, figsize=(6.4, 5.0), dpi=100)
    for a, im, tt in zip(np.ravel(axes), images, times):
        a.imshow(im)
        a.set_axis_off()
        a.set_title(f"t = {tt:.2f} s", fontsize=8)
    fig.suptitle(title, fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def run_scene(plt, name, overrides, duration, direction):
    from ice_melt_sim.solver import Simulation
    from ice_melt_sim.viz.render import render_scene

    sim = Simulation(name, overrides=overrides, device="cpu")
    steps = int(round(duration / sim.scene.time_step_s))
    shots_at = {int(round(k * steps / (SNAPSHOTS - 1))) for k in range(SNAPSHOTS)}
    camera = scene_camera(sim, direction)
    t, ice, water, bodies, images, times = [], [], [], [], [], []
    for k in range(steps + 1):
        if k:
            sim.step()
        s = sim.last_stats
        t.append(s.time_s)
        ice.append(s.ice_mass_kg * 1e3)
        water.append(s.water_mass_kg * 1e3)
        bodies.append(s.n_bodies)
        if k in shots_at:
            images.append(render_scene(sim, camera, *SIZE))
            times.append(s.time_s)
    melt_plot(plt, name, overrides, t, ice, water, bodies, SCENES / f"{name}.png")
    strip(plt, images, times, SCENES / f"{name}_snapshots.png", f"{name} ({', '.join(overrides)})")
    print(f"{name}: {sim.state.n} particles, ice {ice[0]:.1f} -> {ice[-1]:.1f} g, water {water[0]:.1f} -> "
          f"{water[-1]:.1f} g, bodies {bodies[0]} -> {bodies[-1]}", file=sys.stderr)


def gripper(plt, duration_s: float = 4.0, every: int = 4):
    """The demo as shipped (5 mm voxels, fluid on), driven headless by the driver's plan: a GIF of
    the grip, lift and slip, and what the fingers feel."""
    from ice_melt_sim.demos.gripper_driver import drive_headless
    from ice_melt_sim.solver import Simulation
    from ice_melt_sim.viz.render import Camera, render_scene, save_gif

    sim = Simulation("gripper_lift", device="cpu")
    drive = drive_headless(sim)
    weight_n = sim.bodies()[0].mass_kg * 9.81
    cube = sim.particles()
    ice = cube["position"][cube["phase"] == 0]
    # framed on the cube and the room the lift needs above it, not on the whole table
    cam = Camera.framing(ice.min(axis=0) - 0.02, ice.max(axis=0) + np.array([0.02, 0.02, 0.06]), (0.45, -1.0, 0.35),
                         margin=0.8)
    rows, frames = [], []
    for k in range(int(round(duration_s / sim.scene.time_step_s))):
        drive()
        s = sim.step()
        left, right = sim.colliders()
        z = sim.bodies()[0].center_of_mass_m[2] if sim.bodies() else float("nan")
        rows.append((s.time_s, z * 100, 0.5 * (right.force_n[0] - left.force_n[0]),
                     -(left.force_n[2] + right.force_n[2]), left.heat_flow_w + right.heat_flow_w,
                     left.position_m[2] * 100))
        if k % every == 0:
            frames.append(render_scene(sim, cam, 320, 240))
    save_gif(frames, SCENES / "gripper_lift.gif", fps=60.0 / every / 2)  # half speed
    t, z, squeeze, carry, heat, zf = (list(c) for c in zip(*rows))
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(6, 4.4), dpi=100, sharex=True)
    a1.plot(t, z, label="cube centre of mass z [cm]", color="#4aa3df")
    a1.plot(t, zf, label="finger z [cm]", color="#999999", ls="--")
    a1.set_ylabel("[cm]")
    a1.legend(loc="upper right", fontsize=8)
    a1.set_title("gripper_lift (5 mm voxels, x15 heat): close, lift 4 cm, hold; warm fingers melt the grip", fontsize=8)
    h1 = a2.plot(t, squeeze, label="squeeze [N]", color="#cc5500")
    h2 = a2.plot(t, carry, label="weight carried by the fingers [N]", color="#1f3fbf")
    h3 = [a2.axhline(weight_n, color="#1f3fbf", lw=0.5, ls=":", label="the cube's weight at the start [N]")]
    a2.set_ylabel("[N]")
    a2b = a2.twinx()
    h4 = a2b.plot(t, heat, label="heat from the fingers [W]", color="#dd3333", lw=0.8)
    a2b.set_ylabel("[W]")
    a2.set_xlabel("simulated time [s]")
    a2.legend(handles=h1 + h2 + h3 + h4, loc="upper left", fontsize=7)
    fig.tight_layout()
    fig.savefig(SCENES / "gripper_lift.png")
    plt.close(fig)
    print(f"gripper_lift: {sim.state.n} particles, {len(frames)} GIF frames", file=sys.stderr)


def write_pages(names) -> None:
    """docs/scenes/<scene>.md for every built-in scene, and docs/README.md (the index)."""
    from ice_melt_sim.scene.loader import builtin_scenes, load_scene
    from ice_melt_sim.scene.paper_scale import PAPER_SCALE

    index = ["# Built-in scenes", "",
             "One page per scene: what it shows, how to run it, snapshots of the scene (ray-cast iso-surfaces: "
             "ice translucent light blue, water deeper blue, rigid objects grey, heaters and heat sources orange) "
             "and its melt curve, run small on the CPU by `docs/make_figures.py`.", ""]
    for name in names:
        scene, _ = load_scene(name)
        desc = " ".join(scene.description.split())
        index.append(f"- [{name}](scenes/{name}.md): {first_sentence(desc)}")
        if name == "gripper_lift":
            pics = ["![the gripper closes on the cube, lifts it, and the cube slips out as the faces it holds melt]"
                    "(gripper_lift.gif)", "", "![cube height and what the fingers feel](gripper_lift.png)"]
            small = "ice-melt-sim run gripper_lift --drive gripper --device cpu --duration 4   # as plotted below"
        else:
            overrides, duration, _ = RUNS[name]
            sets = " ".join(f"--set {o}" for o in overrides)
            small = f"ice-melt-sim run {name} --device cpu {sets} --duration {duration:g}   # small, as drawn below"
            pics = ["| snapshots | melt curve |", "|---|---|",
                    f"| ![snapshots of {name}]({name}_snapshots.png) | ![melt curve of {name}]({name}.png) |"]
        paper = PAPER_SCALE.get(name)
        runs = [f"ice-melt-sim run {name} --device cuda:0          # as shipped (GPU size)"]
        if paper is not None:
            runs.append(f"ice-melt-sim run {name} --device cuda:0 --paper-scale   # the paper's Fig. {paper.figure} counts")
        page = [f"# {name}", "", desc, "", "```bash", *runs, small,
                f"ice-melt-sim node {name} --device cuda:0          # as a ROS 2 node", "```", ""]
        if paper is not None:
            counts = ", ".join(f"{v:,} {k}" for k, v in paper.particles.items())
            sets = " ".join(f"--set {o}" for o in paper.overrides) or "(the scene as shipped)"
            page += [f"At the paper's scale (Fig. {paper.figure}: {paper.shows}; {counts} particles, "
                     f"{paper.paper_ms_per_step} ms a step on the paper's GeForce GTX 470): `--paper-scale` is "
                     f"{sets}. Measured: `bench/bench_paper.py`, `bench/RESULTS.md`.", ""]
        page += [*pics, "",
                f"Scene file: `config/scenes/{name}.yaml` (voxel size {scene.voxel_size_m:g} m, thermal time "
                f"scale x{scene.thermal_time_scale:g})."]
        (SCENES / f"{name}.md").write_text("\n".join(page) + "\n")
    (HERE / "README.md").write_text("\n".join(index) + "\n")
    assert set(names) <= set(builtin_scenes())


def main() -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ice_melt_sim.solver.warp_init import init_warp

    init_warp()  # (errors only, no CUDA notice on a CPU-only machine)
    only = set(sys.argv[1:])
    if not only or "gripper_lift" in only:
        gripper(plt)
    for name, (overrides, duration, direction) in RUNS.items():
        if not only or name in only:
            run_scene(plt, name, overrides, duration, direction)
    write_pages(sorted([*RUNS, "gripper_lift"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())

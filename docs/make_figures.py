"""Regenerate docs/scenes/<scene>.png: the melt curve of each built-in scene, run small on the CPU.

    .venv/bin/python docs/make_figures.py [SCENE ...]   (needs matplotlib; a few minutes on the CPU)

gripper_lift gets its own figure: the cube's height and what the fingers feel, driven by the demo plan.
"""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
# coarse settings so every scene runs in well under a minute on a CPU; the curves show the shape
RUNS = {
    "ice_cube_in_tray": (["voxel_size_m=0.008"], 6.0),
    "icicle": (["voxel_size_m=0.006", "thermal_time_scale=2000.0", "ambient.temperature_k=300.0"], 2.0),
    "pour_on_ice": (["voxel_size_m=0.01"], 3.0),
    "pour_into_glass": (["voxel_size_m=0.01"], 3.0),
    "heater_behind_object": (["voxel_size_m=0.008", "heat_sources.0.photons_per_step=20000"], 4.0),
    "statue_in_hot_water": (["voxel_size_m=0.01"], 3.0),
    "ice_spike": (["voxel_size_m=0.01"], 6.0),
    "large_melt": (["voxel_size_m=0.01"], 4.0),
}


def main() -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ice_melt_sim.solver.warp_init import init_warp

    init_warp()  # (errors only, no CUDA notice on a CPU-only machine)
    from ice_melt_sim.solver import Simulation

    only = set(sys.argv[1:])
    if not only or "gripper_lift" in only:
        gripper_figure(plt)
    for name, (overrides, duration) in RUNS.items():
        if only and name not in only:
            continue
        sim = Simulation(name, overrides=overrides, device="cpu")
        t, ice, water, bodies = [], [], [], []
        for _ in range(int(round(duration / sim.scene.time_step_s))):
            s = sim.step()
            t.append(s.time_s)
            ice.append(s.ice_mass_kg * 1e3)
            water.append(s.water_mass_kg * 1e3)
            bodies.append(s.n_bodies)
        fig, ax = plt.subplots(figsize=(6, 3.2), dpi=100)
        ax.plot(t, ice, label="ice [g]", color="#4aa3df")
        ax.plot(t, water, label="water [g]", color="#1f3fbf")
        ax2 = ax.twinx()
        ax2.step(t, bodies, where="post", color="#999999", lw=1, label="ice bodies")
        ax2.set_ylabel("ice bodies")
        ax.set_xlabel("simulated time [s]")
        ax.set_title(f"{name} ({', '.join(overrides)})", fontsize=8)
        ax.legend(loc="upper left", fontsize=8)
        fig.tight_layout()
        fig.savefig(HERE / "scenes" / f"{name}.png")
        plt.close(fig)
        print(f"{name}: {sim.state.n} particles, ice {ice[0]:.1f} -> {ice[-1]:.1f} g, water -> {water[-1]:.1f} g, "
              f"bodies {bodies[0]} -> {bodies[-1]}", file=sys.stderr)
    return 0


def gripper_figure(plt, duration_s: float = 4.0) -> None:
    """The demo as shipped (5 mm voxels, fluid on), driven headless by the driver's plan."""
    from ice_melt_sim.demos.gripper_driver import drive_headless
    from ice_melt_sim.solver import Simulation

    sim = Simulation("gripper_lift", device="cpu")
    drive = drive_headless(sim)
    weight_n = sim.bodies()[0].mass_kg * 9.81
    rows = []
    for _ in range(int(round(duration_s / sim.scene.time_step_s))):
        drive()
        s = sim.step()
        left, right = sim.colliders()
        z = sim.bodies()[0].center_of_mass_m[2] if sim.bodies() else float("nan")
        rows.append((s.time_s, z * 100, 0.5 * (right.force_n[0] - left.force_n[0]),
                     -(left.force_n[2] + right.force_n[2]), left.heat_flow_w + right.heat_flow_w,
                     left.position_m[2] * 100))
    t, z, squeeze, carry, heat, zf = (list(c) for c in zip(*rows))
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(6, 4.4), dpi=100, sharex=True)
    a1.plot(t, z, label="cube centre of mass z [cm]", color="#4aa3df")
    a1.plot(t, zf, label="finger z [cm]", color="#999999", ls="--")
    a1.legend(loc="upper right", fontsize=8)
    a1.set_title("gripper_lift (5 mm voxels, x15 heat): close, lift 4 cm, hold; warm fingers melt the grip", fontsize=8)
    a2.plot(t, squeeze, label="squeeze [N]", color="#cc5500")
    a2.plot(t, carry, label="weight carried by the fingers [N]", color="#1f3fbf")
    a2.axhline(weight_n, color="#1f3fbf", lw=0.5, ls=":")  # the cube's weight before it melts
    a2b = a2.twinx()
    a2b.plot(t, heat, label="heat from the fingers [W]", color="#dd3333", lw=0.8)
    a2b.set_ylabel("[W]")
    a2.set_xlabel("simulated time [s]")
    a2.legend(loc="upper left", fontsize=8)
    a2b.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(HERE / "scenes" / "gripper_lift.png")
    plt.close(fig)
    print(f"gripper_lift: {sim.state.n} particles", file=sys.stderr)


if __name__ == "__main__":
    sys.exit(main())

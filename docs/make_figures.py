"""Regenerate docs/scenes/<scene>.png: the melt curve of each built-in scene, run small on the CPU.

    .venv/bin/python docs/make_figures.py          (needs matplotlib; a few minutes on the CPU)
"""

from __future__ import annotations

import sys
from pathlib import Path

import warp as wp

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

    wp.config.log_level = 40
    wp.init()
    from ice_melt_sim.solver import Simulation

    for name, (overrides, duration) in RUNS.items():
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


if __name__ == "__main__":
    sys.exit(main())

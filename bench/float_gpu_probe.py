"""The floating-block test's readings on a device, all of them (a probe, not a test):
test_rigid_bodies.py::test_ice_block_floats_upright_near_the_density_ratio asks std < 0.02 of the
submerged fraction; on an H200 it read 0.029 (2026-12-24). Prints each reading's fraction, tilt
and the block's bottom and top.

    python bench/float_gpu_probe.py [--device cuda:0]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--device", default="cuda:0")
    a = ap.parse_args(argv)
    from scenes import floating_block, submerged_fraction

    from ice_melt_sim.solver import Simulation

    sim = Simulation(floating_block(), device=a.device)
    sim.step(55)
    for _ in range(32):
        sim.step(3)
        f, bottom, top = submerged_fraction(sim)
        qx, qy, _, _ = sim.bodies()[0].orientation_xyzw
        tilt = np.degrees(2 * np.arcsin(min(1.0, np.hypot(qx, qy))))
        com = sim.bodies()[0].center_of_mass_m
        print(f"t {sim.time_s:.2f} s: fraction {f:.4f}, tilt {tilt:.2f} deg, bottom {bottom * 100:.2f} cm, "
              f"top {top * 100:.2f} cm, com {np.round(com * 100, 2)} cm, bodies {len(sim.bodies())}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Compile (or load from Warp's kernel cache) every solver kernel once: `python -m ice_melt_sim.warmup`.

The set-up script runs it so that the first real run and the test suite do not pay the ~30 s of
cold kernel compilation on the CPU. Kernels are cached by content in Warp's kernel cache
(``~/.cache/warp/<version>``, or ``WARP_CACHE_PATH``).
"""

from __future__ import annotations

import sys
import time


def main(argv=None) -> int:
    from .solver.warp_init import init_warp

    init_warp()
    from .solver import Simulation, connected_components

    devices = (argv or sys.argv[1:]) or ["cpu"]
    scene = {
        "name": "warmup", "voxel_size_m": 0.01, "time_step_s": 0.01,
        "objects": [
            {"name": "tray", "material": "rigid", "temperature_k": 300.0, "thermal": {"mode": "fixed"},
             "shape": {"type": "open_box", "size_m": [0.06, 0.06, 0.03], "wall_thickness_m": 0.01},
             "pose": {"position_m": [0, 0, 0.015]}},
            {"name": "ice", "material": "ice", "temperature_k": 260.0,
             "shape": {"type": "sphere", "radius_m": 0.012}, "pose": {"position_m": [0, 0, 0.025]}},
        ],
        # a collider, so that its kernels and the collider branch of the contacts compile too
        "colliders": [{"name": "finger", "shape": {"type": "capsule", "radius_m": 0.01, "height_m": 0.01},
                       "pose": {"position_m": [0.05, 0, 0.02]}, "thermal": {"mode": "fixed"}}],
        "emitters": [{"name": "nozzle", "position_m": [0, 0, 0.06], "speed_m_s": 0.5,
                      "flow_rate_kg_s": 0.05, "temperature_k": 300.0}],
    }
    for dev in devices:
        t = time.perf_counter()
        sim = Simulation(scene, device=dev)
        sim.set_collider_pose("finger", (0.049, 0, 0.02))
        sim.step(2)
        connected_components([[0, 0, 0], [0.5, 0, 0]], 0.1, device=dev)
        print(f"warmup: kernels ready on {dev} in {time.perf_counter() - t:.1f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())

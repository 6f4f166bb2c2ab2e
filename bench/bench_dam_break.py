"""The dam break against Martin & Moyce (1952), issue 11 item 5 (a measurement, not a timed test).

    python bench/bench_dam_break.py --a-over-d 10,20,40 [--set solver.pressure_model=tait] [--device cuda:0]

The scene is test/scenes.py's dam_break (a column a x 2a at the end of a channel four voxels wide);
for each a/d it prints the front Z/a at the experiment's times, the error against the data and the
wall time.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

root = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(root))
sys.path.insert(0, str(root / "test"))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--a-over-d", default="10,20")
    ap.add_argument("--width-voxels", type=int, default=4)
    ap.add_argument("--time-step", type=float, default=0.002, help="[s] (fronts are interpolated between steps)")
    ap.add_argument("--side-wall-friction", type=float, default=None,
                    help="the side walls' water_friction (0: free-slip symmetry planes); unset: one open box")
    ap.add_argument("--set", action="append", default=[], help="solver.KEY=VALUE (a scene override)")
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--json")
    args = ap.parse_args(argv)
    import numpy as np

    from ice_melt_sim.solver import Simulation
    from scenes import MARTIN_MOYCE_T, MARTIN_MOYCE_Z, dam_break, dam_break_fronts

    rows = []
    for n in (int(v) for v in args.a_over_d.split(",")):
        sim = Simulation(dam_break(n, args.width_voxels, args.side_wall_friction, time_step_s=args.time_step),
                         overrides=args.set,
                         device=args.device)
        t0 = time.perf_counter()
        z = dam_break_fronts(sim)
        wall = time.perf_counter() - t0
        err = z / np.array(MARTIN_MOYCE_Z) - 1
        rows.append({"a_over_d": n, "particles": int(sim.state.n), "z_over_a": z.round(4).tolist(),
                     "error": err.round(4).tolist(), "wall_s": round(wall, 1), "set": args.set})
        print(f"a/d = {n} ({sim.state.n} particles, {wall:.0f} s, {' '.join(args.set) or 'defaults'})")
        for t, zz, m, e in zip(MARTIN_MOYCE_T, z, MARTIN_MOYCE_Z, err):
            print(f"  T = {t:.3f}  Z/a = {zz:.3f}  Martin & Moyce {m:.3f}  {100 * e:+.1f} %")
        print(f"  largest |error| {100 * np.abs(err).max():.1f} %", flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Probe (not a test) of test_sph's floating block with dfsph, Eq. 4 fused into the fluid forces
(Solver.fuse_interfacial_tension) against its own pass, on a device (cuda:0 unless given):

- one step, fused twice and separate once (launched and replayed): how far apart they end, and
  the density solves' iterations;
- two steps, the velocities after each substep: how a rounding difference between the two grows
  (the block's plunge amplifies it ~3x a substep in the second step);
- one forces pass from one state: the accelerations and the reactions, fused against separate.

    python bench/probe_fused_tension.py [cpu|cuda:0]
"""
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))
from ice_melt_sim.solver.warp_init import init_warp  # noqa: E402

init_warp()
from ice_melt_sim.solver import Simulation  # noqa: E402
from scenes import floating_block  # noqa: E402

device = sys.argv[1] if len(sys.argv) > 1 else "cuda:0"


def run(fused, graph):
    s = floating_block(solver={"pressure_model": "dfsph"})
    s["materials"] = {}
    sim = Simulation(s, device=device, graph=graph)
    sim.solver.fuse_interfacial_tension = fused
    its = []
    orig = sim.solver.dfsph.eval_density_solve

    def counted(*a, **k):
        orig(*a, **k)
        if not graph:
            its.append(sim.solver.dfsph.last_solve()[0])
    sim.solver.dfsph.eval_density_solve = counted
    sim.step(1)
    n = sim.state.n
    return sim.state.v.numpy()[:n].copy(), its


for graph in (False, True):
    a, ia = run(True, graph)
    b, ib = run(True, graph)
    c, ic = run(False, graph)
    scale = float(np.abs(a).max())
    print(f"graph {graph}: fused twice {np.abs(a - b).max() / scale:.2e}, fused vs separate {np.abs(a - c).max() / scale:.2e}; "
          f"iterations {ia} | {ib} | {ic}", flush=True)


def substeps(fused):
    s = floating_block(solver={"pressure_model": "dfsph"})
    s["materials"] = {}
    sim = Simulation(s, device=device, graph=False)
    sim.solver.fuse_interfacial_tension = fused
    vs = []
    step = sim.solver.step

    def recorded(state_in, state_out, control, dt, *a, **k):
        step(state_in, state_out, control, dt, *a, **k)
        vs.append(state_out.v.numpy()[: state_out.n].copy())
    sim.solver.step = recorded
    sim.step(2)
    return vs


a, b = substeps(True), substeps(False)
scale = max(float(np.abs(x).max()) for x in a)
print("after each substep, fused against separate, of the largest speed:",
      " ".join(f"{np.abs(x - y).max() / scale:.1e}" for x, y in zip(a, b, strict=True)), flush=True)

# the accelerations of one forces pass from one state, fused against separate
s = floating_block(solver={"pressure_model": "dfsph"})
s["materials"] = {}
sim = Simulation(s, device=device, graph=False)
sim.step(1)
from ice_melt_sim.solver import interfacial_tension, sph  # noqa: E402

sv, st, m = sim.solver, sim.state, sim.model
sv.build_grid(st.x, st.n_sim)
sv._clear_near_water(st.n_sim)
sv.dfsph.eval_density_alpha(st, sv.grid, sv.rho, sv.near_water, sv.water_lists, sv.acc)
out = {}
for fused in (True, False):
    sv.acc.zero_()
    sv.f_react.zero_()
    sph.eval_fluid_forces(m, st, sv.grid, sv.rho, sv.pressure, sv.p_implicit, sv.water_lists, sv.acc, sv.f_react,
                          with_tension=fused)
    a0 = sv.acc.numpy()[: st.n].copy()
    if not fused:
        interfacial_tension.eval_interfacial_tension(m, st, sv.grid, sv.water_lists, sv.acc, sv.f_react)
    out[fused] = (a0, sv.acc.numpy()[: st.n].copy(), sv.f_react.numpy()[: st.n].copy())
a_f, a_s = out[True][1], out[False][1]
scale = float(np.abs(a_f).max())
tension = a_s - out[False][0]
print(f"one pass: fused vs separate acc {np.abs(a_f - a_s).max() / scale:.2e} of {scale:.3g}; "
      f"the separate tension's largest {np.abs(tension).max():.3g}, "
      f"fused minus forces alone {np.abs(a_f - out[False][0]).max():.3g}; "
      f"reactions {np.abs(out[True][2] - out[False][2]).max()} of {np.abs(out[True][2]).max()}", flush=True)

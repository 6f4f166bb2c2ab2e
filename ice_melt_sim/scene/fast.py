"""The fast option set: one switch (``ice-melt-sim run SCENE --fast``, the node's ``fast``
parameter) for the non-default options with which the paper's scenes run fastest on a GPU
(bench/RESULTS.md, README: Performance at the paper's scale). It applies after ``--paper-scale``
and before any ``--set`` of the user's, which win.

What each option changes, and why none is the default (the README's items on each):

- ``solver.pressure_model=dfsph``: the incompressible solver; its substep follows the water's
  speed, not Tait's 8 m/s sound speed. With its default walls a small submerged body feels less
  than rho g V, and deep water costs many Jacobi iterations (Fig. 9).
- ``solver.adaptive_cfl=true``: each step's substeps from the fastest ice or water there is (one
  device read a step) instead of the fastest the scene may reach.
- ``solver.cfl_speed=meeting`` (since 2026-12-25): that speed is a particle's speed relative to
  what can come within reach of it within the step (solver/cfl.py), so a drop falling free past
  nothing (the icicle's, beside and below the cone) sets no one's substep; never more substeps
  than the fastest particle's speed would set. The icicle at the paper's scale: 80 -> 40
  substeps after 45 steps (its drops at up to 1.4 m/s), 23.8 -> 14.4 ms a step; after 150 steps
  89 -> 56, 34.0 -> 30.9 ms (NVIDIA H100, 2026-12-25, the rule's first version; its final one
  plans 48 there on the CPU, not timed on a GPU); the other paper scenes' fast water is within
  reach of something, and their plans are the same. A free drop's
  path is integrated with the longer substep: symplectic Euler runs ahead of free fall by
  g dt t / 2 (the icicle's drops, 0.4 ms substeps over a 0.13 s fall: 0.26 mm, half a voxel);
  every approach to something within reach is stepped as before (test_cfl.py).
- ``contact.stiffness_scaling=body`` with ``contact.sag_fraction=0.02``: contact springs per body,
  a resting body sagging 2 % of a voxel; doubles the contact limit on the substep. Its count of
  each body's contacts keeps its candidates over substeps (contact.ContactLists, without colliders;
  the same results: NVIDIA H200, 2026-12-24, large_melt after 45 steps 18.1 -> 14.9 ms a step).
- ``solver.pressure_warm_start=true`` (since 2026-12-25): dfsph's density solve starts from half
  the last substep's pressure inside the water, once a solve has taken 10 iterations or more
  (``solver.pressure_warm_start_from_iterations``: deep water), so deep water does not rebuild
  its hydrostatic pressure from nothing every substep (NVIDIA H100, 2026-12-25, warm from the
  first substep: the statue 152 -> 102 ms a step, the pour 248 -> 187; shallow water, whose
  solves take a few iterations, stays cold: warm, the heater's films ran faster and took 40
  substeps a step instead of 32, NVIDIA H200). In the 10 cm square tank it meets issue 11's rest bar as the cold start does (RMS
  0.35 % of sqrt(g H) at 1 s, at most 0.46 % after; walls 0.983 and 0.985 of rho g H^2 / 2), but
  its noise after 2 s is 0.43 % where the cold start's is 0.33 %, and with extrapolated walls
  the tall slab rolls more slowly (39 degrees at 3 s, not past 45) and the cube rocks to 14
  degrees: not the default. It stays on while a solve takes 2 iterations or more (the warm
  start lowers the count: at a quarter of 10, the 10 cm tank went warm and cold in turn and was
  noisier than either).
- ``solver.pressure_chebyshev_rho=0.9`` with ``solver.pressure_chebyshev_start_iteration=10``
  (since 2026-12-25): Chebyshev's semi-iteration over the density solve's Jacobi iterations from
  its tenth on, so only deep water's long solves are accelerated and shallow water's stay plain
  Jacobi, bit for bit. On the CPU, warm: the CI-size statue 503 -> 330 iterations a step, a tank
  30 voxels deep 208 -> 179 (RMS at most 0.29 % of sqrt(g H) after 1 s, against 0.34 %), the
  10 cm square tank unchanged (no solve there reaches 10 once warm). From the fourth iteration
  on (the option's default) the statue took 271, but the square tank's RMS rose to 0.59 % at
  1 s, past issue 11's 0.5 %; from the seventh, 301 and 0.50 %. Its step is taken in the
  stiffness pass (no launch of its own), so where it never engages it costs nothing. On an
  NVIDIA H200, 2026-12-25, rho 0 then 0.9 with the rest of these options: the statue 95.0 ->
  65.4 ms a step, the pour 181.8 -> 176.6, the heater and the icicle the same launches either
  way. Not the default: the warm start it builds on is not. A larger rho was tried (CPU,
  2026-12-25): at 0.95 the paper-scale statue's solves took 19.6 iterations against 24.0, but a
  tank 20 voxels deep was twice as noisy at rest after 1 s (0.74 % of sqrt(g H) against 0.35 %);
  at 0.98 15.9, and the statue's fastest water nearly doubled.
- ``solver.contact_limit=when_near`` with ``solver.coupling_relaxation=0.5`` (since 2026-12-25): the
  contact springs' limit bounds a step only where some free body can touch something within it
  (contact.contact_threat: its gap closing within 2.5 steps at the speeds now, plus gravity's fall
  over the step); elsewhere a free body in water is bounded by half the artificial viscosity's
  1 / rate (both ends of a water-body pair move). The water's force on a body's particles is
  relaxed by half each substep (rigid_bodies.relaxed_water_force): as given, a light body's
  velocity swings from substep to substep against the water it displaces (~1 cm/s in a 4 cm
  cube at 1 cm voxels; relaxed, 20-100 times less, afloat at the same height: test_contact_limit.py).
  The statue (Fig. 9), floating clear of its tank: 17 -> 8 substeps at its shipped 5 mm, 21 -> 12
  at the paper's 3.4 mm, its water calmer than before (p99 0.02-0.05 m/s against 0.03-0.09 at
  5 mm; CPU). But its pressure solves take twice the iterations at the longer substeps (the
  paper-scale statue 511-556 a step before, 618-654 now, over steps 15-23), so its step costs the
  same on the CPU; not timed on a GPU (none could be had), where a substep's other passes weigh
  more. The longer substeps need the relaxation (without it the statue at 6 substeps swung
  sideways to 4 cm/s). Not the default: the relaxation delays the water's force on a body by
  about a substep, which the explicit coupling does not (its momentum exchange is exact each
  substep, the relaxed one over time).
- ``solver.heat_stepping=rkl1``: heat's sub-cycles as Runge-Kutta-Legendre stages where they are
  at most half the cycles; exact books, not monotone.
- ``solver.heat_interval=contacts`` (``cfl`` until 2026-12-24): heat runs over the longest
  interval in which none of its pairs moves by more than 0.4 r_e relative to its partner, up to the
  whole step, so neither the contact springs nor a falling drop's CFL set it; exact books; the melt
  water appears once per interval, and a new contact is seen up to an interval late (NVIDIA H200,
  2026-12-24: the icicle 43.3 -> 33.6 ms a step, large_melt after 45 steps 20.5 -> 17.1, the
  heater 21.8 -> 18.6).
"""

from __future__ import annotations

FAST_OVERRIDES = (
    "solver.pressure_model=dfsph",
    "solver.adaptive_cfl=true",
    "solver.cfl_speed=meeting",
    "contact.stiffness_scaling=body",
    "contact.sag_fraction=0.02",
    "solver.heat_stepping=rkl1",
    "solver.heat_interval=contacts",
    "solver.pressure_warm_start=true",
    "solver.pressure_chebyshev_rho=0.9",
    "solver.pressure_chebyshev_start_iteration=10",
    "solver.contact_limit=when_near",
    "solver.coupling_relaxation=0.5",
)


def fast_overrides() -> list[str]:
    return list(FAST_OVERRIDES)

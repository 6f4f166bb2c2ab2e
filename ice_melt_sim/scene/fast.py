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
- ``contact.stiffness_scaling=body`` with ``contact.sag_fraction=0.02``: contact springs per body,
  a resting body sagging 2 % of a voxel; doubles the contact limit on the substep.
- ``solver.heat_stepping=rkl1``: heat's sub-cycles as Runge-Kutta-Legendre stages where they are
  at most half the cycles; exact books, not monotone.
- ``solver.heat_interval=cfl``: where contact springs set a shorter substep than the water's CFL
  limit, heat runs once per CFL step, over it; exact books, and the melt water appears once per
  interval.
"""

from __future__ import annotations

FAST_OVERRIDES = (
    "solver.pressure_model=dfsph",
    "solver.adaptive_cfl=true",
    "contact.stiffness_scaling=body",
    "contact.sag_fraction=0.02",
    "solver.heat_stepping=rkl1",
    "solver.heat_interval=cfl",
)


def fast_overrides() -> list[str]:
    return list(FAST_OVERRIDES)

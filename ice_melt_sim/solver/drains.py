"""Water leaving through the domain's open faces (``domain.open_faces``): a drain, the edge of a
table, the floor below a dripping icicle. Not in the paper, whose scenes are closed boxes.

Why: the domain box stops water at its faces (sph.stop_at_domain), so a drop that falls out of a
scene lands on an invisible floor and piles up there, and it keeps falling until it does: in the
icicle (Fig. 6) the drops fell 10 cm and their speed, 1.3-1.9 m/s, set the substep by the CFL
condition (a CPU probe at 1 mm voxels, 2026-12-24). Through an open face water leaves instead.

Each substep, after the water has moved, a water particle past an open face is taken out: its
mass and enthalpy are added to the books (State.drained: particles, kg, J; the statistics'
drained_mass_kg and energy_in_drains_j = -enthalpy, so that the energy books stay exact), and its
slot becomes what an emitter's parked slot is (emitters.py): an insulated rigid particle in no
body, on a lattice below the domain's low corner (PARK_GAP_M beyond it, PARK_SPACING support
radii apart, one point for each particle index), which no neighbour pass counts, no heat reaches
and no phase change touches. Its object id becomes DRAINED_OBJECT, by which the read-outs
(Simulation.frame, particles, surfaces) leave it out. Its own cumulative books (heat from the air,
from fixed solids, from the sources) stay, so their sums stay continuous. All on the device,
inside the substep (a captured graph replays it), one atomic add a drained particle.

Ice is held at every face, open or not (an ice body cut in two by a face would need a relabelling
within the substep).
"""

from __future__ import annotations

import numpy as np
import warp as wp

from .emitters import PARK_GAP_M, PARK_SPACING, park, park_per_row
from .params import WATER, Params, face_open

wp.set_module_options({"enable_backward": False})

DRAINED_OBJECT = -2  # Model.object_id of a drained particle (a scene object's is >= 0, none -1)
DRAINED_COUNT, DRAINED_MASS, DRAINED_ENTHALPY = 0, 1, 2  # State.drained's slots


@wp.func
def past_open_face(x: wp.vec3, p: Params) -> bool:
    """Whether x lies beyond an open face of the domain box."""
    out = False
    for k in range(3):
        if x[k] < p.domain_lo[k] and face_open(p, k, 0):
            out = True
        if x[k] > p.domain_hi[k] and face_open(p, k, 1):
            out = True
    return out


@wp.kernel
def drain_water(p: Params, corner: wp.vec3, spacing: float, per_row: int, phase: wp.array[wp.int32],
                x: wp.array[wp.vec3], v: wp.array[wp.vec3], h: wp.array[wp.float64], temp: wp.array[float],
                body: wp.array[wp.int32], f_fluid: wp.array[wp.vec3], mass: wp.array[float],
                mode: wp.array[wp.int32], obj: wp.array[wp.int32], drained: wp.array[wp.float64]):
    i = wp.tid()
    if phase[i] != WATER or not past_open_face(x[i], p):
        return
    # booked from the very values the particle held, so the books stay exact
    wp.atomic_add(drained, DRAINED_COUNT, wp.float64(1.0))
    wp.atomic_add(drained, DRAINED_MASS, wp.float64(mass[i]))
    wp.atomic_add(drained, DRAINED_ENTHALPY, h[i])
    # parked as an emitter's slot is, on a lattice going down from below the low corner, by particle
    # index: no two within another's reach, none within reach of the scene
    park(i, i, corner, -spacing, per_row, DRAINED_OBJECT, x, v, h, temp, phase, body, mode, obj, f_fluid)


class Drains:
    """The drain of a model whose domain has open faces (active False: none, nothing launched)."""

    def __init__(self, model):
        self.model = model
        self.active = bool(model.scene.domain.open_faces) and model.scene.fluid_enabled
        self.corner = np.asarray(model.domain_lo, dtype=np.float64) - PARK_GAP_M
        self.per_row = park_per_row(model.capacity)
        self.spacing = PARK_SPACING * model.params.support_radius_m

    def eval(self, state) -> None:
        """Take out the water past the open faces (after the substep has moved it)."""
        if not self.active:
            return
        m = self.model
        wp.launch(drain_water, dim=state.n_sim, device=m.device, inputs=[
            m.params, wp.vec3(*self.corner), float(self.spacing), self.per_row, state.phase, state.x, state.v,
            state.enthalpy_j, state.temperature, state.body_id, state.f_fluid, m.mass, m.thermal_mode, m.object_id,
            state.drained])


@wp.kernel
def gather(idx: wp.array[wp.int32], x: wp.array[wp.vec3], phase: wp.array[wp.int32], x_out: wp.array[wp.vec3],
           phase_out: wp.array[wp.int32]):
    k = wp.tid()
    x_out[k] = x[idx[k]]
    phase_out[k] = phase[idx[k]]


def eval_gather(indices: np.ndarray, x: wp.array, phase: wp.array, device):
    """(positions, phases, count) of the particles at `indices` (host ints), new device arrays:
    the scene's particles without the drained water's slots, for a read-out built on the device
    (Simulation.surfaces)."""
    n = len(indices)
    idx = wp.array(np.asarray(indices, dtype=np.int32), dtype=wp.int32, device=device)
    x_out = wp.empty(max(n, 1), dtype=wp.vec3, device=device)
    ph_out = wp.empty(max(n, 1), dtype=wp.int32, device=device)
    if n:
        wp.launch(gather, dim=n, device=device, inputs=[idx, x, phase, x_out, ph_out])
    return x_out, ph_out, n

"""Water emitters: a nozzle disc that pours water at a mass flow rate, speed and temperature.

The schedule is computed on the host from the scene alone (layer k leaves the nozzle at
t_k = start + k * layer_mass / flow), so the host always knows how many particles are live without
reading anything back from the device. A layer is a disc of lattice points normal to the jet;
consecutive layers are one voxel apart along it at the given speed.

Parked slots. A captured graph bakes in its launches' widths, so a graph over the live particles
would be invalid after every emission (and an emitter that pours every step would never replay
one: each step launched kernel by kernel, ~25 us a launch, bench/RESULTS.md). The substeps
therefore advance State.n_sim slots: the live ones, then slots parked ahead of the emitters. A
parked slot is an insulated rigid particle in no body and no collider, on a lattice far outside
the domain (PARK_GAP_M beyond it, PARK_SPACING support radii apart): no water, ice or collider
particle is ever within its reach, so no neighbour pass counts it, no heat reaches it and it
never changes phase; per-particle passes see a rigid particle and leave it be. emit_layer writes
every field a particle has (state and model), so an emitted particle starts as it would in a
fresh slot. Slots are parked in chunks (an eighth of the emitters' room, at least a few layers),
so a graph is recaptured a few times a run rather than every step. Readouts (frames, stats,
bodies) see the live n alone.
"""

from __future__ import annotations

import numpy as np
import warp as wp

from .model import Model, State, disc_offsets
from .params import RIGID, THERMAL_CONDUCTING, THERMAL_INSULATED, WATER, Params
from .phase_change import enthalpy_of

wp.set_module_options({"enable_backward": False})


@wp.kernel
def emit_layer(p: Params, first: int, offsets: wp.array[wp.vec3], origin: wp.vec3, velocity: wp.vec3,
               t: float, m: float, x: wp.array[wp.vec3], v: wp.array[wp.vec3], h: wp.array[wp.float64],
               temp: wp.array[float], phase: wp.array[wp.int32], body: wp.array[wp.int32],
               mass: wp.array[float], mode: wp.array[wp.int32], obj: wp.array[wp.int32],
               e_air: wp.array[wp.float64], e_fixed: wp.array[wp.float64], e_src: wp.array[wp.float64],
               f_fluid: wp.array[wp.vec3], e_emitted: wp.array[wp.float64]):
    k = wp.tid()
    i = first + k
    x[i] = origin + offsets[k]
    v[i] = velocity
    hk = enthalpy_of(WATER, t, m, 0.0, p)
    h[i] = hk
    # booked from the very value stored, so the energy books stay exact
    wp.atomic_add(e_emitted, 0, hk)
    temp[i] = t
    phase[i] = WATER
    body[i] = -1
    mass[i] = m
    mode[i] = THERMAL_CONDUCTING
    obj[i] = -1
    e_air[i] = wp.float64(0.0)
    e_fixed[i] = wp.float64(0.0)
    e_src[i] = wp.float64(0.0)
    f_fluid[i] = wp.vec3(0.0)


PARK_GAP_M = 1.0  # parked slots start this far beyond the domain's upper corner [m]
PARK_SPACING = 3.0  # support radii between parked slots (none within another's reach either)


def park_per_row(count: int) -> int:
    """Points a row of a parking lattice for `count` slots holds (a cube of them, with room)."""
    return int(np.ceil(max(count, 1) ** (1.0 / 3.0))) + 1


@wp.func
def park(i: int, k: int, corner: wp.vec3, spacing: float, per_row: int, object_id: int, x: wp.array[wp.vec3],
         v: wp.array[wp.vec3], h: wp.array[wp.float64], temp: wp.array[float], phase: wp.array[wp.int32],
         body: wp.array[wp.int32], mode: wp.array[wp.int32], obj: wp.array[wp.int32], f_fluid: wp.array[wp.vec3]):
    """Slot i as a parked slot: an insulated rigid particle at rest in no body, at point k of a
    lattice from corner, spacing apart (negative: the other way). A lattice, not one point: the
    hash grid wraps far positions onto the domain's cells, and spread out they add at most a
    candidate or so to a query there (each rejected by distance). Its mass stays what it is."""
    x[i] = corner + spacing * wp.vec3(float(k % per_row), float((k / per_row) % per_row), float(k / (per_row * per_row)))
    v[i] = wp.vec3(0.0)
    h[i] = wp.float64(0.0)
    temp[i] = 0.0
    phase[i] = RIGID
    body[i] = -1
    mode[i] = THERMAL_INSULATED
    obj[i] = object_id
    f_fluid[i] = wp.vec3(0.0)


@wp.kernel
def park_slots(first: int, base: int, corner: wp.vec3, spacing: float, per_row: int, m: float, x: wp.array[wp.vec3],
               v: wp.array[wp.vec3], h: wp.array[wp.float64], temp: wp.array[float], phase: wp.array[wp.int32],
               body: wp.array[wp.int32], mass: wp.array[float], mode: wp.array[wp.int32],
               obj: wp.array[wp.int32], f_fluid: wp.array[wp.vec3]):
    i = first + wp.tid()
    # (the slot's place in one lattice over all the emitters' room: chunks do not overlap)
    park(i, i - base, corner, spacing, per_row, -1, x, v, h, temp, phase, body, mode, obj, f_fluid)
    mass[i] = m  # (not zero: no pass divides by it, but a rigid particle always has mass)


class EmitterRuntime:
    def __init__(self, model: Model):
        self.model = model
        sc = model.scene
        d = sc.voxel_size_m
        self.m = sc.materials.water.density_kg_m3 * d**3
        self.emitters = []
        for e in sc.emitters:
            offs = disc_offsets(e, sc)
            self.emitters.append({
                "spec": e,
                "offsets": wp.array(offs.astype(np.float32), dtype=wp.vec3, device=model.device),
                "count": len(offs),
                "layer_dt": len(offs) * self.m / e.flow_rate_kg_s,
                "emitted_layers": 0,
            })
        self.full_warned = False
        # slots parked at a time: an eighth of the emitters' room (a graph recaptured ~8 times a
        # run), at least 4 of the largest layer
        room = model.capacity - model.n_initial
        widest = max((em["count"] for em in self.emitters), default=0)
        self.park_chunk = max(4 * widest, (room + 7) // 8)
        self.park_per_row = park_per_row(room)

    def park(self, state: State, need: int) -> None:
        """Park slots up to at least `need` (state.n_sim grows; the new slots are inert until emitted)."""
        m = self.model
        new = min(m.capacity, max(need, state.n_sim + self.park_chunk))
        if new <= state.n_sim:
            return
        cnt = new - state.n_sim
        corner = np.asarray(m.domain_hi, dtype=np.float64) + PARK_GAP_M
        wp.launch(park_slots, dim=cnt, device=m.device, inputs=[
            state.n_sim, m.n_initial, wp.vec3(*corner), PARK_SPACING * m.params.support_radius_m, self.park_per_row,
            float(self.m),
            state.x, state.v, state.enthalpy_j, state.temperature, state.phase, state.body_id, m.mass,
            m.thermal_mode, m.object_id, state.f_fluid])
        state.n_sim = new

    def emit(self, state: State, t0: float, dt: float) -> list[str]:
        """Emit the layers due in [t0, t0 + dt). Returns warnings (capacity reached)."""
        warnings = []
        m = self.model
        for em in self.emitters:
            e = em["spec"]
            while True:
                tk = e.start_s + em["emitted_layers"] * em["layer_dt"]
                if tk >= t0 + dt or tk >= e.stop_s:
                    break
                cnt = em["count"]
                if state.n + cnt > m.capacity:
                    if not self.full_warned:
                        warnings.append(f"emitter {e.name}: particle capacity {m.capacity} reached; "
                                        "raise solver.max_particles to pour longer")
                        self.full_warned = True
                    break
                if state.n + cnt > state.n_sim:
                    self.park(state, state.n + cnt)
                # a layer due later in this step starts upstream by the distance it has not yet flown
                lag = max(tk - t0, 0.0)
                a = np.asarray(e.direction)
                origin = np.asarray(e.position_m) - a * e.speed_m_s * lag
                wp.launch(emit_layer, dim=cnt, device=m.device, inputs=[
                    m.params, state.n, em["offsets"], wp.vec3(*origin), wp.vec3(*(a * e.speed_m_s)),
                    float(e.temperature_k), float(self.m), state.x, state.v, state.enthalpy_j, state.temperature,
                    state.phase, state.body_id, m.mass, m.thermal_mode, m.object_id, state.e_air,
                    state.e_fixed, state.e_sources, state.f_fluid, state.e_emitted])
                state.n += cnt
                em["emitted_layers"] += 1
        return warnings

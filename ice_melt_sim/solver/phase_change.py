"""Melting and freezing with latent heat (paper Sec. 4, last paragraph), as an enthalpy method.

An ice particle at the melting point keeps absorbing heat as latent heat (its H goes from 0 to m L
at T = T_m); once it has absorbed all of m L it becomes water. A water particle at the freezing point
releases latent heat (H from m L down to 0 at T = T_m) and becomes ice once all is released. The two
thresholds differ, so a particle does not flicker between phases, and since the phase is a function
of the enthalpy history alone no energy is created or lost by a transition.

Labels and mass books. Between the two thresholds a particle is partly melted: its liquid fraction
is f = clamp(H / (m L), 0, 1) (stats.liquid_fraction). The label flips only at the ends (ice to
water at f = 1, water to ice at f = 0), and mechanically a particle is what its label says: a
partly melted ice particle is still ice to its rigid body (mass, contacts, a boundary to the
water), a partly frozen water particle still flows. Splitting a particle's mass between a rigid
body and the fluid would need particles of variable mass in both solvers; at one voxel per
particle the label is the resolution limit of the shape, not of the books. The books count by
fraction: ``ice_mass_kg`` = sum (1 - f) m and ``water_mass_kg`` = sum f m, so that they agree with
the energy (calorimetry, test_phase_change.py); the label masses are reported beside them.
"""

from __future__ import annotations

import warp as wp

from .params import ICE, RIGID, THERMAL_CONDUCTING, WATER, Params

wp.set_module_options({"enable_backward": False})


@wp.func
def temperature_of(phase: int, h: wp.float64, m: float, c_rigid: float, p: Params) -> float:
    """T [K] from enthalpy H [J] (reference: ice at T_m) for a particle of mass m [kg]."""
    hf = float(h)
    if phase == ICE:
        if hf < 0.0:
            return p.t_melt + hf / (m * p.c_ice)
        return p.t_melt  # absorbing latent heat
    if phase == WATER:
        lat = m * p.latent
        if hf > lat:
            return p.t_melt + (hf - lat) / (m * p.c_water)
        return p.t_melt  # releasing latent heat
    return p.t_melt + hf / (m * c_rigid)


@wp.func
def enthalpy_of(phase: int, t: float, m: float, c_rigid: float, p: Params) -> wp.float64:
    """Inverse of temperature_of for a particle not in the middle of a transition."""
    if phase == ICE:
        return wp.float64(m * p.c_ice) * wp.float64(t - p.t_melt)
    if phase == WATER:
        return wp.float64(m * p.latent) + wp.float64(m * p.c_water) * wp.float64(t - p.t_melt)
    return wp.float64(m * c_rigid) * wp.float64(t - p.t_melt)


@wp.func
def settled_phase(ph: int, h: wp.float64, m: float, p: Params) -> int:
    """The phase of a particle of enthalpy H [J] that was `ph`: ice melts once it has absorbed all of
    m L, water freezes once it has released all of it; in between it keeps its phase."""
    if ph == ICE and h >= wp.float64(m * p.latent):
        return WATER
    if ph == WATER and h <= wp.float64(0.0):
        return ICE
    return ph


@wp.func
def settle_phase(i: int, ph: int, h: wp.float64, m: float, c_rigid: float, p: Params, v: wp.array[wp.vec3],
                 n_changed: wp.array[wp.int32]):
    """(phase, temperature [K]) of particle i after its enthalpy became H: a change of phase is
    counted in n_changed, and water that freezes stops (it becomes part of the ice it touches)."""
    new_ph = settled_phase(ph, h, m, p)
    if new_ph != ph:
        if new_ph == ICE:
            v[i] = wp.vec3(0.0)
        wp.atomic_add(n_changed, 0, 1)
    return new_ph, temperature_of(new_ph, h, m, c_rigid, p)


@wp.kernel
def init_enthalpy(p: Params, phase: wp.array[wp.int32], temp: wp.array[float], mass: wp.array[float],
                  rigid_c: wp.array[float], h: wp.array[wp.float64]):
    i = wp.tid()
    h[i] = enthalpy_of(phase[i], temp[i], mass[i], rigid_c[i], p)


@wp.kernel
def change_phase(
    p: Params,
    mass: wp.array[float],
    rigid_c: wp.array[float],
    thermal_mode: wp.array[wp.int32],
    h: wp.array[wp.float64],
    # updated in place
    phase: wp.array[wp.int32],
    v: wp.array[wp.vec3],
    temp: wp.array[float],
    n_changed: wp.array[wp.int32],
):
    i = wp.tid()
    ph = phase[i]
    if ph == RIGID and thermal_mode[i] != THERMAL_CONDUCTING:
        # insulated or fixed: the temperature stays what it was set to (most of the particles
        # of a scene with a large rigid body, once per heat cycle: nothing to read or write)
        return
    new_ph, t = settle_phase(i, ph, h[i], mass[i], rigid_c[i], p, v, n_changed)
    if new_ph != ph:
        phase[i] = new_ph
    temp[i] = t


def eval_phase_change(model, state, n_changed: wp.array) -> None:
    """Melt or freeze where the enthalpy crossed a phase's bounds; temperatures from enthalpies
    (in place). n_changed: (1,) int32, incremented per particle that changed phase (relabelling is due)."""
    wp.launch(change_phase, dim=state.n_sim, device=model.device, inputs=[
        model.params, model.mass, model.rigid_c, model.thermal_mode, state.enthalpy_j],
        outputs=[state.phase, state.v, state.temperature, n_changed])

"""One substep of the method (paper Fig. 1b): neighbours, heat, phase change, SPH, Eq. 4, motion."""

from __future__ import annotations

import time
from collections import defaultdict

import warp as wp

from . import contact, heat, interfacial_tension, phase_change, sph
from .colliders import ColliderRuntime
from .model import Control, Model, State
from .rigid_bodies import RigidBodies

PHASES = ("neighbours", "heat", "phase_change", "sph", "interfacial_tension", "contacts", "rigid_bodies",
          "colliders", "integrate")


def contact_params(model: Model) -> contact.ContactParams:
    sc = model.scene
    c = contact.ContactParams()
    c.diameter = sc.voxel_size_m
    c.k = contact.contact_stiffness(sc)
    crit = contact.critical_damping(sc)
    c.eta = sc.contact.damping_ratio * crit
    c.eta_t = sc.contact.tangential_damping_ratio * crit
    c.mu = sc.contact.friction
    c.k_t = contact.TANGENTIAL_STIFFNESS_RATIO * c.k
    return c


class Solver:
    def __init__(self, model: Model, profile: bool = False):
        self.model = model
        dev = model.device
        cap = model.capacity
        # cells r_e wide, hashed into dim^3 buckets: ~8 buckets per particle up to Warp's usual 128^3
        # (clearing 2M buckets every substep dominated small CPU scenes)
        dim = int(min(128, max(16, round(2 * cap ** (1 / 3)))))
        self.grid = wp.HashGrid(dim, dim, dim, device=dev)
        self.acc = wp.zeros(cap, dtype=wp.vec3, device=dev)
        self.rho = wp.zeros(cap, dtype=float, device=dev)
        self.pressure = wp.zeros(cap, dtype=float, device=dev)
        self.n_touch = wp.zeros(cap, dtype=wp.int32, device=dev)
        self.n_changed = wp.zeros(1, dtype=wp.int32, device=dev)
        self.rigid = RigidBodies(model)
        self.contact = contact_params(model)
        self.spring = wp.zeros(cap, dtype=wp.vec3, device=dev)  # tangential contact springs (contact.py)
        self.colliders = ColliderRuntime(model, contact.critical_damping(model.scene))
        self._grid_n = -1  # particle count the grid was last built for
        # profile=True synchronises after each phase (for bench/ only: it costs throughput on a GPU)
        self.profile = profile
        self.timings_ms: dict[str, float] = defaultdict(float)

    def _tick(self, name: str, t0: float) -> float:
        if not self.profile:
            return t0
        wp.synchronize_device(self.model.device)
        t1 = time.perf_counter()
        self.timings_ms[name] += (t1 - t0) * 1e3
        return t1

    def step(self, state_in: State, state_out: State, control: Control, dt: float) -> None:
        """Advance one substep of dt seconds. state_out may be state_in (updated in place)."""
        m = self.model
        p = m.params
        p.h_air = control.heat_transfer_coefficient_w_m2k
        dev = m.device
        if state_out is not state_in:
            state_out.assign(state_in)
        s = state_out
        n = s.n
        if n == 0:
            return
        t0 = time.perf_counter() if self.profile else 0.0
        # with the fluid off and no free ice body nothing moves: the grid stays valid until
        # particles are added
        cols = self.colliders
        if cols.count:
            cols.upload(control.colliders)  # (a host check; Simulation.step uploads before the loop)
            cols.begin_substep()
        if m.scene.fluid_enabled or self.bodies_move() or cols.count or self._grid_n != n:
            self.grid.build(s.x[:n], p.h)
            self._grid_n = n
        t0 = self._tick("neighbours", t0)

        wp.launch(heat.heat_transfer, dim=n, device=dev, inputs=[
            self.grid.id, p, float(control.ambient_temperature_k), dt, s.x, s.phase, m.thermal_mode,
            m.rigid_k, s.temperature, s.h, s.e_air, s.e_fixed], outputs=[s.h, s.e_air, s.e_fixed, self.n_touch])
        t0 = self._tick("heat", t0)

        wp.launch(phase_change.change_phase, dim=n, device=dev, inputs=[
            p, m.mass, m.rigid_c, m.thermal_mode, s.h, s.phase, s.v, s.temperature],
            outputs=[s.phase, s.v, s.temperature, self.n_changed])
        t0 = self._tick("phase_change", t0)

        if m.scene.fluid_enabled:
            self._fluid(s, p, dt)
        t0 = time.perf_counter() if self.profile else 0.0
        # with colliders, contacts also run for pinned bodies: a finger pressing an icicle feels it
        if self.bodies_move() or (cols.count and self.rigid.count):
            wp.launch(contact.ice_contacts, dim=n, device=dev, inputs=[
                self.grid.id, p, self.contact, dt, s.x, s.v, s.phase, self.rigid.slot, m.face_normal,
                m.collider_of, cols.pos, cols.rot_rel, cols.mu, cols.eta, self.spring, self.rigid.f_contact,
                cols.force, cols.torque, cols.contacts])
            t0 = self._tick("contacts", t0)
            self.rigid.step(s, dt, p.gravity)
            t0 = self._tick("rigid_bodies", t0)
        if cols.count:
            if m.scene.fluid_enabled:
                cols.add_fluid_wrench(s)
            cols.move(s, dt)
            t0 = self._tick("colliders", t0)
        s.time_s += dt
        if m.scene.fluid_enabled:
            wp.launch(sph.keep_out_of_boundaries, dim=n, device=dev, inputs=[self.grid.id, p, s.phase, s.x, s.v],
                      outputs=[s.x, s.v])
            self._tick("integrate", t0)

    def bodies_move(self) -> bool:
        return self.model.bodies_can_move and self.rigid.count > 0 and not bool(self.rigid.pinned_host.all())

    def _fluid(self, s: State, p, dt: float) -> None:
        m = self.model
        dev = m.device
        n = s.n
        t0 = time.perf_counter() if self.profile else 0.0
        wp.launch(sph.density_pressure, dim=n, device=dev, inputs=[
            self.grid.id, p, s.x, s.phase, m.mass, self.rho, self.pressure])
        wp.launch(sph.fluid_forces, dim=n, device=dev, inputs=[
            self.grid.id, p, s.x, s.v, s.phase, m.mass, self.rho, self.pressure, self.acc, s.f_fluid])
        t0 = self._tick("sph", t0)

        wp.launch(interfacial_tension.interfacial_tension, dim=n, device=dev, inputs=[
            self.grid.id, p, s.x, s.phase, m.mass, self.acc, s.f_fluid])
        t0 = self._tick("interfacial_tension", t0)

        wp.launch(sph.integrate_water, dim=n, device=dev, inputs=[p, dt, s.phase, self.acc, s.x, s.v],
                  outputs=[s.x, s.v])
        self._tick("integrate", t0)

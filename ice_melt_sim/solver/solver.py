"""One substep of the method (paper Fig. 1b): neighbours, heat, phase change, SPH, Eq. 4, motion."""

from __future__ import annotations

import numpy as np
import warp as wp

from . import contact, dfsph, exposed_area, heat, interfacial_tension, phase_change, sph, wetted_contacts
from . import params as P
from .colliders import ColliderRuntime
from .drains import Drains
from .model import Control, Model, State
from .rigid_bodies import RigidBodies
from .neighbour_lanes import NEVER, THREADS_FROM

PHASES = ("neighbours", "heat", "phase_change", "sph", "interfacial_tension", "pressure", "contacts", "rigid_bodies",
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
    c.per_body = int(sc.contact.stiffness_scaling == "body")
    return c


class Solver:
    """Advances a State by substeps: ``step(state_in, state_out, control, dt)``."""

    def __init__(self, model: Model, profile: bool = False):
        self.model = model
        dev = model.device
        cap = model.capacity
        dim = P.hash_grid_dim(cap)  # (cells r_e wide)
        self.grid = wp.HashGrid(dim, dim, dim, device=dev)
        self.acc = wp.zeros(cap, dtype=wp.vec3, device=dev)  # water acceleration [m/s^2]
        # the water's reactions on boundary particles, fixed point (params.add_reaction)
        self.f_react = wp.zeros((cap, 3), dtype=wp.int64, device=dev)
        self.rho = wp.zeros(cap, dtype=float, device=dev)  # SPH density [kg/m^3]
        # tait, muller with density: continuity: rho is carried from substep to substep (0 where not
        # water), rho_sum is the summed density and rho_prev the last substep's rho (sph.density_pressure);
        # otherwise rho_sum is rho
        sv = model.scene.solver
        self.carried_density = sv.pressure_model != "dfsph" and sv.density == "continuity"
        self.rho_sum = wp.zeros(cap, dtype=float, device=dev) if self.carried_density else self.rho
        self.rho_prev = wp.zeros(cap, dtype=float, device=dev) if self.carried_density else None
        # 1 where a boundary (ice, rigid) particle is within r_e of water this substep (sph.mark_near_water)
        self.near_water = wp.zeros(cap, dtype=wp.int32, device=dev)
        # the particles the water's passes walk (neighbour_lanes), and the water's neighbours (water_neighbours)
        self.water_lists = sph.WaterLists(cap, dev, model.scene.solver.smoothing_factor)
        # the water's passes after its listing run only where it listed some (wp.capture_if on the
        # count: a conditional node in a captured graph), so a dry substep (ice melting in air) pays
        # for one listing pass, not for a dozen passes over empty lists; skip_dry_water=False
        # launches them all (tests compare the two). A conditional node costs more than those
        # passes where water is there anyway, so Simulation.step says per step whether it began
        # dry (dry_step: the last stats counted no water and no emitter pours; water melting
        # within the step is still found by the device-side count); a wet step launches all
        self.skip_dry_water = True
        self.dry_step = True
        self._water_count = self.water_lists.counts[0:1]
        self.skip_far_boundaries = True
        # Eq. 4 summed in the fluid-force pass (sph.fluid_forces) instead of a pass of its own
        self.fuse_interfacial_tension = True
        self.pressure = wp.zeros(cap, dtype=float, device=dev)  # [Pa] (weakly compressible models; 0 with dfsph)
        # [Pa] running mean of the pressure dfsph's solve applied to each water particle (zeros
        # otherwise): bounds the hydrostatic step of the boundary pressure (sph.boundary_pressure)
        self.p_implicit = wp.zeros(cap, dtype=float, device=dev)
        self.dfsph = dfsph.PressureSolver(model) if model.scene.solver.pressure_model == "dfsph" else None
        # dfsph's iterations read each pair's gradient and mass from the table (dfsph.pair_term)
        # instead of the neighbour's position, phase and mass; keep_pair_terms=False computes
        # them again each iteration (tests compare the two)
        self.water_lists.neighbours.keep_terms = self.dfsph is not None
        self.n_touch = wp.zeros(cap, dtype=wp.int32, device=dev)  # touching neighbours (exposed area)
        # heat's sub-cycles over a pair list (heat.py), allocated up front (not inside a captured
        # graph: live thermal_time_scale can start sub-cycling later); use_heat_pairs=False keeps
        # the direct kernel (tests compare the two)
        self.use_heat_pairs = True
        self._heat_pairs = heat.HeatPairs(model) if model.params.heat_op != P.HEAT_PAPER else None
        # solver.heat_stepping: rkl1: heat's cycles of a substep as Runge-Kutta-Legendre stages
        self._heat_stages = (heat.HeatStages(cap, dev) if self._heat_pairs is not None
                             and model.scene.solver.heat_stepping == "rkl1" else None)
        self.face_mask = wp.zeros(cap, dtype=wp.int32, device=dev)  # ice faces in the air (exposed_area.py)
        self.area_air = wp.zeros(cap, dtype=float, device=dev)  # ice particles' dA [m^2], surface_fit rule
        self.surface_list = exposed_area.SurfaceList(cap, dev)  # the ice in the air, for area_air
        self._area_step = -1  # the State.step area_air was computed for
        self.n_changed = wp.zeros(1, dtype=wp.int32, device=dev)  # phase changes since the step began
        # the Control's ambient inputs on the device (air temperature [K], coefficient [W/(m^2 K)]):
        # kernels read them there, so a captured graph follows their changes (set_ambient)
        self.ambient = wp.zeros(2, dtype=float, device=dev)
        self._ambient_host = None
        self.rigid = RigidBodies(model)
        self.contact = contact_params(model)
        self.spring = wp.zeros(cap, dtype=wp.vec3, device=dev)  # tangential contact springs (contact.py)
        # each body particle's six own-body face neighbours, found after each relabelling
        # (update_interior): contacts skip particles whose six are still ice (contact.find_interior);
        # skip_interior_contacts=False computes every particle (tests compare the two). These
        # switches (and skip_far_boundaries, fuse_interfacial_tension) are set before the first
        # step: a captured graph keeps what it was captured with
        self.interior_nbr = wp.full((cap, contact.INTERIOR_FACES), -1, dtype=wp.int32, device=dev)
        self._no_interior = None  # all -1: what the contact passes read with the skip off
        self._skip_interior = True
        # with stiffness_scaling: body, count_contacts lists what each particle touches and
        # ice_contacts walks that list instead of querying again (list_contacts=False: it queries;
        # tests compare the two)
        self.touching = contact.ContactLists(cap if self.contact.per_body else 1, dev)
        self.list_contacts = True
        # count_contacts' candidates kept over substeps while nothing moves past their skin
        # (contact.ContactLists: the same rows and counts; keep_contact_lists=False queries every
        # substep; tests compare the two)
        self.keep_contact_lists = True
        # the wetted contacts skip the wide query of surface particles clear of solids while the kept rows
        # stay listed (wetted_contacts.rests_on: the same numbers; skip_clear_films=False queries them all;
        # tests compare the two)
        self.skip_clear_films = True
        self._no_listing = wp.full(1, -1, dtype=wp.int32, device=dev)  # (rests_on: no kept rows)
        self.colliders = ColliderRuntime(model, contact.critical_damping(model.scene))
        self.faces = sph.faces_of(model, self.colliders.rot_rel)  # the no-penetration pass's voxel faces
        self.drains = Drains(model)  # the water past the domain's open faces, taken out each substep
        self._grid_n = -1  # particle count the grid was last built for
        # profile=True synchronises after each phase (for bench/ only: it costs throughput on a GPU);
        # timings_ms[phase] lists the phase's times [ms], one entry per substep it ran in
        self.profile = profile
        self.timings_ms: dict[str, list[float]] = {}

    @property
    def heat_pairs(self) -> heat.HeatPairs | None:
        return self._heat_pairs if self.use_heat_pairs else None

    def update_exposed_area(self, state: State, grid_built: bool = False) -> None:
        """The ice's area in the air by the surface-fit rule (exposed_area.py), once per time step
        (Simulation.step calls it before the substeps): what is exposed changes as particles melt
        or water covers them, slowly against a step, and two neighbour passes per substep would
        cost a quarter of an all-ice step. The same dA serves the flux and its booking, so the
        energy books stay exact. grid_built: the grid is already over the live particles at their
        positions now (the plan's contact threat built it this step)."""
        m = self.model
        self._area_step = state.step
        if m.params.area_rule != P.AREA_SURFACE_FIT or state.n == 0:
            return
        with self._timer("heat"):
            if not grid_built:
                self.build_grid(state.x, state.n)
            exposed_area.eval_exposed_area(m, state, self.grid, self.rigid, self.face_mask, self.area_air,
                                           self.surface_list)

    def build_grid(self, x: wp.array, n: int) -> None:
        """The hash grid over the first n positions (the substeps' kernels walk it by point: n is
        their launch width, State.n_sim, or the live count for the once-a-step passes)."""
        self.grid.build(x[:n], self.model.params.support_radius_m)
        self._grid_n = n

    def update_interior(self, state: State) -> None:
        """Find the interior particles of the bodies (contact.find_interior) after a relabelling,
        on the grid the relabelling built for these positions."""
        if state.n:
            contact.eval_interior(self.model, state, self.grid, self.rigid.slot, self.interior_nbr)

    @property
    def skip_interior_contacts(self) -> bool:
        return self._skip_interior

    @skip_interior_contacts.setter
    def skip_interior_contacts(self, skip: bool) -> None:
        # (allocated here, not in a step, which may be capturing a graph)
        if not skip and self._no_interior is None:
            self._no_interior = wp.full(self.interior_nbr.shape, -1, dtype=wp.int32, device=self.model.device)
        self._skip_interior = bool(skip)

    def _interior_for_contacts(self) -> wp.array:
        return self.interior_nbr if self._skip_interior else self._no_interior

    def notify_model_changed(self, changed: set[str]) -> None:
        """The model's live settings changed (Model.update_live): refresh what derives from them."""
        if "contact.friction" in changed:
            self.contact = contact_params(self.model)

    def set_ambient(self, control: Control) -> None:
        """Upload the Control's ambient inputs where they changed (outside any captured graph)."""
        v = (float(control.ambient_temperature_k), float(control.heat_transfer_coefficient_w_m2k))
        if v != self._ambient_host:
            self.ambient.assign(np.array(v, dtype=np.float32))
            self._ambient_host = v

    @property
    def keep_pair_terms(self) -> bool:
        return self.water_lists.neighbours.keep_terms

    @keep_pair_terms.setter
    def keep_pair_terms(self, on: bool) -> None:
        self.water_lists.neighbours.keep_terms = bool(on) and self.dfsph is not None

    @property
    def iterate_by_threads(self) -> bool:
        """dfsph's iterations and its pressure on the boundaries take a thread a particle over a list
        of neighbour_lanes.THREADS_FROM or more (list_walk), its density pass and the fluid forces
        over DENSITY_THREADS_FROM and FORCES_THREADS_FROM or more, all only over a slot-major
        table (WaterNeighbours.arrange); False: the table stays row-major, so a warp a particle
        however long the list (bench/ compares the two; the CPU's results are the same either way)."""
        return self.dfsph is not None and self.water_lists.neighbours.slot_major_from < NEVER

    @iterate_by_threads.setter
    def iterate_by_threads(self, on: bool) -> None:
        if self.dfsph is not None:
            self.water_lists.neighbours.slot_major_from = THREADS_FROM if on else NEVER

    def reserve_water(self, n_water: int) -> None:
        """Room in the water's table of neighbours (water_neighbours) for the water a step begins
        with, and more; a host call before the substeps (never inside a captured graph)."""
        self.water_lists.neighbours.reserve(n_water)
        if self.dfsph is not None:  # (only with dfsph do the water's passes take a thread a particle)
            self.water_lists.neighbours.arrange(n_water)

    def water_table_id(self) -> tuple[int, bool]:
        """Which table of neighbours the kernels read (a captured graph holds it)."""
        nb = self.water_lists.neighbours
        return nb.generation, nb.enabled

    def _timer(self, phase: str) -> wp.ScopedTimer:
        return wp.ScopedTimer(phase, active=self.profile, print=False, synchronize=True, dict=self.timings_ms)

    def step(self, state_in: State, state_out: State, control: Control, dt: float, heat_cycles: int = 1,
             heat_dt: float | None = None) -> None:
        """Advance one substep of dt seconds (paper Fig. 1b). state_out may be state_in (in place).
        heat_cycles: heat transfer and phase change run that many times at heat_dt / heat_cycles
        within the substep (explicit heat, tightened by thermal_time_scale, may need a shorter step
        than the water; positions hardly move within a substep). heat_dt: the time heat covers
        from here (default dt; solver.heat_interval: cfl, the interval of several substeps at its
        first, 0 at the others: no heat, no phase change)."""
        m = self.model
        if state_out is not state_in:
            state_out.assign(state_in)
        s = state_out
        if s.n_sim == 0:
            return
        cols = self.colliders
        with self._timer("neighbours"):
            if cols.count:
                cols.upload(control.colliders)  # (a host check; Simulation.step uploads before the loop)
                cols.begin_substep()
            # with the fluid off and no free ice body nothing moves: the grid stays valid until
            # particles are added
            if m.scene.fluid_enabled or self.bodies_move() or cols.count or self._grid_n != s.n_sim:
                self.build_grid(s.x, s.n_sim)
        if self._area_step != s.step:  # (a caller stepping the solver alone; Simulation.step updates it first)
            self.update_exposed_area(s)
        self.set_ambient(control)  # (a host check; Simulation.step uploads before the loop)
        if heat_dt is None or heat_dt > 0.0:
            self._heat(s, dt if heat_dt is None else heat_dt, heat_cycles)
        if m.scene.fluid_enabled:
            if self.dfsph is not None:
                self._incompressible_water(s, dt)
            else:
                self._weakly_compressible_water(s, dt)
            with self._timer("sph"):
                # this substep's reactions and the last substep's no-penetration ones, before the
                # bodies read f_fluid
                sph.apply_reactions(m, s, self.f_react)
        # with colliders, contacts also run for pinned bodies: a finger pressing an icicle feels it
        if self.bodies_move() or (cols.count and self.rigid.count):
            with self._timer("contacts"):
                contact.eval_ice_contacts(m, s, self.grid, self.contact, dt, self.rigid, self.spring,
                                          self.rigid.f_contact, cols, self._interior_for_contacts(),
                                          self.touching, self.list_contacts, self.keep_contact_lists, self.n_changed)
                if m.scene.fluid_enabled and m.scene.contact.wetted_contacts:
                    # the water's pressure on faces resting on a solid under water (after the contacts:
                    # it adds; with no water it adds nothing: no head is found)
                    self._if_water(wetted_contacts.eval_contact_films, model=m, state=s, grid=self.grid,
                                   bodies=self.rigid, near_water=self.near_water, rho=self.rho_sum, colliders=cols,
                                   interior_nbr=self._interior_for_contacts(), listed=self._skip_interior,
                                   listing=self._kept_listing())
            with self._timer("rigid_bodies"):
                self.rigid.step(s, dt, m.params.gravity)
        if cols.count:
            with self._timer("colliders"):
                if m.scene.fluid_enabled:
                    cols.add_fluid_wrench(s)
                cols.move(s, dt)
        s.time_s += dt
        if m.scene.fluid_enabled:
            with self._timer("integrate"):
                self._if_water(sph.eval_keep_out_of_boundaries, model=m, state=s, grid=self.grid, dt=dt,
                               f_react=self.f_react, lists=self.water_lists, faces=self.faces)
                self.drains.eval(s)

    def _kept_listing(self) -> wp.array:
        """The count of the contacts' kept listings where they are kept this substep (contact.keeps_lists)
        and the films may skip (skip_clear_films), else an entry of -1."""
        kept = contact.keeps_lists(self.contact, self.keep_contact_lists, self.colliders)
        return self.touching.listings if kept and self.skip_clear_films else self._no_listing

    def _if_water(self, passes, **kwargs) -> None:
        """passes(**kwargs) where this substep's listing found water (skip_dry_water), else always.
        Every pass so skipped walks the water list (or what it marked) and does nothing without it."""
        if self.skip_dry_water and self.dry_step:
            wp.capture_if(self._water_count, on_true=passes, **kwargs)
        else:
            passes(**kwargs)

    def _heat(self, s: State, dt: float, heat_cycles: int) -> None:
        """Heat transfer (Eq. 1, Newton cooling) and the phase change over dt [s], in heat_cycles
        cycles (or RKL1 stages covering them)."""
        m = self.model
        cycles = max(1, int(heat_cycles))
        # sub-cycles read their pairs from a list built once, each cycle with its phase change in
        # the same pass (heat.HeatPairs); one cycle, or the paper's wide operator (no list), queries the grid
        pairs = self.heat_pairs if cycles > 1 else None
        if pairs is not None:
            with self._timer("heat_pairs"):  # (its own phase in the split: the list's build against its cycles)
                pairs.build(m, s, self.grid, self.n_touch)
            with self._timer("heat"):
                # (the stages' extra pass, a phase change, and then copies, cost about two cycles: on
                # an H100 3 cycles as 2 stages were slower, 6 as 3 faster)
                stages = heat.rkl1_stages(cycles) if self._heat_stages is not None else cycles
                if 2 * stages <= cycles:
                    self._heat_stages.eval_heat_stages(m, s, self.ambient, self.grid, pairs, dt, stages, self.n_touch,
                                                       self.area_air, self.n_changed)
                else:
                    pairs.eval_heat_cycles(m, s, self.ambient, self.grid, dt / cycles, cycles, self.n_touch,
                                           self.area_air, self.n_changed)
        else:
            if self._heat_pairs is not None:
                self._heat_pairs.invalidate()  # (the direct kernel writes n_touch: the list's rows must follow)
            for _ in range(cycles):
                with self._timer("heat"):
                    heat.eval_heat_transfer(m, s, self.ambient, self.grid, dt / cycles, self.n_touch, self.area_air)
                with self._timer("phase_change"):
                    phase_change.eval_phase_change(m, s, self.n_changed)

    def _incompressible_water(self, s: State, dt: float) -> None:
        """dfsph.py: divergence-free velocities, then the other forces, then the pressure that
        brings the predicted density to rest density, then positions."""
        with self._timer("sph"):
            self._clear_near_water(s.n_sim)
            self.dfsph.eval_density_alpha(s, self.grid, self.rho, self.near_water, self.water_lists, self.acc)
        self._if_water(self._incompressible_solves, s=s, dt=dt)

    def _incompressible_solves(self, s: State, dt: float) -> None:
        m, pr = self.model, self.dfsph
        with self._timer("sph"):
            pr.eval_divergence_solve(s, self.grid, self.rho, dt)
            # viscosity, the boundary pressure's hydrostatic step (sph.boundary_pressure), Eq. 4
            sph.eval_fluid_forces(m, s, self.grid, self.rho, self.pressure, self.p_implicit, self.water_lists, self.acc,
                                  self.f_react, with_tension=self.fuse_interfacial_tension)
        self._separate_interfacial_tension(s)
        with self._timer("pressure"):
            pr.eval_advance_velocity(s, self.acc, dt, self.rho)
            pr.eval_density_solve(s, self.grid, self.rho, dt)
            pr.eval_boundary_forces(s, self.grid, self.f_react)
        with self._timer("integrate"):
            pr.eval_advance_position(s, dt, self.p_implicit)

    def _weakly_compressible_water(self, s: State, dt: float) -> None:
        """sph.py: pressure from the equation of state, forces, symplectic Euler."""
        m = self.model
        with self._timer("sph"):
            self._clear_near_water(s.n_sim)
            sph.eval_density_pressure(m, s, self.grid, self.rho, self.pressure, self.near_water, self.water_lists,
                                      self.acc, dt, self.rho_sum, self.rho_prev)
        self._if_water(self._weakly_compressible_forces, s=s, dt=dt)

    def _weakly_compressible_forces(self, s: State, dt: float) -> None:
        m = self.model
        with self._timer("sph"):
            sph.eval_fluid_forces(m, s, self.grid, self.rho, self.pressure, self.p_implicit, self.water_lists, self.acc,
                                  self.f_react, with_tension=self.fuse_interfacial_tension)
        self._separate_interfacial_tension(s)
        with self._timer("integrate"):
            sph.eval_integrate_water(m, s, self.acc, dt)

    def _separate_interfacial_tension(self, s: State) -> None:
        """Eq. 4 in its own pass, after the fluid forces, where it is not fused into them
        (fuse_interfacial_tension=False: the tests compare the two)."""
        if not self.fuse_interfacial_tension:
            with self._timer("interfacial_tension"):
                interfacial_tension.eval_interfacial_tension(self.model, s, self.grid, self.water_lists, self.acc,
                                                             self.f_react)

    def _clear_near_water(self, n: int) -> None:
        """Before the water's density pass marks the boundary particles within its reach: those it
        does not mark skip the wetted contacts' neighbour queries (sph.mark_near_water). With
        skip_far_boundaries=False all are marked, and every one queries (the tests compare the
        two)."""
        live = self.near_water[:n]
        if self.skip_far_boundaries:
            live.zero_()
        else:
            live.fill_(1)

    def bodies_move(self) -> bool:
        return self.model.bodies_can_move and self.rigid.count > 0 and not bool(self.rigid.pinned_host.all())

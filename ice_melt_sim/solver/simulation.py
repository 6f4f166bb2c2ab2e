"""The solver's small Python API: a simulation built from a scene, stepped, inspected.

    sim = Simulation("icicle", overrides=["voxel_size_m=0.01"], device="cpu")
    for _ in range(100):
        stats = sim.step()
    p = sim.particles()          # numpy: position, velocity, temperature_k, phase, body_id, mass_kg

One ``step()`` advances ``scene.time_step_s`` in as many substeps as the stiffest process needs
(``sim.substeps``, reasons in ``sim.model.substep_limits_s``). Data stays on the device; ``stats``
reads back one small vector per step and ``particles()`` copies the live particles once per call.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import warp as wp

from ..scene.loader import SceneError, load_scene
from ..scene.schema import HeatSource, Scene, position_error
from . import contact
from . import stats as S
from .cfl import HORIZON_STEPS
from .connected_components import ConnectedComponents
from .drains import DRAINED_COUNT, DRAINED_ENTHALPY, DRAINED_MASS, DRAINED_OBJECT, eval_gather
from .emitters import EmitterRuntime
from . import params as P
from .frame import ROLE_HEATER, ROLE_PLAIN, BodyState, ColliderReadout, Frame, empty_particles
from .model import LIVE_FIELDS, build_model
from .radiation import Radiation
from .rigid_bodies import RELABEL_SKIPPED
from .solver import Solver


class SettledGraph:
    """A captured graph of a callable's launches, for once-a-step work outside the substeps
    (Simulation._relabel, _plan_adaptive): what it bakes in is summed up in a key; a step whose key
    differs from the last step's launches (and drops the graph), the next with the same key
    captures and replays, and the steps after replay while the key stays. disabled: launch always
    (a caller's fallback)."""

    def __init__(self, device):
        self.device = device
        self.key = None
        self.graph = None
        self.disabled = False
        self.captures = self.replays = 0  # (counts: tests, benchmarks)

    def drop(self) -> None:
        """Forget the graph (the work ran another way this step); the key stays."""
        self.graph = None

    def run(self, key, launch) -> bool:
        """launch()'s work, replayed from the graph where key is settled; whether it was replayed."""
        if self.disabled or key != self.key:
            self.key, self.graph = key, None
            launch()
            return False
        if self.graph is None:
            with wp.ScopedCapture(device=self.device) as cap:
                launch()
            self.graph = cap.graph
            self.captures += 1
        wp.capture_launch(self.graph)
        self.replays += 1
        return True


class Simulation:
    def __init__(self, scene: str | Path | dict | Scene, overrides=None, device=None, profile: bool = False,
                 base_dir: Path | None = None, graph: bool | str | None = None, max_particles: int | None = None):
        """scene: a file, built-in name, dict or Scene; overrides: --set style. max_particles:
        refuse (SceneError) a scene estimated above it; in any case one that would not fit in
        the device's free memory is refused before anything is allocated (check_memory). graph:
        the substeps replayed as captured graphs, one a kind of substep ("substep", the default,
        or True), one a whole step's ("step"), or launched kernel by kernel (False)."""
        if isinstance(scene, Scene):
            if overrides:
                scene, base = load_scene(scene.model_dump(mode="json"), overrides)
            base = base_dir or Path.cwd()
        else:
            scene, base = load_scene(scene, overrides)
            base = base_dir or base
        self.scene = scene
        self.base_dir = base
        self.device = wp.get_device(device)
        check_memory(scene, self.device, max_particles)
        self.profile = profile
        # the substep loop replayed as captured graphs (CUDA graphs on a GPU; Warp records and
        # replays on the CPU too): the same launches without Python's per-launch cost, bitwise the
        # same results (test_graph.py). Off with graph=False, and when profiling phases. By default
        # a graph is a substep's (two kinds where heat runs every k-th substep: with heat and
        # without), replayed substeps times: capturing one costs a substep's launches from Python
        # (~40), where a whole step's graph ("step") costs all of them (the icicle's 101 substeps:
        # ~3,600 launches, 336-481 ms a capture on an H200, each time the adaptive plan picks a new
        # count; bench/RESULTS.md, 2026-12-24). A whole step's replays one launch a step instead of
        # one a substep.
        if graph not in (None, True, False, "step", "substep"):
            raise ValueError(f"graph={graph!r}: one of True, False, 'step', 'substep'")
        self.graph = (graph is not False) and not profile
        self.graph_granularity = "step" if graph == "step" else "substep"
        self._build()

    # ------------------------------------------------------------------------------------------
    def _build(self) -> None:
        self.model, self.state, self.control = build_model(self.scene, self.base_dir, self.device)
        self.solver = Solver(self.model, profile=self.profile)
        self.emitters = EmitterRuntime(self.model)
        self.radiation = Radiation(self.model)
        self.cc = ConnectedComponents(self.model.capacity, self.device)
        dt = self.scene.time_step_s
        self._heat_motion_s = None  # solver.heat_interval: contacts: the interval the pairs' motion allows [s]
        self._set_plan(substep_plan(dt, self.model.substep_limits_s)[0], self.model.substep_limits_s)
        if self.heat_evaluations > self.scene.solver.max_substeps:
            worst = min(self.model.substep_limits_s, key=self.model.substep_limits_s.get)
            raise SceneError(
                f"time_step_s={dt} needs {self.heat_evaluations} substeps (limited by {worst}: "
                f"{self.model.substep_limits_s[worst]:.3g} s) > solver.max_substeps="
                f"{self.scene.solver.max_substeps}; lower time_step_s or thermal_time_scale, "
                "or raise max_substeps")
        # plan -> captured graph (a whole step's) or {with heat: graph} (a substep's), all under _graph_key
        self._graphs = {}
        self._graph_key = None
        self._last_key = None
        self.graph_captures = 0
        self.replayed = False  # the last step's substeps were a replayed graph
        # (4,) float, solver.adaptive_cfl's fastest speed, heat's fastest pair (contacts), meeting speed, and 1 where
        # a free body can touch something this step (solver.contact_limit: when_near)
        self._speed_buf = None
        self._grid_built_by_plan = False  # (the plan's contact threat built the grid over the live particles this step)
        self._adaptive_n = None  # solver.adaptive_cfl's count of the last step
        self._meeting = None  # solver.cfl_speed: meeting's coarse grid (cfl.MeetingSpeed), made at its first plan
        self._speeds_graph = SettledGraph(self.device)  # (the plan's speeds as a captured graph: _plan_adaptive)
        self.cfl_speed_m_s = None  # [m/s] the speed the last adaptive plan counted (solver.cfl_speed)
        self._stats_buf = wp.zeros(S.BUFFER_SLOTS, dtype=wp.float64, device=self.device)
        self._surface_builder = None
        self.roles = self._particle_roles()
        self.warnings: list[str] = self._thin_features()
        # a step's relabelling in place (RigidBodies.relabel_in_place), its labels kept until the
        # step's statistics say whether it held (False: the full relabelling every time; tests)
        self.relabel_in_place = True
        self._pending_labels = None
        self.relabels_in_place = self.relabels_in_place_missed = 0  # (counts: tests, benchmarks)
        self._relabel_graph = SettledGraph(self.device)  # (a captured relabelling in place: _relabel)
        self.n_bodies = self._label_bodies(first=True)
        self._last_ice_mass = None
        self.last_stats = self._stats()
        self._last_ice_mass = self.last_stats.ice_mass_kg

    def _thin_features(self) -> list[str]:
        """Rigid objects' and colliders' features thinner than the lattice holds, which voxelisation
        grew (voxelize.conservative_shape): said once, at load."""
        from .voxelize import conservative_shape

        d = self.scene.voxel_size_m
        items = [(f"objects.{k}", o) for k, o in enumerate(self.scene.objects) if o.material == "rigid"]
        items += [(f"colliders.{k}", c) for k, c in enumerate(self.scene.colliders)]
        out = []
        for where, o in items:
            grown = conservative_shape(o.shape, d)[1]
            if grown:
                out.append(f"{where} ({o.name}): {grown} thinner than voxel_size_m={d:g} holds: grown about its "
                           "middle to one voxel (a glass's wall to 1.41 voxels, so that water cannot pass it)")
        return out

    def _particle_roles(self) -> np.ndarray:
        """(capacity,) uint8, read-only, what a viewer colours a particle as besides its phase:
        ROLE_HEATER where it is held at a temperature above the air's (a hot plate, a heated
        finger: a heat source), ROLE_PLAIN elsewhere (the same for the scene's whole run)."""
        m = self.model
        mode = m.thermal_mode.numpy()
        temp = self.state.temperature.numpy()
        roles = np.where((mode == P.THERMAL_FIXED) & (temp > self.scene.ambient.temperature_k + 0.5),
                         ROLE_HEATER, ROLE_PLAIN).astype(np.uint8)
        roles.setflags(write=False)
        return roles

    def surface_builder(self):
        """The SurfaceBuilder of this scene's ``surfaces`` settings on this device (made on first use)."""
        from .surfaces import SurfaceBuilder

        b = self._surface_builder
        if b is None or b.options != self.scene.surfaces:
            b = self._surface_builder = SurfaceBuilder(self.scene.surfaces, self.scene.voxel_size_m, self.device)
        return b

    def surfaces(self, phases=("ice", "water"), iso_levels=None) -> dict:
        """Iso-surfaces of the live particles of `phases` (solver/surfaces.py), as host meshes,
        built on the device with the scene's ``surfaces`` settings."""
        return self._surfaces(self.readout_mask(), phases, iso_levels)

    def _surfaces(self, keep: np.ndarray | None, phases=("ice", "water"), iso_levels=None) -> dict:
        """surfaces() over the slots keep (readout_mask) holds."""
        x, phase, n = self.state.x, self.state.phase, self.state.n
        if keep is not None:  # (the drained water's slots left out: they lie far outside the domain)
            x, phase, n = eval_gather(np.flatnonzero(keep), x, phase, self.device)
        return self.surface_builder().build(x, phase, n, phases, iso_levels)

    def readout_mask(self) -> np.ndarray | None:
        """None where every live slot holds a particle of the scene; else (n,) bool, False at the
        slots of water drained through the domain's open faces (drains.py), which the read-outs
        (frame, particles, surfaces) leave out. A device read only where the scene drains."""
        if not self.solver.drains.active or self.state.n == 0:
            return None
        if int(self.state.drained.numpy()[DRAINED_COUNT]) == 0:
            return None
        return _host(self.model.object_id, self.state.n) != DRAINED_OBJECT

    def reset(self) -> None:
        """Back to the scene's initial state (recompiles nothing)."""
        self._build()

    # ------------------------------------------------------------------------------------------
    def step(self, n: int = 1) -> S.Stats:
        for _ in range(n):
            t_wall = time.perf_counter()
            st = self.state
            self.warnings += self.emitters.emit(st, st.time_s, self.scene.time_step_s)
            # (the water's passes under a conditional node where the step begins dry: Solver.skip_dry_water)
            self.solver.dry_step = self.last_stats.n_water == 0 and not self.scene.emitters
            self.solver.reserve_water(self.last_stats.n_water)
            self._grid_built_by_plan = False
            if self.scene.solver.adaptive_cfl:  # (after the emitters: their jets count; before the colliders take the count)
                self._plan_adaptive(st)
            # radiation once per step (the paper's N photons per time step), where particles are now
            self.radiation.step(st, self.control.heat_sources, st.step)
            self.solver.n_changed.zero_()
            self.solver.touching.invalidate()  # (bodies and their interiors change at a relabelling)
            self.solver.colliders.begin_step(self.control.colliders, st.time_s, self.substeps)
            self.solver.set_ambient(self.control)
            # (nothing moves between the plan and here: radiation deposits heat, and scenes with
            # colliders, which begin_step moves, have no contact threat)
            self.solver.update_exposed_area(st, grid_built=self._grid_built_by_plan)
            self._substeps()
            st.step += 1
            st.time_s = st.step * self.scene.time_step_s
            self.solver.colliders.end_step(st)
            stats_done = self._relabel()
            self.last_stats = self._stats(t_wall=t_wall, launched=not stats_done)
        return self.last_stats

    def _plan_adaptive(self, st) -> None:
        """solver.adaptive_cfl (dfsph): this step's substeps from the fastest ice or water now,
        read once (the step's one device-to-host read beyond the stats), rather than from the
        fastest the scene may reach. The speed allowed for is 1.25 x that plus what gravity adds
        over the step (at least 0.1 m/s); the CFL limit is never tighter than the scene's own, so
        the count is never above the static plan's (nor above max_substeps). Counts are rounded up
        to a few values (dfsph.nice_substeps) and fall only when the need falls by more than 1.6x
        (they rise at once), so that a captured graph is replayed, not recaptured, while the
        water's speed changes little."""
        from .dfsph import eval_fastest_speed, nice_substeps

        limits = dict(self.model.substep_limits_s)
        dt = self.scene.time_step_s
        if "cfl" not in limits or st.n == 0:
            return
        if self._speed_buf is None:
            self._speed_buf = wp.zeros(4, dtype=float, device=self.device)
        pairs = self.solver.heat_pairs
        by_pairs = self.scene.solver.heat_interval == "contacts" and pairs is not None
        meeting = self.scene.solver.cfl_speed == "meeting"
        if meeting and self._meeting is None:
            from .cfl import MeetingSpeed

            self._meeting = MeetingSpeed(self.model)

        near = self._contact_when_near(limits)
        self._grid_built_by_plan = near
        rb = self.solver.rigid

        def launch_speeds():
            eval_fastest_speed(st, self._speed_buf, self.device)
            if by_pairs:
                pairs.eval_fastest_pair_speed(st, self._speed_buf, 1)
            if meeting:
                self._meeting.eval(st, dt, self._speed_buf, 2)  # (solver.cfl_speed: what can meet within the step)
            if near:  # (solver.contact_limit: when_near: whether a free body can touch anything this step)
                self.solver.build_grid(st.x, st.n)
                contact.eval_contact_threat(self.model, st, self.solver.grid, rb, dt, HORIZON_STEPS * dt,
                                            self._speed_buf, 0, 3)
        # With graphs on, the speeds' ~9 launches are a captured graph: launched from Python they
        # cost ~1 ms of host time at the step's start, for ~0.3 ms of GPU work, and the GPU stands
        # idle until the read (bench/profile_step_host.py). What the graph bakes in: the live count
        # (the launch widths), the step, gravity (the meeting speed's widening) and the live
        # parameters its kernels read; captured once they stayed the same over a step.
        # On an NVIDIA H100 (2026-12-25) it captured once and replayed at every later step; the
        # contact threat's pass in it (solver.contact_limit: when_near) came after and is not yet
        # run on a GPU. Should a CUDA graph of it fail to capture or instantiate, as the
        # relabelling's first one did (its conditional node's rules; this one has none), the
        # speeds are launched from then on
        key = (st.n, dt, by_pairs, meeting, tuple(self.scene.gravity_m_s2), self.scene.thermal_time_scale, near,
               id(rb.slot), id(rb.pinned))
        if not self.graph:
            launch_speeds()
        else:
            try:
                self._speeds_graph.run(key, launch_speeds)
            except RuntimeError as e:
                self._speeds_graph.disabled = True
                self.warnings.append(f"the CFL speeds' graph failed ({e}); launched from now on")
                launch_speeds()
        speeds = self._speed_buf.numpy()  # (the one read: every speed)
        # the meeting speed never above the fastest (two streams meeting head on count their own speeds, as the
        # absolute rule does): never more substeps than it
        self.cfl_speed_m_s = min(float(speeds[2]), float(speeds[0])) if meeting else float(speeds[0])
        g = float(np.linalg.norm(self.scene.gravity_m_s2))
        v = max(1.25 * self.cfl_speed_m_s + g * dt, 0.1)
        h = self.model.params.support_radius_m
        limits["cfl"] = max(limits["cfl"], self.scene.solver.cfl_number * h / v)
        # solver.heat_interval: contacts: the longest interval over which no listed pair of heat's
        # moves apart or together by more than the CFL's 0.4 r_e (its speed 1.25 x now's, plus g)
        self._heat_motion_s = (pair_motion_interval(1.25 * float(speeds[1]), g, self.scene.solver.cfl_number * h)
                               if by_pairs else None)
        if "contact" in limits and self._all_bodies_pinned():
            # contact springs move only free bodies (a pinned one ignores its forces): with none
            # there, their limit guards nothing this step (the ice spike: drops freeze onto the
            # pinned block and are pinned with it). Bodies and their flags change only at a
            # relabelling, at the end of a step, and ice frozen within a step stands still until
            # then (no body yet), so a free body (a fragment breaking off, a drop freezing apart)
            # brings the limit back from the next step's plan on, before it first moves
            del limits["contact"]
        elif near and float(speeds[3]) == 0.0:
            # solver.contact_limit: when_near: no free body can touch anything this step (the
            # statue floating clear of the tank, its parts apart). What bounds a free body in water
            # instead: its boundary particles move with it, so against a water particle both ends
            # of the pair move and the artificial viscosity's rate between them is up to twice the
            # one-sided rate of the limit (model.artificial_viscosity_rate). Measured (bench/RESULTS.md):
            # the paper-scale statue ran away at 0.91 / rate, calm at 0.46 / rate
            del limits["contact"]
            if "artificial_viscosity" in limits:
                limits["body_coupling"] = 0.5 * limits["artificial_viscosity"]
        n_static = substep_plan(dt, self.model.substep_limits_s)[0]
        n, _ = substep_plan(dt, limits)
        n = min(nice_substeps(n), n_static)
        if self._adaptive_n is not None and n < self._adaptive_n < 1.6 * n:
            n = self._adaptive_n  # (hysteresis: fall only by two rounded values or more, so counts settle)
        self._adaptive_n = n
        self._set_plan(n, limits)
        if self.heat_evaluations > self.scene.solver.max_substeps:
            self._set_plan(n_static, self.model.substep_limits_s)  # (heat's rounding: keep the static plan)

    def _contact_when_near(self, limits: dict) -> bool:
        """solver.contact_limit: when_near applies this step: the contact limit is in the plan,
        some body is free, and no collider moves (a collider's speed is its own: the limit stays)."""
        return (self.scene.solver.contact_limit == "when_near" and "contact" in limits and not self.scene.colliders
                and self.solver.rigid.count > 0 and not self._all_bodies_pinned())

    def _all_bodies_pinned(self) -> bool:
        """Whether every ice body is pinned (none can be moved by a contact); host-side flags
        from the last relabelling, so no device read."""
        rb = self.solver.rigid
        return bool(np.all(rb.pinned_host[: rb.count]))

    def _set_plan(self, n: int, limits: dict[str, float]) -> None:
        """The step's plan: n substeps; heat every heat_every of them (solver.heat_interval: cfl or
        contacts, else 1), in heat_cycles cycles over that interval. With cfl, heat_every is the
        largest divisor of n whose interval fits in limits' CFL limit: between two heat evaluations
        no ice or water moves more than 0.4 r_e, as between two substeps where the CFL sets the
        substep, and no collider either (its own limit, 0.2 d a substep, scaled to 0.4 r_e). With
        contacts, the interval the pairs' motion allows (_plan_adaptive), bounded by the colliders'
        the same way, split into as few near-equal parts as fit (the last may be shorter)."""
        dt_sub = self.scene.time_step_s / n
        every = 1
        mode = self.scene.solver.heat_interval
        by_pairs = mode == "contacts" and self._heat_motion_s is not None
        interval = None
        if by_pairs:
            interval = self._heat_motion_s
        elif mode in ("cfl", "contacts") and "cfl" in limits:
            interval = limits["cfl"]
        if interval is not None:
            if "colliders" in limits:
                # a collider moves at most 0.2 d a colliders-limit: 0.4 r_e in 2 r_e / d of them
                p = self.model.params
                interval = min(interval, 2.0 * p.support_radius_m / p.d * limits["colliders"])
            if by_pairs:
                # as few intervals as fit, of equal length (the last may be shorter: Simulation._loop)
                parts = max(1, math.ceil(n * dt_sub / interval - 1e-9))
                every = math.ceil(n / parts)
            else:
                most = max(1, int(interval / dt_sub + 1e-9))
                every = max(k for k in range(1, n + 1) if n % k == 0 and k <= most)
        self.substeps, self.heat_every, self.dt_sub = n, every, dt_sub
        self.heat_cycles = heat_cycles_for(every * dt_sub, limits)
        self.plan_limits_s = dict(limits)  # (what bounded this plan: model.substep_limits_s, less or more)

    @property
    def heat_evaluations(self) -> int:
        """Heat cycles a step of the current plan runs (what solver.max_substeps bounds)."""
        return -(-self.substeps // self.heat_every) * self.heat_cycles

    def _substeps(self) -> None:
        """The step's substeps: launched one by one, or replayed from captured graphs (a
        substep's of each kind, by default, or a whole step's: graph="step").

        A graph bakes in every launch's arguments: the launch width (State.n_sim: an emitter pours
        into slots parked ahead of it, so pouring changes no width until a new chunk is parked),
        the body arrays (not the body count: a device value), the parameter structs (live settings), the substep. So it is
        captured only when those have not changed since the previous step and replayed while they
        stay the same (a new substep plan or launch width alone is captured at once). Times that change within a step are
        read on the device (colliders.t_now), and so are the ambient inputs (solver.ambient)."""
        key = self._graph_signature() if self.graph else None
        if key is not None and key[1:] != self._graph_key:
            # what the graphs were captured under (arrays, parameters) changed: none is valid now.
            # Graphs are kept per (substeps, heat cycles, dt), all under the same live arrays
            # (solver.adaptive_cfl's counts change from step to step and come back)
            self._graphs, self._graph_key = {}, key[1:]
        graph = self._graphs.get(key[0]) if key is not None else None
        # A whole step's graph is captured at once where only the substep plan (solver.adaptive_cfl
        # picked a count: counts settle) or the launch width (an emitter parked a chunk of slots: it
        # lasts many steps) is new; else once the bodies and parameters have stayed the same for two
        # steps (a relabelling or a live change may be followed by another: a capture costs about a
        # launched step). A substep's graphs cost a substep's launches, far less than a launched
        # step: captured at once after any change, from the second step on (the first runs
        # launched, so that what the host keeps between substeps is as it will stay)
        settled = self._last_key is not None and (self.graph_granularity == "substep" or key[2:] == self._last_key[2:])
        if graph is None and key is not None and settled:
            if self.graph_granularity == "step":
                with wp.ScopedCapture(device=self.device) as cap:
                    self._loop()
                graph = cap.graph
            else:
                graph = {}  # (the substeps' graphs, captured as the loop first meets each kind)
            self._graphs[key[0]] = graph
            self.graph_captures += 1  # (a plan's graphs, however many)
        if isinstance(graph, dict):
            self._loop(graph)
        elif graph is not None:
            wp.capture_launch(graph)
        else:
            self._loop()
        self._last_key = key
        self.replayed = graph is not None  # (benchmarks report it: a step launched kernel by kernel is host-bound)

    def _loop(self, graphs: dict | None = None) -> None:
        """The step's substeps, launched, or (graphs: {substeps heat covers, 0 for none: graph} of this plan) each replayed
        from the graph of its kind, captured where missing (a capture runs nothing: the substep's
        launches are recorded, then replayed)."""
        k, n = self.heat_every, self.substeps
        for i in range(n):
            # heat (and the phase change) at the first substep of each interval of k, over it (the
            # last interval may be shorter where k does not divide n: solver.heat_interval: contacts)
            length = min(k, n - i) if i % k == 0 else 0  # (substeps heat covers from here; a graph per length)
            heat_dt = length * self.dt_sub
            if graphs is None:
                self._substep(heat_dt)
                continue
            g = graphs.get(length)
            if g is None:
                with wp.ScopedCapture(device=self.device) as cap:
                    self._substep(heat_dt)
                g = graphs[length] = cap.graph
            wp.capture_launch(g)

    def _substep(self, heat_dt: float) -> None:
        self.solver.step(self.state, self.state, self.control, self.dt_sub, self.heat_cycles, heat_dt=heat_dt)

    def _graph_signature(self) -> tuple:
        sv, r = self.solver, self.solver.rigid
        p, c = self.model.params, sv.contact

        def values(struct):
            return tuple(tuple(v) if hasattr(v, "__len__") else v
                         for v in (getattr(struct, k) for k in struct._cls.vars))
        plan = (self.substeps, self.heat_cycles, self.heat_every, self.dt_sub, sv.dry_step)
        # (the launch width and the water's table of neighbours, which grows with the water, are
        # new arrays a graph is captured for at once. Of the bodies, only whether there are any:
        # the body count is a device value the graph reads (rigid_bodies.RigidBodies.count_d), so a
        # relabelling that adds or removes bodies, a drop freezing apart on the spike every few
        # steps, replays the same graph instead of a step launched kernel by kernel and a capture)
        return (plan, (self.state.n_sim, sv.water_table_id()), r.count > 0, id(r.m), id(r.slot), sv.bodies_move(),
                values(p), values(c))  # (ambient inputs are device values the graph reads: not here)

    def run(self, duration_s: float, callback=None) -> S.Stats:
        steps = int(round(duration_s / self.scene.time_step_s))
        for _ in range(steps):
            s = self.step()
            if callback is not None:
                callback(s)
        return self.last_stats

    # ------------------------------------------------------------------------------------------
    def _relabel(self) -> bool:
        """The step's relabelling where a phase changed (Solver.n_changed). Launched from Python it
        costs ~30 launches after a read of n_changed, the wait for the substeps: the GPU stands idle
        while the host launches them (the relabelling's kernels take ~0.5 ms of GPU time, its host
        ~2 ms; bench/profile_step_host.py). So, with graphs on and a relabelling in place to do, it
        is a captured graph: held set to RELABEL_SKIPPED, then a conditional node on n_changed
        (wp.capture_if, decided on the device) over the relabelling in place. The step's statistics
        read held as before (_finish_relabel: the full relabelling, launched, where it did not
        hold; SKIPPED: nothing relabelled), whose device part (their reduction and copies) the
        graph ends with, launched or replayed. Returns whether it did (then _stats only reads). A
        graph bakes in the launch widths (State.n, the body count) and the body arrays, so it is
        captured once they stayed the same over a step, and replayed while they stay so
        (SettledGraph). The same launches in the same order as launched, so the same
        results (test_graph.py). Without bodies (a full relabelling: host decisions), or with the
        paper's label sweeps (host reads), it is launched."""
        st, rb = self.state, self.solver.rigid
        capturable = (self.graph and self.relabel_in_place and rb.count > 0 and st.n > 0
                      and self.cc.method == "union_find")
        if not capturable:
            self._relabel_graph.drop()
            if int(self.solver.n_changed.numpy()[0]) > 0:
                self.n_bodies = self._label_bodies(in_place=self.relabel_in_place)
            return False
        # (what the graph bakes in beyond the substeps' key: the live count, the body count, the
        # per-body arrays (RigidBodies._alloc) and the ids a full relabelling uploads anew)
        key = (self._graph_key, st.n, rb.count, rb.m.ptr, rb.ids_d.ptr)

        def launch():
            self._relabel_conditional()
            self._stats_device()
        self._relabel_graph.run(key, launch)
        self._pending_labels = self.cc.b  # (union_find's labels; read only where held says it ran and failed)
        self.solver._grid_n = st.n  # (the relabelling may have built the grid over the live particles)
        return True

    def _relabel_conditional(self) -> None:
        """held = RELABEL_SKIPPED and the grid over the live particles, then the relabelling in place
        where n_changed is nonzero (on the device inside a captured graph, a host read outside one).
        The grid is built outside the conditional node: its build uploads the grid's descriptor
        from the host, and a conditional node's body may copy only device to device (CUDA: the
        graph fails to instantiate, "invalid argument"). Built where nothing changed it changes
        nothing: the next step builds it again before any pass reads it (update_exposed_area, the
        substeps; where neither does, nothing moved and it is the same grid)."""
        st = self.state
        self.solver.rigid.held.fill_(RELABEL_SKIPPED)
        self.solver.build_grid(st.x, st.n)
        wp.capture_if(self.solver.n_changed, on_true=self._label_bodies, in_place=True, grid_built=True)

    def _label_bodies(self, first: bool = False, in_place: bool = False, grid_built: bool = False) -> int:
        """Connected components of the ice -> bodies with stable ids (rigid_bodies.py). in_place:
        RigidBodies.relabel_in_place, all on the device, whose outcome the step's statistics read
        (_finish_relabel: the full relabelling where it did not hold). grid_built: the grid is
        already over the live particles at their positions now."""
        st = self.state
        if st.n == 0:
            return 0
        if not grid_built:
            self.solver.build_grid(st.x, st.n)
        # initially each scene object (or object group) is its own body, even where they touch
        group = self.model.body_group if first else self.solver.rigid.slot
        labels = self.cc.label(self.solver.grid, st.x, st.phase, group, st.n, self.model.params.r_contact)
        if in_place and not first:
            self.solver.rigid.relabel_in_place(st, labels)
            self._pending_labels = labels
        else:
            self.solver.rigid.relabel(st, labels, first)
        self.solver.update_interior(st)
        return self.solver.rigid.count

    def _finish_relabel(self, held: float) -> None:
        """After a relabelling in place: where it did not hold (a body split, joined, melted away,
        ice froze apart, the bodies' order changed), the full relabelling from the same labels,
        on the same grid; either way the bodies come out the same."""
        labels, self._pending_labels = self._pending_labels, None
        if labels is None or held != 0.0:  # (held, or RELABEL_SKIPPED: nothing changed phase)
            return
        self.relabels_in_place_missed += 1
        self.solver.rigid.relabel(self.state, labels, False)
        self.solver.update_interior(self.state)
        self.n_bodies = self.solver.rigid.count

    def bodies(self) -> list[BodyState]:
        """The ice bodies now (small copies)."""
        return self.solver.rigid.bodies()

    def frame(self, particles: bool = True, surfaces: bool = False) -> Frame:
        """This step's outputs on the host (solver/frame.py): one device-to-host copy of the
        particles into arrays the frame owns (particles=False: none), the bodies, colliders, heat
        sources and statistics; with surfaces, the ice and water iso-surfaces (built on the device)."""
        parts = None
        roles = self.roles[:self.state.n]
        keep = self.readout_mask() if particles or surfaces else None  # (one read for both)
        if particles:
            parts = empty_particles(self.state.n)
            self.particles_view(out=parts)
            if keep is not None:
                parts = {k: v[keep] for k, v in parts.items()}
                roles = roles[keep]
        return Frame(time_s=self.time_s, step=self.state.step, stats=self.last_stats, bodies=self.bodies(),
                     colliders=self.colliders(), heat_sources=list(self.control.heat_sources), particles=parts,
                     ambient_temperature_k=float(self.control.ambient_temperature_k),
                     surfaces=self._surfaces(keep) if surfaces else None, roles=roles,
                     melting_point_k=self.scene.materials.ice.melting_point_k)

    def _stats_device(self) -> None:
        """The statistics' device part: the reduction over the particles and the values copied beside it."""
        st, buf = self.state, self._stats_buf
        buf.zero_()
        if st.n:
            S.eval_reduce_stats(st, self.model, buf)
        wp.copy(buf, st.e_emitted, dest_offset=S.S_E_EMITTED, count=1)
        wp.copy(buf, st.drained, dest_offset=S.S_DRAINED, count=3)
        wp.copy(buf, self.solver.rigid.held, dest_offset=S.S_RELABEL_HELD, count=1)
        wp.copy(buf, self.radiation.acc, dest_offset=S.S_RADIATION, count=2)

    def _stats(self, t_wall: float | None = None, launched: bool = True) -> S.Stats:
        """The step's statistics (one device read, which also says whether a relabelling in place
        held: _finish_relabel); wall_ms_per_step from t_wall to after them. launched=False: their
        device part ran with the relabelling (_relabel)."""
        st = self.state
        if launched:
            self._stats_device()
        b = self._stats_buf.numpy()
        if self._pending_labels is not None:
            held = float(b[S.S_RELABEL_HELD])
            self.relabels_in_place += held != RELABEL_SKIPPED
            self._finish_relabel(held)
        wall_ms = 0.0 if t_wall is None else (time.perf_counter() - t_wall) * 1e3
        n_drained = int(b[S.S_DRAINED + DRAINED_COUNT])
        r_emitted, r_lost, r_blocked = self.radiation.books(b[S.S_RADIATION:S.S_RADIATION + 2])
        ice_mass = float(b[S.S_M_ICE])
        dt = self.scene.time_step_s
        rate = 0.0 if self._last_ice_mass is None else (self._last_ice_mass - ice_mass) / dt
        self._last_ice_mass = ice_mass
        return S.Stats(
            time_s=st.time_s, step=st.step, n_ice=int(b[S.S_N_ICE]), n_water=int(b[S.S_N_WATER]),
            n_rigid=int(b[S.S_N_RIGID]) - n_drained, ice_mass_kg=ice_mass, water_mass_kg=float(b[S.S_M_WATER]),
            total_energy_j=float(b[S.S_E_TOTAL]), energy_in_air_j=float(b[S.S_E_AIR]),
            energy_in_sources_j=float(b[S.S_E_SOURCES]), energy_in_fixed_j=float(b[S.S_E_FIXED]),
            energy_in_emitters_j=float(b[S.S_E_EMITTED]), radiation_emitted_j=r_emitted,
            radiation_lost_j=r_lost, radiation_blocked_j=r_blocked, kinetic_energy_water_j=float(b[S.S_KE_WATER]),
            n_bodies=self.n_bodies, melt_rate_kg_s=rate, wall_ms_per_step=wall_ms,
            ice_label_mass_kg=float(b[S.S_M_ICE_LABEL]), water_label_mass_kg=float(b[S.S_M_WATER_LABEL]),
            n_drained=n_drained, drained_mass_kg=float(b[S.S_DRAINED + DRAINED_MASS]),
            energy_in_drains_j=-float(b[S.S_DRAINED + DRAINED_ENTHALPY]))

    # ------------------------------------------------------------------------------------------
    def _particle_arrays(self) -> dict[str, wp.array]:
        st, m = self.state, self.model
        return {"position": st.x, "velocity": st.v, "temperature_k": st.temperature, "phase": st.phase,
                "body_id": st.body_id, "mass_kg": m.mass}

    def particles(self, include_rigid: bool = True) -> dict[str, np.ndarray]:
        """The live particles as numpy arrays, copies that later steps do not change."""
        out = {k: v.copy() for k, v in self.particles_view().items()}
        keep = self.readout_mask()
        if keep is not None:  # (the slots of drained water: drains.py)
            out = {k: v[keep] for k, v in out.items()}
        if not include_rigid:
            keep = out["phase"] != 2
            out = {k: v[keep] for k, v in out.items()}
        return out

    def particles_view(self, out: dict[str, np.ndarray] | None = None) -> dict[str, np.ndarray]:
        """The live particles copied once (one device-to-host copy per array) into `out` (host
        arrays of frame.PARTICLE_FIELDS, n long; returned), or, without `out`, into host buffers
        that are reused (pinned memory on a GPU) and returned as numpy views into them: valid
        until the next call. Use particles() or frame() for arrays to keep. Every live slot, the
        drained water's included (readout_mask: particles() and frame() leave them out)."""
        n = self.state.n
        src = self._particle_arrays()
        if out is not None:
            for k, a in src.items():
                wp.copy(wp.array(out[k], dtype=a.dtype, device="cpu", copy=False), a, count=n)
            wp.synchronize_device(self.device)
            return out
        if getattr(self, "_mirror_cap", -1) < n:
            pinned = not self.device.is_cpu
            cap = max(n, self.model.capacity)
            self._mirror = {k: wp.empty(cap, dtype=a.dtype, device="cpu", pinned=pinned) for k, a in src.items()}
            self._mirror_cap = cap
        for k, host in self._mirror.items():
            wp.copy(host, src[k], count=n)
        wp.synchronize_device(self.device)
        return {k: host.numpy()[:n] for k, host in self._mirror.items()}

    def enthalpy(self) -> np.ndarray:
        return _host(self.state.enthalpy_j, self.state.n)

    @property
    def time_s(self) -> float:
        return self.state.time_s

    # --- heat sources at run time (the ROS node drives these from topics) ----------------------
    @property
    def heat_sources(self) -> list[HeatSource]:
        return list(self.control.heat_sources)

    def _source_index(self, name: str) -> int:
        for k, s in enumerate(self.control.heat_sources):
            if s.name == name:
                return k
        raise KeyError(f"no heat source named {name!r}")

    def add_heat_source(self, spec: dict | HeatSource) -> HeatSource:
        """Add a source (validated by the scene schema); it shines from the next step."""
        src = self._valid_source(spec)
        if any(s.name == src.name for s in self.control.heat_sources):
            raise ValueError(f"a heat source named {src.name!r} exists; use set_heat_source")
        self.control.heat_sources.append(src)
        return src

    def set_heat_source(self, name: str, **changes) -> HeatSource:
        """Change fields of a source (position_m, orientation_xyzw, temperature_k, enabled, ...),
        all or nothing: an invalid value raises ValueError and leaves the source as it was."""
        k = self._source_index(name)
        merged = self.control.heat_sources[k].model_dump()
        for key, value in changes.items():
            if key in ("position_m", "orientation_xyzw"):
                merged["pose"][key] = value
            else:
                merged[key] = value
        merged["name"] = name
        src = self._valid_source(merged)
        self.control.heat_sources[k] = src
        return src

    def _valid_source(self, spec) -> HeatSource:
        """A source by the schema, placed where float32 keeps the lattice (ValueError if not)."""
        src = spec if isinstance(spec, HeatSource) else HeatSource.model_validate(spec)
        why = position_error(src.pose.position_m, self.scene.voxel_size_m)
        if why:
            raise ValueError(f"heat source {src.name}: pose.position_m: {why}")
        return src

    def remove_heat_source(self, name: str) -> None:
        del self.control.heat_sources[self._source_index(name)]

    # --- kinematic colliders (the ROS node drives these from colliders/<name>/pose) -------------
    @property
    def collider_names(self) -> list[str]:
        return [c.name for c in self.scene.colliders]

    def set_collider_pose(self, name: str, position_m, orientation_xyzw=None, stamp_s: float | None = None):
        """Command a collider to a pose (simulation frame), reached smoothly (colliders.py);
        orientation_xyzw None keeps the orientation it was last commanded to. stamp_s:
        the command's time (default now), which orders commands and spaces the interpolation.
        Raises ColliderCommandError (a ValueError; StaleCommand for an old stamp) and changes
        nothing on an unknown name, a non-finite or non-unit pose, a stale stamp or a jump larger
        than the collider's max_jump_m per step."""
        return self.control.colliders.command(name, position_m, orientation_xyzw, now_s=self.state.time_s,
                                              time_step_s=self.scene.time_step_s, stamp_s=stamp_s)

    def teleport_collider(self, name: str, position_m, orientation_xyzw=None):
        """Place a collider at a pose now, at rest: no interpolation, no max_jump_m check (to bring
        it to where the robot is before driving it; placing it into ice starts a hard contact).
        ColliderCommandError on an unknown name or a bad pose, and nothing changes."""
        tr = self.control.colliders.teleport(name, position_m, orientation_xyzw, now_s=self.state.time_s)
        self.solver.colliders.place_at_rest(self.control.colliders, self.state, self.state.time_s)
        return tr

    def colliders(self) -> list[ColliderReadout]:
        """Per collider: pose, twist, what the scene exerts on it (mean over the last step, world
        axes, torque about its frame origin), the heat it gave, commands accepted and refused."""
        return self.solver.colliders.readout(self.control.colliders, self.state.time_s, self.scene.time_step_s)

    # --- live settings (the ROS parameters) ------------------------------------------------------
    LIVE_FIELDS = LIVE_FIELDS

    def check_live(self, path: str, value) -> Scene:
        """The scene with `path` set to `value`, if the running simulation can take it: a live
        field, valid by the scene schema, within solver.max_substeps. Raises SceneError (its
        `reason` is one line naming the field) and changes nothing otherwise."""
        if path not in LIVE_FIELDS:
            raise SceneError(f"{path} cannot change at run time (live: {', '.join(LIVE_FIELDS)})", field=path)
        scene, _ = load_scene(self.scene.model_dump(mode="json"), {path: value})
        n, cycles = substep_plan(scene.time_step_s, self.model.live_limits(scene))
        n *= cycles
        if n > scene.solver.max_substeps:
            raise SceneError(f"{path}: {value} needs {n} substeps per step > solver.max_substeps="
                             f"{scene.solver.max_substeps}", field=path)
        return scene

    def set_live(self, path: str, value) -> None:
        """Change a scene field that may change while running (LIVE_FIELDS): the one path for
        every live change. Validated first (check_live); all or nothing."""
        scene = self.check_live(path, value)
        changed = self.model.update_live(scene)
        self.solver.notify_model_changed(changed)
        self.scene = scene
        if path == "ambient.temperature_k":  # inputs: the Control's, not the model's
            self.control.ambient_temperature_k = scene.ambient.temperature_k
        elif path == "ambient.heat_transfer_coefficient_w_m2k":
            self.control.heat_transfer_coefficient_w_m2k = scene.ambient.heat_transfer_coefficient_w_m2k
        self._set_plan(substep_plan(scene.time_step_s, self.model.substep_limits_s)[0], self.model.substep_limits_s)


# Device memory of one particle across the model, state and solver arrays (model.py: ~68 B,
# State: ~80 B, solver, hash grid, bodies, components and radiation: ~120 B, heat's pair list:
# 132 B), rounded up.
BYTES_PER_PARTICLE = 520


def device_free_bytes(device) -> int | None:
    """Free memory of a Warp device [bytes]: the GPU's, or the host's available memory."""
    if device.is_cuda:
        return int(device.free_memory)
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return None


def check_memory(scene: Scene, device, max_particles: int | None = None) -> None:
    """Refuse, before voxelising or allocating, a scene whose estimated particle count is above
    max_particles or whose arrays would not fit in 80 % of the device's free memory."""
    from .voxelize import estimate_particles

    n = estimate_particles(scene)
    d = scene.voxel_size_m
    if max_particles is not None and n > max_particles:
        raise SceneError(f"the scene makes about {n:,} particles at voxel_size_m={d:g} > max_particles="
                         f"{max_particles:,}; use larger voxels or a smaller scene")
    free = device_free_bytes(device)
    need = n * BYTES_PER_PARTICLE
    if free is not None and need > 0.8 * free:
        raise SceneError(f"the scene makes about {n:,} particles at voxel_size_m={d:g}: ~{need / 2**30:.1f} GiB, "
                         f"more than {device} has free ({free / 2**30:.1f} GiB)")


def substep_plan(time_step_s: float, limits_s: dict[str, float]) -> tuple[int, int]:
    """(substeps, heat cycles a substep) for a step of time_step_s: the substep is set by every
    process but heat, and heat is sub-cycled within it to its own limit (a scene with nothing but
    heat takes the heat limit for its substeps, one cycle each). Explicit heat scaled by
    thermal_time_scale is the tightest limit in most scenes (issue 12); sub-cycling it runs
    heat's two cheap kernels more often instead of every process."""
    others = {k: v for k, v in limits_s.items() if k != "heat"}
    if not others or "heat" not in limits_s:
        return substeps_for(time_step_s, limits_s), 1
    n = substeps_for(time_step_s, others)
    return n, heat_cycles_for(time_step_s / n, limits_s)


def pair_motion_interval(speed: float, accel: float, reach: float) -> float:
    """The longest time [s] in which two particles moving apart at `speed` [m/s] and accelerating
    apart by at most `accel` [m/s^2] separate by `reach` [m]: speed t + accel t^2 / 2 = reach
    (solver.heat_interval: contacts)."""
    if speed <= 0.0 and accel <= 0.0:
        return math.inf
    return 2.0 * reach / (speed + math.sqrt(speed * speed + 2.0 * accel * reach))


def heat_cycles_for(substep_s: float, limits_s: dict[str, float]) -> int:
    """Heat's sub-cycles within a substep of substep_s under limits_s's heat limit (1 without one)."""
    return substeps_for(substep_s, {"heat": limits_s["heat"]}) if "heat" in limits_s else 1


def substeps_for(time_step_s: float, limits_s: dict[str, float]) -> int:
    """Substeps a step of time_step_s needs under the processes' stability limits."""
    dt_min = min(limits_s.values(), default=math.inf)
    return max(1, math.ceil(time_step_s / dt_min - 1e-9)) if math.isfinite(dt_min) else 1


def _host(a: wp.array, n: int) -> np.ndarray:
    """First n entries of a device array as an independent numpy array (one device-to-host copy)."""
    return a[:n].numpy().copy() if a.device.is_cpu else a[:n].numpy()


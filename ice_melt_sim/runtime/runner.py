"""The one step loop: commands, steps, pacing, publishing frames to sinks.

The ROS node runs it in its solver thread (``run(stop)``); the headless CLI runs it for a number
of steps. Between two steps the loop applies the queued commands (commands.py); after a step it
publishes a frame (solver/frame.py) to every sink that is due, at ``publish_rate_hz`` of
simulation time (0: every step). ``real_time_factor`` > 0 paces simulation time to that multiple
of wall time. Imports neither rclpy nor rerun.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterable
from pathlib import Path

from ..scene.loader import SceneError, builtin_scenes, load_scene, load_scene_text
from .commands import CommandQueue, Result
from .limits import Limits, scene_budget_error
from .sinks import FrameSink, sink_due, sink_needs_particles, sink_wants_surfaces


class StepRequest:
    """A step service request the loop is working through."""

    def __init__(self, total: int, future, timeout_s: float | None = None):
        self.total, self.done, self.future = total, 0, future
        self.timeout_s = timeout_s
        self.deadline = None if timeout_s is None else time.monotonic() + timeout_s

    def finish(self, result: Result) -> None:
        if self.future is not None and not self.future.done():
            self.future.set_result(result)


class Runner:
    def __init__(self, sim, sinks: Iterable[FrameSink] = (), commands: CommandQueue | None = None,
                 publish_rate_hz: float = 0.0, real_time_factor: float = 0.0, paused: bool = False,
                 before_step: Iterable[Callable[[], None]] = (), warn: Callable[[str], None] | None = None,
                 check_scene: Callable | None = None, graph: bool = True, limits: Limits | None = None,
                 scene_paths: Iterable[str | Path] | None = None):
        """sim: a solver Simulation. before_step: called before every step (TF following, a
        scripted driver). warn: where refusals and solver warnings go (default: kept in
        ``warnings``). check_scene(scene): raises ValueError for a scene this front end cannot run
        (load_scene refuses it). graph: graph replay for scenes loaded later. limits: what
        commands and loaded scenes may cost. scene_paths: the folders load_scene may read scene
        files from (with the built-in scenes); None: any path (a local, trusted caller)."""
        self.sim = sim
        self.sinks: list[FrameSink] = list(sinks)
        self.commands = commands or CommandQueue()
        self.publish_rate_hz = float(publish_rate_hz)
        self.real_time_factor = float(real_time_factor)
        self.paused = bool(paused)
        self.before_step = list(before_step)
        self.warnings: list[str] = []
        self._warn = warn or self.warnings.append
        self.check_scene = check_scene
        self.graph = graph
        self.limits = limits or Limits()
        self.scene_paths = None if scene_paths is None else [Path(p).resolve() for p in scene_paths]
        self.step_request: StepRequest | None = None
        self.last_frame = None  # the last frame published
        self.episode = 0  # counts resets and scene loads: each starts a new episode in the sinks
        self.scene_listeners: list[Callable] = []  # called with the new Simulation after load_scene
        self.live_listeners: list[Callable] = []  # called (path, value) when a live value in use changed
        self.frames_published = 0
        self._next_publish = 0.0
        self._pace_origin = (time.perf_counter(), sim.time_s)

    # --- the loop ----------------------------------------------------------------------------
    def run(self, stop: threading.Event | None = None, steps: int | None = None) -> None:
        """Publish the current frame, then step until `stop` is set or `steps` steps ran (None:
        no limit), applying commands between steps; while paused only commands run."""
        stop = stop or threading.Event()
        self.publish()
        self._pace_origin = (time.perf_counter(), self.sim.time_s)
        done = 0
        try:
            while not stop.is_set() and (steps is None or done < steps):
                self.commands.apply(self)
                if self.step_request is not None:  # a step request runs while paused, one step per pass
                    self._requested_step()
                    continue
                if self.paused:
                    stop.wait(0.005)
                    self._pace_origin = (time.perf_counter(), self.sim.time_s)
                    continue
                self.step_once()
                done += 1
                self._pace(stop)
        finally:
            self.cancel_steps("stopped: the simulation is shutting down")
            if stop.is_set():
                self.commands.refuse_all("not run: the simulation is shutting down")

    def process_commands(self) -> None:
        """Apply the queued commands now, and run any step request they start to its end (for a
        caller that drives the runner itself instead of run())."""
        self.commands.apply(self)
        while self.step_request is not None:
            self._requested_step()
            self.commands.apply(self)

    def _requested_step(self) -> None:
        req = self.step_request
        if req.deadline is not None and time.monotonic() > req.deadline:
            self.cancel_steps(f"timed out after {req.timeout_s:g} s (service_timeout_s)")
            return
        self.step_once()
        req.done += 1
        if req.done >= req.total:
            self.step_request = None
            req.finish(Result(True, f"stepped {req.total}; t = {self.sim.time_s:.6f} s"))

    def _pace(self, stop: threading.Event) -> None:
        rtf = self.real_time_factor
        if rtf > 0:
            wall0, sim0 = self._pace_origin
            ahead = (self.sim.time_s - sim0) / rtf - (time.perf_counter() - wall0)
            if ahead > 0:
                stop.wait(ahead)

    def step_once(self) -> None:
        """One simulation step (before_step hooks first), then a frame where one is due."""
        for hook in self.before_step:
            hook()
        sim = self.sim
        sim.step()
        for w in sim.warnings:
            self.warn(w)
        sim.warnings.clear()
        if self.publish_rate_hz <= 0 or sim.time_s + 1e-9 >= self._next_publish:
            self.publish()

    def publish(self) -> None:
        """Build this step's frame (with particles only if a due sink wants them) and write it to
        every due sink: exactly one device-to-host copy of the particles per frame (and the
        surfaces, built once, when a due sink wants them). The next
        frame is due 1 / publish_rate_hz of simulation time later."""
        t = self.sim.time_s
        if self.publish_rate_hz > 0:
            self._next_publish = t + 1.0 / self.publish_rate_hz
        due = [s for s in self.sinks if sink_due(s, t)]
        if not due:
            return
        frame = self.sim.frame(particles=any(sink_needs_particles(s) for s in due),
                               surfaces=any(sink_wants_surfaces(s, t) for s in due))
        for s in due:
            s.write(frame)
        self.frames_published += 1
        self.last_frame = frame  # what other threads read (the ROS entity services), never a step half done

    def warn(self, text: str) -> None:
        self._warn(text)

    # --- what commands do --------------------------------------------------------------------
    def state_changed(self) -> None:
        """A command changed what the frame shows (a source, a teleport) between steps: refresh
        last_frame (without particles, and without publishing: no second frame at one time)."""
        self.last_frame = self.sim.frame(particles=False)

    def notify_live(self, paths=None) -> None:
        """Tell live_listeners the values in use of `paths` (default: every live field)."""
        from ..solver.model import LIVE_FIELDS, live_value

        for path in paths or LIVE_FIELDS:
            value = live_value(self.sim.scene, path)
            for listener in self.live_listeners:
                listener(path, value)

    def request_steps(self, n: int, future, timeout_s: float | None = None) -> None:
        self.step_request = StepRequest(n, future, timeout_s)

    def cancel_steps(self, why: str) -> None:
        """End a running step request; its future says how many of its steps ran."""
        req, self.step_request = self.step_request, None
        if req is not None:
            req.finish(Result(False, f"{why} after {req.done} of {req.total} steps; t = {self.sim.time_s:.6f} s"))

    def new_episode(self) -> None:
        """Simulation time restarts: sinks that record (bag, rerun) start a new recording
        (new_episode(k)), so that none holds two runs on one time line."""
        self.episode += 1
        for s in self.sinks:
            if hasattr(s, "new_episode"):
                try:
                    s.new_episode(self.episode)
                except Exception as e:  # noqa: BLE001 - a sink that cannot go on is said, the rest go on
                    self.warn(f"{type(s).__name__}: cannot start episode {self.episode}: {e}")

    def reset(self) -> None:
        self.sim.reset()
        self._next_publish = 0.0
        self.new_episode()
        self.publish()

    def load_scene(self, path: str = "", text: str = ""):
        """Build a Simulation from a scene file/name or YAML text on the running device and
        switch to it; any error (SceneError, ValueError) leaves the running one as it was."""
        scene, base = load_scene(self._allowed_scene(path)) if path else load_scene_text(text)
        return self.replace_scene(scene, base)

    def edit_scene(self, add: dict | None = None, remove: str | None = None):
        """The running scene with an object or collider added (add: {"objects": {...}} or
        {"colliders": {...}}, scene-schema fields) or one removed by name, rebuilt from t = 0 (the
        heat sources and live settings in force are kept). Raises SceneError / ValueError and
        changes nothing when the result is not a valid scene."""
        data = self.sim.scene.model_dump(mode="json")
        data["heat_sources"] = [s.model_dump(mode="json") for s in self.sim.heat_sources]
        if add:
            (key, item), = add.items()
            data[key] = list(data.get(key, [])) + [item]
        if remove:
            kept = {k: [x for x in data[k] if x["name"] != remove] for k in ("objects", "colliders")}
            if sum(map(len, kept.values())) == len(data["objects"]) + len(data["colliders"]):
                raise SceneError(f"no object or collider named {remove!r}")
            data.update(kept)
        scene, _ = load_scene(data)
        return self.replace_scene(scene, self.sim.base_dir)

    def replace_scene(self, scene, base):
        """Switch to a new Simulation of `scene` (budget and front-end checks first)."""
        from ..solver import Simulation

        why = scene_budget_error(scene, self.limits)
        if why:
            raise SceneError(why)
        if self.check_scene is not None:
            self.check_scene(scene)
        sim = Simulation(scene, device=str(self.sim.device), base_dir=Path(base), graph=self.graph,
                         max_particles=self.limits.max_particles)
        self.sim = sim
        self._next_publish = 0.0
        self.new_episode()
        for listener in self.scene_listeners:
            listener(sim)
        self.notify_live()
        self.publish()
        return sim

    def _allowed_scene(self, path: str) -> str:
        """A built-in scene's name, or a file under scene_paths; anything else is refused with one
        message whether it exists or not, and nothing of it is read."""
        if self.scene_paths is None:
            return path
        if path in builtin_scenes():
            return path
        p = Path(path).expanduser()
        try:
            real = p.resolve(strict=False)
        except (OSError, RuntimeError):
            real = None
        if real is not None and any(real.is_relative_to(d) for d in self.scene_paths) and real.is_file():
            return str(real)
        raise SceneError("scene_path refused: not a built-in scene, nor a readable scene file under the "
                         "node's scene_paths")

    def close(self) -> None:
        """Give every sink the final frame (sinks with finish(frame), e.g. the NPZ of the final
        state), then close them all; a sink that fails to close does not stop the others."""
        self.cancel_steps("stopped: the simulation is shutting down")
        finishing = [s for s in self.sinks if hasattr(s, "finish")]
        if finishing:
            frame = self.sim.frame(particles=True)
            for s in finishing:
                s.finish(frame)
        errors = []
        for s in self.sinks:
            try:
                s.close()
            except Exception as e:  # noqa: BLE001 - report, and close the rest
                errors.append(f"{type(s).__name__}: {e}")
        for e in errors:
            self.warn(f"closing {e}")

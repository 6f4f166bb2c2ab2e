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

from ..scene.loader import load_scene, load_scene_text
from .commands import CommandQueue
from .sinks import FrameSink, sink_due, sink_needs_particles


class Runner:
    def __init__(self, sim, sinks: Iterable[FrameSink] = (), commands: CommandQueue | None = None,
                 publish_rate_hz: float = 0.0, real_time_factor: float = 0.0, paused: bool = False,
                 before_step: Iterable[Callable[[], None]] = (), warn: Callable[[str], None] | None = None,
                 check_scene: Callable | None = None, graph: bool = True):
        """sim: a solver Simulation. before_step: called before every step (TF following, a
        scripted driver). warn: where refusals and solver warnings go (default: kept in
        ``warnings``). check_scene(scene): raises ValueError for a scene this front end cannot run
        (load_scene refuses it). graph: graph replay for scenes loaded later."""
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
        self.scene_listeners: list[Callable] = []  # called with the new Simulation after load_scene
        self.frames_published = 0
        self.steps_run = 0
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
        while not stop.is_set() and (steps is None or done < steps):
            stepped = self.commands.apply(self)
            if self.paused:
                if not stepped:
                    stop.wait(0.005)
                self._pace_origin = (time.perf_counter(), self.sim.time_s)
                continue
            self.step_once()
            done += 1
            self._pace(stop)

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
        self.steps_run += 1
        for w in sim.warnings:
            self.warn(w)
        sim.warnings.clear()
        if self.publish_rate_hz <= 0 or sim.time_s + 1e-9 >= self._next_publish:
            self.publish()

    def publish(self) -> None:
        """Build this step's frame (with particles only if a due sink wants them) and write it to
        every due sink: exactly one device-to-host copy of the particles per frame. The next
        frame is due 1 / publish_rate_hz of simulation time later."""
        t = self.sim.time_s
        if self.publish_rate_hz > 0:
            self._next_publish = t + 1.0 / self.publish_rate_hz
        due = [s for s in self.sinks if sink_due(s, t)]
        if not due:
            return
        frame = self.sim.frame(particles=any(sink_needs_particles(s) for s in due))
        for s in due:
            s.write(frame)
        self.frames_published += 1

    def warn(self, text: str) -> None:
        self._warn(text)

    # --- what commands do --------------------------------------------------------------------
    def reset(self) -> None:
        self.sim.reset()
        self._next_publish = 0.0
        self.publish()

    def load_scene(self, path: str = "", text: str = ""):
        """Build a Simulation from a scene file/name or YAML text on the running device and
        switch to it; any error (SceneError, ValueError) leaves the running one as it was."""
        from ..solver import Simulation

        scene, base = load_scene(path) if path else load_scene_text(text)
        if self.check_scene is not None:
            self.check_scene(scene)
        sim = Simulation(scene, device=str(self.sim.device), base_dir=Path(base), graph=self.graph)
        self.sim = sim
        self._next_publish = 0.0
        for listener in self.scene_listeners:
            listener(sim)
        self.publish()
        return sim

    def close(self) -> None:
        """Give every sink the final frame (sinks with finish(frame), e.g. the NPZ of the final
        state), then close them all; a sink that fails to close does not stop the others."""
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

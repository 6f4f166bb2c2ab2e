"""Typed commands to a running simulation, and the queue that carries them across threads.

Whoever receives a request (a ROS callback, a test, a script) builds a command and submits it;
the step loop (runner.py) applies every queued command between two steps, in order, so the
solver is only ever touched from its own thread. ``submit`` returns a Future that resolves to
``Result(ok, message)`` once the command ran; ``put`` is for fire-and-forget inputs (topics).

A refused command (a bad value, an unknown name, a scene that does not load) resolves to
``ok=False`` with the reason and changes nothing; the simulation goes on.
"""

from __future__ import annotations

import queue
from concurrent.futures import Future
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

from ..scene.loader import SceneError

if TYPE_CHECKING:
    from .runner import Runner

MAX_STEPS_PER_REQUEST = 1_000_000


class Result(NamedTuple):
    ok: bool
    message: str = ""


class Command:
    """A request to the simulation. ``apply(runner)`` runs in the step loop's thread."""

    kind = "command"  # the name a refusal is logged under

    def apply(self, runner: "Runner") -> Result:
        raise NotImplementedError


@dataclass(frozen=True)
class SetLive(Command):
    """A live scene setting (solver LIVE_FIELDS), e.g. ambient.temperature_k."""
    path: str
    value: object
    kind = "live"

    def apply(self, runner):
        runner.sim.set_live(self.path, self.value)
        return Result(True, f"{self.path} = {self.value}")


@dataclass(frozen=True)
class SetSourcePose(Command):
    """Move an existing heat source (simulation frame)."""
    name: str
    position_m: tuple
    orientation_xyzw: tuple
    kind = "source_pose"

    def apply(self, runner):
        sim = runner.sim
        if self.name not in {s.name for s in sim.heat_sources}:
            return Result(False, f"heat_sources/{self.name}/pose: no such source")
        sim.set_heat_source(self.name, position_m=list(self.position_m), orientation_xyzw=list(self.orientation_xyzw))
        return Result(True)


@dataclass(frozen=True)
class UpsertSource(Command):
    """Every setting of a heat source at once (a scene-schema HeatSource dict); a new name adds one."""
    spec: dict
    kind = "source"

    def apply(self, runner):
        sim, spec = runner.sim, self.spec
        name = spec["name"]
        if name in {s.name for s in sim.heat_sources}:
            sim.set_heat_source(name, **{k: v for k, v in spec.items() if k not in ("name", "pose")}, **spec["pose"])
            return Result(True, f"heat source {name} changed")
        sim.add_heat_source(spec)
        return Result(True, f"heat source {name} added")


@dataclass(frozen=True)
class ColliderPose(Command):
    """A collider's target pose (simulation frame), reached by interpolation; stamp_s None: now."""
    name: str
    position_m: tuple
    orientation_xyzw: tuple | None
    stamp_s: float | None = None
    kind = "collider_pose"

    def apply(self, runner):
        runner.sim.set_collider_pose(self.name, list(self.position_m),
                                     None if self.orientation_xyzw is None else list(self.orientation_xyzw),
                                     stamp_s=self.stamp_s)
        return Result(True)


@dataclass(frozen=True)
class Teleport(Command):
    """Place a collider at a pose at once, at rest."""
    name: str
    position_m: tuple
    orientation_xyzw: tuple | None
    kind = "collider_teleport"

    def apply(self, runner):
        runner.sim.teleport_collider(self.name, list(self.position_m),
                                     None if self.orientation_xyzw is None else list(self.orientation_xyzw))
        return Result(True, f"collider {self.name} at {list(self.position_m)}")


@dataclass(frozen=True)
class Pause(Command):
    paused: bool
    kind = "pause"

    def apply(self, runner):
        runner.paused = bool(self.paused)
        return Result(True, "paused" if self.paused else "running")


@dataclass(frozen=True)
class Step(Command):
    """Run `steps` steps now (only while paused), publishing as running would."""
    steps: int
    kind = "step"

    def apply(self, runner):
        if not runner.paused:
            return Result(False, "step works only while paused (call pause with data: true)")
        if not 0 < self.steps <= MAX_STEPS_PER_REQUEST:
            return Result(False, f"steps must be in 1..{MAX_STEPS_PER_REQUEST}, got {self.steps}")
        for _ in range(self.steps):
            runner.step_once()
        return Result(True, f"stepped {self.steps}; t = {runner.sim.time_s:.6f} s")


@dataclass(frozen=True)
class Reset(Command):
    kind = "reset"

    def apply(self, runner):
        runner.reset()
        return Result(True, "reset to the scene's initial state")


@dataclass(frozen=True)
class LoadScene(Command):
    """Replace the running scene by a file (path or built-in name) or YAML text; exactly one."""
    path: str = ""
    text: str = ""
    kind = "load_scene"

    def apply(self, runner):
        if bool(self.path) == bool(self.text):
            return Result(False, "give exactly one of scene_path and scene_yaml")
        try:
            sim = runner.load_scene(self.path, self.text)
        except (SceneError, ValueError) as e:
            return Result(False, f"scene refused, the running one goes on: {e}")
        return Result(True, f"loaded {sim.scene.name}: {sim.state.n} particles")


class CommandQueue:
    """Commands from any thread to the step loop's; applied in submission order."""

    def __init__(self):
        self._q: queue.Queue = queue.Queue()

    def submit(self, cmd: Command) -> Future:
        """Queue `cmd`; the Future resolves to its Result once the step loop applied it."""
        fut: Future = Future()
        self._q.put((cmd, fut))
        return fut

    def put(self, cmd: Command) -> None:
        """Queue `cmd` with no one waiting for its result (a refusal is still logged)."""
        self._q.put((cmd, None))

    def __len__(self) -> int:
        return self._q.qsize()

    def apply(self, runner: "Runner") -> bool:
        """Apply every queued command (step loop thread). Returns whether any ran steps."""
        stepped = False
        while True:
            try:
                cmd, fut = self._q.get_nowait()
            except queue.Empty:
                return stepped
            try:
                result = cmd.apply(runner)
            except (ValueError, KeyError) as e:  # SceneError and the solver's command errors included
                reason = getattr(e, "reason", None) if isinstance(cmd, SetLive) else None
                result = Result(False, reason or str(e).strip("'\""))
            if not result.ok:
                runner.warn(f"rejected {cmd.kind}: {result.message}")
            stepped |= isinstance(cmd, Step) and result.ok
            if fut is not None:
                fut.set_result(result)

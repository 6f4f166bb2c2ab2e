"""Typed commands to a running simulation, and the queue that carries them across threads.

Whoever receives a request (a ROS callback, a test, a script) builds a command and submits it;
the step loop (runner.py) applies every queued command between two steps, in order, so the
solver is only ever touched from its own thread. ``submit`` returns a Future that resolves to
``Result(ok, message)`` once the command ran; ``put`` is for fire-and-forget inputs (topics).

A refused command (a bad value, an unknown name, a scene that does not load) resolves to
``ok=False`` with the reason and changes nothing; the simulation goes on.
"""

from __future__ import annotations

import threading
from collections import deque
from concurrent.futures import Future
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

from ..scene.loader import SceneError
from ..scene.schema import HeatSource
from .limits import sources_budget_error

if TYPE_CHECKING:
    from .runner import Runner


class Result(NamedTuple):
    ok: bool
    message: str = ""


class Command:
    """A request to the simulation. ``apply(runner)`` runs in the step loop's thread."""

    kind = "command"  # the name a refusal is logged under

    @property
    def coalesce_key(self):
        """Commands with the same key, queued with ``put`` before the loop applies them, are one:
        the last wins (a flood of poses costs one command a step). None: never coalesced."""
        return None

    def apply(self, runner: "Runner") -> Result:
        raise NotImplementedError


@dataclass(frozen=True)
class SetLive(Command):
    """A live scene setting (solver LIVE_FIELDS), e.g. ambient.temperature_k."""
    path: str
    value: object
    kind = "live"

    @property
    def coalesce_key(self):
        return (self.kind, self.path)

    def apply(self, runner):
        runner.sim.set_live(self.path, self.value)
        runner.notify_live([self.path])
        return Result(True, f"{self.path} = {self.value}")


@dataclass(frozen=True)
class SetSourcePose(Command):
    """Move an existing heat source (simulation frame)."""
    name: str
    position_m: tuple
    orientation_xyzw: tuple
    kind = "source_pose"

    @property
    def coalesce_key(self):
        return (self.kind, self.name)

    def apply(self, runner):
        sim = runner.sim
        if self.name not in {s.name for s in sim.heat_sources}:
            return Result(False, f"heat_sources/{self.name}/pose: no such source")
        sim.set_heat_source(self.name, position_m=list(self.position_m), orientation_xyzw=list(self.orientation_xyzw))
        runner.state_changed()
        return Result(True)


@dataclass(frozen=True)
class UpsertSource(Command):
    """Every setting of a heat source at once (a scene-schema HeatSource dict); a new name adds one."""
    spec: dict
    kind = "source"

    @property
    def coalesce_key(self):
        return (self.kind, self.spec.get("name"))

    def apply(self, runner):
        sim, spec = runner.sim, self.spec
        name = spec["name"]
        others = [s for s in sim.heat_sources if s.name != name]
        # the sources as they would be (the schema's defaults for what the spec leaves out)
        why = sources_budget_error(others + [HeatSource.model_validate(spec)], runner.limits)
        if why:
            return Result(False, f"heat source {name}: {why}")
        if len(others) < len(sim.heat_sources):
            sim.set_heat_source(name, **{k: v for k, v in spec.items() if k not in ("name", "pose")}, **spec["pose"])
            runner.state_changed()
            return Result(True, f"heat source {name} changed")
        sim.add_heat_source(spec)
        runner.state_changed()
        return Result(True, f"heat source {name} added")


@dataclass(frozen=True)
class RemoveSource(Command):
    """Remove a heat source (it stops shining from the next step)."""
    name: str
    kind = "remove_source"

    def apply(self, runner):
        runner.sim.remove_heat_source(self.name)
        runner.state_changed()
        return Result(True, f"heat source {self.name} removed")


@dataclass(frozen=True)
class ColliderPose(Command):
    """A collider's target pose (simulation frame), reached by interpolation; stamp_s None: now."""
    name: str
    position_m: tuple
    orientation_xyzw: tuple | None
    stamp_s: float | None = None
    kind = "collider_pose"

    @property
    def coalesce_key(self):
        return (self.kind, self.name)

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
        runner.state_changed()
        return Result(True, f"collider {self.name} at {list(self.position_m)}")


@dataclass(frozen=True)
class Pause(Command):
    paused: bool
    kind = "pause"

    def apply(self, runner):
        if not self.paused:
            runner.cancel_steps("cancelled by pause(false): running on")
        runner.paused = bool(self.paused)
        return Result(True, "paused" if self.paused else "running")


@dataclass(frozen=True)
class Step(Command):
    """Run `steps` steps (only while paused), publishing as running would. The loop runs them one
    at a time between its command checks, so pause, reset and a shutdown get through within one
    step; the future resolves when the last has run (or when they are cancelled)."""
    steps: int
    timeout_s: float | None = None  # the loop cancels what is left after this long (wall time)
    kind = "step"

    def apply(self, runner, future=None):
        if not runner.paused:
            return Result(False, "step works only while paused (call pause with data: true)")
        cap = runner.limits.max_steps_per_request
        if not 0 < self.steps <= cap:
            return Result(False, f"steps must be in 1..{cap} (max_steps_per_request), got {self.steps}")
        if runner.step_request is not None:
            return Result(False, "a step request is running; wait for it, or cancel it with pause or reset")
        runner.request_steps(self.steps, future, self.timeout_s)
        return None  # resolved by the runner when done


@dataclass(frozen=True)
class CancelSteps(Command):
    """End a running step request now (its future says how many steps ran)."""
    why: str = "cancelled"
    kind = "cancel_steps"

    def apply(self, runner):
        runner.cancel_steps(self.why)
        return Result(True, self.why)


@dataclass(frozen=True)
class Reset(Command):
    kind = "reset"

    def apply(self, runner):
        runner.cancel_steps("cancelled by reset")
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
        except MemoryError:
            return Result(False, "scene refused, the running one goes on: out of memory while building it")
        return Result(True, f"loaded {sim.scene.name}: {sim.state.n} particles")


@dataclass(frozen=True)
class EditScene(Command):
    """Add an object or a collider to the scene ({"objects": fields} / {"colliders": fields}) or
    remove one by name; the scene is rebuilt and starts again at t = 0."""
    add: dict | None = None
    remove: str | None = None
    kind = "edit_scene"

    def apply(self, runner):
        runner.cancel_steps("cancelled by a scene edit")
        try:
            sim = runner.edit_scene(self.add, self.remove)
        except (SceneError, ValueError) as e:
            return Result(False, f"scene not changed: {getattr(e, 'reason', None) or e}")
        return Result(True, f"{sim.scene.name}: {sim.state.n} particles")


class CommandQueue:
    """Commands from any thread to the step loop's; applied in submission order. Fire-and-forget
    commands with a coalesce_key replace a queued one of the same key (keeping its place)."""

    def __init__(self):
        self._lock = threading.Lock()
        self._items: deque = deque()  # [cmd, future] slots
        self._slots: dict = {}  # coalesce key -> its queued slot
        self.coalesced = 0  # commands replaced by a later one before they ran

    def submit(self, cmd: Command) -> Future:
        """Queue `cmd`; the Future resolves to its Result once the step loop applied it."""
        fut: Future = Future()
        with self._lock:
            self._items.append([cmd, fut])
        return fut

    def put(self, cmd: Command) -> None:
        """Queue `cmd` with no one waiting for its result (a refusal is still logged)."""
        key = cmd.coalesce_key
        with self._lock:
            slot = self._slots.get(key) if key is not None else None
            if slot is not None:
                slot[0] = cmd
                self.coalesced += 1
                return
            slot = [cmd, None]
            self._items.append(slot)
            if key is not None:
                self._slots[key] = slot

    def _take_all(self) -> list:
        with self._lock:
            items = list(self._items)
            self._items.clear()
            self._slots.clear()
        return items

    def refuse_all(self, why: str) -> None:
        """Answer every queued command with a refusal (the loop is ending): no caller waits for
        a command that will never run."""
        for _, fut in self._take_all():
            if fut is not None and not fut.done():
                fut.set_result(Result(False, why))

    def __len__(self) -> int:
        with self._lock:
            return len(self._items)

    def apply(self, runner: "Runner") -> None:
        """Apply every queued command (step loop thread). Nothing a command raises escapes: it is
        answered (and logged) as a refusal with its reason, and the loop goes on."""
        for cmd, fut in self._take_all():
            try:
                result = cmd.apply(runner, fut) if isinstance(cmd, Step) else cmd.apply(runner)
            except (ValueError, KeyError) as e:  # SceneError and the solver's command errors included
                reason = getattr(e, "reason", None) if isinstance(cmd, SetLive) else None
                result = Result(False, short_text(reason or str(e).strip("'\"")))
            except Exception as e:  # noqa: BLE001 - whatever it is, answer it; the loop must not die
                result = Result(False, f"{cmd.kind} failed: {type(e).__name__}: {short_text(str(e))}")
            if result is None:  # a step request: the runner resolves its future
                continue
            if not result.ok:
                runner.warn(f"rejected {cmd.kind}: {result.message}")
            if fut is not None:
                fut.set_result(result)


def short_text(text: str, limit: int = 2000) -> str:
    """A message kept to `limit` characters (a refusal quotes at most that much of anything)."""
    return text if len(text) <= limit else text[:limit] + f"... ({len(text) - limit} more characters)"

"""Where frames go: the FrameSink protocol, and sinks for CSV (the melt curve) and NPZ (states).

A sink has ``write(frame)`` and ``close()``. Optionally:
- ``due(time_s) -> bool``: whether it wants a frame at this simulation time (a rate of its own);
  the runner builds no frame when no sink is due;
- ``needs_particles: bool`` (default True): False for sinks that read only stats, bodies and
  colliders, so a frame for them alone copies no particles;
- ``wants_surfaces(time_s) -> bool`` (default False): whether this frame should carry the ice and
  water iso-surfaces (solver/surfaces.py; built on the device only when a due sink wants them);
- ``finish(frame)``: called once with the final frame before ``close()``.

The ROS publisher and the bag (ros/), and rerun (viz/), are sinks of the same shape.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np

from ..solver.frame import Frame
from ..solver.stats import CSV_COLUMNS


@runtime_checkable
class FrameSink(Protocol):
    def write(self, frame: Frame) -> None: ...

    def close(self) -> None: ...


def sink_due(sink, time_s: float) -> bool:
    due = getattr(sink, "due", None)
    return True if due is None else bool(due(time_s))


def sink_needs_particles(sink) -> bool:
    return bool(getattr(sink, "needs_particles", True))


def sink_wants_surfaces(sink, time_s: float) -> bool:
    wants = getattr(sink, "wants_surfaces", None)
    return False if wants is None else bool(wants(time_s))


class RateGate:
    """Due once per 1 / rate_hz of simulation time (rate_hz <= 0: never): the surfaces' own rate
    in the node's publisher and the headless bag. The rate is given at each call, so a live
    parameter takes effect at once."""

    def __init__(self):
        self._next = -1.0

    def due(self, time_s: float, rate_hz: float) -> bool:
        return rate_hz > 0 and time_s + 1e-9 >= self._next

    def take(self, time_s: float, rate_hz: float) -> bool:
        """due(), and if so the next is 1 / rate_hz later."""
        if not self.due(time_s, rate_hz):
            return False
        self._next = time_s + 1.0 / rate_hz
        return True

    def reset(self) -> None:
        self._next = -1.0


class CsvSink:
    """One row of statistics per frame (stats.csv: solver.stats.CSV_COLUMNS)."""

    needs_particles = False

    def __init__(self, path: str | Path, columns=CSV_COLUMNS):
        self.path = Path(path)
        self._file = open(self.path, "w", newline="")
        self._w = csv.DictWriter(self._file, fieldnames=list(columns), extrasaction="ignore")
        self._w.writeheader()
        self.rows = 0

    def write(self, frame: Frame) -> None:
        self._w.writerow(frame.stats.as_dict())
        self.rows += 1

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()


def write_npz(path: str | Path, frame: Frame) -> None:
    """The frame's particles (frame.PARTICLE_FIELDS names) and its time, compressed."""
    p = frame.particles
    if p is None:
        raise ValueError("the frame has no particles")
    np.savez_compressed(path, time_s=np.float64(frame.time_s), step=np.int64(frame.step), **p)


class NpzSink:
    """Particle states as .npz: the final state (``final_state.npz`` in `folder`), and with
    every_frame, one ``frame_<step>.npz`` per frame written."""

    def __init__(self, folder: str | Path, every_frame: bool = False, final_name: str = "final_state.npz"):
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.every_frame = every_frame
        self.needs_particles = every_frame
        self.final_name = final_name
        self.written: list[Path] = []

    def due(self, time_s: float) -> bool:
        return self.every_frame

    def write(self, frame: Frame) -> None:
        if self.every_frame:
            path = self.folder / f"frame_{frame.step:08d}.npz"
            write_npz(path, frame)
            self.written.append(path)

    def finish(self, frame: Frame) -> None:
        path = self.folder / self.final_name
        write_npz(path, frame)
        self.written.append(path)

    def close(self) -> None:
        pass


class CallbackSink:
    """Calls fn(frame) for every frame (tests, progress bars, scripts)."""

    def __init__(self, fn, needs_particles: bool = False):
        self.fn = fn
        self.needs_particles = needs_particles

    def write(self, frame: Frame) -> None:
        self.fn(frame)

    def close(self) -> None:
        pass

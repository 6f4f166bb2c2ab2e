"""Visual logging with rerun (0.41): particles, ice bodies, heat sources and melt curves on a
`sim_time` timeline, at a rate of its own (``rate_hz``, in simulation time) independent of the
step rate. Sinks: save to .rrd, spawn a viewer, serve for a viewer to connect later (any mix).

Colours: by temperature, a linear ramp over ``temperature_range_k`` (default 253.15-293.15 K,
so white is 0 degC): blue at the low end -> white at the midpoint -> red at the high end, clamped
outside; or by phase: ice light blue, water deep blue, rigid grey. Constant attributes (the
particle radius, the phase palette's legend) are logged once, static; a blueprint lays out the 3D view beside the plots.
"""

from __future__ import annotations

import uuid
from pathlib import Path

import numpy as np

from ..solver.transforms import axis_z

FORCE_ARROW_M_PER_N = 0.02  # length of a collider's force arrow per newton [m/N]
PHASE_COLORS = np.array([[170, 220, 255], [30, 90, 220], [150, 150, 150]], dtype=np.uint8)  # ice, water, rigid


def temperature_colors(t_k: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """Blue -> white -> red over [lo, hi] (clamped); uint8 RGB."""
    u = np.clip((np.asarray(t_k, np.float64) - lo) / max(hi - lo, 1e-9), 0.0, 1.0)
    rgb = np.empty((len(u), 3))
    cold = u < 0.5
    w = u[cold] * 2.0  # 0 blue .. 1 white
    rgb[cold] = np.stack([w, w, np.ones_like(w)], axis=1)
    h = (u[~cold] - 0.5) * 2.0  # 0 white .. 1 red
    rgb[~cold] = np.stack([np.ones_like(h), 1 - h, 1 - h], axis=1)
    return np.round(rgb * 255).astype(np.uint8)


class RerunLogger:
    def __init__(self, application_id: str = "ice_melt_sim", save: str | None = None, spawn: bool = False,
                 serve: bool = False, rate_hz: float = 20.0, color_by: str = "temperature",
                 temperature_range_k: tuple[float, float] = (253.15, 293.15), voxel_size_m: float = 0.005,
                 bind: str = "127.0.0.1"):
        """serve: host a gRPC proxy that viewers connect to later (``rerun URL``), listening on
        `bind` only (default loopback; the SDK's own server listens on every interface)."""
        import rerun as rr
        import rerun.blueprint as rrb

        if color_by not in ("temperature", "phase"):
            raise ValueError(f"color_by must be temperature or phase, got {color_by!r}")
        self.rr = rr
        self.application_id = application_id
        self.save = save
        self.spawn = spawn
        self.url = None
        self._server = None
        if serve:
            self._server, self.url = start_grpc_proxy(bind)
        self.blueprint = rrb.Blueprint(rrb.Horizontal(
            rrb.Spatial3DView(origin="/world", name="scene"),
            rrb.Vertical(rrb.TimeSeriesView(origin="/plots/mass", name="ice and water mass [kg]"),
                         rrb.TimeSeriesView(origin="/plots/melt_rate", name="melt rate [kg/s]"),
                         rrb.TimeSeriesView(origin="/plots/energy_in", name="energy in [J]"),
                         rrb.TimeSeriesView(origin="/plots/colliders", name="collider force [N], heat flow [W]")),
            column_shares=[3, 2]))
        self.rate_hz = rate_hz
        self.color_by = color_by
        self.t_range = temperature_range_k
        self.voxel_size_m = voxel_size_m
        self.frames = 0
        self.episode = 0
        self._open(0)

    def _open(self, episode: int) -> None:
        """A recording for one episode (a run from a reset): its own recording id, and with save,
        its own file (PATH for the first, PATH with .<k> before the suffix after the k-th reset)."""
        rr = self.rr
        self.rec = rr.RecordingStream(self.application_id, recording_id=f"{uuid.uuid4()}-episode-{episode}")
        sinks = []
        if self.save:
            p = Path(self.save)
            path = p if episode == 0 else p.with_name(f"{p.stem}.{episode}{p.suffix}")
            sinks.append(rr.FileSink(str(path)))
        if self.url:
            sinks.append(rr.GrpcSink(self.url))
        if sinks:
            self.rec.set_sinks(*sinks, default_blueprint=self.blueprint)
        if self.spawn:
            self.rec.spawn(default_blueprint=self.blueprint)
        self._next = -1.0
        rr.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True, recording=self.rec)
        rr.log("world/particles", rr.Points3D.from_fields(radii=0.5 * self.voxel_size_m), static=True,
               recording=self.rec)
        rr.log("episode", rr.TextDocument(f"episode {episode}"), static=True, recording=self.rec)
        for k, name in enumerate(("ice", "water")):
            rr.log(f"plots/mass/{name}", rr.SeriesLines(colors=PHASE_COLORS[k], names=name), static=True,
                   recording=self.rec)

    def new_episode(self, episode: int) -> None:
        """The simulation was reset (or a scene loaded): close this episode's recording, open the
        next, so that no recording holds two runs on one timeline."""
        self.rec.flush()
        self.rec.disconnect()
        self.episode = episode
        self._open(episode)

    needs_particles = True

    @classmethod
    def from_spec(cls, spec: str, **kw) -> "RerunLogger":
        """A logger from a comma-separated sink list: save:PATH.rrd, spawn, serve (any mix)."""
        sinks = [x.strip() for x in spec.split(",") if x.strip()]
        bad = [x for x in sinks if not (x.startswith("save:") or x in ("spawn", "serve"))]
        if bad or not sinks:
            raise ValueError(f"rerun sinks must be save:PATH, spawn or serve, got {bad or spec!r}")
        save = next((x[5:] for x in sinks if x.startswith("save:")), None)
        return cls(save=save, spawn="spawn" in sinks, serve="serve" in sinks, **kw)

    def due(self, t: float) -> bool:
        return self.rate_hz <= 0 or t + 1e-9 >= self._next

    def write(self, frame) -> bool:
        """Log one frame (solver Frame: particles, bodies, heat sources, stats, colliders) if it
        is due (rate_hz in simulation time). The frame owns its arrays, so what rerun keeps a
        reference to is never overwritten by a later step."""
        t = frame.time_s
        if not self.due(t):
            return False
        rr = self.rr
        self._next = t + (1.0 / self.rate_hz if self.rate_hz > 0 else 0.0)
        rec = self.rec
        rr.set_time("sim_time", duration=float(t), recording=rec)
        if frame.particles is not None:
            p = frame.particles
            phase = np.asarray(p["phase"])
            colors = (PHASE_COLORS[np.clip(phase, 0, 2)] if self.color_by == "phase"
                      else temperature_colors(p["temperature_k"], *self.t_range))
            rr.log("world/particles", rr.Points3D(np.asarray(p["position"], np.float32), colors=colors), recording=rec)
        for b in frame.bodies:
            rr.log(f"world/bodies/{b.id}", rr.Transform3D(translation=b.center_of_mass_m,
                                                          quaternion=rr.Quaternion(xyzw=b.orientation_xyzw)),
                   rr.Points3D([[0.0, 0.0, 0.0]], labels=[f"body {b.id}"], radii=0.002), recording=rec)
        for s in frame.heat_sources:
            rr.log(f"world/heat_sources/{s.name}", rr.Arrows3D(
                origins=[s.pose.position_m], vectors=[0.05 * axis_z(s.pose.orientation_xyzw)],
                colors=[[255, 120, 0] if s.enabled else [120, 120, 120]],
                labels=[f"{s.name} {s.temperature_k:.0f} K {'on' if s.enabled else 'off'}"]), recording=rec)
        for c in frame.colliders:
            f = np.asarray(c.force_n, np.float64)
            rr.log(f"world/colliders/{c.name}", rr.Transform3D(
                translation=c.position_m, quaternion=rr.Quaternion(xyzw=c.orientation_xyzw)), recording=rec)
            # the force on the collider, drawn from its origin at FORCE_ARROW_M_PER_N
            rr.log(f"world/collider_forces/{c.name}", rr.Arrows3D(
                origins=[c.position_m], vectors=[FORCE_ARROW_M_PER_N * f], colors=[[255, 200, 0]],
                labels=[f"{c.name} {np.linalg.norm(f):.2f} N"]), recording=rec)
            for k, axis in enumerate("xyz"):
                rr.log(f"plots/colliders/{c.name}/force_{axis}_n", rr.Scalars(f[k]), recording=rec)
            rr.log(f"plots/colliders/{c.name}/heat_flow_w", rr.Scalars(c.heat_flow_w), recording=rec)
        st = frame.stats
        if st is not None:
            rr.log("plots/mass/ice", rr.Scalars(st.ice_mass_kg), recording=rec)
            rr.log("plots/mass/water", rr.Scalars(st.water_mass_kg), recording=rec)
            rr.log("plots/melt_rate", rr.Scalars(st.melt_rate_kg_s), recording=rec)
            rr.log("plots/energy_in/air", rr.Scalars(st.energy_in_air_j), recording=rec)
            rr.log("plots/energy_in/sources", rr.Scalars(st.energy_in_sources_j), recording=rec)
        self.frames += 1
        return True

    def log_simulation(self, sim) -> bool:
        """Log the simulation's current frame if one is due (a convenience for scripts)."""
        if not self.due(sim.time_s):
            return False
        return self.write(sim.frame())

    def close(self) -> None:
        self.rec.flush()
        self.rec.disconnect()
        if self._server is not None:
            import os
            import signal

            try:
                os.killpg(self._server.pid, signal.SIGTERM)
                self._server.wait(timeout=10)
            except Exception:  # noqa: BLE001 - a proxy that will not stop is killed
                self._server.kill()
            self._server = None


def start_grpc_proxy(bind: str, timeout_s: float = 20.0):
    """Start the rerun CLI's gRPC proxy (``rerun --serve-grpc``, shipped in the rerun-sdk wheel)
    listening on `bind` at a free port; return (process, URL for loggers and viewers)."""
    import shutil
    import socket
    import subprocess
    import sys
    import time
    from pathlib import Path

    import importlib.util

    spec = importlib.util.find_spec("rerun_cli")  # the binary itself (the `rerun` script wraps it)
    exe = Path(spec.origin).parent / "rerun" if spec and spec.origin else Path(sys.executable).parent / "rerun"
    exe = str(exe) if exe.exists() else shutil.which("rerun")
    if exe is None:
        raise RuntimeError("the rerun CLI is not installed (it comes with rerun-sdk)")
    with socket.socket(socket.AF_INET6 if ":" in bind else socket.AF_INET) as s:
        s.bind((bind, 0))
        port = s.getsockname()[1]
    # its own process group, so that stopping it stops whatever it started
    proc = subprocess.Popen([exe, "--serve-grpc", "--bind", bind, "--port", str(port)], stdin=subprocess.DEVNULL,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    host = "127.0.0.1" if bind in ("0.0.0.0", "::") else bind
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if proc.poll() is not None:
            raise RuntimeError(f"rerun --serve-grpc exited ({proc.returncode}) on {bind}:{port}")
        try:
            with socket.create_connection((host, port), timeout=0.5):
                return proc, f"rerun+http://{host if ':' not in host else f'[{host}]'}:{port}/proxy"
        except OSError:
            time.sleep(0.1)
    proc.kill()
    raise RuntimeError(f"rerun --serve-grpc did not listen on {bind}:{port} within {timeout_s:g} s")

"""Visual logging with rerun (0.41): particles, ice bodies, heat sources and melt curves on a
`sim_time` timeline, at a rate of its own (``rate_hz``, in simulation time) independent of the
step rate. Sinks: save to .rrd, spawn a viewer, serve for a viewer to connect later (any mix).

Colours (viz/colors.py): by default phase first, then temperature within the phase (ice deep blue
-> white-blue at the melting point, water cyan -> blue, rigid grey, heaters orange), with the
legend logged as a text document beside the view; or the older temperature ramp over
``temperature_range_k``; or phase alone. With ``surfaces`` (or a frame that carries them), the
ice and water iso-surfaces are logged as ``Mesh3D`` with vertex normals: ice translucent light
blue, water deeper blue. Constant attributes (the particle radius, the legend) are logged once,
static; a blueprint lays out the 3D view beside the plots.
"""

from __future__ import annotations

import uuid
from pathlib import Path

import numpy as np

from ..solver.transforms import axis_z
from .colors import COLOR_MODES, HEATER_ORANGE, LEGEND_MD, PHASE_COLORS, SURFACE_RGBA, particle_colors
from .colors import temperature_colors  # noqa: F401 - (re-exported: the older map's home was here)

FORCE_ARROW_M_PER_N = 0.02  # length of a collider's force arrow per newton [m/N]


class RerunLogger:
    def __init__(self, application_id: str = "ice_melt_sim", save: str | None = None, spawn: bool = False,
                 serve: bool = False, rate_hz: float = 20.0, color_by: str = "phase_temperature",
                 temperature_range_k: tuple[float, float] = (253.15, 293.15), voxel_size_m: float = 0.005,
                 bind: str = "127.0.0.1", surfaces: bool = False):
        """serve: host a gRPC proxy that viewers connect to later (``rerun URL``), listening on
        `bind` only (default loopback; the SDK's own server listens on every interface).
        surfaces: ask for the ice and water iso-surfaces with every frame it logs."""
        import rerun as rr
        import rerun.blueprint as rrb

        if color_by not in COLOR_MODES:
            raise ValueError(f"color_by must be one of {', '.join(COLOR_MODES)}, got {color_by!r}")
        self.surfaces = bool(surfaces)
        self.rr = rr
        self.application_id = application_id
        self.save = save
        self.spawn = spawn
        self.url = None
        self._server = None
        if serve:
            self._server, self.url = start_grpc_proxy(bind)
        self.blueprint = rrb.Blueprint(rrb.Horizontal(
            rrb.Vertical(rrb.Spatial3DView(origin="/world", name="scene"),
                         rrb.TextDocumentView(origin="/legend", name="colours"), row_shares=[6, 1]),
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
        rr.log("legend", rr.TextDocument(LEGEND_MD, media_type=rr.MediaType.MARKDOWN), static=True,
               recording=self.rec)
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

    def wants_surfaces(self, t: float) -> bool:
        return self.surfaces and self.due(t)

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
            colors = particle_colors(self.color_by, p["phase"], p["temperature_k"], frame.roles,
                                     frame.melting_point_k, self.t_range)
            rr.log("world/particles", rr.Points3D(np.asarray(p["position"], np.float32), colors=colors), recording=rec)
        if frame.surfaces is not None:
            self.log_surfaces(frame.surfaces)
        for b in frame.bodies:
            rr.log(f"world/bodies/{b.id}", rr.Transform3D(translation=b.center_of_mass_m,
                                                          quaternion=rr.Quaternion(xyzw=b.orientation_xyzw)),
                   rr.Points3D([[0.0, 0.0, 0.0]], labels=[f"body {b.id}"], radii=0.002), recording=rec)
        for s in frame.heat_sources:
            rr.log(f"world/heat_sources/{s.name}", rr.Arrows3D(
                origins=[s.pose.position_m], vectors=[0.05 * axis_z(s.pose.orientation_xyzw)],
                colors=[HEATER_ORANGE if s.enabled else [120, 120, 120]],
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
            if st.n_drained:  # (water left through the domain's open faces: its plots from the first drop on)
                rr.log("plots/mass/drained", rr.Scalars(st.drained_mass_kg), recording=rec)
                rr.log("plots/energy_in/drains", rr.Scalars(st.energy_in_drains_j), recording=rec)
        self.frames += 1
        return True

    def log_surfaces(self, surfaces: dict) -> None:
        """One Mesh3D per phase (solver.surfaces.Mesh), at the current time; an empty phase clears
        its entity (the last ice melted)."""
        rr = self.rr
        for name, mesh in surfaces.items():
            path = f"world/surfaces/{name}"
            if mesh.n_triangles == 0:
                rr.log(path, rr.Clear(recursive=False), recording=self.rec)
                continue
            rgba = np.asarray(SURFACE_RGBA.get(name, (200, 200, 200, 255)), np.uint8)
            rr.log(path, rr.Mesh3D(vertex_positions=mesh.vertices, triangle_indices=mesh.triangles,
                                   vertex_normals=mesh.normals, albedo_factor=rgba), recording=self.rec)

    def log_simulation(self, sim) -> bool:
        """Log the simulation's current frame if one is due (a convenience for scripts)."""
        if not self.due(sim.time_s):
            return False
        return self.write(sim.frame(surfaces=self.surfaces))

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

"""The colour map every view uses (rerun, the docs' pictures, RViz markers): phase first, then
temperature within the phase, so that what a particle *is* reads before how warm it is.

- ice: deep blue at ``ice_span_k`` below the melting point T_m (and colder) -> white-blue at T_m;
- water: cyan at T_m -> blue at ``water_span_k`` above T_m (and warmer);
- rigid objects: neutral grey, whatever their temperature (a 293 K tray is not a heater);
- heaters (rigid objects or colliders held above the air's temperature: hot plates, heated
  fingers) and heat sources: orange.

Ice at T_m and water at T_m differ (white-blue against cyan), so a melt front is visible even
where everything is at 0 degC. The surfaces: ice translucent light blue, water deeper blue.
"""

from __future__ import annotations

import numpy as np

from ..solver.frame import ROLE_HEATER
from . import COLOR_MODES

ICE_COLD = np.array([25, 60, 170])  # deep blue
ICE_AT_MELT = np.array([220, 238, 255])  # white-blue
WATER_AT_MELT = np.array([60, 215, 235])  # cyan
WATER_WARM = np.array([25, 70, 205])  # blue
RIGID_GREY = np.array([150, 150, 150])
HEATER_ORANGE = np.array([255, 140, 0])
# iso-surfaces (RGBA): ice translucent light blue, water a deeper, less translucent blue
SURFACE_RGBA = {"ice": (170, 215, 255, 150), "water": (40, 100, 225, 190), "rigid": (150, 150, 150, 255)}
# the docs' pictures (viz/render.py) composite every layer a ray crosses: a pool is two water
# surfaces deep, so they draw water and rigid objects more see-through than a live viewer does
PICTURE_RGBA = {"ice": (175, 215, 255, 170), "water": (40, 100, 225, 105), "rigid": (150, 150, 150, 90)}

LEGEND_MD = """\
**Colours: phase first, then temperature**

- **ice**: deep blue (30 K or more below the melting point) → white-blue (at the melting point)
- **water**: cyan (at the melting point) → blue (60 K or more above it)
- **rigid objects**: grey, whatever their temperature
- **heaters** (objects and colliders held above the air's temperature) and **heat sources**: orange
- surfaces: ice translucent light blue, water deeper blue
"""


def _ramp(a: np.ndarray, b: np.ndarray, u: np.ndarray) -> np.ndarray:
    u = np.clip(u, 0.0, 1.0)[:, None]
    return a[None, :] * (1.0 - u) + b[None, :] * u


def phase_temperature_colors(phase: np.ndarray, temperature_k: np.ndarray, roles: np.ndarray | None = None,
                             melting_point_k: float = 273.15, ice_span_k: float = 30.0,
                             water_span_k: float = 60.0) -> np.ndarray:
    """(n, 3) uint8 RGB of the map above; roles: frame.ROLE_* per particle (None: all plain)."""
    phase = np.asarray(phase)
    t = np.asarray(temperature_k, np.float64)
    out = np.empty((len(phase), 3))
    ice, water = phase == 0, phase == 1
    out[ice] = _ramp(ICE_COLD, ICE_AT_MELT, 1.0 - (melting_point_k - t[ice]) / ice_span_k)
    out[water] = _ramp(WATER_AT_MELT, WATER_WARM, (t[water] - melting_point_k) / water_span_k)
    rigid = ~(ice | water)
    out[rigid] = RIGID_GREY
    if roles is not None and len(roles) == len(phase):
        out[rigid & (np.asarray(roles) == ROLE_HEATER)] = HEATER_ORANGE
    return np.round(out).astype(np.uint8)


def temperature_colors(t_k: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """The older map, kept as an option: blue -> white -> red over [lo, hi] (clamped); uint8 RGB."""
    u = np.clip((np.asarray(t_k, np.float64) - lo) / max(hi - lo, 1e-9), 0.0, 1.0)
    rgb = np.empty((len(u), 3))
    cold = u < 0.5
    w = u[cold] * 2.0  # 0 blue .. 1 white
    rgb[cold] = np.stack([w, w, np.ones_like(w)], axis=1)
    h = (u[~cold] - 0.5) * 2.0  # 0 white .. 1 red
    rgb[~cold] = np.stack([np.ones_like(h), 1 - h, 1 - h], axis=1)
    return np.round(rgb * 255).astype(np.uint8)


PHASE_COLORS = np.array([ICE_AT_MELT, WATER_WARM, RIGID_GREY], dtype=np.uint8)  # ice, water, rigid


def particle_colors(mode: str, phase, temperature_k, roles=None, melting_point_k: float = 273.15,
                    temperature_range_k=(253.15, 293.15)) -> np.ndarray:
    """The colours of one frame's particles in a COLOR_MODES mode."""
    if mode == "phase_temperature":
        return phase_temperature_colors(phase, temperature_k, roles, melting_point_k)
    if mode == "temperature":
        return temperature_colors(temperature_k, *temperature_range_k)
    if mode == "phase":
        return PHASE_COLORS[np.clip(np.asarray(phase), 0, 2)]
    raise ValueError(f"colour mode must be one of {', '.join(COLOR_MODES)}, got {mode!r}")

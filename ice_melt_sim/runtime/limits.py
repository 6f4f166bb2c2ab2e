"""What a client may make the simulation spend: the node's budget (node parameters of the same
names), checked where commands are applied and scenes are loaded."""

from __future__ import annotations

from dataclasses import dataclass, fields


@dataclass
class Limits:
    max_particles: int = 20_000_000  # a scene estimated above this is refused before anything is allocated
    max_heat_sources: int = 16  # sources at once (scene and added by commands)
    max_colliders: int = 16  # colliders of a scene loaded at run time
    max_photons_per_step: int = 2_000_000  # summed over the enabled sources
    max_steps_per_request: int = 100_000  # one step service call (longer runs: several calls, or run unpaused)
    max_discovered_topics: int = 64  # heat-source / collider names found by discovery beyond the scene's
    service_timeout_s: float = 60.0  # the longest a service call waits for the step loop

    @classmethod
    def names(cls) -> list[str]:
        return [f.name for f in fields(cls)]


def sources_budget_error(sources, limits: Limits) -> str | None:
    """Why a set of heat sources (schema HeatSource) exceeds the budget (count, photons per step
    of the enabled ones), or None: a scene's, or the running one's after a command."""
    if len(sources) > limits.max_heat_sources:
        return f"{len(sources)} heat sources > max_heat_sources={limits.max_heat_sources}"
    photons = sum(h.photons_per_step for h in sources if h.enabled)
    if photons > limits.max_photons_per_step:
        return f"{photons} photons per step in all > max_photons_per_step={limits.max_photons_per_step}"
    return None


def scene_budget_error(scene, limits: Limits) -> str | None:
    """Why `scene` exceeds the budget (sources, photons, colliders), or None. The particle
    estimate is the Simulation's own check (solver.simulation.check_memory)."""
    why = sources_budget_error(scene.heat_sources, limits)
    if why:
        return f"heat_sources: {why}"
    if len(scene.colliders) > limits.max_colliders:
        return f"colliders: {len(scene.colliders)} colliders > max_colliders={limits.max_colliders}"
    return None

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


def scene_budget_error(scene, limits: Limits) -> str | None:
    """Why `scene` exceeds the budget (sources, photons, colliders), or None. The particle
    estimate is the Simulation's own check (solver.simulation.check_memory)."""
    if len(scene.heat_sources) > limits.max_heat_sources:
        return f"heat_sources: {len(scene.heat_sources)} sources > max_heat_sources={limits.max_heat_sources}"
    photons = sum(h.photons_per_step for h in scene.heat_sources if h.enabled)
    if photons > limits.max_photons_per_step:
        return f"heat_sources: {photons} photons per step > max_photons_per_step={limits.max_photons_per_step}"
    if len(scene.colliders) > limits.max_colliders:
        return f"colliders: {len(scene.colliders)} colliders > max_colliders={limits.max_colliders}"
    return None

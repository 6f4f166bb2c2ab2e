"""The paper's six result scenes (Figs. 5-10) at the paper's particle counts: one switch per scene
(``ice-melt-sim run SCENE --paper-scale``, the node's ``paper_scale`` parameter), which applies
the overrides below before any ``--set`` of the user's.

The built-in scene files are sized for a CPU (the tests build each at 1 cm); these overrides make
the counts the paper states (Sec. 8 and the captions), for a GPU. ``particles`` are the paper's
figures, by what it counts: ice for most, ice / glass / water for Fig. 7, all for Fig. 9.
``bench/bench_paper.py`` runs them beside the paper's own times; test_paper_scale.py checks that
each preset voxelises to the paper's counts within 15 %.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PaperScene:
    figure: int
    overrides: tuple[str, ...]
    particles: dict  # what the paper counts -> its count ("ice", "rigid", "water" or "total")
    paper_ms_per_step: str  # the paper's time per step on a GeForce GTX 470 (its step length is not stated)
    shows: str  # what the paper's figure shows, for the benchmark's and the docs' tables


PAPER_SCALE = {
    "large_melt": PaperScene(5, (), {"ice": 240_000}, "37",
                             "an ice dragon melting in warm air; meltwater drops running off"),
    "icicle": PaperScene(6, ("voxel_size_m=0.0005",), {"ice": 102_000}, "14",
                         "icicles melting in air; meltwater runs down and forms drops at the tips"),
    "pour_into_glass": PaperScene(
        7, ("voxel_size_m=0.00125", "objects.0.shape.wall_thickness_m=0.0035", "emitters.0.flow_rate_kg_s=0.16"),
        {"ice": 32_000, "rigid": 65_000, "water": 200_000}, "17-84",
        "water poured into a glass with four ice cubes; the cubes float up and melt"),
    "heater_behind_object": PaperScene(8, ("voxel_size_m=0.001",), {"ice": 141_000}, "45",
                                       "an ice bunny melted from behind by a heater: its back melts"),
    "statue_in_hot_water": PaperScene(9, ("voxel_size_m=0.0034",), {"total": 60_000}, "63",
                                      "an ice statue in hot water: the legs melt, body and pedestal part and float"),
    "ice_spike": PaperScene(10, ("voxel_size_m=0.0015",), {"ice": 22_000}, "6",
                            "an ice spike growing from freezing water drops"),
}


def paper_overrides(scene_name: str) -> list[str]:
    """The overrides that bring a built-in paper scene to the paper's counts; ValueError for a
    scene the paper does not have."""
    try:
        return list(PAPER_SCALE[scene_name].overrides)
    except KeyError:
        raise ValueError(f"--paper-scale: {scene_name!r} is not one of the paper's scenes "
                         f"({', '.join(sorted(PAPER_SCALE))})") from None

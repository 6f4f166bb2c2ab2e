"""The ice-melting solver (NVIDIA Warp). No ROS in here: a library with a small Python API."""

from .colliders import ColliderCommandError, StaleCommand
from .connected_components import connected_components
from .model import Control, Model, State, build_model
from .simulation import Simulation
from .solver import Solver
from .stats import CSV_COLUMNS, Stats

__all__ = ["Simulation", "Solver", "Model", "State", "Control", "build_model", "Stats", "CSV_COLUMNS",
           "connected_components", "ColliderCommandError", "StaleCommand"]

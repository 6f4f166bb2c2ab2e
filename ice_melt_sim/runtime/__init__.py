"""The ROS-free runtime between the solver and its front ends (the ROS node, the CLI): typed
commands, the one step loop, frame sinks and the budget of what clients may spend. Imports
neither rclpy nor rerun."""

from .commands import (CancelSteps, ColliderPose, Command, CommandQueue, EditScene, LoadScene, Pause, RemoveSource, Reset,
                       Result, SetLive, SetSourcePose, Step, Teleport, UpsertSource)
from .limits import Limits
from .runner import Runner
from .sinks import CallbackSink, CsvSink, FrameSink, NpzSink

__all__ = ["Command", "CommandQueue", "Result", "SetLive", "SetSourcePose", "UpsertSource", "RemoveSource",
           "ColliderPose", "Teleport", "Pause", "Step", "CancelSteps", "Reset", "LoadScene", "EditScene", "Runner", "Limits",
           "FrameSink", "CsvSink", "NpzSink", "CallbackSink"]

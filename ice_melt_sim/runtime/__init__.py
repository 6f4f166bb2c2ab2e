"""The ROS-free runtime between the solver and its front ends (the ROS node, the CLI): typed
commands, the one step loop, and frame sinks. Imports neither rclpy nor rerun."""

from .commands import (ColliderPose, Command, CommandQueue, LoadScene, Pause, Reset, Result, SetLive, SetSourcePose,
                       Step, Teleport, UpsertSource)
from .runner import Runner
from .sinks import CallbackSink, CsvSink, FrameSink, NpzSink

__all__ = ["Command", "CommandQueue", "Result", "SetLive", "SetSourcePose", "UpsertSource", "ColliderPose", "Teleport",
           "Pause", "Step", "Reset", "LoadScene", "Runner", "FrameSink", "CsvSink", "NpzSink", "CallbackSink"]

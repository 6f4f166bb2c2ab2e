"""rosbag2 recording (MCAP storage, bag format version 9) with the pure-Python `rosbags` writer.

The bag holds every topic the node or the headless run publishes and every command it received,
serialised with rclpy (CDR bytes interchangeable with rosbags'), stamped with simulation time, and
a metadata.yaml, so `ros2 bag info` / `ros2 bag play` on a normal Jazzy install read it. The custom
ice_melt_msgs types are registered from their .msg files so the MCAP carries their definitions.

Failures never touch the simulation: a bag that cannot be opened is an error at start (before
anything runs); a write that fails later (disk full) is reported once, recording stops, the
simulation goes on.
"""

from __future__ import annotations

import threading
from pathlib import Path

from rclpy.serialization import serialize_message
from rosbags.rosbag2 import Writer
from rosbags.rosbag2.enums import StoragePlugin
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

CUSTOM_TYPES = ("IceBody", "IceBodyArray", "HeatSource", "HeatSourceArray", "MeltStats", "ColliderState",
                "ColliderStateArray")


class RecorderError(RuntimeError):
    pass


def msg_dir() -> Path:
    """The ice_melt_msgs .msg files: the installed share folder, else the source tree."""
    try:
        from ament_index_python.packages import get_package_share_directory

        d = Path(get_package_share_directory("ice_melt_msgs")) / "msg"
        if d.is_dir():
            return d
    except Exception:  # not on the ament index (plain source checkout)
        pass
    import sys

    for d in (Path(sys.prefix) / "share" / "ice_melt_msgs" / "msg",
              Path(__file__).resolve().parents[2] / "msg_defs" / "ice_melt_msgs" / "msg"):
        if d.is_dir():
            return d
    raise RecorderError("cannot find the ice_melt_msgs .msg files")


def typestore():
    ts = get_typestore(Stores.ROS2_JAZZY)
    add = {}
    d = msg_dir()
    for name in CUSTOM_TYPES:
        add.update(get_types_from_msg((d / f"{name}.msg").read_text(), f"ice_melt_msgs/msg/{name}"))
    ts.register(add)
    return ts


def ros_type_name(msg) -> str:
    """'sensor_msgs/msg/PointCloud2' for an rclpy message instance."""
    mod = type(msg).__module__.split(".")  # e.g. sensor_msgs.msg._point_cloud2
    return f"{mod[0]}/msg/{type(msg).__name__}"


class BagRecorder:
    def __init__(self, path: str | Path, log=None):
        self.path = Path(path)
        self.log = log or (lambda text: None)
        if self.path.exists():
            raise RecorderError(f"bag {self.path} exists already; give a new folder")
        parent = self.path.parent
        if not parent.exists():
            raise RecorderError(f"cannot record to {self.path}: {parent} does not exist")
        self._ts = typestore()
        self._writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        try:
            self._writer.open()
        except Exception as e:  # permissions, read-only file system, ...
            raise RecorderError(f"cannot record to {self.path}: {e}") from None
        self._conns: dict[str, object] = {}
        self._lock = threading.Lock()  # the solver thread writes outputs, ROS threads write commands
        self.failed = False
        self.count = 0

    def write(self, topic: str, msg, stamp_ns: int) -> None:
        if self.failed:
            return
        try:
            data = serialize_message(msg)
            with self._lock:
                conn = self._conns.get(topic)
                if conn is None:
                    conn = self._writer.add_connection(topic, ros_type_name(msg), typestore=self._ts)
                    self._conns[topic] = conn
                self._writer.write(conn, int(stamp_ns), data)
                self.count += 1
        except Exception as e:  # disk full, ...: stop recording, keep simulating
            self.failed = True
            self.log(f"recording to {self.path} stopped: {e}")

    def close(self) -> None:
        with self._lock:
            if self._writer is not None:
                try:
                    self._writer.close()
                except Exception as e:
                    self.log(f"closing {self.path}: {e}")
                self._writer = None


class BagSink:
    """A frame sink (runtime/sinks.py) that records the frame's messages, as the node publishes
    them, to a BagRecorder: the headless run's --bag. Topics are absolute (a leading /)."""

    def __init__(self, recorder: BagRecorder, frame_id: str = "world", include_rigid: bool = False,
                 clock: bool = True):
        from . import conversions as cv

        self.recorder = recorder
        self.frame_id = frame_id
        self.include_rigid = include_rigid
        self.clock = clock
        self._packer = cv.CloudPacker()
        self._cv = cv

    def write(self, frame) -> None:
        cv = self._cv
        t_ns = cv.stamp_ns(frame.time_s)
        for topic, msg in cv.frame_messages(frame, self.frame_id, self.include_rigid, self._packer, clock=self.clock):
            self.recorder.write(topic if topic.startswith("/") else "/" + topic, msg, t_ns)

    def close(self) -> None:
        self.recorder.close()

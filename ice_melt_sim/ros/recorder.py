"""rosbag2 recording (MCAP storage, bag format version 9) with the pure-Python `rosbags` writer.

The bag holds every topic the node or the headless run publishes and every command it received,
serialised with rclpy (CDR bytes interchangeable with rosbags'), stamped with simulation time, and
a metadata.yaml, so `ros2 bag info` / `ros2 bag play` on a normal Jazzy install read it. The custom
ice_melt_msgs types are registered from their .msg files so the MCAP carries their definitions.

Failures never touch the simulation: a bag that cannot be opened is an error at start (before
anything runs); a write that fails later (disk full) is reported once, recording stops, the
simulation goes on.

A hard stop (SIGKILL, power, a full disk) leaves the MCAP file without its summary and footer,
which readers need. So every ``checkpoint_s`` of simulation time the recorder closes the MCAP
chunk it is filling and flushes the file: what was written up to the last checkpoint is on disk
as complete chunks, and ``repair_bag`` (``ice-melt-sim bag-repair BAG``) rebuilds a complete bag
from them. At most the last checkpoint interval (1 s of simulated time) is lost.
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


COMPRESSIONS = ("none", "zstd")


class BagRecorder:
    def __init__(self, path: str | Path, log=None, checkpoint_s: float = 1.0, topics=("*",),
                 compression: str = "none"):
        """topics: fnmatch patterns of the (absolute) topic names to record ("*": all; e.g.
        "*/melt_stats", "/particles"). compression: none, or zstd (MCAP chunk compression, which
        every MCAP reader decodes)."""
        import fnmatch

        self.path = Path(path)
        self.base_path = self.path
        self.options = {"log": log, "checkpoint_s": checkpoint_s, "topics": topics, "compression": compression}
        self.topics = tuple(topics) or ("*",)
        self._match = lambda topic: any(fnmatch.fnmatchcase(topic, p) for p in self.topics)  # noqa: E731
        if compression not in COMPRESSIONS:
            raise RecorderError(f"record compression must be one of {', '.join(COMPRESSIONS)}, got {compression!r}")
        self.log = log or (lambda text: None)
        if self.path.exists():
            raise RecorderError(f"bag {self.path} exists already; give a new folder")
        parent = self.path.parent
        if not parent.exists():
            raise RecorderError(f"cannot record to {self.path}: {parent} does not exist")
        self._ts = typestore()
        self._writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        if compression == "zstd":
            from rosbags.rosbag2.enums import CompressionFormat, CompressionMode

            self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        try:
            self._writer.open()
        except Exception as e:  # permissions, read-only file system, ...
            raise RecorderError(f"cannot record to {self.path}: {e}") from None
        self._conns: dict[str, object] = {}
        self._lock = threading.Lock()  # the solver thread writes outputs, ROS threads write commands
        self.failed = False
        self.count = 0
        self.checkpoint_ns = int(checkpoint_s * 1e9)
        self._last_checkpoint_ns = None
        self.checkpoints = 0

    def write(self, topic: str, msg, stamp_ns: int) -> None:
        if self.failed or self._writer is None or not self._match(topic):
            return
        try:
            from .conversions import Serialized

            raw = isinstance(msg, Serialized)
            data = msg.data if raw else serialize_message(msg)  # (Serialized: already CDR bytes)
            with self._lock:
                if self._writer is None:  # closed meanwhile (a new episode): the message is the next bag's
                    return
                conn = self._conns.get(topic)
                if conn is None:
                    conn = self._writer.add_connection(topic, ros_type_name(msg.msg_type() if raw else msg),
                                                       typestore=self._ts)
                    self._conns[topic] = conn
                self._writer.write(conn, int(stamp_ns), data)
                self.count += 1
                if self._last_checkpoint_ns is None:
                    self._last_checkpoint_ns = int(stamp_ns)
                elif abs(int(stamp_ns) - self._last_checkpoint_ns) >= self.checkpoint_ns:
                    self._checkpoint(int(stamp_ns))
        except Exception as e:  # disk full, ...: stop recording, keep simulating
            self.failed = True
            self.log(f"recording to {self.path} stopped: {e}")

    def reopen(self, path) -> "BagRecorder":
        """A new recorder like this one, at `path` (the next episode's bag)."""
        rec = BagRecorder(path, **self.options)
        rec.base_path = self.base_path
        return rec

    def _checkpoint(self, stamp_ns: int) -> None:
        """Close the MCAP chunk being filled and flush the file (rosbags 0.11's McapWriter,
        pinned in requirements.txt): complete chunks on disk survive a hard stop."""
        storage = self._writer.storage
        if storage is not None and hasattr(storage, "close_chunk") and storage.chunk.bio.tell():
            storage.close_chunk()
            storage.bio.flush()
            self.checkpoints += 1
        self._last_checkpoint_ns = stamp_ns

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
                 clock: bool = True, scene=None, surfaces_rate_hz: float = 0.0):
        """scene: recorded first, on /scene (what the node latches); surfaces_rate_hz > 0: the
        iso-surfaces on /surfaces at that rate in simulation time, as the node publishes them."""
        from . import conversions as cv

        self.recorder = recorder
        if scene is not None:
            recorder.write("/scene", cv.scene_msg(scene), 0)
        from ..runtime.sinks import RateGate

        self.surfaces_rate_hz = surfaces_rate_hz
        self._surfaces = RateGate()
        self.frame_id = frame_id
        self.include_rigid = include_rigid
        self.clock = clock
        self._packer = cv.CloudPacker()
        self._cv = cv

    def write(self, frame) -> None:
        cv = self._cv
        t_ns = cv.stamp_ns(frame.time_s)
        # (a frame may carry surfaces another sink asked for: they go in at this bag's own rate)
        surfaces = frame.surfaces is not None and self._surfaces.take(frame.time_s, self.surfaces_rate_hz)
        outs = cv.frame_messages(frame, self.frame_id, self.include_rigid, self._packer, clock=self.clock,
                                 surfaces=surfaces)
        for topic, msg in outs:
            self.recorder.write(topic if topic.startswith("/") else "/" + topic, msg, t_ns)

    def wants_surfaces(self, time_s: float) -> bool:
        return self._surfaces.due(time_s, self.surfaces_rate_hz)

    def close(self) -> None:
        self.recorder.close()


def repair_bag(path: str | Path) -> dict:
    """Rebuild a bag whose MCAP file was cut short (a hard stop, a full disk): every complete
    record is read back in order (the mcap package's stream reader, stopping at the first
    incomplete one) and written to a new, complete MCAP file with its metadata.yaml. The cut file
    is kept beside it as <name>.mcap.damaged. Returns counts. Raises RecorderError if the folder
    holds no MCAP file or its start is not MCAP."""
    import shutil

    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader

    bag = Path(path)
    files = sorted(bag.glob("*.mcap")) if bag.is_dir() else []
    if not files:
        raise RecorderError(f"{bag}: no .mcap file in it: not a bag folder this can repair")
    tmp = bag.with_name(bag.name + ".repairing")
    if tmp.exists():
        shutil.rmtree(tmp)
    ts = typestore()
    writer = Writer(tmp, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    # streamed: each record is written as it is read (a bag of any size in constant memory);
    # schemas and channels come before the messages that use them
    schemas: dict[int, Schema] = {}
    conns: dict[int, object] = {}
    kept, end, cut = 0, 0, None
    for f in files:
        with open(f, "rb") as fh:
            try:
                for rec in StreamReader(fh, skip_magic=False, validate_crcs=True).records:
                    if isinstance(rec, Schema):
                        schemas[rec.id] = rec
                    elif isinstance(rec, Channel) and rec.schema_id in schemas and rec.id not in conns:
                        conns[rec.id] = writer.add_connection(rec.topic, schemas[rec.schema_id].name, typestore=ts)
                    elif isinstance(rec, Message) and rec.channel_id in conns:
                        writer.write(conns[rec.channel_id], rec.log_time, bytes(rec.data))
                        kept += 1
                        end = max(end, rec.log_time)
            except Exception as e:  # noqa: BLE001 - the cut: a torn record fails in many ways
                cut = f"{f.name}: {type(e).__name__}"
    if not conns:
        writer.close()
        shutil.rmtree(tmp)
        raise RecorderError(f"{bag}: nothing readable in its MCAP file")
    writer.close()
    for f in files:
        f.rename(f.with_name(f.name + ".damaged"))
    for f in tmp.iterdir():
        f.replace(bag / (bag.name + ".mcap" if f.suffix == ".mcap" else f.name))
    tmp.rmdir()
    _rename_in_metadata(bag)
    return {"messages": kept, "topics": len(conns), "end_time_s": end * 1e-9, "cut": cut}


def _rename_in_metadata(bag: Path) -> None:
    """metadata.yaml names its MCAP file after the folder it was written in (the temporary one):
    point it at the file's name in the repaired bag."""
    meta = bag / "metadata.yaml"
    text = meta.read_text()
    meta.write_text(text.replace(bag.name + ".repairing.mcap", bag.name + ".mcap"))

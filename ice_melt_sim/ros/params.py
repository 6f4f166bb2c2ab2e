"""ROS parameter descriptors derived from the scene schema (one schema: types, units, ranges)."""

from __future__ import annotations

import typing

import annotated_types as at
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType

from ..runtime.limits import Limits
from ..scene.schema import field_info

SCENE_PREFIX = "scene."


def _bounds(info):
    lo = hi = None
    for m in info.metadata:
        if isinstance(m, (at.Ge, at.Gt)):
            lo = float(getattr(m, "ge", getattr(m, "gt", None)))
        if isinstance(m, (at.Le, at.Lt)):
            hi = float(getattr(m, "le", getattr(m, "lt", None)))
    return lo, hi


def scene_descriptor(path: str, read_only: bool = False) -> ParameterDescriptor:
    info = field_info(path)
    ann = info.annotation
    desc = ParameterDescriptor(name=SCENE_PREFIX + path, description=(info.description or path), read_only=read_only)
    origin = typing.get_origin(ann)
    if ann is float:
        desc.type = ParameterType.PARAMETER_DOUBLE
        lo, hi = _bounds(info)
        if lo is not None and hi is not None:
            desc.floating_point_range = [FloatingPointRange(from_value=lo, to_value=hi, step=0.0)]
    elif ann is int:
        desc.type = ParameterType.PARAMETER_INTEGER
        lo, hi = _bounds(info)
        if lo is not None and hi is not None:
            desc.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
    elif ann is bool:
        desc.type = ParameterType.PARAMETER_BOOL
    elif origin is tuple:
        desc.type = ParameterType.PARAMETER_DOUBLE_ARRAY
    else:
        desc.type = ParameterType.PARAMETER_STRING
    return desc


# The node's own parameters: name -> (default, description, read_only). The scene's live settings
# are declared beside them as scene.<dotted path>, with descriptors from the scene schema.
NODE_PARAMETERS = {
    "scene": ("ice_cube_in_tray", "scene file or built-in scene name", True),
    "scene_overrides": ([""], "scene fields to override at start, as the CLI's --set: dotted.path=value "
                              "(e.g. voxel_size_m=0.008, objects.1.temperature_k=260)", True),
    "paper_scale": (False, "the paper's particle counts for its six scenes (Figs. 5-10; scene/paper_scale.py), "
                           "before scene_overrides", True),
    "fast": (False, "the option set with which the paper's scenes run fastest on a GPU (dfsph, adaptive CFL, "
                    "contact springs per body, RKL1 heat; scene/fast.py), after paper_scale, before scene_overrides",
             True),
    "device": ("", "Warp device: cpu, cuda:0; empty: Warp's default", True),
    "graph": (True, "replay the substeps from captured graphs, one a kind of substep (CUDA graphs on a GPU); "
                    "false: launch kernel by kernel", True),
    "frame_id": ("world", "frame of every published pose and cloud", True),
    "publish_rate_hz": (0.0, "publish rate in simulation time [Hz]; 0: every step", False),
    "publish_rigid_particles": (False, "include rigid particles in the cloud", False),
    "publish_clock": (True, "publish /clock (simulation time)", True),
    "real_time_factor": (0.0, "pace simulation time to this multiple of wall time; 0: as fast as possible", False),
    "paused": (False, "start paused (use the pause and step services)", True),
    "qos_depth": (10, "history depth of the particles and bodies topics", True),
    "qos_reliability": ("reliable", "reliable or best_effort (particles topic)", True),
    "rerun": ("", "rerun sinks, comma-separated: save:PATH.rrd, spawn, serve; empty: off", True),
    "rerun_rate_hz": (20.0, "rerun frames per second of simulation time", True),
    "rerun_color_by": ("phase_temperature", "phase_temperature (phase first, then temperature: see README), "
                                            "temperature or phase", True),
    "rerun_surfaces": (False, "also log the ice and water iso-surfaces (Mesh3D) with every rerun frame", True),
    "surfaces_rate_hz": (2.0, "rate of the ice and water iso-surfaces on `surfaces` (MarkerArray, TRIANGLE_LIST "
                              "per phase) in simulation time [Hz]; 0: off", False),
    "rerun_bind": ("127.0.0.1", "address the rerun serve sink listens on (0.0.0.0: every interface)", True),
    "record_bag": ("", "record every published topic and received command to this new rosbag2 (MCAP) folder "
                       "(after the k-th reset or scene load: PATH.k); empty: off", True),
    "record_topics": (["*"], "the topics to record: fnmatch patterns of absolute names (*/melt_stats, /tf, ...)",
                      True),
    "record_compression": ("none", "none, or zstd (MCAP chunk compression)", True),
}
# The budget of what clients may make the node spend (runtime/limits.py), read-only parameters.
_LIMIT_DOCS = {
    "max_particles": "a scene (at start or by load_scene) estimated above this many particles is refused",
    "max_heat_sources": "heat sources at once; a command adding one more is refused",
    "max_colliders": "colliders of a scene loaded by load_scene",
    "max_photons_per_step": "photons per step summed over the enabled heat sources",
    "max_steps_per_request": "steps one step service call may ask for",
    "max_discovered_topics": "command topics of names the scene does not have that the node subscribes to",
    "service_timeout_s": "the longest a service call waits for the simulation [s]; a step request still "
                         "running then is cancelled",
}
NODE_PARAMETERS.update({name: (getattr(Limits(), name), doc, True) for name, doc in _LIMIT_DOCS.items()})
NODE_PARAMETERS["scene_paths"] = (
    [""], "folders load_scene may read scene files from (besides the built-in scenes); an empty entry: "
          "the folder the node was started in", True)
# node parameters that must be finite and >= 0 (checked when set at run time)
NON_NEGATIVE = ("publish_rate_hz", "real_time_factor", "surfaces_rate_hz")


def declare_node_parameters(node) -> None:
    for name, (default, description, read_only) in NODE_PARAMETERS.items():
        node.declare_parameter(name, default, ParameterDescriptor(description=description, read_only=read_only))


def node_limits(node) -> Limits:
    """The Limits the node's parameters set (each must be > 0)."""
    values = {name: node.get_parameter(name).value for name in Limits.names()}
    bad = [f"{k}={v}" for k, v in values.items() if not (isinstance(v, (int, float)) and v > 0)]
    if bad:
        raise ValueError(f"limits must be > 0: {', '.join(bad)}")
    return Limits(**values)


def wants_help(argv) -> bool:
    """-h/--help before --ros-args, or --help among the ROS arguments."""
    return any(a in ("-h", "--help") for a in argv[1:])


def usage() -> str:
    lines = ["usage: ice_melt_node [--ros-args -p NAME:=VALUE ... --params-file FILE -r __ns:=/NS]", "",
             "The ice_melt_sim ROS 2 node. Parameters (read-only ones are set at start):"]
    for name, (default, doc, read_only) in NODE_PARAMETERS.items():
        lines.append(f"  {name} (default {default!r}{', read-only' if read_only else ''}): {doc}")
    lines += ["  scene.<dotted path>: the scene's live settings (ambient.temperature_k, thermal_time_scale, ...)",
              "", "Topics, services and QoS: see the README's 'The ROS 2 node'."]
    return "\n".join(lines)

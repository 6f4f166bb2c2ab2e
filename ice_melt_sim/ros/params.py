"""ROS parameter descriptors derived from the scene schema (one schema: types, units, ranges)."""

from __future__ import annotations

import typing

import annotated_types as at
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType

from ..scene.schema import Scene

SCENE_PREFIX = "scene."


def field_info(path: str):
    """The pydantic FieldInfo of a dotted scene path."""
    model = Scene
    parts = path.split(".")
    for k, name in enumerate(parts):
        info = model.model_fields[name]
        if k == len(parts) - 1:
            return info
        model = info.annotation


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


def scene_value(scene: Scene, path: str):
    v = scene
    for name in path.split("."):
        v = getattr(v, name)
    return list(v) if isinstance(v, tuple) else v

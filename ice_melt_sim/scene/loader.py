"""Loading scenes: YAML files, dicts, built-in names, and dotted-path overrides (``--set``)."""

from __future__ import annotations

import copy
import sys
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from .schema import Scene


class SceneError(ValueError):
    """A scene (or a scene setting) that cannot be used. The message names the file (if any) and
    the field; ``reason`` is the first error on one line ("dotted.field: what is wrong"), for a log
    line or a service reply, and ``field`` its dotted path where one field is to blame."""

    def __init__(self, message: str, reason: str | None = None, field: str | None = None):
        super().__init__(message)
        self.reason = reason or message.strip().splitlines()[-1].strip()
        self.field = field


def builtin_scene_dirs() -> list[Path]:
    """Where built-in scenes live: the source tree's config/scenes, or the installed share dir."""
    here = Path(__file__).resolve().parents[2] / "config" / "scenes"
    shared = Path(sys.prefix) / "share" / "ice_melt_sim" / "config" / "scenes"
    return [p for p in (here, shared) if p.is_dir()]


def builtin_scenes() -> dict[str, Path]:
    out: dict[str, Path] = {}
    for d in reversed(builtin_scene_dirs()):
        for p in sorted(d.glob("*.yaml")):
            out[p.stem] = p
    return dict(sorted(out.items()))


def resolve_scene_path(name_or_path: str | Path) -> Path:
    p = Path(name_or_path)
    if p.is_file():
        return p
    scenes = builtin_scenes()
    if str(name_or_path) in scenes:
        return scenes[str(name_or_path)]
    raise SceneError(f"{name_or_path}: no such scene file or built-in scene "
                     f"(built-in: {', '.join(scenes) or 'none'})")


def _parse_value(text: str) -> Any:
    # YAML scalars/flow sequences, so `--set gravity_m_s2=[0,0,0]` and `--set fluid_enabled=false` work.
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise SceneError(f"--set value {text!r} is not valid YAML: {e}") from None


def apply_overrides(data: dict, overrides: list[str] | dict[str, Any]) -> dict:
    """Set fields by dotted path: ``solver.sound_speed_m_s=10``, ``objects.0.temperature_k=260``."""
    data = copy.deepcopy(data)
    items = overrides.items() if isinstance(overrides, dict) else [_split(o) for o in overrides]
    for path, value in items:
        if isinstance(value, str) and not isinstance(overrides, dict):
            value = _parse_value(value)
        keys = path.split(".")
        node: Any = data
        for _k_i, key in enumerate(keys[:-1]):
            node = _child(node, key, path, create=True)
        last = keys[-1]
        if isinstance(node, list):
            idx = _index(node, last, path)
            node[idx] = value
        elif isinstance(node, dict):
            node[last] = value
        else:
            raise SceneError(f"--set {path}: {'.'.join(keys[:-1])} is not a mapping or list")
    return data


def _split(item: str) -> tuple[str, str]:
    if "=" not in item:
        raise SceneError(f"--set {item!r}: expected key=value")
    k, v = item.split("=", 1)
    if not k.strip():
        raise SceneError(f"--set {item!r}: empty key")
    return k.strip(), v


def _index(node: list, key: str, path: str) -> int:
    try:
        idx = int(key)
    except ValueError:
        raise SceneError(f"--set {path}: {key!r} must be a list index") from None
    if not -len(node) <= idx < len(node):
        raise SceneError(f"--set {path}: index {idx} out of range (list has {len(node)} items)")
    return idx


def _child(node: Any, key: str, path: str, create: bool) -> Any:
    if isinstance(node, list):
        return node[_index(node, key, path)]
    if isinstance(node, dict):
        if key not in node or node[key] is None:
            if not create:
                raise SceneError(f"--set {path}: no field {key!r}")
            node[key] = {}
        return node[key]
    raise SceneError(f"--set {path}: cannot descend into {key!r}")


def first_error(e: Exception) -> str:
    """'dotted.field: message' of the first error of a pydantic ValidationError (else str(e)):
    the one line a refused command is logged with."""
    errs = getattr(e, "errors", None)
    if callable(errs):
        first = errs()[0]
        return f"{'.'.join(str(x) for x in first['loc'])}: {first['msg']}"
    return str(e)


def format_validation_error(err: ValidationError, source: str) -> str:
    lines = [f"{source}: invalid scene ({err.error_count()} error{'s' if err.error_count() != 1 else ''})"]
    for e in err.errors():
        loc = ".".join(str(x) for x in e["loc"]) or "<scene>"
        msg = e["msg"]
        if e["type"] == "extra_forbidden":
            msg = "unknown field"
        elif e["type"] == "missing":
            msg = "missing required field"
        lines.append(f"  {loc}: {msg}" + (f" (got {e['input']!r})" if e["type"] not in ("missing",) and
                                          not isinstance(e.get("input"), dict) else ""))
    return "\n".join(lines)


def load_scene(source: str | Path | dict, overrides: list[str] | dict | None = None) -> tuple[Scene, Path]:
    """Return the validated scene and the folder its relative paths (meshes) are relative to."""
    if isinstance(source, dict):
        data, label, base = source, "<dict>", Path.cwd()
    else:
        path = resolve_scene_path(source)
        label, base = str(path), path.parent
        try:
            data = yaml.safe_load(path.read_text())
        except yaml.YAMLError as e:
            raise SceneError(f"{path}: not valid YAML: {e}") from None
        except OSError as e:
            raise SceneError(f"{path}: cannot read: {e}") from None
        if not isinstance(data, dict):
            raise SceneError(f"{path}: a scene must be a YAML mapping at the top level")
    if overrides:
        data = apply_overrides(data, overrides)
    try:
        scene = Scene.model_validate(data)
    except ValidationError as e:
        first = e.errors()[0]
        raise SceneError(format_validation_error(e, label), reason=first_error(e),
                         field=".".join(str(x) for x in first["loc"])) from None
    return scene, base


def load_scene_text(text: str, base: Path | None = None) -> tuple[Scene, Path]:
    """A scene given as YAML text (the ROS node's load_scene service)."""
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise SceneError(f"<text>: not valid YAML: {e}") from None
    if not isinstance(data, dict):
        raise SceneError("<text>: a scene must be a YAML mapping at the top level")
    scene, _ = load_scene(data)
    return scene, base or Path.cwd()

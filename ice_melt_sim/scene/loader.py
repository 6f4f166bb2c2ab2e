"""Loading scenes: YAML files, dicts, built-in names, and dotted-path overrides (``--set``)."""

from __future__ import annotations

import copy
import re
import reprlib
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


def share_dir() -> Path | None:
    """The package's installed share folder, found through the ament index (a colcon install
    tree, a normal ROS install), else under sys.prefix (a pip install); None in neither."""
    try:
        from ament_index_python.packages import get_package_share_directory

        return Path(get_package_share_directory("ice_melt_sim"))
    except Exception:  # noqa: BLE001 - not installed on the ament index (or no ament_index_python)
        p = Path(sys.prefix) / "share" / "ice_melt_sim"
        return p if p.is_dir() else None


def builtin_scene_dirs() -> list[Path]:
    """Where built-in scenes live: the source tree's config/scenes (a checkout or an editable
    install), and the installed share folder's."""
    here = Path(__file__).resolve().parents[2] / "config" / "scenes"
    share = share_dir()
    shared = share / "config" / "scenes" if share is not None else None
    return [p for p in (here, shared) if p is not None and p.is_dir()]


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
        loc = ".".join(str(x) for x in first["loc"])
        msg = first["msg"].removeprefix("Value error, ")
        return f"{loc}: {msg}" if loc else msg  # a scene-level check names its field in msg
    return str(e)


_DOTTED = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z0-9_]+)*$")
_SHORT = reprlib.Repr()
_SHORT.maxlevel, _SHORT.maxtuple, _SHORT.maxlist, _SHORT.maxdict = 2, 4, 4, 4
_SHORT.maxstring = _SHORT.maxother = 40


def short(value) -> str:
    """A value quoted in an error: at most ~40 characters, and cheap for huge inputs."""
    return _SHORT.repr(value)


def format_validation_error(err: ValidationError, source: str) -> str:
    lines = [f"{source}: invalid scene ({err.error_count()} error{'s' if err.error_count() != 1 else ''})"]
    for e in err.errors():
        loc = ".".join(str(x) for x in e["loc"]) or "<scene>"
        msg = e["msg"]
        if e["type"] == "extra_forbidden":
            msg = "unknown field"
        elif e["type"] == "missing":
            msg = "missing required field"
        lines.append(f"  {loc}: {msg}" + (f" (got {short(e['input'])})" if e["type"] not in ("missing",) and
                                          not isinstance(e.get("input"), dict) else ""))
    return "\n".join(lines)


# Bounds on scene YAML, checked before anything is built from it (scene text and files can come
# from a remote client through load_scene): a scene is a few kB and a few hundred nodes.
MAX_YAML_BYTES = 1 << 20
MAX_YAML_DEPTH = 32
MAX_YAML_NODES = 100_000  # after expanding aliases (a "billion laughs" expands to 10^9)


def parse_yaml(text: str, label: str):
    """yaml.safe_load of scene text, refused (SceneError) when it is over MAX_YAML_BYTES, nests
    deeper than MAX_YAML_DEPTH or expands (aliases included) to more than MAX_YAML_NODES nodes:
    checked on the event stream, which PyYAML produces without recursion or expansion."""
    if len(text) > MAX_YAML_BYTES:
        raise SceneError(f"{label}: {len(text)} characters, more than a scene may have ({MAX_YAML_BYTES})")
    stack: list[list] = []  # open collections: [expanded node count, anchor]
    sizes: dict[str, int] = {}  # anchor -> expanded node count
    total = 0
    try:
        for ev in yaml.parse(text, Loader=yaml.SafeLoader):
            n = 0
            if isinstance(ev, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
                stack.append([1, ev.anchor])
                if len(stack) > MAX_YAML_DEPTH:
                    raise SceneError(f"{label}: nested deeper than {MAX_YAML_DEPTH} levels")
            elif isinstance(ev, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
                n, anchor = stack.pop()
                if anchor:
                    sizes[anchor] = n
            elif isinstance(ev, yaml.ScalarEvent):
                n = 1
                if ev.anchor:
                    sizes[ev.anchor] = 1
            elif isinstance(ev, yaml.AliasEvent):
                n = sizes.get(ev.anchor, 1)
            if n:
                if stack:
                    stack[-1][0] += n
                    n = stack[-1][0]
                else:
                    total += n
                    n = total
                if n > MAX_YAML_NODES:
                    raise SceneError(f"{label}: expands to more than {MAX_YAML_NODES} YAML nodes (aliases included)")
        return yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark is not None else ""
        raise SceneError(f"{label}: not valid YAML: {getattr(e, 'problem', None) or type(e).__name__}{where}") from None


def read_scene_file(path: Path) -> str:
    """A scene file's text: a regular file, at most MAX_YAML_BYTES, UTF-8 (SceneError naming it)."""
    try:
        if not path.is_file():
            raise SceneError(f"{path}: not a regular file")
        if path.stat().st_size > MAX_YAML_BYTES:
            raise SceneError(f"{path}: larger than a scene may be ({MAX_YAML_BYTES} bytes)")
        return path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as e:
        raise SceneError(f"{path}: not a text (UTF-8) file: byte {e.start} is {e.object[e.start]:#04x}") from None
    except OSError as e:
        raise SceneError(f"{path}: cannot read: {e.strerror or e}") from None


def load_scene(source: str | Path | dict, overrides: list[str] | dict | None = None) -> tuple[Scene, Path]:
    """Return the validated scene and the folder its relative paths (meshes) are relative to."""
    if isinstance(source, dict):
        data, label, base = source, "<dict>", Path.cwd()
    else:
        path = resolve_scene_path(source)
        label, base = str(path), path.parent
        data = parse_yaml(read_scene_file(path), label)
        if not isinstance(data, dict):
            raise SceneError(f"{path}: a scene must be a YAML mapping at the top level")
    if overrides:
        data = apply_overrides(data, overrides)
    try:
        scene = Scene.model_validate(data)
    except ValidationError as e:
        reason = first_error(e)
        head = reason.split(":", 1)[0]
        raise SceneError(format_validation_error(e, label), reason=reason,
                         field=head if _DOTTED.match(head) else None) from None
    return scene, base


def load_scene_text(text: str, base: Path | None = None) -> tuple[Scene, Path]:
    """A scene given as YAML text (the ROS node's load_scene service)."""
    data = parse_yaml(text, "<text>")
    if not isinstance(data, dict):
        raise SceneError("<text>: a scene must be a YAML mapping at the top level")
    scene, _ = load_scene(data)
    return scene, base or Path.cwd()

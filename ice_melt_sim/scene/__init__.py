from .loader import SceneError, builtin_scenes, load_scene, load_scene_text
from .schema import Scene

__all__ = ["Scene", "SceneError", "load_scene", "load_scene_text", "builtin_scenes"]

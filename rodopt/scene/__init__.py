"""Scenes: validated, frozen descriptions of one rod and what holds it."""

from .build import build_scene
from .errors import SceneError
from .schema import Scene
from .supports import Supports, supports_of

__all__ = ["Scene", "SceneError", "Supports", "build_scene", "supports_of"]

"""Scenes: procedural kinds, mesh import, camera views, previews; all stored as the core's PLY."""

from pathlib import Path

DEFAULT_CACHE_DIR = Path("scenes/cache")  # generated, imported and fetched scenes; never committed


class SceneInputError(ValueError):
    """A scene input (mesh file, PLY, views) that cannot be read or used; the message names
    the file and what is wrong with it, with the line or record where that applies."""

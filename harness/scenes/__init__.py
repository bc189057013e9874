"""Scenes: procedural kinds, mesh import, camera views, previews; all stored as the core's PLY."""

from pathlib import Path

DEFAULT_CACHE_DIR = Path("scenes/cache")  # generated, imported and fetched scenes; never committed

"""Scenes and views ready for the core: each config scene as a canonical PLY in the scene
cache, with its views JSON beside it. Everything is made once and found again by name:
procedural scenes by their parameters and generator version, imported meshes by their
content, view files by the views they hold."""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

from harness.config.runs import scene_identity, views_identity
from harness.config.schema import ExplicitView, GeneratedViews, ImportedScene, ProceduralScene, RegistryScene
from harness.scenes import registry_meshes
from harness.scenes.importer import import_mesh
from harness.scenes.kinds import kinds
from harness.scenes.ply import read_ply, write_ply
from harness.scenes.views import generate_views, write_views


@dataclass(frozen=True)
class PreparedScene:
    name: str
    ply: Path
    views: Path


def prepare(scene: ProceduralScene | ImportedScene | RegistryScene,
            views: GeneratedViews | tuple[ExplicitView, ...], cache_dir: Path) -> PreparedScene:
    ply = scene_file(scene, cache_dir)
    digest = hashlib.sha256(json.dumps(views_identity(views), sort_keys=True).encode()).hexdigest()[:12]
    views_path = ply.with_name(f"{ply.stem}-views-{digest}.views.json")
    if not views_path.exists():
        write_views(views_path, view_list(views, ply))
    return PreparedScene(scene.label, ply, views_path)


def scene_file(scene: ProceduralScene | ImportedScene | RegistryScene, cache_dir: Path) -> Path:
    """The scene's canonical PLY, generated, imported or fetched on first use."""
    if isinstance(scene, ProceduralScene):
        return procedural_file(scene.kind, scene.triangles, scene.seed, cache_dir, scene.label)
    if isinstance(scene, ImportedScene):
        return Path(import_mesh(Path(scene.path), cache_dir).output)
    source = registry_meshes.fetch(scene.registry, scene.resolution, cache_dir)
    return Path(import_mesh(source, cache_dir).output)


def procedural_file(kind: str, triangles: int, seed: int, cache_dir: Path, name: str | None = None) -> Path:
    scene = ProceduralScene(kind=kind, triangles=triangles, seed=seed, name=name)
    digest = hashlib.sha256(json.dumps(scene_identity(scene), sort_keys=True).encode()).hexdigest()[:12]
    path = cache_dir / f"{scene.label}-{digest}.ply"
    if not path.exists():
        write_ply(path, *kinds()[kind].generate(triangles, seed))
    return path


def view_list(views: GeneratedViews | tuple[ExplicitView, ...], ply: Path) -> list[dict]:
    if isinstance(views, GeneratedViews):
        vertices, faces = read_ply(ply)
        return generate_views(vertices, faces, views.count, views.seed, views.fov_y_deg)
    return [{"name": view.name or f"view{index}", "position": view.position, "look_at": view.look_at,
             "up": view.up, "fov_y_deg": view.fov_y_deg} for index, view in enumerate(views)]

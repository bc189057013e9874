"""Import of meshes from files (anything trimesh reads: OBJ, glTF/GLB, PLY, STL, OFF) into
the core's canonical PLY, cached by content, and checked against the source: the
triangle count, total area and bounds of what was written must match what the file holds.

The check exists because loaders drop geometry silently: trimesh skips OBJ lines that
separate their fields with tabs ("v\\t1.0\\t2.0\\t3.0"), and a scene flattened without its
node transforms has the right triangle count but the wrong area and bounds.
"""

from __future__ import annotations

import json
import re
import struct
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from harness.atomic_files import atomic_write
from harness.hashing import sha256_file
from harness.scenes.geometry import bounds
from harness.scenes.ply import read_ply, write_ply

IMPORTER_VERSION = 1
AREA_RELATIVE_TOLERANCE = 1e-4  # float32 rounding of the written vertices
BOUNDS_RELATIVE_TOLERANCE = 1e-6  # of the largest coordinate


class ImportCheckError(Exception):
    """The written mesh does not match its source."""


@dataclass(frozen=True)
class MeshStats:
    triangles: int
    area: float
    bounds_min: tuple[float, float, float]
    bounds_max: tuple[float, float, float]

    @classmethod
    def of(cls, vertices: np.ndarray, faces: np.ndarray) -> "MeshStats":
        low, high = bounds(vertices, faces)
        return cls(len(faces), float(triangle_areas(vertices, faces).sum()), tuple(low.tolist()), tuple(high.tolist()))


@dataclass(frozen=True)
class ImportReport:
    source: str
    output: str
    source_sha256: str
    triangles: int
    degenerate: int
    area: float
    bounds_min: tuple[float, float, float]
    bounds_max: tuple[float, float, float]
    reference: str  # how the source's own statistics were obtained
    whitespace_normalized: bool

    @classmethod
    def read(cls, path: Path) -> "ImportReport":
        fields = json.loads(path.read_text())
        return cls(**{**fields, "bounds_min": tuple(fields["bounds_min"]), "bounds_max": tuple(fields["bounds_max"])})


def triangle_areas(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    v = np.asarray(vertices, dtype=np.float64)
    a, b, c = v[faces[:, 0]], v[faces[:, 1]], v[faces[:, 2]]
    return 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)


def import_mesh(source: Path, cache_dir: Path) -> ImportReport:
    """Imports source into cache_dir (once per content), returning what was imported."""
    source = Path(source)
    digest = sha256_file(source, f"importer {IMPORTER_VERSION}".encode())
    output = cache_dir / f"{_safe_stem(source)}-{digest[:16]}.ply"
    report_path = output.with_suffix(".import.json")
    if output.exists() and report_path.exists():
        return ImportReport.read(report_path)

    vertices, faces, reference, how, normalized = _load_with_reference(source)
    write_ply(output, vertices, faces)
    written_vertices, written_faces = read_ply(output)
    written = MeshStats.of(written_vertices, written_faces)
    problems = compare(written, reference)
    if problems:
        output.unlink()
        raise ImportCheckError(f"{source}: the imported mesh does not match the file ({how}): " + "; ".join(problems))
    report = ImportReport(
        source=str(source), output=str(output), source_sha256=digest, triangles=written.triangles,
        degenerate=int((triangle_areas(written_vertices, written_faces) == 0).sum()), area=written.area,
        bounds_min=written.bounds_min, bounds_max=written.bounds_max, reference=how, whitespace_normalized=normalized,
    )
    atomic_write(report_path, json.dumps(asdict(report), indent=1).encode())
    return report


def compare(written: MeshStats, reference: MeshStats) -> list[str]:
    """What differs between the written mesh and its source, in words (empty: all agree)."""
    problems = []
    if written.triangles != reference.triangles:
        problems.append(f"{written.triangles} triangles written, the source has {reference.triangles}")
    if not np.isclose(written.area, reference.area, rtol=AREA_RELATIVE_TOLERANCE, atol=0.0):
        problems.append(f"total area {written.area:.6g} written, the source has {reference.area:.6g}")
    scale = max(np.abs(reference.bounds_min).max(), np.abs(reference.bounds_max).max(), 1e-30)
    for label, got, want in (("min", written.bounds_min, reference.bounds_min),
                             ("max", written.bounds_max, reference.bounds_max)):
        if not np.allclose(got, want, rtol=0.0, atol=BOUNDS_RELATIVE_TOLERANCE * scale):
            problems.append(f"bounds {label} {np.round(got, 6).tolist()} written, the source has "
                            f"{np.round(want, 6).tolist()}")
    return problems


def _safe_stem(path: Path) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", path.stem)


def _load_with_reference(source: Path) -> tuple[np.ndarray, np.ndarray, MeshStats, str, bool]:
    """The mesh to write (via trimesh), the source's statistics from an independent reading
    where one is cheap, a description of that reading, and whether whitespace was fixed."""
    suffix = source.suffix.lower()
    if suffix == ".obj":
        text = source.read_text(errors="replace")
        reference = obj_reference(text)
        normalized = _has_odd_whitespace(text)
        if normalized:
            # trimesh splits OBJ records on single spaces: load a copy with plain spaces.
            with tempfile.TemporaryDirectory() as scratch:
                copy = Path(scratch) / source.name
                copy.write_text(_normalize_whitespace(text))
                vertices, faces = _trimesh_load(copy)
        else:
            vertices, faces = _trimesh_load(source)
        return vertices, faces, reference, "OBJ records parsed by the importer", normalized
    if suffix in (".glb", ".gltf"):
        import trimesh

        scene = trimesh.load(source, force="scene", process=False)
        vertices, faces = _flatten(scene)
        instances = [MeshStats.of(v, f) for v, f in _scene_instances(scene)]
        if not instances:
            raise ImportCheckError(f"{source}: the scene holds no triangle mesh")
        reference = MeshStats(
            triangles=gltf_triangle_count(source),
            area=sum(instance.area for instance in instances),
            bounds_min=tuple(np.min([instance.bounds_min for instance in instances], axis=0).tolist()),
            bounds_max=tuple(np.max([instance.bounds_max for instance in instances], axis=0).tolist()),
        )
        return vertices, faces, reference, "glTF accessors and per-node transformed geometry", False
    vertices, faces = _trimesh_load(source)
    return vertices, faces, MeshStats.of(vertices, faces), "the mesh as trimesh loaded it", False


def _trimesh_load(path: Path) -> tuple[np.ndarray, np.ndarray]:
    import trimesh

    # Only geometry matters: skip the materials (loading an OBJ scene's textures is slow).
    loaded = trimesh.load(path, process=False, skip_materials=True)
    if isinstance(loaded, trimesh.Scene):
        return _flatten(loaded)
    if not isinstance(loaded, trimesh.Trimesh):
        raise ImportCheckError(f"{path}: holds no triangle mesh (trimesh read a {type(loaded).__name__})")
    return np.asarray(loaded.vertices), np.asarray(loaded.faces)


def _scene_instances(scene) -> list[tuple[np.ndarray, np.ndarray]]:
    """Every placed triangle mesh of a scene: its vertices in world space and its faces."""
    import trimesh

    placed = []
    for node in scene.graph.nodes_geometry:
        transform, geometry_name = scene.graph[node]
        geometry = scene.geometry[geometry_name]
        if isinstance(geometry, trimesh.Trimesh) and len(geometry.faces):
            vertices = np.asarray(geometry.vertices, dtype=np.float64)
            world = vertices @ transform[:3, :3].T + transform[:3, 3]
            placed.append((world, np.asarray(geometry.faces)))
    return placed


def _flatten(scene) -> tuple[np.ndarray, np.ndarray]:
    """All geometry of a scene as one mesh, with each node's transform applied."""
    import trimesh

    mesh = scene.to_geometry()
    if not isinstance(mesh, trimesh.Trimesh):
        raise ImportCheckError("the scene holds no triangle mesh")
    return np.asarray(mesh.vertices), np.asarray(mesh.faces)


_ODD_WHITESPACE = {ord("\t"): " ", ord("\v"): " ", ord("\f"): " "}


def _has_odd_whitespace(text: str) -> bool:
    """Whether any field may be separated by other whitespace than spaces (then trimesh
    would silently skip the record)."""
    return any(character in text for character in "\t\v\f")


def _normalize_whitespace(text: str) -> str:
    return text.translate(_ODD_WHITESPACE)


# [^\S\n] is any whitespace but a line break: the reference reading tolerates tabs.
_OBJ_VERTEX = re.compile(r"^[^\S\n]*v[^\S\n]+(\S+[^\S\n]+\S+[^\S\n]+\S+)", re.MULTILINE)
_OBJ_FACE = re.compile(r"^[^\S\n]*f[^\S\n]+([^\n#]*)", re.MULTILINE)


def obj_reference(text: str) -> MeshStats:
    """Triangle count, area and bounds of an OBJ read straight from its records, tolerant of
    any whitespace: polygons are fan-triangulated as trimesh does, indices may carry /vt/vn
    parts and may be negative (relative to the vertices defined so far)."""
    # numpy's text parsing (np.fromstring with a separator) reads millions of numbers in C.
    vertices = np.fromstring(" ".join(_OBJ_VERTEX.findall(text)), dtype=np.float64, sep=" ").reshape(-1, 3)
    records = " 0 ".join(_OBJ_FACE.findall(text)) + " 0"  # 0 is no OBJ index: it ends each record
    if "-" in records:
        corners, sizes = _relative_face_corners(text)
    else:
        tokens = np.fromstring(re.sub(r"/\S*", "", records), dtype=np.int64, sep=" ")
        ends = np.flatnonzero(tokens == 0)
        sizes = np.diff(np.concatenate([[-1], ends])) - 1
        corners = tokens[tokens != 0] - 1
    polygon = np.repeat(np.arange(len(sizes)), sizes)
    kept = sizes >= 3
    triangles = _fan_triangulate(corners[kept[polygon]], sizes[kept])
    if len(triangles) == 0:
        raise ImportCheckError("the OBJ file has no faces")
    return MeshStats.of(vertices, triangles)


def _relative_face_corners(text: str) -> tuple[np.ndarray, np.ndarray]:
    """Zero-based corners and polygon sizes of face records that may use negative indices
    (record by record: rare, and each needs the count of vertices defined before it)."""
    vertex_starts = np.array([m.start() for m in _OBJ_VERTEX.finditer(text)])
    corners, sizes = [], []
    for record in _OBJ_FACE.finditer(text):
        indices = [int(token.split("/")[0]) for token in record.group(1).split()]
        defined = int(np.searchsorted(vertex_starts, record.start()))
        corners.extend(i - 1 if i > 0 else defined + i for i in indices)
        sizes.append(len(indices))
    return np.array(corners, dtype=np.int64), np.array(sizes, dtype=np.int64)


def _fan_triangulate(corners: np.ndarray, sizes: np.ndarray) -> np.ndarray:
    """Polygons (corner lists back to back, with their sizes) as fans of triangles."""
    starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    per_polygon = sizes - 2
    first = np.repeat(starts, per_polygon)
    k = np.arange(per_polygon.sum()) - np.repeat(np.cumsum(per_polygon) - per_polygon, per_polygon)
    return np.stack([corners[first], corners[first + k + 1], corners[first + k + 2]], axis=1)


def gltf_triangle_count(path: Path) -> int:
    """Triangles a glTF/GLB scene draws, counted from its JSON (accessor counts of the
    triangle primitives of every mesh instance reachable from the default scene)."""
    data = path.read_bytes()
    if data[:4] == b"glTF":
        length = struct.unpack_from("<I", data, 12)[0]
        document = json.loads(data[20 : 20 + length])
    else:
        document = json.loads(data)
    accessors = document.get("accessors", [])
    meshes = document.get("meshes", [])
    nodes = document.get("nodes", [])

    def mesh_triangles(mesh: dict) -> int:
        total = 0
        for primitive in mesh.get("primitives", []):
            mode = primitive.get("mode", 4)
            index = primitive.get("indices", primitive["attributes"]["POSITION"])
            count = accessors[index]["count"]
            total += {4: count // 3, 5: max(0, count - 2), 6: max(0, count - 2)}.get(mode, 0)
        return total

    scenes = document.get("scenes", [{"nodes": list(range(len(nodes)))}])
    stack = list(scenes[document.get("scene", 0)].get("nodes", []))
    total = 0
    while stack:
        node = nodes[stack.pop()]
        if "mesh" in node:
            total += mesh_triangles(meshes[node["mesh"]])
        stack.extend(node.get("children", []))
    return total

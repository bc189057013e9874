"""Import of meshes from files (anything trimesh reads: OBJ, glTF/GLB, PLY, STL, OFF) into
the core's canonical PLY, cached by content, and checked against the source: the
triangle count, total area and bounds of what was written must match what the file holds.

The check exists because loaders get geometry wrong silently: trimesh skips OBJ lines
that separate their fields with tabs ("v\\t1.0\\t2.0\\t3.0"), or start with blanks, or
end in a comment; it counts negative (relative) OBJ indices from the end of the file,
not from the vertices defined so far ("f -4 -3 -2 -1" after each object's four
vertices, as the classic archives write them, makes every face the last one); it
misreads face records whose corners take different forms (v/vt/vn, v/vt); and a
scene flattened without its node transforms has the right triangle count but the wrong
area and bounds. An OBJ is therefore handed to trimesh rewritten where it has those
quirks, and read independently, strictly (any malformed record is an error naming its
line), for the check.
"""

from __future__ import annotations

import itertools
import json
import re
import struct
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from harness.atomic_files import atomic_write
from harness.hashing import sha256_file
from harness.scenes import SceneInputError
from harness.scenes.geometry import bounds
from harness.scenes.ply import read_ply, write_ply

IMPORTER_VERSION = 2  # 2: OBJ face corners reach trimesh absolute, without /vt/vn; new report fields
AREA_RELATIVE_TOLERANCE = 1e-4  # float32 rounding of the written vertices
BOUNDS_RELATIVE_TOLERANCE = 1e-6  # of the largest coordinate
FLOAT32_MAX = float(np.finfo(np.float32).max)  # the PLY's coordinates are float32


class ImportCheckError(SceneInputError):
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
    whitespace_normalized: bool  # OBJ tabs, indents, CR line ends, a BOM or end-of-line comments rewritten for trimesh
    face_corners_rewritten: bool  # OBJ face corners written as absolute vertex indices for trimesh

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
    _check_readable(source)
    digest = sha256_file(source, f"importer {IMPORTER_VERSION}".encode())
    output = cache_dir / f"{_safe_stem(source)}-{digest[:16]}.ply"
    report_path = output.with_suffix(".import.json")
    if output.exists() and report_path.exists():
        return ImportReport.read(report_path)

    vertices, faces, reference, how, rewritten = _load_with_reference(source)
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
        bounds_min=written.bounds_min, bounds_max=written.bounds_max, reference=how,
        whitespace_normalized=rewritten.whitespace, face_corners_rewritten=rewritten.corners,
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


def _check_readable(source: Path) -> None:
    if source.is_dir():
        raise SceneInputError(f"{source}: is a directory, not a mesh file")
    if not source.is_file():
        raise SceneInputError(f"{source}: no such file")
    try:
        with open(source, "rb") as file:
            empty = not file.read(1)
    except OSError as error:
        raise SceneInputError(f"{source}: cannot read: {error.strerror or error}") from None
    if empty:
        raise SceneInputError(f"{source}: empty file")


def _check_mesh(source: Path, vertices: np.ndarray, faces: np.ndarray) -> None:
    """What the core needs of any mesh, whichever loader read it: triangles whose indices
    are in range, and finite coordinates."""
    if len(faces) == 0:
        raise SceneInputError(f"{source}: holds no triangles")
    if faces.min() < 0 or faces.max() >= len(vertices):
        bad = faces[(faces < 0) | (faces >= len(vertices))][0]
        raise SceneInputError(f"{source}: a face refers to vertex {bad}, out of range (vertex count {len(vertices)})")
    finite = (np.abs(vertices) <= FLOAT32_MAX).all(axis=1)  # NaN compares false too
    if not finite.all():
        index = int(np.argmin(finite))
        raise SceneInputError(f"{source}: vertex {index}: a coordinate is not finite in float32 "
                              f"({vertices[index].tolist()})")


@dataclass(frozen=True)
class _Rewritten:
    """What of an OBJ was rewritten in the copy that trimesh loads."""

    whitespace: bool = False
    relative_indices: bool = False
    corner_parts: bool = False  # /vt/vn

    @property
    def corners(self) -> bool:
        return self.relative_indices or self.corner_parts


def _load_with_reference(source: Path) -> tuple[np.ndarray, np.ndarray, MeshStats, str, _Rewritten]:
    """The mesh to write (via trimesh), the source's statistics from an independent reading
    where one is cheap, a description of that reading, and what was rewritten for trimesh."""
    suffix = source.suffix.lower()
    if suffix == ".obj":
        text, odd_line_ends = _obj_text(source)
        face_records = "\n".join(_OBJ_FACE.findall(text))
        reference = obj_reference(text, face_records, source)
        rewritten = _Rewritten(whitespace=odd_line_ends or _has_odd_whitespace(text) or _has_trailing_comments(text),
                               relative_indices="-" in face_records, corner_parts="/" in face_records)
        if rewritten == _Rewritten():
            vertices, faces = _trimesh_load(source, source)
        else:
            with tempfile.TemporaryDirectory() as scratch:
                copy = Path(scratch) / source.name
                copy.write_text(_rewrite_for_trimesh(text, rewritten))
                vertices, faces = _trimesh_load(copy, source)
        return vertices, faces, reference, "OBJ records parsed by the importer", rewritten
    if suffix in (".glb", ".gltf"):
        import trimesh

        try:
            scene = trimesh.load(source, force="scene", process=False)
            triangles = gltf_triangle_count(source)
        except Exception as error:  # the loaders raise whatever a malformed file makes them hit
            raise SceneInputError(f"{source}: not a glTF scene the importer can read: {_first_line(error)}") from None
        instances = [MeshStats.of(v, f) for v, f in _scene_instances(scene)]
        if not instances:
            raise SceneInputError(f"{source}: the scene holds no triangle mesh")
        vertices, faces = _flatten(scene)
        _check_mesh(source, vertices, faces)
        reference = MeshStats(
            triangles=triangles,
            area=sum(instance.area for instance in instances),
            bounds_min=tuple(np.min([instance.bounds_min for instance in instances], axis=0).tolist()),
            bounds_max=tuple(np.max([instance.bounds_max for instance in instances], axis=0).tolist()),
        )
        return vertices, faces, reference, "glTF accessors and per-node transformed geometry", _Rewritten()
    vertices, faces = _trimesh_load(source, source)
    return vertices, faces, MeshStats.of(vertices, faces), "the mesh as trimesh loaded it", _Rewritten()


def _first_line(error: Exception) -> str:
    lines = str(error).strip().splitlines()
    return lines[0] if lines else type(error).__name__


def _trimesh_load(path: Path, source: Path) -> tuple[np.ndarray, np.ndarray]:
    """The mesh trimesh reads from path (source, or a rewritten copy of it)."""
    import trimesh

    try:
        # Only geometry matters: skip the materials (loading an OBJ scene's textures is slow).
        loaded = trimesh.load(path, process=False, skip_materials=True)
    except Exception as error:  # trimesh raises whatever a malformed file makes its parsers hit
        raise SceneInputError(f"{source}: trimesh cannot read it: {_first_line(error)}") from None
    if isinstance(loaded, trimesh.Scene):
        if not _scene_instances(loaded):
            raise SceneInputError(f"{source}: holds no triangle mesh")
        vertices, faces = _flatten(loaded)
    elif isinstance(loaded, trimesh.Trimesh):
        vertices, faces = np.asarray(loaded.vertices), np.asarray(loaded.faces)
    else:
        raise SceneInputError(f"{source}: holds no triangle mesh (trimesh read a {type(loaded).__name__})")
    _check_mesh(source, vertices, faces)
    return vertices, faces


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


# --- OBJ -----------------------------------------------------------------------------
# [^\S\n] is any whitespace but a line break: the reference reading tolerates tabs and runs
# of blanks anywhere. A keyword is followed by whitespace, a comment or the line's end.
_OBJ_ANY_VERTEX = re.compile(r"^[^\S\n]*v(?![^\s#])", re.MULTILINE)
_OBJ_VERTEX = re.compile(r"^[^\S\n]*v[^\S\n]+([^\s#]+[^\S\n]+[^\s#]+[^\S\n]+[^\s#]+)", re.MULTILINE)
_OBJ_FACE = re.compile(r"^[^\S\n]*f(?![^\s#])([^\n#]*)", re.MULTILINE)
_OBJ_RELATIVE_FACE = re.compile(r"^([^\S\n]*f[^\S\n]+)([^\n#]*-[^\n#]*)", re.MULTILINE)
_NUMBER = re.compile(r"[+-]?(?:(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?|inf(?:inity)?|nan)", re.IGNORECASE)
_CORNER = re.compile(r"([+-]?\d+)(?:/[+-]?\d*(?:/[+-]?\d*)?)?")  # v, v/vt, v//vn, v/vt/vn
_CORNER_SUFFIX = re.compile(r"/[+-]?\d*(?:/[+-]?\d*)?(?!\S)")  # the /vt/vn part, when well-formed
_SLASH_PARTS = re.compile(r"/\S*")
_ODD_WHITESPACE = {ord("\t"): " ", ord("\v"): " ", ord("\f"): " "}
_TRAILING_COMMENT = re.compile(r"^([^#\n]*[^\s#])[^\S\n]*#[^\n]*", re.MULTILINE)


def _obj_text(source: Path) -> tuple[str, bool]:
    """The OBJ's text, strictly UTF-8, with plain line breaks (CRLF and CR as LF) and no
    byte order mark; and whether it had what trimesh does not read (a mark, CR alone)."""
    data = source.read_bytes()
    try:
        raw = data.decode("utf-8").replace("\r\n", "\n")
    except UnicodeDecodeError as error:
        line = data.count(b"\n", 0, error.start) + 1
        raise SceneInputError(f"{source}: line {line}: not UTF-8 text (byte {data[error.start]:#04x})") from None
    text = raw.removeprefix("\ufeff").replace("\r", "\n")
    return text, text != raw


def _has_odd_whitespace(text: str) -> bool:
    """Whether a field may be separated by other whitespace than spaces, or a record
    indented (then trimesh would silently skip the record)."""
    return any(part in text for part in ("\t", "\v", "\f", "\n ")) or text.startswith(" ")


def _has_trailing_comments(text: str) -> bool:
    """Whether a record ends in a comment (then trimesh fails on, or skips, the record).
    Comment by comment (they are few): a pattern tried at every position of a large file
    takes seconds."""
    comment = text.find("#")
    while comment >= 0:
        before = text[text.rfind("\n", 0, comment) + 1 : comment].strip()
        if before and not before.startswith("#"):
            return True
        line_end = text.find("\n", comment)
        comment = text.find("#", line_end) if line_end >= 0 else -1
    return False


def _rewrite_for_trimesh(text: str, rewritten: _Rewritten) -> str:
    if rewritten.whitespace:
        text = re.sub(r"^ +", "", text.translate(_ODD_WHITESPACE), flags=re.MULTILINE)
        text = _TRAILING_COMMENT.sub(r"\1", text)
    if rewritten.corners:
        text = _plain_corners(text, rewritten.relative_indices)
    return text


def _plain_corners(text: str, relative_indices: bool) -> str:
    """The text with every face corner as its absolute vertex index: a negative index is
    counted back from the last vertex defined before the face record, and /vt/vn parts
    are dropped (only geometry is imported, and trimesh misreads records whose corners
    take different forms but add up to as many numbers, "f 1/1/1 2/1/1 3/1/1 4/1/1" and
    "f 5/1 6/1 7/1 8/1 9/1 10/1"). The reference reading has checked every face record."""
    if relative_indices:
        vertex_starts = np.array([m.start() for m in _OBJ_ANY_VERTEX.finditer(text)], dtype=np.int64)

        def absolute(record: re.Match) -> str:
            defined = int(np.searchsorted(vertex_starts, record.start()))
            indices = (int(corner.split("/")[0]) for corner in record.group(2).split())
            return record.group(1) + " ".join(str(defined + 1 + i if i < 0 else i) for i in indices)

        text = _OBJ_RELATIVE_FACE.sub(absolute, text)  # record by record
    # The /vt/vn parts in one pass: no other record has a slash where it changes geometry
    # (a comment, group or material name may lose a part of its name).
    return _SLASH_PARTS.sub("", text)


def obj_reference(text: str, face_records: str, source: Path) -> MeshStats:
    """Triangle count, area and bounds of an OBJ read straight from its records, tolerant of
    any whitespace and strict about everything else (an error names the line): polygons are
    fan-triangulated as trimesh does, indices may carry /vt/vn parts and may be negative
    (relative to the vertices defined so far). face_records: what follows each "f", one a line."""
    vertices = _obj_vertices(text, source)
    corners, sizes = _obj_faces(text, face_records, len(vertices), source)
    return MeshStats.of(vertices, _fan_triangulate(corners, sizes))


def _line(text: str, position: int) -> int:
    return text.count("\n", 0, position) + 1


def _record_error(source: Path, text: str, position: int, what: str) -> SceneInputError:
    end = text.find("\n", position)
    record = text[position : end if end >= 0 else len(text)].strip()
    shown = record if len(record) <= 60 else record[:57] + "..."
    return SceneInputError(f"{source}: line {_line(text, position)}: {what} ({shown!r})")


def _obj_vertices(text: str, source: Path) -> np.ndarray:
    # numpy's text parsing (np.fromstring with a separator) reads millions of numbers in C;
    # only when that fails are the records looked at one by one, to name the bad one.
    coordinates = _OBJ_VERTEX.findall(text)
    if len(coordinates) != len(_OBJ_ANY_VERTEX.findall(text)):
        for record in _OBJ_ANY_VERTEX.finditer(text):
            if not _OBJ_VERTEX.match(text, record.start()):
                raise _record_error(source, text, record.start(), "a vertex needs three coordinates")
    try:
        values = np.fromstring(" ".join(coordinates), dtype=np.float64, sep=" ")
    except ValueError:
        values = None
    if values is None or len(values) != 3 * len(coordinates):
        for record in _OBJ_VERTEX.finditer(text):
            for token in record.group(1).split():
                if not _NUMBER.fullmatch(token):
                    raise _record_error(source, text, record.start(), f"vertex coordinate {token!r} is not a number")
        raise SceneInputError(f"{source}: a vertex coordinate is not a number")
    vertices = values.reshape(-1, 3)
    finite = (np.abs(vertices) <= FLOAT32_MAX).all(axis=1)  # NaN compares false too
    if not finite.all():
        record = next(itertools.islice(_OBJ_VERTEX.finditer(text), int(np.argmin(finite)), None))
        raise _record_error(source, text, record.start(), "a vertex coordinate is not finite (in float32)")
    return vertices


def _obj_faces(text: str, face_records: str, vertex_count: int, source: Path) -> tuple[np.ndarray, np.ndarray]:
    """Zero-based corners of all face records back to back, and each record's size."""
    if not face_records and not _OBJ_FACE.search(text):
        raise SceneInputError(f"{source}: no faces (the file has no 'f' records)")
    if "-" not in face_records:  # absolute indices only: all records at once
        try:
            # -1 (no index here) ends each record.
            tokens = np.fromstring(_CORNER_SUFFIX.sub("", face_records).replace("\n", " -1 ") + " -1",
                                   dtype=np.int64, sep=" ")
        except ValueError:
            tokens = np.zeros(0, dtype=np.int64)
        ends = np.flatnonzero(tokens == -1)
        sizes = np.diff(np.concatenate([[-1], ends])) - 1
        corners = tokens[tokens != -1] - 1
        if (len(ends) == face_records.count("\n") + 1 and (sizes >= 3).all() and len(corners)
                and corners.min() >= 0 and corners.max() < vertex_count):
            return corners, sizes
    return _obj_faces_record_by_record(text, vertex_count, source)


def _obj_faces_record_by_record(text: str, vertex_count: int, source: Path) -> tuple[np.ndarray, np.ndarray]:
    """Face records one by one: those with negative indices need the count of vertices
    defined before each (rare), and a bad record is named by its line."""
    vertex_starts = np.array([m.start() for m in _OBJ_ANY_VERTEX.finditer(text)], dtype=np.int64)
    corners, sizes = [], []
    for record in _OBJ_FACE.finditer(text):
        tokens = record.group(1).split()
        if len(tokens) < 3:
            raise _record_error(source, text, record.start(), "a face needs at least three corners")
        defined = int(np.searchsorted(vertex_starts, record.start()))
        for token in tokens:
            corner = _CORNER.fullmatch(token)
            if not corner:
                raise _record_error(source, text, record.start(),
                                    f"face corner {token!r} is not v, v/vt, v//vn or v/vt/vn")
            index = int(corner.group(1))
            if index == 0:
                raise _record_error(source, text, record.start(), "face index 0 (OBJ indices start at 1)")
            if index > vertex_count:
                raise _record_error(source, text, record.start(),
                                    f"face index {index} is out of range (the file has {vertex_count} vertices)")
            if index < 0 and defined + index < 0:
                raise _record_error(source, text, record.start(), f"relative face index {index} is out of range "
                                    f"({defined} vertices defined before this line)")
            corners.append(index - 1 if index > 0 else defined + index)
        sizes.append(len(tokens))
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

"""The core's canonical scene format: binary little-endian PLY with float32 x, y, z
vertices and triangles as a uchar count (always 3) and three int32 indices (write_ply).

read_ply reads what the core reads, not only that layout: any binary little-endian PLY
with float x, y, z vertex properties (among others), an int or uint index list
`vertex_indices` in the face element (polygons fan-triangulated as the core does),
comments, obj_info and other fixed-size elements. Anything else is refused with a
SceneInputError that says to import the file, which rewrites it in the canonical layout.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from harness.atomic_files import atomic_write
from harness.scenes import SceneInputError

_HEADER = (
    "ply\nformat binary_little_endian 1.0\n"
    "element vertex {vertices}\nproperty float x\nproperty float y\nproperty float z\n"
    "element face {faces}\nproperty list uchar int vertex_indices\nend_header\n"
)
_VERTEX = np.dtype([("xyz", "<f4", (3,))])
_FACE = np.dtype([("count", "u1"), ("indices", "<i4", (3,))])  # packed: 13 bytes

IMPORT_HINT = "import it first (python -m harness scenes import FILE writes the core's layout)"
# Both the original PLY type names and the sized aliases, as the core reads them.
_SCALARS = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "<i2", "int16": "<i2",
    "ushort": "<u2", "uint16": "<u2", "int": "<i4", "int32": "<i4", "uint": "<u4", "uint32": "<u4",
    "float": "<f4", "float32": "<f4", "double": "<f8", "float64": "<f8",
}
_INDEX_TYPES = ("<i4", "<u4")
_INDEX_LISTS = ("vertex_indices", "vertex_index")


def write_ply(path: Path, vertices: np.ndarray, faces: np.ndarray) -> None:
    """Writes the mesh atomically, filled into one buffer and written at once."""
    header = _HEADER.format(vertices=len(vertices), faces=len(faces)).encode("ascii")
    vertex_bytes, face_bytes = len(vertices) * _VERTEX.itemsize, len(faces) * _FACE.itemsize
    buffer = bytearray(len(header) + vertex_bytes + face_bytes)
    buffer[: len(header)] = header
    np.frombuffer(buffer, _VERTEX, len(vertices), len(header))["xyz"][:] = vertices
    records = np.frombuffer(buffer, _FACE, len(faces), len(header) + vertex_bytes)
    records["count"] = 3
    records["indices"] = faces
    atomic_write(Path(path), buffer)


@dataclass(frozen=True)
class _Property:
    name: str
    type: str  # numpy dtype string; the item type of a list
    count_type: str | None = None  # set for a list


@dataclass
class _Element:
    name: str
    count: int
    properties: list[_Property]

    def fixed_dtype(self, path: Path) -> np.dtype:
        lists = [p.name for p in self.properties if p.count_type]
        if lists:
            raise SceneInputError(f"{path}: element '{self.name}' has a list property '{lists[0]}': only the "
                                  f"face element may have one; {IMPORT_HINT}")
        return np.dtype([(f"p{i}", p.type) for i, p in enumerate(self.properties)])


def read_ply(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """The mesh of a PLY the core can read: (vertices float32 (N, 3), triangles int32 (M, 3))."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as error:
        raise SceneInputError(f"{path}: cannot read: {error.strerror or error}") from None
    elements, offset = _parse_header(path, data)
    vertices = faces = None
    for element in elements:
        if element.name == "face":
            if vertices is None:
                raise SceneInputError(f"{path}: the 'face' element must come after the 'vertex' element")
            faces, offset = _read_faces(path, data, offset, element, len(vertices))
            break  # what follows the faces is not needed
        table, offset = _read_fixed(path, data, offset, element)
        if element.name == "vertex":
            vertices = _positions(path, element, table)
    if vertices is None:
        raise SceneInputError(f"{path}: no 'vertex' element")
    if faces is None:
        raise SceneInputError(f"{path}: no 'face' element")
    return vertices, faces


def _parse_header(path: Path, data: bytes) -> tuple[list[_Element], int]:
    if not data:
        raise SceneInputError(f"{path}: empty file (not a PLY file)")
    if not re.match(rb"ply\r?\n", data):
        raise SceneInputError(f"{path}: not a PLY file (does not start with 'ply')")
    elements: list[_Element] = []
    have_format = False
    position, number = 0, 0
    while True:
        newline = data.find(b"\n", position)
        if newline < 0:
            raise SceneInputError(f"{path}: the PLY header has no end_header line (truncated?)")
        raw, position, number = data[position:newline], newline + 1, number + 1
        try:
            words = raw.decode("ascii").split()
        except UnicodeDecodeError:
            raise SceneInputError(f"{path}: header line {number} is not ASCII text") from None

        def fail(what: str) -> SceneInputError:
            return SceneInputError(f"{path}: header line {number}: {what}")

        if number == 1 or not words or words[0] in ("comment", "obj_info"):
            continue
        keyword = words[0]
        if keyword == "end_header":
            break
        if keyword == "format":
            if len(words) != 3:
                raise fail("expected 'format binary_little_endian 1.0'")
            if words[1] in ("ascii", "binary_big_endian"):
                raise SceneInputError(f"{path}: {words[1]} PLY is not read here; {IMPORT_HINT}")
            if words[1] != "binary_little_endian" or words[2] != "1.0":
                raise fail(f"unknown format '{words[1]} {words[2]}'")
            have_format = True
        elif keyword == "element":
            if len(words) != 3 or not words[2].isdigit():
                raise fail("expected 'element NAME COUNT'")
            if any(element.name == words[1] for element in elements):
                raise fail(f"element '{words[1]}' declared twice")
            elements.append(_Element(words[1], int(words[2]), []))
        elif keyword == "property":
            if not elements:
                raise fail("property before any element")
            is_list = len(words) == 5 and words[1] == "list"
            if not is_list and len(words) != 3:
                raise fail("expected 'property TYPE NAME' or 'property list COUNT_TYPE ITEM_TYPE NAME'")
            types = words[2:4] if is_list else words[1:2]
            unknown = [name for name in types if name not in _SCALARS]
            if unknown:
                raise fail(f"unknown property type '{unknown[0]}'")
            if any(p.name == words[-1] for p in elements[-1].properties):
                raise fail(f"property '{words[-1]}' declared twice in element '{elements[-1].name}'")
            property_ = _Property(words[-1], _SCALARS[types[-1]], _SCALARS[types[0]] if is_list else None)
            elements[-1].properties.append(property_)
        else:
            raise fail(f"unexpected '{keyword}'")
    if not have_format:
        raise SceneInputError(f"{path}: the PLY header has no format line")
    return elements, position


def _read_fixed(path: Path, data: bytes, offset: int, element: _Element) -> tuple[np.ndarray, int]:
    dtype = element.fixed_dtype(path)
    available = (len(data) - offset) // dtype.itemsize if dtype.itemsize else element.count
    if element.count > available:
        raise SceneInputError(f"{path}: truncated: the file ends after {available} of {element.count} "
                              f"'{element.name}' elements")
    # An element without properties takes no bytes (and is of no use: no vertex has no x).
    table = np.frombuffer(data, dtype, element.count, offset) if dtype.itemsize else np.zeros(0, dtype)
    return table, offset + element.count * dtype.itemsize


def _positions(path: Path, element: _Element, table: np.ndarray) -> np.ndarray:
    fields = {p.name: (f"p{i}", p.type) for i, p in enumerate(element.properties)}
    for axis in "xyz":
        if axis not in fields:
            raise SceneInputError(f"{path}: the vertex element has no property '{axis}'")
        if fields[axis][1] != "<f4":
            raise SceneInputError(f"{path}: vertex property '{axis}' is not float (float32); {IMPORT_HINT}")
    if [p.name for p in element.properties] == ["x", "y", "z"]:  # write_ply's layout: one copy
        vertices = table.view("<f4").reshape(-1, 3).copy()
    else:
        vertices = np.empty((len(table), 3), dtype=np.float32)
        for axis, name in enumerate("xyz"):
            vertices[:, axis] = table[fields[name][0]]
    if not np.isfinite(vertices).all():
        index = int(np.argmin(np.isfinite(vertices).all(axis=1)))
        raise SceneInputError(f"{path}: vertex {index}: a coordinate is not finite ({vertices[index].tolist()})")
    return vertices


def _read_faces(path: Path, data: bytes, offset: int, element: _Element,
                vertex_count: int) -> tuple[np.ndarray, int]:
    lists = [i for i, p in enumerate(element.properties) if p.count_type and p.name in _INDEX_LISTS]
    if not lists:
        raise SceneInputError(f"{path}: the face element has no list property 'vertex_indices'")
    at = lists[0]
    index_list = element.properties[at]
    others = [p for i, p in enumerate(element.properties) if i != at]
    if any(p.count_type for p in others):
        raise SceneInputError(f"{path}: the face element has another list than 'vertex_indices'; {IMPORT_HINT}")
    if index_list.count_type[-2] == "f":
        raise SceneInputError(f"{path}: the face list '{index_list.name}' has a floating-point count type")
    if index_list.type not in _INDEX_TYPES:
        raise SceneInputError(f"{path}: the face list '{index_list.name}' does not have int or uint indices; "
                              f"{IMPORT_HINT}")
    if element.count == 0:
        raise SceneInputError(f"{path}: no faces (element 'face' has count 0)")
    prefix = np.dtype([(f"p{i}", p.type) for i, p in enumerate(element.properties[:at])])
    suffix = np.dtype([(f"p{i}", p.type) for i, p in enumerate(element.properties[at + 1 :])])
    count_type = np.dtype(index_list.count_type)
    index_type = np.dtype(index_list.type)

    def corners_at(position: int, face: int) -> int:
        if position + prefix.itemsize + count_type.itemsize > len(data):
            raise SceneInputError(f"{path}: face {face}: truncated (the file ends inside this face)")
        corners = int(np.frombuffer(data, count_type, 1, position + prefix.itemsize)[0])
        if corners < 3:
            raise SceneInputError(f"{path}: face {face}: {corners} vertex indices (a face needs at least 3)")
        # Checked before any record type is made of it: numpy refuses record sizes past a C int.
        if corners * index_type.itemsize > len(data) - position - prefix.itemsize - count_type.itemsize:
            raise SceneInputError(f"{path}: face {face}: truncated ({corners} vertex indices, more than the file holds)")
        return corners

    # Mostly every face has as many corners as the first (triangles): then the records
    # have one size and are read at once; otherwise face by face.
    corners = corners_at(offset, 0)
    record = np.dtype([("prefix", prefix), ("count", count_type), ("indices", index_list.type, (corners,)),
                       ("suffix", suffix)])
    fits = (len(data) - offset) // record.itemsize >= element.count
    records = np.frombuffer(data, record, element.count, offset) if fits else None
    if records is not None and (records["count"] == corners).all():
        polygons = [np.ascontiguousarray(records["indices"])]  # reduced faster than in place
        offset += element.count * record.itemsize
    else:
        polygons = []
        for face in range(element.count):
            corners = corners_at(offset, face)
            start = offset + prefix.itemsize + count_type.itemsize
            offset = start + corners * index_type.itemsize + suffix.itemsize
            if offset > len(data):
                raise SceneInputError(f"{path}: face {face}: truncated (the file ends inside this face)")
            polygons.append(np.frombuffer(data, index_list.type, corners, start)[None, :].copy())
    for block in polygons:
        if block.min() < 0 or block.max() >= vertex_count:
            index = int(block[(block < 0) | (block >= vertex_count)][0])
            raise SceneInputError(f"{path}: a face refers to vertex {index}, out of range "
                                  f"(vertex count {vertex_count})")
    triangles = _fan(polygons[0]) if len(polygons) == 1 else np.concatenate([_fan(block) for block in polygons])
    return triangles.astype(np.int32, copy=False), offset


def _fan(polygons: np.ndarray) -> np.ndarray:
    """Polygons of one size (P, K) as triangles (P * (K - 2), 3), face by face as the core
    fans them: (0, 1, 2), (0, 2, 3), ..."""
    corners = polygons.shape[1]
    if corners == 3:
        return polygons
    fans = [polygons[:, [0, k - 1, k]] for k in range(2, corners)]
    return np.stack(fans, axis=1).reshape(-1, 3)

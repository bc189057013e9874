"""The core's canonical scene format: binary little-endian PLY with float32 x, y, z
vertices and triangles as a uchar count (always 3) and three int32 indices."""

from pathlib import Path

import numpy as np

from harness.atomic_files import atomic_write

_HEADER = (
    "ply\nformat binary_little_endian 1.0\n"
    "element vertex {vertices}\nproperty float x\nproperty float y\nproperty float z\n"
    "element face {faces}\nproperty list uchar int vertex_indices\nend_header\n"
)
_VERTEX = np.dtype([("xyz", "<f4", (3,))])
_FACE = np.dtype([("count", "u1"), ("indices", "<i4", (3,))])  # packed: 13 bytes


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


def read_ply(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Reads a PLY that write_ply wrote: (vertices float32 (N, 3), faces int32 (M, 3))."""
    data = Path(path).read_bytes()
    end = data.find(b"end_header\n")
    if end < 0:
        raise ValueError(f"{path}: not a PLY file")
    header = data[: end + len(b"end_header\n")]
    lines = header.decode("ascii").splitlines()
    vertices = int(lines[2].split()[2])
    faces = int(lines[6].split()[2])
    if header != _HEADER.format(vertices=vertices, faces=faces).encode("ascii"):
        raise ValueError(f"{path}: not in the canonical layout of write_ply (import it first)")
    offset = len(header)
    vertex_array = np.frombuffer(data, _VERTEX, vertices, offset)["xyz"]
    records = np.frombuffer(data, _FACE, faces, offset + vertices * _VERTEX.itemsize)
    if faces and not (records["count"] == 3).all():
        raise ValueError(f"{path}: a face is not a triangle")
    return vertex_array.copy(), records["indices"].astype(np.int32)

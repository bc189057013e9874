"""`wbvh scene` against trimesh: meshes trimesh writes load with the same
triangle count and bounds, and malformed files fail with a clear message."""
import hashlib
import json
import struct
import subprocess

import numpy as np
import pytest
import trimesh


def run(wbvh, *args):
    return subprocess.run([str(wbvh), *args], capture_output=True, text=True, timeout=30)


def colored_sphere():
    mesh = trimesh.creation.icosphere(subdivisions=3, radius=2.5)
    mesh.apply_translation([1.0, -2.0, 0.25])
    mesh.visual.vertex_colors = np.tile([200, 30, 60, 255], (len(mesh.vertices), 1)).astype(np.uint8)
    return mesh


def face_colored_box():
    mesh = trimesh.creation.box(extents=[1.0, 2.0, 3.0])
    mesh.visual.face_colors = [0, 255, 0, 255]
    return mesh


MESHES = {
    "icosphere": (lambda: trimesh.creation.icosphere(subdivisions=4), {}),
    "box": (lambda: trimesh.creation.box(extents=[3.0, 0.5, 7.0]), {}),
    "colors_and_normals": (colored_sphere, {"vertex_normal": True}),
    "face_colors": (face_colored_box, {}),
}


def export(mesh, path, encoding="binary", **options):
    path.write_bytes(mesh.export(file_type="ply", encoding=encoding, **options))
    return path


@pytest.mark.parametrize("name", MESHES)
def test_scene_json_matches_trimesh(wbvh, tmp_path, name):
    make, options = MESHES[name]
    mesh = make()
    path = export(mesh, tmp_path / f"{name}.ply", **options)

    result = run(wbvh, "--json", "scene", "--scene", str(path))
    assert result.returncode == 0, result.stderr
    doc = json.loads(result.stdout)
    assert doc["schema_version"] == 1
    scene = doc["scene"]
    assert list(scene) == ["path", "sha256", "triangles", "degenerate", "bounds", "load_ms"]
    assert scene["path"] == str(path)
    assert scene["sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()
    assert scene["triangles"] == len(mesh.faces)
    assert scene["degenerate"] == 0
    bounds = mesh.vertices[mesh.faces.ravel()].astype(np.float32)
    np.testing.assert_allclose(scene["bounds"]["min"], bounds.min(axis=0), rtol=1e-6)
    np.testing.assert_allclose(scene["bounds"]["max"], bounds.max(axis=0), rtol=1e-6)
    assert scene["load_ms"] >= 0


def test_scene_text_output(wbvh, tmp_path):
    path = export(trimesh.creation.box(), tmp_path / "box.ply")
    result = run(wbvh, "scene", "--scene", str(path))
    assert result.returncode == 0, result.stderr
    assert "triangles  12 (0 degenerate)" in result.stdout
    assert hashlib.sha256(path.read_bytes()).hexdigest() in result.stdout


def box_bytes():
    """A binary box: 8 vertices (x y z float), 12 faces (uchar 3, int i j k)."""
    data = trimesh.creation.box().export(file_type="ply", encoding="binary")
    header_end = data.index(b"end_header\n") + len(b"end_header\n")
    assert len(data) == header_end + 8 * 12 + 12 * 13
    return bytearray(data), header_end


def truncated(data, header_end):
    return data[:-1]


def index_out_of_range(data, header_end):
    struct.pack_into("<i", data, len(data) - 4, 8)  # last index of the last face
    return data


def nan_coordinate(data, header_end):
    struct.pack_into("<f", data, header_end + 12 * 5 + 4, float("nan"))  # y of vertex 5
    return data


@pytest.mark.parametrize(
    "corrupt, message",
    [
        (truncated, "face 11: truncated"),
        (index_out_of_range, "face 11: vertex index 8 out of range (vertex count 8)"),
        (nan_coordinate, "vertex 5: coordinate is not finite"),
    ],
)
def test_malformed_binary_is_rejected(wbvh, tmp_path, corrupt, message):
    path = tmp_path / "bad.ply"
    path.write_bytes(corrupt(*box_bytes()))
    result = run(wbvh, "--json", "scene", "--scene", str(path))
    assert result.returncode == 1
    assert result.stdout == ""
    assert f"{path}: {message}" in result.stderr


def test_ascii_ply_is_rejected_with_conversion_hint(wbvh, tmp_path):
    path = export(trimesh.creation.box(), tmp_path / "ascii.ply", encoding="ascii")
    result = run(wbvh, "scene", "--scene", str(path))
    assert result.returncode == 1
    assert "ASCII PLY is not supported" in result.stderr
    assert "python -m harness scenes import" in result.stderr


def test_missing_file_is_an_error(wbvh, tmp_path):
    result = run(wbvh, "scene", "--scene", str(tmp_path / "absent.ply"))
    assert result.returncode == 1
    assert "absent.ply: cannot open" in result.stderr


@pytest.mark.parametrize("args", [["scene", "--bogus"], ["scene"]])
def test_usage_errors_exit_2(wbvh, args):
    assert run(wbvh, *args).returncode == 2

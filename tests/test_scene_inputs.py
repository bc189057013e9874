"""Scene inputs as they come: OBJ files as the classic archives write them, PLY files of
other tools, broken files of every kind, views files. Each is read correctly or ends in a
SceneInputError: one line naming the file and what is wrong, and a non-zero exit; never
a traceback, never a silently wrong mesh or view."""

import json
import tempfile
from pathlib import Path

import numpy as np
import pytest
import trimesh
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from harness.__main__ import main
from harness.scenes import SceneInputError, importer
from harness.scenes.importer import ImportCheckError, import_mesh
from harness.scenes.ply import read_ply, write_ply
from harness.scenes.views import generate_views, read_views, write_views

ARCHIVE_STYLE_OBJ = Path(__file__).parent / "fixtures" / "scenes" / "cornell-archive-style.obj"
PROPERTIES = settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


def run(capsys, *argv) -> tuple[int, str]:
    """The CLI's exit code and what it wrote to stderr."""
    code = main([str(arg) for arg in argv])
    return code, capsys.readouterr().err


def assert_one_line_error(code: int, err: str, *parts: str) -> None:
    assert code == 1, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    for part in parts:
        assert part in lines[0], lines[0]


def assert_valid_view(view: dict) -> None:
    position, look_at, up = (np.array(view[key], dtype=np.float64) for key in ("position", "look_at", "up"))
    assert np.isfinite([position, look_at, up]).all(), view
    direction = look_at - position
    assert np.linalg.norm(direction) > 0, view
    assert np.linalg.norm(up) > 0, view
    sine = np.linalg.norm(np.cross(direction, up)) / (np.linalg.norm(direction) * np.linalg.norm(up))
    assert sine > 1e-6, view
    assert 0 < view["fov_y_deg"] < 180


# --- OBJ files as the archives write them ----------------------------------------------

def test_the_archive_style_fixture_has_the_archives_quirks():
    data = ARCHIVE_STYLE_OBJ.read_bytes()
    assert data.count(b"\r\n") == data.count(b"\n")  # CRLF throughout (not normalized by git)
    for quirk in (b"v\t", b"  ", b"f -4 -3 -2 -1", b"/-1 ", b"//", b"usemtl ", b"mtllib ", b"\ng ", b"\no ",
                  b"\nvt ", b"\nvn ", b"# a comment after the record"):
        assert quirk in data, quirk


def test_an_archive_style_obj_imports_whole(tmp_path):
    # Expected from the fixture's geometry by hand: a 2 m room without its front wall
    # (floor, ceiling, back, left: 4 m2 and 2 triangles each), a right wall with a corner
    # cut off (a pentagon: 3.5 m2, 3 triangles), a hexagonal light (0.12 m2, 4 triangles)
    # and one 0.4 x 1.2 m triangle.
    report = import_mesh(ARCHIVE_STYLE_OBJ, tmp_path / "cache")
    assert report.triangles == 4 * 2 + 3 + 4 + 1
    assert report.area == pytest.approx(4 * 4 + 3.5 + 0.12 + 0.24, rel=1e-6)
    assert report.bounds_min == (0, 0, 0) and report.bounds_max == (2, 2, 2)
    assert report.whitespace_normalized and report.face_corners_rewritten
    vertices, faces = read_ply(Path(report.output))
    assert len(faces) == report.triangles


def test_relative_indices_count_from_the_vertices_defined_so_far(tmp_path):
    # Each object's face refers to its own four vertices; trimesh counts them from the end
    # of the file, so both faces would be the second square (area 8 instead of 1 + 4).
    source = tmp_path / "two.obj"
    source.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf -4 -3 -2 -1\n"
                      "v 0 0 1\nv 2 0 1\nv 2 2 1\nv 0 2 1\nf -4 -3 -2 -1\n")
    report = import_mesh(source, tmp_path / "cache")
    assert report.triangles == 4 and report.area == pytest.approx(5.0)
    assert report.bounds_min == (0, 0, 0) and report.bounds_max == (2, 2, 1)


def test_an_obj_with_cr_line_ends_and_a_byte_order_mark_imports(tmp_path):
    source = tmp_path / "mac.obj"
    source.write_bytes(b"\xef\xbb\xbfv 0 0 0\rv 2 0 0\rv 0 2 0\rf 1 2 3\r")
    report = import_mesh(source, tmp_path / "cache")
    assert report.triangles == 1 and report.area == pytest.approx(2.0) and report.whitespace_normalized


def test_the_check_stops_a_loader_that_counts_relative_indices_from_the_end(tmp_path, monkeypatch):
    plain_corners = importer._plain_corners  # relative indices left as they are: trimesh reads them
    monkeypatch.setattr(importer, "_plain_corners", lambda text, relative_indices: plain_corners(text, False))
    with pytest.raises(ImportCheckError, match="total area 12.9732 written, the source has 19.86"):
        import_mesh(ARCHIVE_STYLE_OBJ, tmp_path / "cache")


def test_the_cli_imports_the_archive_style_obj(tmp_path, capsys):
    assert main(["scenes", "import", str(ARCHIVE_STYLE_OBJ), "--cache-dir", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "16 triangles" in out and "face corners were rewritten" in out


# --- Broken files: one line, the file, the line -----------------------------------------

BAD_OBJS = {
    "latin1": (b"v 0 0 0\nv 1 0 0\nv 0 1 0\n# caf\xe9\nf 1 2 3\n", ["line 4", "UTF-8"]),
    "empty": (b"", ["empty file"]),
    "comments only": (b"# nothing\n", ["no faces"]),
    "nan": (b"v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n", ["line 2", "not finite"]),
    "inf": (b"v 0 0 0\nv 1 0 0\nv 0 -inf 0\nf 1 2 3\n", ["line 3", "not finite"]),
    "beyond float32": (b"v 0 0 0\nv 1e39 0 0\nv 0 1 0\nf 1 2 3\n", ["line 2", "float32"]),
    "not a number": (b"v 0 0 0\nv 1 x 0\nv 0 1 0\nf 1 2 3\n", ["line 2", "'x'"]),
    "two coordinates": (b"v 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", ["line 1", "three coordinates"]),
    "index out of range": (b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", ["line 4", "out of range"]),
    "index zero": (b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", ["line 4", "index 0"]),
    "relative out of range": (b"v 0 0 0\nv 1 0 0\nf -1 -2 -3\nv 0 1 0\n", ["line 3", "-3"]),
    "two corners": (b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n", ["line 4", "three corners"]),
    "bad corner": (b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3/x\n", ["line 4", "'3/x'"]),
}


@pytest.mark.parametrize("name", list(BAD_OBJS))
def test_a_broken_obj_is_a_one_line_error(tmp_path, capsys, name):
    data, parts = BAD_OBJS[name]
    source = tmp_path / "broken.obj"
    source.write_bytes(data)
    assert_one_line_error(*run(capsys, "scenes", "import", source, "--cache-dir", tmp_path / "cache"),
                          str(source), *parts)


def test_importing_a_directory_or_a_missing_file_is_a_one_line_error(tmp_path, capsys):
    (tmp_path / "folder.obj").mkdir()
    assert_one_line_error(*run(capsys, "scenes", "import", tmp_path / "folder.obj"), "folder.obj", "directory")
    assert_one_line_error(*run(capsys, "scenes", "import", tmp_path / "missing.obj"), "missing.obj", "no such file")


def triangle_ply(path: Path) -> bytes:
    write_ply(path, np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32), np.array([[0, 1, 2]]))
    return path.read_bytes()


def test_importing_a_truncated_ply_is_a_one_line_error(tmp_path, capsys):
    source = tmp_path / "cut.ply"
    source.write_bytes(triangle_ply(tmp_path / "whole.ply")[:-5])
    assert_one_line_error(*run(capsys, "scenes", "import", source, "--cache-dir", tmp_path / "cache"),
                          str(source), "length")


@pytest.mark.parametrize("name,data,part", [
    ("empty", b"", "empty file"),
    ("not a ply", b"solid stl\n", "not a PLY file"),
    ("no end", b"ply\nformat binary_little_endian 1.0\nelement vertex 3\n", "no end_header"),
    ("truncated", None, "truncated"),
])
def test_views_of_a_broken_ply_is_a_one_line_error(tmp_path, capsys, name, data, part):
    scene = tmp_path / "scene.ply"
    scene.write_bytes(triangle_ply(tmp_path / "whole.ply")[:-5] if data is None else data)
    assert_one_line_error(*run(capsys, "scenes", "views", scene), str(scene), part)
    assert not scene.with_suffix(".views.json").exists()


# --- PLY files of other tools -----------------------------------------------------------

PLY_TYPES = {"char": "i1", "uchar": "u1", "short": "<i2", "ushort": "<u2", "int": "<i4", "uint": "<u4",
             "float": "<f4", "double": "<f8", "int8": "i1", "uint8": "u1", "int32": "<i4", "float32": "<f4"}


def general_ply(vertices, polygons, *, vertex_properties=("x", "y", "z"), extra_type="uchar",
                count_type="uchar", index_type="int", face_before=(), face_after=(), leading_elements=0,
                header_notes=("comment made by hand", "obj_info a note")) -> bytes:
    """A binary little-endian PLY in another layout than write_ply's: extra vertex
    properties (any name but x, y, z, of extra_type), elements before the vertices, scalar
    face properties around the index list, comments and obj_info lines."""
    header = ["ply", "format binary_little_endian 1.0", *header_notes]
    body = b""
    for element in range(leading_elements):
        header += [f"element material{element} 2", "property uchar red", "property float shine"]
        body += np.zeros(2, np.dtype([("red", "u1"), ("shine", "<f4")])).tobytes()
    header.append(f"element vertex {len(vertices)}")
    fields = []
    for name in vertex_properties:
        kind = "float" if name in "xyz" else extra_type
        header.append(f"property {kind} {name}")
        fields.append((name, PLY_TYPES[kind]))
    table = np.zeros(len(vertices), np.dtype(fields))
    for axis, name in enumerate("xyz"):
        table[name] = vertices[:, axis]
    for name in vertex_properties:
        if name not in "xyz":
            table[name] = 7
    body += table.tobytes()
    header.append(f"element face {len(polygons)}")
    header += [f"property uchar {name}" for name in face_before]
    header.append(f"property list {count_type} {index_type} vertex_indices")
    header += [f"property uchar {name}" for name in face_after]
    for polygon in polygons:
        body += bytes(len(face_before)) + np.array([len(polygon)], PLY_TYPES[count_type]).tobytes()
        body += np.array(polygon, PLY_TYPES[index_type]).tobytes() + bytes(len(face_after))
    return ("\n".join(header) + "\nend_header\n").encode() + body


def fan(polygons) -> np.ndarray:
    return np.array([[p[0], p[k - 1], p[k]] for p in polygons for k in range(2, len(p))])


SQUARE = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0.5, 0.5, 1]], np.float32)
LAYOUTS = {
    "comments and obj_info": {},
    "extra vertex properties": {"vertex_properties": ("nx", "x", "ny", "y", "z", "confidence"), "extra_type": "float"},
    "colours": {"vertex_properties": ("x", "y", "z", "red", "green", "blue")},
    "other elements first": {"leading_elements": 2},
    "face properties around the list": {"face_before": ("flags",), "face_after": ("material",)},
    "int counts, uint indices": {"count_type": "int", "index_type": "uint"},
    "sized type names": {"count_type": "uint8", "index_type": "int32"},
    "no notes": {"header_notes": ()},
}


@pytest.mark.parametrize("layout", list(LAYOUTS))
@pytest.mark.parametrize("polygons", [[[0, 1, 2], [0, 2, 3], [0, 1, 4]], [[0, 1, 2, 3], [0, 1, 4]],
                                      [[0, 1, 2, 3, 4]]], ids=["triangles", "quad and triangle", "pentagon"])
def test_plys_of_other_tools_are_read_as_the_core_reads_them(tmp_path, layout, polygons):
    path = tmp_path / "other.ply"
    path.write_bytes(general_ply(SQUARE, polygons, **LAYOUTS[layout]))
    vertices, faces = read_ply(path)
    assert np.array_equal(vertices, SQUARE) and vertices.dtype == np.float32
    assert np.array_equal(faces, fan(polygons)) and faces.dtype == np.int32


def test_views_of_a_ply_with_comments_are_placed(tmp_path, capsys):
    box = trimesh.creation.box(extents=[6, 3, 6])
    box.invert()
    scene = tmp_path / "room.ply"
    scene.write_bytes(general_ply(np.asarray(box.vertices, np.float32), np.asarray(box.faces)))
    assert main(["scenes", "views", str(scene), "--count", "2"]) == 0
    views = read_views(scene.with_suffix(".views.json"))
    assert len(views) == 2
    for view in views:
        assert_valid_view(view)


@pytest.mark.parametrize("change,part", [
    (lambda h: h.replace(b"binary_little_endian", b"ascii"), "import it first"),
    (lambda h: h.replace(b"binary_little_endian", b"binary_big_endian"), "import it first"),
    (lambda h: h.replace(b"property float x", b"property double x"), "import it first"),
    (lambda h: h.replace(b"list uchar int", b"list uchar short"), "import it first"),
    (lambda h: h.replace(b"list uchar int", b"list float int"), "floating-point count"),
    (lambda h: h.replace(b"property float z\n", b"property float z\nproperty list uchar int extra\n"),
     "import it first"),
    (lambda h: h.replace(b"element face 1", b"element face 0"), "no faces"),
    (lambda h: h.replace(b"property float y\n", b""), "no property 'y'"),
    (lambda h: h.replace(b"format", b"formet"), "header line 2"),
    (lambda h: h.replace(b"element vertex 3", b"element vertex 3\nproperty float x"), "declared twice"),
])
def test_a_ply_the_core_cannot_read_is_refused_with_what_to_do(tmp_path, change, part):
    path = tmp_path / "other.ply"
    data = triangle_ply(tmp_path / "canonical.ply")
    end = data.index(b"end_header\n")
    path.write_bytes(change(data[:end]) + data[end:])
    with pytest.raises(SceneInputError, match=part) as caught:
        read_ply(path)
    assert str(path) in str(caught.value)


def test_a_ply_with_faces_out_of_range_or_non_finite_vertices_is_refused(tmp_path):
    path = tmp_path / "bad.ply"
    write_ply(path, np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32), np.array([[0, 1, 3]]))
    with pytest.raises(SceneInputError, match="vertex 3, out of range"):
        read_ply(path)
    write_ply(path, np.array([[0, 0, 0], [np.nan, 0, 0], [0, 1, 0]], np.float32), np.array([[0, 1, 2]]))
    with pytest.raises(SceneInputError, match="vertex 1: a coordinate is not finite"):
        read_ply(path)


# --- Views in scenes that leave no room for them ----------------------------------------

DEGENERATE = {
    "one point": (np.zeros((3, 3)), "one point"),
    "collinear": (np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0]]), "zero area"),
    "tiny": (np.array([[0, 0, 0], [1e-6, 0, 0], [0, 1e-6, 1e-6]]), "cannot place a valid view"),
}


@pytest.mark.parametrize("name", list(DEGENERATE))
def test_views_of_a_scene_without_room_for_a_view_are_refused(tmp_path, capsys, name):
    vertices, part = DEGENERATE[name]
    scene = tmp_path / "scene.ply"
    write_ply(scene, vertices.astype(np.float32), np.array([[0, 1, 2]]))
    assert_one_line_error(*run(capsys, "scenes", "views", scene), str(scene), part)
    assert not scene.with_suffix(".views.json").exists()


def test_views_of_a_scene_without_open_space_are_refused(tmp_path, capsys):
    rod = trimesh.creation.box(extents=[10, 0.05, 0.05])  # every voxel of the grid is solid
    scene = tmp_path / "rod.ply"
    write_ply(scene, np.asarray(rod.vertices, np.float32), np.asarray(rod.faces))
    assert_one_line_error(*run(capsys, "scenes", "views", scene), str(scene), "no open space")


@pytest.mark.parametrize("vertices", [
    [[0, 0, 0], [10, 0, 0], [10, 0, 10], [0, 0, 10]],  # a floor alone
    [[0, 0, 0], [10, 0, 0], [10, 5, 0], [0, 5, 0]],  # a wall alone
], ids=["floor", "wall"])
def test_views_of_a_flat_scene_are_valid(vertices):
    views = generate_views(np.array(vertices, np.float32), np.array([[0, 1, 2], [0, 2, 3]]), count=4, seed=0)
    assert len(views) == 4
    for view in views:
        assert_valid_view(view)


def test_views_are_asked_for_sensibly():
    vertices, faces = np.eye(3, dtype=np.float32), np.array([[0, 1, 2]])
    with pytest.raises(SceneInputError, match="at least 1"):
        generate_views(vertices, faces, count=0, seed=0)
    with pytest.raises(SceneInputError, match="field of view"):
        generate_views(vertices, faces, count=1, seed=0, fov_y_deg=180.0)


GOOD_VIEW = {"name": "v0", "position": [0, 1, 0], "look_at": [1, 1, 0], "up": [0, 1, 0], "fov_y_deg": 60}


@pytest.mark.parametrize("change,part", [
    ({"look_at": [0, 1, 0]}, "look_at is the position"),
    ({"look_at": [0, 1.00000001, 0]}, "look_at is the position"),  # the same point in float32
    ({"up": [0, 0, 0]}, "up is zero"),
    ({"look_at": [0, 5, 0]}, "up is along the view direction"),
    ({"position": [0, float("nan"), 0]}, "position is not three finite numbers"),
    ({"up": [0, 1]}, "up is not three"),
    ({"fov_y_deg": 0}, "fov_y_deg"),
    ({"name": "a b"}, "the name"),
    ({"extra": 1}, "has the keys"),
])
def test_views_the_core_would_refuse_are_neither_written_nor_read(tmp_path, change, part):
    view = {**GOOD_VIEW, **change}
    with pytest.raises(SceneInputError, match=part):
        write_views(tmp_path / "w.views.json", [view])
    assert not (tmp_path / "w.views.json").exists()
    path = tmp_path / "r.views.json"
    path.write_text(json.dumps({"views": [view]}))
    with pytest.raises(SceneInputError, match=f"view 0: {part}"):
        read_views(path)


@pytest.mark.parametrize("text,part", [
    ("", "not JSON"), ("{", "not JSON"), ('{"views": []}', "no views"), ('{"views": {}}', "expected"),
    ("[]", "expected"), ('{"views": [], "x": 1}', "expected"), ("[" * 100_000, "JSON"),
])
def test_a_broken_views_file_is_refused(tmp_path, text, part):
    path = tmp_path / "v.views.json"
    path.write_text(text)
    with pytest.raises(SceneInputError, match=part):
        read_views(path)
    with pytest.raises(SceneInputError, match="cannot read"):
        read_views(tmp_path)


def test_two_views_of_one_name_are_refused(tmp_path):
    with pytest.raises(SceneInputError, match="view 1: the name 'v0' is taken"):
        write_views(tmp_path / "v.views.json", [GOOD_VIEW, GOOD_VIEW])


# --- Property-based: any input reads correctly or ends in a SceneInputError -------------

numbers = st.one_of(st.integers(-3, 3).map(str), st.floats(width=32).map(repr),
                    st.sampled_from(["nan", "-inf", "1e39", "x", "1e", "", "1_0", "+2", ".5", "1/2"]))
indices = st.one_of(st.integers(-6, 6).map(str),
                    st.sampled_from(["1/1", "2//1", "-1/-1/-1", "1/1/1", "/1", "1/x", "1/2/3/4", "a",
                                     "99999999999999999999"]))
blanks = st.sampled_from([" ", "  ", "\t", " \t"])
records = st.one_of(
    st.tuples(st.just("v"), st.lists(numbers, max_size=5)),
    st.tuples(st.just("f"), st.lists(indices, max_size=6)),
    st.tuples(st.sampled_from(["vt", "vn", "g", "o", "usemtl", "#", "s", "mtllib", "  v", "l"]),
              st.lists(numbers, max_size=3)),
).flatmap(lambda record: blanks.map(lambda blank: blank.join([record[0], *record[1]])))
obj_texts = st.tuples(st.lists(st.one_of(records, st.text(max_size=12)), max_size=14),
                      st.sampled_from(["\n", "\r\n", "\r"]), st.booleans()).map(
    lambda t: t[1].join(t[0]).encode("utf-8" if t[2] else "latin-1", errors="replace"))


def import_or_refuse(data: bytes, suffix: str):
    """import_mesh of data; a SceneInputError is a clean refusal (returns None)."""
    with tempfile.TemporaryDirectory() as scratch:
        source = Path(scratch) / f"input{suffix}"
        source.write_bytes(data)
        try:
            report = import_mesh(source, Path(scratch) / "cache")
        except SceneInputError as error:
            assert str(source) in str(error) and "\n" not in str(error)
            return None
        vertices, faces = read_ply(Path(report.output))
        assert len(faces) == report.triangles > 0 and np.isfinite(vertices).all()
        return report


@PROPERTIES
@given(data=st.one_of(obj_texts, st.binary(max_size=200)))
def test_any_obj_imports_or_is_refused_cleanly(data):
    import_or_refuse(data, ".obj")


@st.composite
def valid_objs(draw):
    """An OBJ of integer-coordinate vertices and polygons, each face written after its
    vertices with absolute or relative corners in any of the four corner forms, and what
    it holds: (text, triangles, area, low, high)."""
    newline, blank = draw(st.sampled_from(["\n", "\r\n"])), draw(blanks)
    lines, vertices, triangles = [], [], []
    for _ in range(draw(st.integers(1, 4))):
        count = draw(st.integers(3, 6))
        points = draw(st.lists(st.tuples(*[st.integers(-4, 4)] * 3), min_size=count, max_size=count))
        lines += [blank.join(["v", *map(str, point)]) for point in points] + ["vt 0 0", "vn 0 0 1"]
        vertices += points
        corners = list(range(len(vertices) - count, len(vertices)))
        relative = draw(st.booleans())
        form = draw(st.sampled_from(["{v}", "{v}/{t}", "{v}//{t}", "{v}/{t}/{t}"]))
        lines.append(blank.join(["f", *[form.format(v=(c - len(vertices) if relative else c + 1),
                                                     t=-1 if relative else len(vertices) // count)
                                         for c in corners]]))
        triangles += [[corners[0], corners[k - 1], corners[k]] for k in range(2, count)]
        if draw(st.booleans()):
            lines.append(draw(st.sampled_from(["# a comment", "g group", "usemtl stone", "o thing", ""])))
    points, faces = np.array(vertices, np.float64), np.array(triangles)
    a, b, c = points[faces[:, 0]], points[faces[:, 1]], points[faces[:, 2]]
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1).sum()
    used = points[np.unique(faces)]
    return newline.join(lines) + newline, len(faces), area, used.min(0), used.max(0)


@PROPERTIES
@given(obj=valid_objs())
def test_a_valid_obj_imports_exactly(obj):
    text, triangles, area, low, high = obj
    report = import_or_refuse(text.encode(), ".obj")
    assert report is not None, text
    assert report.triangles == triangles
    assert report.area == pytest.approx(area, rel=1e-6, abs=1e-9)
    assert np.array_equal(report.bounds_min, low) and np.array_equal(report.bounds_max, high)


@st.composite
def valid_plys(draw):
    count = draw(st.integers(3, 8))
    vertices = np.array(draw(st.lists(st.tuples(*[st.integers(-100, 100)] * 3), min_size=count, max_size=count)),
                        np.float32) / 4
    polygons = draw(st.lists(st.lists(st.integers(0, count - 1), min_size=3, max_size=5), min_size=1, max_size=6))
    extras = draw(st.lists(st.sampled_from(["nx", "ny", "nz", "red", "quality"]), unique=True, max_size=3))
    layout = {
        "vertex_properties": tuple(draw(st.permutations(["x", "y", "z", *extras]))),
        "extra_type": draw(st.sampled_from(["uchar", "float", "double", "short"])),
        "count_type": draw(st.sampled_from(["uchar", "char", "ushort", "int", "uint"])),
        "index_type": draw(st.sampled_from(["int", "uint"])),
        "face_before": tuple(draw(st.lists(st.just("flags"), max_size=1))),
        "face_after": tuple(draw(st.lists(st.just("material"), max_size=1))),
        "leading_elements": draw(st.integers(0, 2)),
    }
    return general_ply(vertices, polygons, **layout), vertices, fan(polygons)


@PROPERTIES
@given(ply=valid_plys())
def test_a_valid_ply_of_any_layout_is_read_exactly(tmp_path, ply):
    data, vertices, faces = ply
    (tmp_path / "any.ply").write_bytes(data)
    read_vertices, read_faces = read_ply(tmp_path / "any.ply")
    assert np.array_equal(read_vertices, vertices) and np.array_equal(read_faces, faces)


@st.composite
def damaged_plys(draw):
    data = bytearray(draw(valid_plys())[0])
    for _ in range(draw(st.integers(1, 3))):
        position = draw(st.integers(0, len(data)))
        action = draw(st.sampled_from(["cut", "flip", "insert", "digit"]))
        if action == "cut":
            del data[position:]
        elif action == "flip" and position < len(data):
            data[position] = draw(st.integers(0, 255))
        elif action == "insert":
            data[position:position] = draw(st.binary(min_size=1, max_size=4))
        elif action == "digit":  # counts in the header grow or shrink
            grown = data.replace(b" 1", b" 9", 1)
            data[:] = grown if draw(st.booleans()) else data.replace(b"3\n", b"99999999999\n", 1)
    return bytes(data)


@PROPERTIES
@given(data=st.one_of(damaged_plys(), st.binary(max_size=300)))
def test_any_ply_is_read_or_refused_cleanly(tmp_path, data):
    path = tmp_path / "damaged.ply"
    path.write_bytes(data)
    try:
        vertices, faces = read_ply(path)
    except SceneInputError as error:
        assert str(path) in str(error) and "\n" not in str(error)
        return
    assert vertices.dtype == np.float32 and np.isfinite(vertices).all()
    assert faces.dtype == np.int32 and faces.ndim == 2 and faces.shape[1] == 3
    assert len(faces) and faces.min() >= 0 and faces.max() < len(vertices)


@settings(max_examples=100, deadline=None)
@given(data=damaged_plys())
def test_any_ply_imports_or_is_refused_cleanly(data):
    import_or_refuse(data, ".ply")


coordinates = st.one_of(st.floats(), st.integers(-10, 10), st.just(10**400), st.booleans(), st.text(max_size=2))
points = st.one_of(st.lists(st.one_of(st.floats(-10, 10), st.integers(-10, 10)), min_size=3, max_size=3),
                   st.lists(coordinates, max_size=4))
views = st.fixed_dictionaries(
    {"name": st.one_of(st.from_regex(r"[A-Za-z0-9_-]{1,6}", fullmatch=True), st.text(max_size=4), st.integers()),
     "position": points, "look_at": points, "up": st.one_of(st.just([0, 1, 0]), points),
     "fov_y_deg": st.one_of(st.floats(), st.integers(-10, 200))},
    optional={"extra": st.none()})


def json_containers(inner):
    return st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=5), inner, max_size=3)


json_values = st.recursive(st.none() | st.booleans() | st.floats() | st.integers() | st.text(max_size=4),
                           json_containers, max_leaves=12)
view_documents = st.one_of(st.fixed_dictionaries({"views": st.lists(views, max_size=3)}),
                           st.fixed_dictionaries({"views": st.lists(json_values, max_size=3)}), json_values)


@PROPERTIES
@given(document=view_documents)
def test_any_views_file_is_read_or_refused_cleanly(tmp_path, document):
    path = tmp_path / "any.views.json"
    path.write_text(json.dumps(document))
    try:
        read = read_views(path)
    except SceneInputError as error:
        assert str(path) in str(error) and "\n" not in str(error)
        return
    assert read == document["views"] and read
    for view in read:
        assert_valid_view(view)


@PROPERTIES
@given(written=st.lists(views, max_size=3))
def test_views_are_written_to_be_read_back_or_refused(tmp_path, written):
    path = tmp_path / "written.views.json"
    path.unlink(missing_ok=True)
    try:
        write_views(path, written)
    except SceneInputError:
        assert not path.exists()
        return
    assert read_views(path) == written


@PROPERTIES
@given(data=st.binary(max_size=100))
def test_any_bytes_as_views_are_read_or_refused_cleanly(tmp_path, data):
    path = tmp_path / "bytes.views.json"
    path.write_bytes(data)
    try:
        read = read_views(path)
    except SceneInputError:
        return
    for view in read:
        assert_valid_view(view)

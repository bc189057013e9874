"""`wbvh` on hostile inputs: every input ends with a documented exit code and
a message naming the problem (no abort, no silent misreading)."""
import json
import os
import struct
import subprocess

import pytest

OK, ERROR, UNSUPPORTED = 0, 1, 3


def run(wbvh, *args, timeout=120):
    return subprocess.run([str(wbvh), *map(str, args)], capture_output=True, text=True, timeout=timeout)


def write_ply(path, triangles):
    """Binary little-endian PLY, three unshared float32 vertices a triangle."""
    header = (f"ply\nformat binary_little_endian 1.0\nelement vertex {3 * len(triangles)}\n"
              "property float x\nproperty float y\nproperty float z\n"
              f"element face {len(triangles)}\nproperty list uchar int vertex_indices\nend_header\n")
    body = b"".join(struct.pack("<9f", *(c for v in t for c in v)) for t in triangles)
    body += b"".join(struct.pack("<B3i", 3, 3 * i, 3 * i + 1, 3 * i + 2) for i in range(len(triangles)))
    path.write_bytes(header.encode() + body)
    return path


def write_views(path, *views):
    path.write_text(json.dumps({"views": list(views)}))
    return path


def view(name, position, look_at, up=(0, 1, 0), fov=50.0):
    return {"name": name, "position": list(position), "look_at": list(look_at), "up": list(up), "fov_y_deg": fov}


@pytest.mark.parametrize("seconds", ["2e10", "1e300", "inf", "nan", "0", "-1"])
def test_timeout_outside_the_range_is_refused(wbvh, seconds):
    """2e10 s used to overflow the nanoseconds and time out at once (exit 10)."""
    result = run(wbvh, "--timeout-s", seconds, "selftest")
    assert result.returncode == ERROR, result.stderr
    assert "fence timeout (--timeout-s)" in result.stderr and "must be in (0, 1e+06] seconds" in result.stderr


def test_largest_timeout_waits_normally(wbvh):
    result = run(wbvh, "--timeout-s", "1e6", "selftest")
    assert result.returncode == OK, result.stderr


@pytest.fixture(scope="module")
def huge(tmp_path_factory):
    """Finite float32 coordinates Embree cannot handle, seen from afar."""
    folder = tmp_path_factory.mktemp("huge")
    scene = write_ply(folder / "huge.ply", [((-1e30, -1e30, 0), (1e30, -1e30, 0), (0, 1e30, 0)),
                                             ((-1, -1, -5), (1, -1, -5), (0, 1, -5))])
    views = write_views(folder / "huge.views.json", view("front", (0, 0, 10), (0, 0, 0)))
    return scene, views


@pytest.mark.parametrize("command", [["verify"], ["run", "--backend", "embree"]])
def test_coordinates_embree_cannot_trace_are_unsupported(wbvh, huge, command):
    scene, views = huge
    result = run(wbvh, *command, "--scene", scene, "--views", views, "--resolution", "16x16")
    assert result.returncode == UNSUPPORTED, result.stderr
    assert "Embree cannot trace this scene: triangle 0 has coordinate -1.00000002e+30" in result.stderr, result.stderr


def test_gpu_run_traces_huge_coordinates(wbvh, huge):
    scene, views = huge
    # Samples of 1 ms: at the default 200 ms of traversal a two-triangle view renders thousands
    # of times per sample, and each render's launches wait far longer than they trace.
    result = run(wbvh, "run", "--scene", scene, "--views", views, "--resolution", "16x16", "--min-sample-ms", "1")
    assert result.returncode == OK, result.stderr


def test_views_directory_is_named(wbvh, huge, tmp_path):
    scene, _ = huge
    result = run(wbvh, "run", "--scene", scene, "--views", tmp_path, "--resolution", "16x16")
    assert result.returncode == ERROR, result.stderr
    assert f"{tmp_path}: not a regular file" in result.stderr and "internal error" not in result.stderr


def test_duplicate_views_key_is_refused(wbvh, huge, tmp_path):
    scene, _ = huge
    one = json.dumps([view("front", (0, 0, 10), (0, 0, 0))])
    views = tmp_path / "twice.views.json"
    views.write_text('{"views": ' + one + ', "views": ' + one + '}')
    result = run(wbvh, "run", "--scene", scene, "--views", views, "--resolution", "16x16")
    assert result.returncode == ERROR, result.stderr
    assert f'{views}: "views": duplicate key' in result.stderr, result.stderr


def test_scene_directory_is_named(wbvh, tmp_path):
    result = run(wbvh, "scene", "--scene", tmp_path)
    assert result.returncode == ERROR, result.stderr
    assert f"{tmp_path}: not a regular file" in result.stderr


def test_verify_accepts_rounding_at_the_hits_scale(wbvh, tmp_path):
    """A camera 3 mm above a tilted 2 km triangle: device and Embree differ by
    more than 1e-4 relative at t = 4 mm, by rounding of coordinates ~1.5."""
    scene = write_ply(tmp_path / "ground.ply", [((-1000, -10, 1000), (1000, 3, 1000), (7, 0.5, -1000))])
    ground = -1.52275  # the plane's height at x = z = 0
    views = write_views(tmp_path / "ground.views.json",
                        view("low", (0.1, ground + 0.003, 0.2), (0.3, ground - 1, 0.2), up=(0, 0, 1), fov=60.0))
    result = run(wbvh, "--json", "verify", "--scene", scene, "--views", views, "--arity", "8", "--kernel",
                 "separated", "--nodes", "full")
    assert result.returncode == OK, result.stderr
    primary = json.loads(result.stdout)["verify"]["variants"][0]["primary"]
    assert primary["disagreements"] == 0 and primary["max_relative_error"] > 1e-4, primary


def test_fifos_are_refused_without_waiting(wbvh, huge, tmp_path):
    scene, views = huge
    fifo = tmp_path / "input.fifo"
    os.mkfifo(fifo)
    for args in (["scene", "--scene", fifo], ["run", "--scene", scene, "--views", fifo]):
        result = run(wbvh, *args, timeout=30)
        assert result.returncode == ERROR, result.stderr
        assert f"{fifo}: not a regular file" in result.stderr


def test_camera_beyond_embrees_limit_is_unsupported(wbvh, tmp_path):
    scene = write_ply(tmp_path / "unit.ply", [((-1, -1, -5), (1, -1, -5), (0, 1, -5))])
    views = write_views(tmp_path / "far.views.json", view("far", (0, 0, 1e30), (0, 0, 0)))
    result = run(wbvh, "run", "--backend", "embree", "--scene", scene, "--views", views, "--resolution", "16x16")
    assert result.returncode == UNSUPPORTED, result.stderr
    assert "Embree cannot trace ray 0 (origin 0 0 1.00000002e+30" in result.stderr, result.stderr

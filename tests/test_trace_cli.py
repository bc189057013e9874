"""`wbvh run` and `wbvh verify` from outside, on lavapipe with the validation
layer: every traversal variant agrees with Embree, stack overflow and lost rays
are errors, images repeat bit for bit, impossible workgroups are refused, the
separated kernel's shader clock agrees with its timestamps."""
import json
import os
import subprocess

import numpy as np
import pytest
import trimesh

from dispatch_checks import assert_participating_workgroups_consistent

pytestmark = pytest.mark.slow  # minutes on lavapipe: started first (conftest.py)


def run(wbvh, *args, timeout=240):
    return subprocess.run([str(wbvh), "--validate", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout)


def write_scene(folder, name, mesh, views):
    path = folder / f"{name}.ply"
    mesh.export(path, encoding="binary")
    views_path = folder / f"{name}.views.json"
    views_path.write_text(json.dumps({"views": views}))
    return path, views_path


def view(name, position, look_at, up=(0, 1, 0), fov=50.0):
    return {"name": name, "position": list(position), "look_at": list(look_at), "up": list(up), "fov_y_deg": fov}


@pytest.fixture(scope="module")
def clutter(tmp_path_factory):
    """A ground plane, a sphere and scattered boxes: curved, flat and
    axis-aligned faces (zero direction components meet box slabs)."""
    parts = [trimesh.creation.box(extents=[6, 0.1, 6]).apply_translation([0, -0.05, 0]),
             trimesh.creation.icosphere(subdivisions=3, radius=0.7).apply_translation([0, 0.7, 0])]
    rng = np.random.default_rng(7)
    for centre in rng.uniform([-2.5, 0, -2.5], [2.5, 1.5, 2.5], (60, 3)):
        parts.append(trimesh.creation.box(extents=rng.uniform(0.05, 0.4, 3)).apply_translation(centre))
    views = [view("front", (0, 1.2, 4.5), (0, 0.6, 0)),
             view("axis", (0, 0.5, 5), (0, 0.5, 0), fov=70.0),  # rays with exactly zero components
             view("above", (0.5, 5, 0.3), (0, 0, 0), up=(0, 0, -1), fov=60.0)]
    return write_scene(tmp_path_factory.mktemp("clutter"), "clutter", trimesh.util.concatenate(parts), views)


@pytest.fixture(scope="module")
def slivers(tmp_path_factory):
    """Long thin triangles, a fan of needles sharing one vertex, coincident
    copies of the same triangles and a finely split quad whose triangles share
    every edge: the cases where traversal and intersection go wrong."""
    rng = np.random.default_rng(11)
    tris = []
    for _ in range(300):  # needles: 4 units long, 1e-3 wide
        a = rng.uniform(-2, 2, 3)
        d = rng.normal(size=3)
        d *= 4 / np.linalg.norm(d)
        side = np.cross(d, rng.normal(size=3))
        tris.append([a, a + d, a + d + 1e-3 * side / np.linalg.norm(side)])
    for k in range(64):  # fan around the origin
        t0, t1 = 2 * np.pi * k / 64, 2 * np.pi * (k + 1) / 64
        tris.append([[0, 0, -1], [3 * np.cos(t0), 3 * np.sin(t0), -1], [3 * np.cos(t1), 3 * np.sin(t1), -1]])
    coincident = [tris[i] for i in range(0, 300, 7)]
    tris += coincident + coincident
    n = 24  # split quad at z = -2
    for i in range(n):
        for j in range(n):
            x0, x1, y0, y1 = -3 + 6 * i / n, -3 + 6 * (i + 1) / n, -3 + 6 * j / n, -3 + 6 * (j + 1) / n
            tris.append([[x0, y0, -2], [x1, y0, -2], [x1, y1, -2]])
            tris.append([[x0, y0, -2], [x1, y1, -2], [x0, y1, -2]])
    vertices = np.asarray(tris, dtype=np.float64).reshape(-1, 3)
    mesh = trimesh.Trimesh(vertices=vertices, faces=np.arange(len(vertices)).reshape(-1, 3), process=False)
    views = [view("centre", (0.01, 0.02, 5), (0, 0, -1)), view("oblique", (4, 3, 4), (0, 0, -1), fov=60.0)]
    return write_scene(tmp_path_factory.mktemp("slivers"), "slivers", mesh, views)


@pytest.fixture(scope="module")
def stacked(tmp_path_factory):
    """128 parallel quads seen head-on: every ray meets every box, so the
    traversal stack grows with the depth of the tree."""
    tris = []
    for k in range(128):
        z = -0.05 * k
        tris += [[[-1, -1, z], [1, -1, z], [1, 1, z]], [[-1, -1, z], [1, 1, z], [-1, 1, z]]]
    vertices = np.asarray(tris, dtype=np.float64).reshape(-1, 3)
    mesh = trimesh.Trimesh(vertices=vertices, faces=np.arange(len(vertices)).reshape(-1, 3), process=False)
    return write_scene(tmp_path_factory.mktemp("stacked"), "stacked", mesh, [view("head_on", (0, 0, 3), (0, 0, 0))])


SMALL = ["--resolution", "40x30", "--spp", "1", "--bounces", "3"]
# Runs of such small images take 1 ms samples: at the default 200 ms of traversal they render
# thousands of times per sample, each render waiting on its launches far longer than it traces
# (test_run_reports_every_ray_and_counters keeps the default).
SHORT_SAMPLES = ["--min-sample-ms", "1"]


@pytest.mark.parametrize("scene", ["clutter", "slivers"])
def test_every_variant_agrees_with_embree(wbvh, scene, request):
    path, views = request.getfixturevalue(scene)
    result = run(wbvh, "verify", "--scene", path, "--views", views, "--arity", "2,4,6,8",
                 "--kernel", "separated,single", "--workgroup", "32x2,8x4", "--traversal", "sorting_network,cwbvh",
                 *SMALL, "--json")
    assert result.returncode == 0, result.stderr
    doc = json.loads(result.stdout)["verify"]
    assert doc["passed"] and doc["tolerance"] == 1e-4
    variants = doc["variants"]
    # Every arity x kernel x workgroup x nodes x stack entry with the sorting network, and the
    # CWBVH (8-wide, full nodes and node entries only) in each kernel mode and workgroup.
    assert len(variants) == 4 * 2 * 2 * 2 * 2 + 2 * 2
    assert {v["nodes"] for v in variants} == {"full", "quantized"}
    assert {v["stack_entry"] for v in variants} == {"node", "node_distance"}
    assert {(v["arity"], v["nodes"], v["stack_entry"]) for v in variants if v["traversal"] == "cwbvh"} == {
        (8, "full", "node")}
    for v in variants:
        assert v["passed"], v
        assert v["primary"]["rays"] == 40 * 30 * (3 if scene == "clutter" else 2)
        assert v["secondary"]["rays"] > 0
        assert v["rays_issued"] == v["rays_finished"] == v["primary"]["rays"] + v["secondary"]["rays"]
        assert v["primary"]["disagreements"] == v["secondary"]["disagreements"] == 0


def test_stack_overflow_is_an_error(wbvh, stacked):
    path, views = stacked
    common = ["run", "--scene", path, "--views", views, "--arity", "2", "--resolution", "16x16", "--spp", "1",
              "--bounces", "0", "--repeat", "1"]
    result = run(wbvh, *common, "--stack-size", "2")
    assert result.returncode == 4, result.stderr
    assert "stack overflow" in result.stderr and "--stack-size 2" in result.stderr
    assert run(wbvh, *common, "--stack-size", "64").returncode == 0


@pytest.mark.parametrize("kernel", ["separated", "single"])
def test_images_repeat_bit_for_bit(wbvh, clutter, tmp_path, kernel):
    path, views = clutter
    images = []
    for attempt in range(2):
        folder = tmp_path / str(attempt)
        result = run(wbvh, "run", "--scene", path, "--views", views, "--kernel", kernel, "--resolution", "32x24",
                     "--spp", "2", "--bounces", "2", "--repeat", "2", *SHORT_SAMPLES, "--image-dir", folder, "--json")
        assert result.returncode == 0, result.stderr
        assert json.loads(result.stdout)["trace"]["images_identical_across_repeats"]
        images.append({p.name: p.read_bytes() for p in sorted(folder.glob("*.pfm"))})
    assert sorted(images[0]) == ["above.pfm", "axis.pfm", "front.pfm"]
    assert images[0] == images[1]
    header, pixels = images[0]["front.pfm"].split(b"\n-1.0\n", 1)
    assert header == b"PF\n32 24" and len(pixels) == 32 * 24 * 12
    rgb = np.frombuffer(pixels, dtype="<f4")
    assert np.isfinite(rgb).all() and rgb.max() > 0.1  # the sky lights the scene


def test_run_reports_every_ray_and_counters(wbvh, clutter):
    path, views = clutter
    result = run(wbvh, "run", "--scene", path, "--views", views, "--kernel", "single", "--arity", "8",
                 "--resolution", "24x16", "--spp", "2", "--bounces", "2", "--repeat", "2", "--counters", "--json")
    assert result.returncode == 0, result.stderr
    doc = json.loads(result.stdout)
    trace = doc["trace"]
    assert trace["kernel"] == "single" and trace["workgroup"] == [32, 2] and trace["language"] == "glsl"
    assert trace["dispatch"]["workgroups"] >= 1 and trace["dispatch"]["reason"]
    assert trace["intersection"]["triangle"] == "watertight"
    assert trace["rays_issued"] == trace["rays_finished"] > 0
    # A sample renders each view renders_per_sample times (at least min_sample_ms).
    assert trace["clock"] == "shader_clock" and trace["min_sample_ms"] == 200
    assert trace["primary"]["rays"] == sum(v["renders_per_sample"] for v in trace["views"]) * 24 * 16 * 2
    assert trace["counters"]["primary"]["rays"] == 3 * 24 * 16 * 2
    for v in trace["views"]:
        assert len(v["primary"]["ms"]) == len(v["primary"]["mrps"]) == 2
        assert all(m > 0 for m in v["primary"]["mrps"] + v["secondary"]["mrps"])
    counters = trace["counters"]
    for kind in ("primary", "secondary"):
        c = counters[kind]
        assert c["nodes_visited"] >= c["rays"] > 0 and c["boxes_tested"] >= c["nodes_visited"]
        assert isinstance(c["triangles_tested"], int) and c["triangles_tested"] > 0
    assert doc["pipeline"] == {"available": False} or doc["pipeline"]["available"]
    assert doc["build"]["arity"] == 8 and doc["build"]["stats"]["internal_nodes"] > 0


def test_quantized_nodes_trace_the_same_image(wbvh, clutter, tmp_path):
    """Same tree and conservative boxes: the same closest hits, so the same image."""
    path, views = clutter
    docs = {}
    for nodes in ("full", "quantized"):
        result = run(wbvh, "run", "--scene", path, "--views", views, "--arity", "4", "--nodes", nodes,
                     *SMALL, *SHORT_SAMPLES, "--repeat", "1", "--image-dir", tmp_path / nodes, "--json")
        assert result.returncode == 0, result.stderr
        docs[nodes] = json.loads(result.stdout)
    assert docs["full"]["trace"]["nodes"]["format"] == "full"
    assert docs["full"]["trace"]["nodes"]["node_size_bytes"] == 120
    quantized = docs["quantized"]["trace"]["nodes"]
    assert quantized["format"] == "quantized" and quantized["node_size_bytes"] == 56
    assert quantized["bytes"] == 56 * docs["quantized"]["build"]["stats"]["internal_nodes"]
    for image in (tmp_path / "full").iterdir():
        assert image.read_bytes() == (tmp_path / "quantized" / image.name).read_bytes(), image.name


def test_embree_backend_traces_the_same_paths(wbvh, clutter):
    path, views = clutter
    args = ["run", "--scene", path, "--views", views, "--resolution", "32x24", "--spp", "1", "--bounces", "2",
            "--repeat", "1", *SHORT_SAMPLES, "--json"]
    gpu = json.loads(run(wbvh, *args).stdout)["trace"]
    result = run(wbvh, *args, "--backend", "embree")
    assert result.returncode == 0, result.stderr
    embree = json.loads(result.stdout)["trace"]
    assert embree["backend"] == "embree" and embree["embree"]["threads"] >= 1
    def per_render(trace, kind):
        return sum(v[kind]["rays"] / v["renders_per_sample"] for v in trace["views"])
    assert per_render(embree, "primary") == per_render(gpu, "primary")
    # Same camera, random numbers and shading: the bounces differ only by rounding.
    assert abs(per_render(embree, "secondary") - per_render(gpu, "secondary")) <= 0.01 * per_render(gpu, "secondary")
    assert embree["primary"]["mrps"] > 0 and embree["secondary"]["mrps"] > 0


@pytest.mark.parametrize("workgroup", ["1025x1", "64x32", "1x2000"])
def test_impossible_workgroup_is_refused(wbvh, clutter, workgroup):
    path, views = clutter
    result = run(wbvh, "run", "--scene", path, "--views", views, "--workgroup", workgroup, timeout=60)
    assert result.returncode == 3, result.stderr
    assert f"--workgroup {workgroup}" in result.stderr
    result = run(wbvh, "verify", "--scene", path, "--views", views, "--workgroup", f"32x2,{workgroup}", timeout=60)
    assert result.returncode == 3, result.stderr


@pytest.mark.parametrize("views, field", [
    ({"views": [{"name": "a", "position": [0, 0, 1], "look_at": [0, 0, 0], "up": [0, 1, 0]}]}, "views[0].fov_y_deg"),
    ({"views": [{"name": "a", "position": [0, 0], "look_at": [0, 0, 0], "up": [0, 1, 0], "fov_y_deg": 40}]},
     "views[0].position"),
    ({"views": [{"name": "a b", "position": [0, 0, 1], "look_at": [0, 0, 0], "up": [0, 1, 0], "fov_y_deg": 40}]},
     "views[0].name"),
    ({"views": [{"name": "a", "position": [0, 0, 1], "look_at": [0, 0, 0], "up": [0, 0, 1], "fov_y_deg": 40}]},
     "views[0].up"),
    ({"cameras": []}, "cameras"),
])
def test_bad_views_file_names_the_field(wbvh, clutter, tmp_path, views, field):
    path, _ = clutter
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(views))
    result = run(wbvh, "run", "--scene", path, "--views", bad, timeout=60)
    assert result.returncode == 1
    assert str(bad) in result.stderr and field in result.stderr


@pytest.mark.parametrize("kernel", ["separated", "single"])
@pytest.mark.parametrize("nodes", ["full", "quantized"])
def test_slang_and_glsl_render_the_same_image(wbvh, clutter, tmp_path, kernel, nodes):
    """The Slang kernels are the GLSL ones written in Slang: same rays, same hits, same pixels."""
    path, views = clutter
    for language in ("glsl", "slang"):
        result = run(wbvh, "run", "--scene", path, "--views", views, "--kernel", kernel, "--language", language,
                     "--nodes", nodes, *SMALL, *SHORT_SAMPLES, "--repeat", "1", "--image-dir", tmp_path / language)
        assert result.returncode == 0, result.stderr
    for image in (tmp_path / "glsl").iterdir():
        assert image.read_bytes() == (tmp_path / "slang" / image.name).read_bytes(), image.name


def test_slang_traversal_kernel_agrees_with_embree(wbvh, slivers):
    path, views = slivers
    result = run(wbvh, "verify", "--scene", path, "--views", views, "--language", "slang", "--arity", "2,4,6,8",
                 "--kernel", "separated,single", *SMALL, "--json")
    assert result.returncode == 0, result.stderr
    doc = json.loads(result.stdout)["verify"]
    assert doc["passed"] and all(v["language"] == "slang" for v in doc["variants"])
    assert {(v["kernel"], v["nodes"]) for v in doc["variants"]} == {
        (kernel, nodes) for kernel in ("separated", "single") for nodes in ("full", "quantized")}


def test_both_stack_entries_trace_the_same_image(wbvh, clutter, tmp_path):
    """Node-only entries (the paper's) skip no entry at pop, so they visit at least the
    nodes that entries with distances visit, and find the same closest hits."""
    path, views = clutter
    counters = {}
    for entry in ("node", "node_distance"):
        result = run(wbvh, "run", "--scene", path, "--views", views, "--arity", "4", "--stack-entry", entry,
                     *SMALL, *SHORT_SAMPLES, "--repeat", "1", "--counters", "--image-dir", tmp_path / entry, "--json")
        assert result.returncode == 0, result.stderr
        trace = json.loads(result.stdout)["trace"]
        assert trace["stack_entry"] == entry and trace["stack_size"] == 64 and trace["stack_size_requested"] == 0
        counters[entry] = trace["counters"]
    for kind in ("primary", "secondary"):
        assert counters["node"][kind]["nodes_visited"] >= counters["node_distance"][kind]["nodes_visited"] > 0
    assert counters["node"]["secondary"]["nodes_visited"] > counters["node_distance"]["secondary"]["nodes_visited"]
    for image in (tmp_path / "node").iterdir():
        assert image.read_bytes() == (tmp_path / "node_distance" / image.name).read_bytes(), image.name


# --- The driver's traversal (--backend ray_query) ---------------------------------


@pytest.mark.parametrize("scene", ["clutter", "slivers"])
def test_ray_query_agrees_with_embree(wbvh, scene, request):
    """The driver's hits on our rays, in both kernel modes; axes that do not apply to it
    (arity, nodes, stack entries) name no variant."""
    path, views = request.getfixturevalue(scene)
    result = run(wbvh, "verify", "--scene", path, "--views", views, "--backend", "ray_query",
                 "--kernel", "separated,single", "--workgroup", "32x2,8x4", *SMALL, "--json")
    assert result.returncode == 0, result.stderr
    doc = json.loads(result.stdout)["verify"]
    assert doc["passed"] and doc["backend"] == "ray_query"
    assert [(v["kernel"], v["workgroup"]) for v in doc["variants"]] == [
        ("separated", [32, 2]), ("separated", [8, 4]), ("single", [32, 2]), ("single", [8, 4])]
    for v in doc["variants"]:
        assert "arity" not in v and "nodes" not in v and v["language"] == "glsl"
        assert v["rays_issued"] == v["rays_finished"] == v["primary"]["rays"] + v["secondary"]["rays"]
        assert v["primary"]["disagreements"] == v["secondary"]["disagreements"] == 0


def test_ray_query_run_reports_the_drivers_build_and_no_counters(wbvh, clutter):
    path, views = clutter
    result = run(wbvh, "run", "--scene", path, "--views", views, "--backend", "ray_query", "--arity", "8",
                 "--resolution", "24x16", "--spp", "1", "--bounces", "2", "--repeat", "2", "--build-repeat", "2",
                 "--counters", "--json")
    assert result.returncode == 0, result.stderr
    doc = json.loads(result.stdout)
    trace, build = doc["trace"], doc["build"]
    assert trace["backend"] == "ray_query" and trace["kernel"] == "separated" and trace["language"] == "glsl"
    assert trace["rays_issued"] == trace["rays_finished"] > 0
    assert trace["primary"]["mrps"] > 0 and trace["secondary"]["mrps"] > 0
    # Not counted by the driver: absent, not zero; our BVH's parameters do not apply.
    assert "counters" not in trace and "nodes" not in trace and "stack_size" not in trace
    assert "arity" not in build and "stats" not in build
    memory = build["memory"]
    assert 0 < memory["blas_compacted_bytes"] <= memory["blas_bytes"] and memory["tlas_bytes"] > 0
    triangles = doc["scene"]["triangles"]
    assert memory["vertex_bytes"] == 36 * triangles
    assert build["repetitions"] == 2 and len(build["samples_ms"]["blas"]) == 2
    assert build["times_ms"]["total"] == pytest.approx(sum(build["times_ms"][s] for s in ("blas", "compact", "tlas")))
    assert [p["shader"] for p in doc["pipeline_compile"] if p["shader"].startswith("trace/traverse")] == [
        "trace/traverse_ray_query_clock"]


def test_ray_query_renders_embrees_image(wbvh, clutter, tmp_path):
    """Same rays, same shading: the driver's image is Embree's up to rounding."""
    path, views = clutter
    images = {}
    for backend in ("ray_query", "embree"):
        result = run(wbvh, "run", "--scene", path, "--views", views, "--backend", backend, *SMALL, *SHORT_SAMPLES, "--repeat", "1",
                     "--image-dir", tmp_path / backend)
        assert result.returncode == 0, result.stderr
        images[backend] = sorted((tmp_path / backend).glob("*.pfm"))
    assert [p.name for p in images["ray_query"]] == [p.name for p in images["embree"]] != []
    for ours, theirs in zip(images["ray_query"], images["embree"]):
        a = np.frombuffer(ours.read_bytes()[-40 * 30 * 12:], dtype="<f4")
        b = np.frombuffer(theirs.read_bytes()[-40 * 30 * 12:], dtype="<f4")
        assert np.mean(np.abs(a - b)) < 1e-3, ours.name


def test_ray_query_refuses_what_it_cannot_do(wbvh, clutter):
    path, views = clutter
    common = ["--scene", path, "--views", views, "--resolution", "8x8", "--spp", "1", "--bounces", "0"]
    slang = run(wbvh, "run", *common, "--backend", "ray_query", "--language", "slang")
    # No Slang kernels (the registry's ray_query has GLSL only): unsupported, as the CWBVH's Slang.
    assert slang.returncode == 3 and "--backend ray_query with --language slang" in slang.stderr
    assert "GLSL only" in slang.stderr
    embree = run(wbvh, "verify", *common, "--backend", "embree")
    assert embree.returncode == 1 and "compare Embree with itself" in embree.stderr


@pytest.mark.parametrize("threads, lowest_ratio", [("0", 0.8), ("2", 0.5)])
def test_separated_kernel_shader_clock_lies_inside_its_timestamps(wbvh, clutter, threads, lowest_ratio):
    """Per sample, the shader clock (first start to last end of a traversal's
    invocations) spans part of what the timestamps around its dispatch span:
    never more, and most of it on dispatches long enough to time (tens of ms).
    The gap is lavapipe's per-dispatch start and stop: with a thread pool
    (LP_NUM_THREADS > 0) waking the workers and the queue thread, under load
    up to several ms; without one (0) microseconds (docs/measurement.md)."""
    path, views = clutter
    result = subprocess.run([str(wbvh), "run", "--scene", str(path), "--views", str(views), "--kernel", "separated",
                             "--workgroup", "32x32", "--resolution", "192x192", "--spp", "1", "--bounces", "0",
                             "--repeat", "2", "--json"],
                            capture_output=True, text=True, timeout=240, env={**os.environ, "LP_NUM_THREADS": threads})
    assert result.returncode == 0, result.stderr
    trace = json.loads(result.stdout)["trace"]
    assert trace["clock"] == "shader_clock"
    for view in trace["views"]:
        for clock_ms, timestamps_ms in zip(view["primary"]["ms"], view["timestamps_ms"]["primary"], strict=True):
            assert lowest_ratio * timestamps_ms <= clock_ms <= 1.001 * timestamps_ms, (view["view"], threads)
    # The core's own check of the same: Mesa's clock counts nanoseconds, and the run agrees within its band.
    check = trace["clock_check"]
    assert check["tick_ns"] == 1.0 and "Mesa" in check["source"] and check["compared"] == "traversal dispatches"
    assert check["ok"] and check["band"][0] <= check["best_ratio"] <= check["band"][1], check
    assert check["ratio"] <= check["best_ratio"]


@pytest.mark.parametrize("threads", ["1", "2", "4"])
def test_separated_launch_does_not_grow_with_the_rays(wbvh, clutter, threads):
    """The separated traversal launches what lavapipe runs at once, one workgroup
    per driver thread, at any resolution; only subgroups that traced a ray take
    part (count and time); a forced per-ray launch (--persistent-workgroups, the
    launch GPUs got before) launches that many, of which as few take part."""
    path, views = clutter
    env = {**os.environ, "LP_NUM_THREADS": threads}

    def dispatch(resolution, *flags):
        result = subprocess.run([str(wbvh), "--validate", "run", "--scene", str(path), "--views", str(views),
                                 "--kernel", "separated", "--resolution", resolution, "--spp", "1", "--bounces", "2",
                                 "--repeat", "1", "--min-sample-ms", "1", "--json", *flags],
                                capture_output=True, text=True, timeout=240, env=env)
        assert result.returncode == 0, result.stderr
        trace = json.loads(result.stdout)["trace"]
        assert trace["rays_issued"] == trace["rays_finished"]
        return trace["dispatch"]

    small, large = dispatch("24x16"), dispatch("128x96")  # 6 and 192 workgroups of rays
    for d in (small, large):
        assert d["workgroups"] == int(threads) and "one workgroup per driver thread" in d["reason"], d
        taking_part = d["participating_subgroups"]
        assert 1 <= taking_part["min"] <= taking_part["max"] <= d["launched_subgroups"], d
        assert taking_part["launches"] >= 3  # every launch with rays, of the warm-up and timed renders
        assert_participating_workgroups_consistent(d)
    per_ray = dispatch("128x96", "--persistent-workgroups", str(128 * 96 // 64))
    assert per_ray["workgroups"] == 192 and per_ray["launched_subgroups"] > large["launched_subgroups"]
    assert per_ray["participating_subgroups"]["max"] <= per_ray["launched_subgroups"]
    assert_participating_workgroups_consistent(per_ray)
@pytest.mark.parametrize("scene", ["clutter", "slivers"])
def test_cwbvh_agrees_with_embree(wbvh, scene, request):
    path, views = request.getfixturevalue(scene)
    result = run(wbvh, "verify", "--scene", path, "--views", views, "--arity", "8", "--traversal", "cwbvh",
                 "--kernel", "separated,single", "--workgroup", "32x2,8x4", *SMALL, "--json")
    assert result.returncode == 0, result.stderr
    variants = json.loads(result.stdout)["verify"]["variants"]
    assert len(variants) == 4 and all(v["traversal"] == "cwbvh" for v in variants)
    for v in variants:
        assert v["passed"] and v["stack_overflows"] == 0, v
        assert v["primary"]["disagreements"] == v["secondary"]["disagreements"] == 0
        assert v["rays_issued"] == v["rays_finished"] == v["primary"]["rays"] + v["secondary"]["rays"]


@pytest.mark.parametrize("scene", ["clutter", "slivers"])
def test_shared_stack_agrees_with_embree(wbvh, scene, request):
    """The variant added through the registry alone: its stack in workgroup memory, by lane
    (two workgroup sizes: 64 and 32 lanes interleaved), every node layout and entry kind."""
    path, views = request.getfixturevalue(scene)
    result = run(wbvh, "verify", "--scene", path, "--views", views, "--arity", "2,8", "--traversal", "shared_stack",
                 "--kernel", "separated,single", "--workgroup", "32x2,8x4", *SMALL, "--json")
    assert result.returncode == 0, result.stderr
    variants = json.loads(result.stdout)["verify"]["variants"]
    assert len(variants) == 2 * 2 * 2 * 2 * 2 and {v["traversal"] for v in variants} == {"shared_stack"}
    for v in variants:
        assert v["passed"] and v["stack_overflows"] == 0, v
        assert v["primary"]["disagreements"] == v["secondary"]["disagreements"] == 0


def test_shared_stack_counts_what_the_sorting_network_counts(wbvh, clutter):
    """Only where the stack lives differs: the same nodes, boxes and triangles, ray for ray;
    the run reports the stack it ran (48 entries of 4 bytes in shared memory)."""
    path, views = clutter
    docs = {}
    for traversal in ("sorting_network", "shared_stack"):
        result = run(wbvh, "run", "--scene", path, "--views", views, "--arity", "4", "--traversal", traversal,
                     *SMALL, *SHORT_SAMPLES, "--repeat", "1", "--counters", "--json")
        assert result.returncode == 0, result.stderr
        docs[traversal] = json.loads(result.stdout)["trace"]
    assert docs["shared_stack"]["counters"] == docs["sorting_network"]["counters"]
    assert (docs["shared_stack"]["stack_size"], docs["shared_stack"]["stack_bytes"],
            docs["shared_stack"]["stack_memory"]) == (48, 192, "shared")
    assert (docs["sorting_network"]["stack_size"], docs["sorting_network"]["stack_bytes"],
            docs["sorting_network"]["stack_memory"]) == (64, 256, "local")


def test_shared_stack_beyond_the_devices_shared_memory_is_unsupported(wbvh, clutter):
    path, views = clutter
    result = run(wbvh, "run", "--scene", path, "--views", views, "--arity", "4", "--traversal", "shared_stack",
                 "--stack-size", "1024", "--stack-entry", "node_distance", *SMALL, *SHORT_SAMPLES, "--repeat", "1")
    assert result.returncode == 3, result.stderr
    assert "bytes of shared memory" in result.stderr and "--stack-size" in result.stderr


def test_cwbvh_run_reports_its_nodes_and_counters(wbvh, clutter):
    path, views = clutter
    docs = {}
    for traversal in ("sorting_network", "cwbvh"):
        result = run(wbvh, "run", "--scene", path, "--views", views, "--arity", "8", "--traversal", traversal,
                     *SMALL, *SHORT_SAMPLES, "--repeat", "1", "--counters", "--json")
        assert result.returncode == 0, result.stderr
        docs[traversal] = json.loads(result.stdout)
    doc = docs["cwbvh"]
    trace, cwbvh = doc["trace"], doc["build"]["cwbvh"]
    assert trace["traversal"] == "cwbvh" and trace["stack_size"] == 32
    assert trace["stack_bytes"] == 32 * 8 and trace["stack_memory"] == "local"  # the registry's, not 64 x 8
    assert trace["nodes"]["node_size_bytes"] == cwbvh["node_size_bytes"] == 80
    assert trace["nodes"]["bytes"] == cwbvh["node_bytes"] == 80 * cwbvh["internal_nodes"]
    assert doc["build"]["times_ms"]["cwbvh_encode"] > 0 and cwbvh["slot_assignment"] == "greedy"
    assert "cwbvh_encode" not in docs["sorting_network"]["build"]["times_ms"]  # a stage of the CWBVH runs only
    # The same tree: as many nodes, plus one per leaf that needed a node of its own.
    stats = doc["build"]["stats"]
    assert docs["sorting_network"]["build"]["stats"] == stats and "cwbvh" not in docs["sorting_network"]["build"]
    assert cwbvh["internal_nodes"] == stats["internal_nodes"] + cwbvh["leaves_split_into_nodes"]
    assert sum(size * count for size, count in enumerate(cwbvh["leaf_slot_histogram"])) == stats["triangles"]
    for kind in ("primary", "secondary"):
        c, reference = trace["counters"][kind], docs["sorting_network"]["trace"]["counters"][kind]
        assert c["rays"] == reference["rays"]
        assert c["nodes_visited"] >= c["rays"] > 0 and c["boxes_tested"] >= c["nodes_visited"]
        assert c["triangles_tested"] > 0


@pytest.mark.parametrize("flags, code, message", [
    (["--arity", "4"], 1, "--traversal cwbvh with --arity 4"),
    (["--arity", "8", "--nodes", "quantized"], 1, "--traversal cwbvh with --nodes quantized"),
    (["--arity", "8", "--stack-entry", "node_distance"], 1, "--traversal cwbvh with --stack-entry node_distance"),
    (["--arity", "8", "--language", "slang"], 3, "GLSL only"),
])
def test_cwbvh_refuses_what_it_is_not(wbvh, clutter, flags, code, message):
    path, views = clutter
    result = run(wbvh, "run", "--scene", path, "--views", views, "--traversal", "cwbvh", *flags, *SMALL, *SHORT_SAMPLES,
                 "--repeat", "1")
    assert result.returncode == code, result.stderr
    assert message in result.stderr

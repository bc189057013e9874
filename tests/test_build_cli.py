"""`wbvh build` from outside: JSON shape, --check, injected faults, bad flags."""
import json
import subprocess

import numpy as np
import pytest
import trimesh


def run(wbvh, *args):
    return subprocess.run([str(wbvh), "--validate", *map(str, args)], capture_output=True, text=True, timeout=120)


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    """A sphere plus scattered small boxes: curved, flat and coincident faces."""
    parts = [trimesh.creation.icosphere(subdivisions=4)]
    rng = np.random.default_rng(3)
    for centre in rng.uniform(-2, 2, (40, 3)):
        parts.append(trimesh.creation.box(extents=[0.1, 0.2, 0.05]).apply_translation(centre))
    mesh = trimesh.util.concatenate(parts)
    path = tmp_path_factory.mktemp("scene") / "scene.ply"
    mesh.export(path, encoding="binary")
    return path, len(mesh.faces)


@pytest.mark.parametrize("arity", [2, 4, 6, 8])
@pytest.mark.parametrize("builder", ["ploc", "lbvh"])
def test_build_reports_statistics_and_passes_check(wbvh, scene, arity, builder):
    path, faces = scene
    result = run(wbvh, "build", "--scene", path, "--arity", arity, "--builder", builder, "--check", "--json")
    assert result.returncode == 0, result.stderr
    doc = json.loads(result.stdout)
    build, stats = doc["build"], doc["build"]["stats"]
    assert doc["scene"]["triangles"] == faces
    assert doc["check"] == {"passed": True, "violation": ""}
    assert build["arity"] == arity and build["builder"] == builder
    assert build["times_ms"]["total"] > 0
    assert set(build["times_ms"]) >= {"bounds", "morton", "sort", builder, "collapse", "widen", "total"}
    assert (build["ploc_iterations"] > 0) == (builder == "ploc")
    assert 1 < stats["avg_children_per_node"] <= arity
    assert sum(stats["leaf_size_histogram"]) == stats["leaves"]
    assert sum(size * n for size, n in enumerate(stats["leaf_size_histogram"])) == faces
    assert stats["node_bytes"] == stats["internal_nodes"] * (8 + 28 * arity)
    assert stats["sah_cost"] > 0


def test_same_input_gives_the_same_bvh(wbvh, scene):
    path, _ = scene
    first, second = (json.loads(run(wbvh, "build", "--scene", path, "--json").stdout)["build"]["stats"]
                     for _ in range(2))
    assert first == second


@pytest.mark.parametrize("fault, message", [("box", "does not contain"), ("triangle", "triangle"),
                                            ("ref", "referenced")])
def test_check_catches_injected_faults(wbvh, scene, fault, message):
    path, _ = scene
    result = run(wbvh, "build", "--scene", path, "--check", "--inject-fault", fault)
    assert result.returncode == 4, result.stderr
    assert message in result.stderr


@pytest.mark.parametrize("flags, message", [(["--arity", "5"], "--arity"), (["--max-leaf-size", "16"], "max-leaf-size"),
                                            (["--ct", "0"], "--ct"), (["--builder", "sah"], "--builder")])
def test_bad_parameters_are_refused(wbvh, scene, flags, message):
    path, _ = scene
    result = run(wbvh, "build", "--scene", path, *flags)
    assert result.returncode in (1, 2)
    assert message in result.stderr


def test_cwbvh_is_a_build_stage_checked_against_the_host_encoder(wbvh, scene):
    """--cwbvh: the CWBVH encoded on the device (stage cwbvh_encode, no host wait of its
    own), compared word for word with the host encoder's by --check and timed beside it by
    --compare host-cwbvh; refused at another arity and without --cwbvh, naming why."""
    path, faces = scene
    result = run(wbvh, "build", "--scene", path, "--arity", 8, "--cwbvh", "--check", "--compare", "host-cwbvh",
                 "--repeat", 2, "--json")
    assert result.returncode == 0, result.stderr
    doc = json.loads(result.stdout)
    build, host = doc["build"], doc["compare"]["host_cwbvh"]
    assert doc["check"] == {"passed": True, "violation": ""}
    assert build["times_ms"]["cwbvh_encode"] > 0 and build["host_syncs"]["cwbvh_encode"] == 0
    assert build["host_syncs"]["total"] == 2
    assert build["cwbvh"]["triangle_bytes"] == 36 * faces
    assert len(host["samples_ms"]) == 2 and host["device_over_host"] == pytest.approx(
        build["times_ms"]["cwbvh_encode"] / host["encode_ms"])
    plain = json.loads(run(wbvh, "build", "--scene", path, "--arity", 8, "--json").stdout)["build"]
    assert "cwbvh_encode" not in plain["times_ms"] and "cwbvh" not in plain
    four = run(wbvh, "build", "--scene", path, "--arity", 4, "--cwbvh")
    assert four.returncode == 1 and "arity-8 tree, not arity 4" in four.stderr
    alone = run(wbvh, "build", "--scene", path, "--arity", 8, "--compare", "host-cwbvh")
    assert alone.returncode == 2 and "--compare host-cwbvh needs --cwbvh" in alone.stderr

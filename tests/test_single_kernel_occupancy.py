"""The single kernel's occupancy discovery on lavapipe, from outside: with 1, 2
and 4 driver threads and with subgroups of 4, 8 and 16 lanes, it completes
well inside the fence timeout, admits at least one and at most the launched
workgroups, and renders the separated kernel's images bit for bit, in GLSL and
Slang; a forced count it cannot make co-resident is refused. LP_* are read
when the driver loads, so each setting is a `wbvh` process of its own."""
import json
import os
import subprocess

import numpy as np
import pytest
import trimesh

from dispatch_checks import assert_participating_workgroups_consistent

# Every render must end well inside the fence timeout (the core's default):
# within a tenth of it. The timeout itself also covers the first dispatch,
# during which lavapipe compiles the kernel for the vector width.
FENCE_TIMEOUT_S = 120
RENDER = ["--resolution", "40x30", "--spp", "2", "--bounces", "2", "--repeat", "1", "--min-sample-ms", "1"]


def run(wbvh, env, *args):
    return subprocess.run([str(wbvh), "--validate", "--timeout-s", str(FENCE_TIMEOUT_S), *map(str, args)],
                          capture_output=True, text=True, timeout=300, env={**os.environ, **env})


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    """A ground plane, a sphere and boxes: rays that bounce, hit and escape."""
    parts = [trimesh.creation.box(extents=[6, 0.1, 6]).apply_translation([0, -0.05, 0]),
             trimesh.creation.icosphere(subdivisions=2, radius=0.7).apply_translation([0, 0.7, 0])]
    rng = np.random.default_rng(3)
    for centre in rng.uniform([-2.5, 0, -2.5], [2.5, 1.5, 2.5], (20, 3)):
        parts.append(trimesh.creation.box(extents=rng.uniform(0.1, 0.5, 3)).apply_translation(centre))
    folder = tmp_path_factory.mktemp("occupancy")
    path = folder / "scene.ply"
    trimesh.util.concatenate(parts).export(path, encoding="binary")
    views = folder / "scene.views.json"
    views.write_text(json.dumps({"views": [
        {"name": "front", "position": [0, 1.2, 4.5], "look_at": [0, 0.6, 0], "up": [0, 1, 0], "fov_y_deg": 50},
        {"name": "above", "position": [0.5, 5, 0.3], "look_at": [0, 0, 0], "up": [0, 0, -1], "fov_y_deg": 60}]}))
    return path, views


def render(wbvh, scene, env, folder, *args):
    path, views = scene
    result = run(wbvh, env, "run", "--scene", path, "--views", views, *RENDER, "--image-dir", folder, "--json", *args)
    assert result.returncode == 0, result.stderr
    images = {p.name: p.read_bytes() for p in sorted(folder.glob("*.pfm"))}
    assert sorted(images) == ["above.pfm", "front.pfm"]
    return json.loads(result.stdout)["trace"], images


@pytest.mark.parametrize("threads, vector_width, subgroup", [
    (1, 256, 8), (2, 256, 8), (4, 256, 8), (2, 128, 4), (2, 512, 16)])
def test_discovery_completes_and_renders_the_separated_kernels_images(wbvh, scene, tmp_path, threads,
                                                                        vector_width, subgroup):
    env = {"LP_NUM_THREADS": str(threads), "LP_NATIVE_VECTOR_WIDTH": str(vector_width)}
    separated, expected = render(wbvh, scene, env, tmp_path / "separated", "--kernel", "separated")
    assert separated["subgroup_size"] == subgroup
    assert "discovered_workgroups" not in separated["dispatch"]
    assert_participating_workgroups_consistent(separated["dispatch"])
    for language in ("glsl", "slang"):
        single, images = render(wbvh, scene, env, tmp_path / language, "--kernel", "single", "--language", language)
        dispatch = single["dispatch"]
        # Launched generously (4 per driver thread); the poll closes at the driver threads.
        assert dispatch["workgroups"] == 4 * threads and dispatch["discovery_target"] == threads
        discovered = dispatch["discovered_workgroups"]
        assert 1 <= discovered["min"] <= discovered["max"] <= threads
        assert discovered["renders"] >= 3  # warm-up, probe and timed renders of both views
        # Only admitted workgroups trace: at least one and at most the most admitted per launch.
        assert_participating_workgroups_consistent(dispatch, admitted=discovered["max"])
        assert single["rays_issued"] == single["rays_finished"]
        for view in single["views"]:
            assert max(view["total_ms"]) / view["renders_per_sample"] < FENCE_TIMEOUT_S * 1000 / 10
        assert images == expected, language


def test_forced_count_beyond_what_discovery_admits_is_refused(wbvh, scene, tmp_path):
    env = {"LP_NUM_THREADS": "2"}
    path, views = scene
    result = run(wbvh, env, "run", "--scene", path, "--views", views, *RENDER, "--kernel", "single",
                 "--persistent-workgroups", "64")
    assert result.returncode == 3, result.stderr
    assert "--persistent-workgroups 64" in result.stderr and "of the 64 launched" in result.stderr
    # One workgroup is always co-resident with itself.
    trace, _ = render(wbvh, scene, env, tmp_path / "one", "--kernel", "single", "--persistent-workgroups", "1")
    assert trace["dispatch"]["workgroups"] == 1
    assert trace["dispatch"]["discovered_workgroups"]["min"] == 1

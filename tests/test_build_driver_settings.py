"""The device build under every CPU driver setting the suite uses (lavapipe
with 1, 2 and 4 threads; subgroups of 4, 8 and 16 lanes): it completes well
inside the fence timeout, waits for the device twice, and builds the same
tree each time, and the same CWBVH as the host encoder (--cwbvh --check) (its loops only ever wait on workgroups that run: look-back on
tickets, barriers among discovered workgroups). LP_* are read when the driver
loads, so each setting is a `wbvh` process of its own."""
import json
import os
import subprocess

import numpy as np
import pytest
import trimesh

FENCE_TIMEOUT_S = 120
SETTINGS = [(1, 256, 8), (2, 256, 8), (4, 256, 8), (2, 128, 4), (2, 512, 16)]


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    """30k random small triangles plus a sphere: dozens of PLOC++ iterations and wide levels."""
    rng = np.random.default_rng(5)
    centres = rng.random((30000, 1, 3))
    vertices = (centres + 0.02 * (rng.random((30000, 3, 3)) - 0.5)).reshape(-1, 3)
    parts = [trimesh.Trimesh(vertices, np.arange(len(vertices)).reshape(-1, 3), process=False),
             trimesh.creation.icosphere(subdivisions=4)]
    path = tmp_path_factory.mktemp("driver_settings") / "scene.ply"
    trimesh.util.concatenate(parts).export(path, encoding="binary")
    return path


def build(wbvh, scene, env, *args):
    result = subprocess.run([str(wbvh), "--validate", "--timeout-s", str(FENCE_TIMEOUT_S), "build", "--scene",
                             str(scene), "--check", "--json", "--repeat", "2", *map(str, args)],
                            capture_output=True, text=True, timeout=600, env={**os.environ, **env})
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout)


@pytest.mark.parametrize("treelet_leaves", [0, 7])  # 7: PLOC++'s treelet restructuring runs too
@pytest.mark.parametrize("loop", ["recorded", "persistent"])
def test_every_driver_setting_builds_the_same_tree_with_two_host_waits(wbvh, scene, loop, treelet_leaves):
    trees = []
    for threads, vector_width, subgroup in SETTINGS:
        env = {"LP_NUM_THREADS": str(threads), "LP_NATIVE_VECTOR_WIDTH": str(vector_width)}
        doc = build(wbvh, scene, env, "--arity", 8, "--device-loop", loop, "--cwbvh",
                    "--treelet-leaves", treelet_leaves)
        b = doc["build"]
        assert doc["device"]["subgroup_size"] == subgroup
        assert doc["check"]["passed"], doc["check"]
        assert b["device_loop"] == loop
        assert b["host_syncs"]["total"] == 2 and b["host_syncs"]["ploc"] == 1
        assert b["host_syncs"]["cwbvh_encode"] == 0 and b["dispatches"]["cwbvh_encode"] > 0
        assert b["times_ms"]["cwbvh_encode"] > 0
        if loop == "persistent":
            # Launched generously (4 per driver thread); discovery admits those running at once.
            for stage in ("ploc", "widen"):
                assert b["persistent"][stage]["workgroups"] == 4 * threads
                assert 1 <= b["persistent"][stage]["discovered_workgroups"] <= threads
        else:
            assert "persistent" not in b
        assert b["ploc_iterations"] > 10 and b["widen_levels"] > 5
        # The warm build within a tenth of the fence timeout. The cold one compiles the kernels
        # inside its fence waits (CPU drivers compile at the first dispatch): on a cold shader
        # cache it took 11-53 s at these settings, within the timeout (it finished) but not a tenth.
        assert b["host_ms"] < FENCE_TIMEOUT_S * 1000 / 10
        trees.append((b["ploc_iterations"], b["widen_levels"], b["stats"], b["cwbvh"]))
    assert all(tree == trees[0] for tree in trees), trees

"""The speed check end to end on lavapipe, both ways it must hold: the CI protocol (the
sweep of configs/ci.yaml, then `harness regress` against the committed baseline) passes
while a busy loop runs on every core, and fails when one method's traversal really is
slower (the core's test hook WBVH_TEST_TRAVERSAL_SPIN, vulkan_core/src/trace/README.md),
which refuses a value it cannot read.

Slow (minutes): CI's forest scene with Binary and Wide6 only (the comparison seen to fail
under load, 1.18 → 0.34), against the baseline's rows of those runs."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
import trimesh
import yaml

REPO = Path(__file__).resolve().parent.parent
SCENE_KIND = "forest"
METHODS = ("Binary", "Wide6")
SLOWED = "6:800"  # arity 6's traversal 4-5 times slower on lavapipe: far below the 0.6 floor
COMMAND_LIMIT_S = 1800


@pytest.fixture
def reduced_ci(tmp_path):
    """configs/ci.yaml cut to one scene and two methods, and the baseline's rows of them."""
    config = yaml.safe_load((REPO / "configs" / "ci.yaml").read_text())
    config["scenes"] = [scene for scene in config["scenes"] if scene["kind"] == SCENE_KIND]
    config["methods"] = {name: config["methods"][name] for name in METHODS}
    (tmp_path / "ci.yaml").write_text(yaml.safe_dump(config))
    baseline = pd.read_parquet(REPO / "results" / "baselines" / "ci.parquet")
    baseline = baseline[(baseline["scene"] == SCENE_KIND) & baseline["method"].isin(METHODS)]
    assert set(baseline["method"]) == set(METHODS)
    baseline.to_parquet(tmp_path / "baseline.parquet", index=False)
    return tmp_path


def sweep_and_regress(folder: Path, wbvh: Path, environment: dict[str, str]) -> subprocess.CompletedProcess:
    """The two commands of `make test-regress` on the reduced config; the regress run."""
    def harness(*arguments):
        return subprocess.run([sys.executable, "-m", "harness", *map(str, arguments)], cwd=REPO, env=environment,
                              capture_output=True, text=True, timeout=COMMAND_LIMIT_S)

    sweep = harness("sweep", folder / "ci.yaml", "--wbvh", wbvh, "--results-dir", folder / "results",
                    "--cache-dir", folder / "cache", "--fail-fast")
    assert sweep.returncode == 0, sweep.stdout + sweep.stderr
    return harness("regress", folder / "results" / "ci", "--baseline", folder / "baseline.parquet", "--wbvh", wbvh)


@pytest.mark.slow
def test_the_speed_check_passes_while_every_core_is_busy(reduced_ci, wbvh):
    spinners = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(os.cpu_count() or 1)]
    try:
        regress = sweep_and_regress(reduced_ci, wbvh, dict(os.environ))
        assert all(spinner.poll() is None for spinner in spinners)  # busy all along
    finally:
        for spinner in spinners:
            spinner.kill()
            spinner.wait()
    assert regress.returncode == 0, regress.stdout + regress.stderr
    assert "regression check passed" in regress.stdout


@pytest.mark.slow
def test_the_speed_check_fails_on_a_slower_traversal(reduced_ci, wbvh):
    regress = sweep_and_regress(reduced_ci, wbvh, {**os.environ, "WBVH_TEST_TRAVERSAL_SPIN": SLOWED})
    assert regress.returncode == 1, regress.stdout + regress.stderr
    failures = [line for line in regress.stdout.splitlines() if line.startswith("FAIL ")]
    # Only speed: the hook leaves counters and BVH statistics as they are.
    assert sorted(line.split(":")[0] for line in failures) == [f"FAIL {SCENE_KIND} / Wide6 / primary",
                                                                f"FAIL {SCENE_KIND} / Wide6 / secondary"]
    assert all("MRays/s relative to Binary" in line and "; reproduced: " in line and "over 5 interleaved rounds"
               in line for line in failures), regress.stdout
    assert "Drops measured again" in regress.stdout


@pytest.mark.parametrize("value", ["6", "6:", "six:800", "6:800x", "6:-1"])
def test_the_slowdown_hook_refuses_a_value_of_another_form(wbvh, tmp_path, value):
    scene, views = tmp_path / "ball.ply", tmp_path / "ball.views.json"
    trimesh.creation.icosphere(subdivisions=2).export(scene, encoding="binary")
    views.write_text(json.dumps({"views": [{"name": "front", "position": [0, 0, 4], "look_at": [0, 0, 0],
                                            "up": [0, 1, 0], "fov_y_deg": 50}]}))
    done = subprocess.run([str(wbvh), "run", "--scene", str(scene), "--views", str(views), "--arity", "6",
                           "--resolution", "16x16", "--spp", "1", "--bounces", "1"],
                          env={**os.environ, "WBVH_TEST_TRAVERSAL_SPIN": value}, capture_output=True, text=True,
                          timeout=COMMAND_LIMIT_S)
    assert done.returncode == 1
    assert f"WBVH_TEST_TRAVERSAL_SPIN {value}: must be ARITY:ROUNDS" in done.stderr

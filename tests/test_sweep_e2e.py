"""End to end: configs/ci.yaml through the real core on the CPU driver (lavapipe), into one
tidy results table, then the CI regression check against the committed baseline (the two
commands of `make test-regress`)."""
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
import yaml

pytestmark = pytest.mark.slow  # minutes on lavapipe: started first (conftest.py)

REPO = Path(__file__).resolve().parent.parent


def test_ci_sweep_produces_the_expected_table_and_passes_the_regression_check(wbvh, tmp_path):
    config = yaml.safe_load((REPO / "configs" / "ci.yaml").read_text())
    command = [sys.executable, "-m", "harness", "sweep", str(REPO / "configs" / "ci.yaml"), "--wbvh", str(wbvh),
               "--results-dir", str(tmp_path / "results"), "--cache-dir", str(tmp_path / "cache"), "--fail-fast"]
    result = subprocess.run(command, cwd=REPO, capture_output=True, text=True, timeout=900)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]

    table = pd.read_parquet(tmp_path / "results" / config["name"] / "results.parquet")
    runs = len(config["scenes"]) * len(config["methods"])
    views = config["views"]["count"]
    assert len(table) == runs * views * 2  # one row per run x view x ray kind
    assert set(table["ray_kind"]) == {"primary", "secondary"}
    assert table.groupby(["scene", "method"]).ngroups == runs
    # Our build's stages and statistics for our kernels; the driver's stages and memory for
    # its ray queries, whose structure has no statistics of ours and no counters.
    driver_stages = [f"build_times_ms_{stage}" for stage in ("blas", "compact", "tlas")]
    ours, driver = table[table["backend"] == "gpu"], table[table["backend"] == "ray_query"]
    assert len(ours) and len(driver) and len(ours) + len(driver) == len(table)
    # The CWBVH's encoding is a build stage of its runs only.
    encode = "build_times_ms_cwbvh_encode"
    cwbvh = table["traversal"] == "cwbvh"
    assert cwbvh.any() and table.loc[cwbvh, encode].notna().all() and table.loc[~cwbvh, encode].isna().all()
    for rows, measured in (
            (ours, [c for c in table.columns if c.endswith("_median") or c.startswith("build_stats_")
                    or (c.startswith("build_times_ms_") and c not in (*driver_stages, encode))]),
            (driver, [c for c in table.columns if c.endswith("_median") or c.startswith("build_memory_")]
             + [*driver_stages, "build_times_ms_total"])):
        assert measured, "no measured columns"
        nan_columns = [c for c in measured if rows[c].isna().any()]
        assert not nan_columns, f"NaN in measured columns: {nan_columns}"
    assert driver.filter(regex="^(build_stats|counters)_").isna().all().all()
    assert (table["mrps_median"] > 0).all()
    # Interleaved rounds: at least the repetitions, more until the ratios are known (harness.rounds).
    assert table["mrps"].map(len).ge(config["repetitions"]).all()
    assert table["mrps"].map(len).eq(table["repetitions_used"]).all()
    assert table["rounds_round_set"].notna().all()
    for column in ("device_name", "device_driver_info", "binary_sha256", "git_commit", "config_sha256", "host"):
        assert column in table.columns and table[column].notna().all(), column

    # Re-running the same command skips every finished run.
    again = subprocess.run(command, cwd=REPO, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0
    assert len(pd.read_parquet(tmp_path / "results" / config["name"] / "results.parquet")) == len(table)

    # The committed baseline: exact BVH statistics and counters, the generous speed check.
    regress = subprocess.run([sys.executable, "-m", "harness", "regress", str(tmp_path / "results" / config["name"]),
                              "--baseline", str(REPO / "results" / "baselines" / "ci.parquet"), "--wbvh", str(wbvh)],
                             cwd=REPO, capture_output=True, text=True, timeout=900)
    assert regress.returncode == 0, regress.stdout[-3000:] + regress.stderr[-3000:]
    assert "regression check passed" in regress.stdout

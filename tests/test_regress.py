"""The regression check on copies of the results fixture: unchanged passes; a changed
counter, BVH statistic, Embree verdict or missing run fails naming what moved; a large
significant speed drop fails while a small noisy one passes; measured again (constructed
rounds), a drop fails only where it reproduces."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from rich.console import Console

from harness.regress.check import compare
from harness.regress.remeasure import CoreRemeasurer
from harness.regress.speed import REMEASURE_ROUNDS, SPEED_FLOOR, RemeasureError, reproduced_drop
from harness.results_query import load_results, pooled_mrps

REPO = Path(__file__).resolve().parent.parent
FIXTURE = REPO / "tests" / "fixtures" / "results"


@pytest.fixture(scope="module")
def baseline():
    return load_results([FIXTURE])


def one_run(frame, scene="bistro_ext", method="Wide6", ct=2.0):
    return ((frame["scene"] == scene) & (frame["method"] == method) & (frame["ct"] == ct)
            & (frame["kernel"] == "separated") & (frame["workgroup"] == "32x2"))


def test_an_unchanged_copy_passes(baseline):
    regression = compare(baseline.copy(), baseline)
    assert regression.passed, regression.failures
    assert len(regression.speed) == len(baseline[baseline["method"] != "Binary"]) / 2  # per run and ray kind
    assert not regression.speed["failed"].any()


def test_a_changed_counter_fails_naming_it(baseline):
    results = baseline.copy()
    changed = one_run(results) & (results["ray_kind"] == "primary")
    results.loc[changed, "counters_nodes_visited"] += 1
    regression = compare(results, baseline)
    assert not regression.passed
    [failure] = regression.failures  # the counter is a total over views: named once, not per view
    assert failure.startswith("bistro_ext / Wide6 (ct 2, kernel separated, workgroup 32x2) / primary: "
                              "counters_nodes_visited ")
    before = int(baseline.loc[changed, "counters_nodes_visited"].iloc[0])
    assert f"{before} → {before + 1}" in failure


def test_bvh_statistics_compare_to_a_millionth(baseline):
    results = baseline.copy()
    results.loc[one_run(results), "build_stats_sah_cost"] *= 1 + 1e-8
    assert compare(results, baseline).passed
    results.loc[one_run(results), "build_stats_sah_cost"] *= 1 + 1e-5
    [failure] = compare(results, baseline).failures
    assert "bistro_ext / Wide6" in failure and "build_stats_sah_cost" in failure and "+0.0010%" in failure


def test_a_failed_embree_agreement_and_a_missing_run_fail(baseline):
    results = baseline.assign(verify_passed=True)
    results.loc[one_run(results, method="Wide8"), "verify_passed"] = False
    results = results[~one_run(results, scene="san_miguel", method="Binary", ct=6.0)]
    failures = compare(results, baseline).failures
    assert any("bistro_ext / Wide8" in f and "Embree agreement (wbvh verify) failed" in f for f in failures)
    assert any(f.startswith("san_miguel / Binary (ct 6, kernel separated, workgroup 32x2): in the baseline, "
                            "missing from the results") for f in failures)


def sped_up(frame, method, factors):
    """frame with the traversal times of method's rows divided by factors() (one per row)."""
    return frame.assign(ms=[np.asarray(samples) / factors() if row_method == method else samples
                            for samples, row_method in zip(frame["ms"], frame["method"])])


def test_a_large_significant_speed_drop_fails(baseline):
    regression = compare(sped_up(baseline, "Wide4", lambda: 0.5), baseline)
    assert not regression.passed
    assert all("/ Wide4 " in f and "MRays/s relative to Binary" in f and "(-50%, p = 0.0005)" in f
               for f in regression.failures)
    assert len(regression.failures) == len(baseline[baseline["method"] == "Wide4"]) / 2  # per run and ray kind


def test_a_small_noisy_speed_change_passes(baseline):
    rng = np.random.Generator(np.random.PCG64(7))
    noisy = sped_up(baseline, "Wide4", lambda: rng.uniform(0.7, 1.25, size=3))
    regression = compare(noisy, baseline)
    assert regression.passed, regression.failures
    wide4 = regression.speed[regression.speed["method"] == "Wide4"]
    assert (wide4["now"] != wide4["baseline"]).all()


def test_a_drop_reproduces_only_when_most_rounds_show_it():
    reference = np.full(REMEASURE_ROUNDS, 10.0)
    quiet = np.full(REMEASURE_ROUNDS, 10.0)  # relative speed 1.0, as the baseline's
    spoiled = quiet.copy()
    spoiled[:2] = 3.0  # two rounds' method run hit by a burst of load
    remeasured, ratios, reproduced = reproduced_drop(1.0, spoiled, reference)
    assert not reproduced and remeasured == 1.0 and list(ratios[:2]) == [0.3, 0.3]
    slowed = spoiled.copy()
    slowed[2] = 3.0  # three of five: the drop is there
    assert reproduced_drop(1.0, slowed, reference)[2]
    at_floor = np.full(REMEASURE_ROUNDS, 10.0 * SPEED_FLOOR)
    assert not reproduced_drop(1.0, at_floor, reference)[2]


class ConstructedRounds:
    """Stands in for the core: each round's MRays/s for a re-measured pair of runs, the
    method at `relative` times its baseline speed relative to the reference."""

    def __init__(self, baseline, relative):
        self.baseline, self.relative, self.calls = baseline, relative, []

    def __call__(self, method_rows, reference_rows, rounds):
        self.calls.append((method_rows, reference_rows, rounds))
        measured = {}
        for kind in ("primary", "secondary"):
            method, reference = (self.baseline[self.baseline["run_key"].isin(rows["run_key"])
                                               & (self.baseline["ray_kind"] == kind)] for rows in (method_rows, reference_rows))
            before = np.median(pooled_mrps(method)) / np.median(pooled_mrps(reference))
            measured[kind] = (np.full(rounds, 10.0 * before * self.relative), np.full(rounds, 10.0))
        return measured


def test_a_reproduced_drop_fails_and_a_transient_one_passes(baseline):
    slowed = sped_up(baseline, "Wide4", lambda: 0.5)
    wide4_runs = baseline[baseline["method"] == "Wide4"]["run_key"].nunique()
    transient = ConstructedRounds(baseline, relative=0.95)
    regression = compare(slowed, baseline, transient)
    assert regression.passed, regression.failures
    assert len(transient.calls) == wide4_runs  # one re-measurement per run, for both ray kinds
    for method_rows, reference_rows, rounds in transient.calls:
        assert set(method_rows["method"]) == {"Wide4"} and set(reference_rows["method"]) == {"Binary"}
        assert method_rows["run_key"].nunique() == reference_rows["run_key"].nunique() == 1
        assert set(method_rows["scene"]) == set(reference_rows["scene"]) and rounds == REMEASURE_ROUNDS
    dropped = regression.speed[regression.speed["dropped"]]
    assert set(dropped["method"]) == {"Wide4"} and not dropped["failed"].any()
    assert (dropped["remeasured"] / dropped["baseline"]).round(6).eq(0.95).all()
    assert dropped["verdict"].str.startswith("not reproduced").all()

    reproduced = compare(slowed, baseline, ConstructedRounds(baseline, relative=0.5))
    assert len(reproduced.failures) == len(dropped)
    assert all("/ Wide4 " in f and "(-50%, p = 0.0005); reproduced: " in f and "(-50%) over 5 interleaved rounds" in f
               for f in reproduced.failures)


def test_a_drop_that_cannot_be_measured_again_fails_saying_why(baseline):
    def unavailable(method_rows, reference_rows, rounds):
        raise RemeasureError("the scene file scenes/cache/x.ply is gone")

    regression = compare(sped_up(baseline, "Wide4", lambda: 0.5), baseline, unavailable)
    assert regression.failures and all(
        f.endswith("; not measured again (the scene file scenes/cache/x.ply is gone)") for f in regression.failures)


def test_the_core_measures_again_only_runs_of_its_own_binary(tmp_path, baseline):
    other = tmp_path / "wbvh"
    other.write_text("#!/bin/sh\nexit 1\n")
    other.chmod(0o755)
    with pytest.raises(RemeasureError, match=r"^Wide6 was measured by wbvh [0-9a-f]{12}, this wbvh is [0-9a-f]{12}$"):
        CoreRemeasurer(other, Console())(baseline[one_run(baseline)], baseline[one_run(baseline, method="Binary")],
                                         REMEASURE_ROUNDS)


def run_harness(*arguments):
    return subprocess.run([sys.executable, "-m", "harness", *map(str, arguments)], cwd=REPO, capture_output=True,
                          text=True, timeout=60)


def test_the_command_writes_a_baseline_and_exits_non_zero_on_a_change(tmp_path, baseline):
    written = run_harness("regress", FIXTURE, "--baseline", tmp_path / "ci.parquet", "--write-baseline")
    assert written.returncode == 0 and f"{len(baseline)} rows" in written.stdout
    same = run_harness("regress", FIXTURE, "--baseline", tmp_path / "ci.parquet")
    assert same.returncode == 0 and "regression check passed" in same.stdout
    changed = baseline.drop(columns=["source"])
    changed.loc[one_run(changed), "build_stats_internal_nodes"] += 2
    changed.to_parquet(tmp_path / "changed.parquet", index=False)
    failed = run_harness("regress", tmp_path / "changed.parquet", "--baseline", tmp_path / "ci.parquet")
    assert failed.returncode == 1
    assert ("FAIL bistro_ext / Wide6 (ct 2, kernel separated, workgroup 32x2): build_stats_internal_nodes"
            in failed.stdout)
    missing = run_harness("regress", FIXTURE, "--baseline", tmp_path / "none.parquet")
    assert missing.returncode == 1 and "no baseline at" in missing.stderr


def test_a_mistyped_wbvh_is_an_error_before_anything_is_compared(tmp_path):
    refused = run_harness("regress", FIXTURE, "--baseline", FIXTURE / "results.parquet", "--wbvh", tmp_path / "wbvh")
    assert refused.returncode == 1 and f"--wbvh {tmp_path / 'wbvh'}: no executable file there" in refused.stderr

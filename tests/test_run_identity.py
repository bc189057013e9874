"""Issue 24, 1 and 2: what changes a number is part of "the same run" (views, measurement
settings, the driver's environment), the report refuses to compare runs that differ in
them, and regress says what changed in the inputs before it blames the core (against the
fake wbvh of conftest.py)."""

import io
import subprocess
import sys
from pathlib import Path

import pytest
from rich.console import Console

from harness.config import expand, load_config
from harness.config.runs import keyed
from harness.regress.check import compare, print_regression
from harness.results_query import VIEWS_SHA256, load_results
from harness.sweep.batch import SweepOptions
from harness.sweep.run import run_sweep

REPO = Path(__file__).resolve().parent.parent

CONFIG = """\
name: small
scenes:
  - {kind: %(kind)s, triangles: 2000, seed: 1, name: room}
views: {count: 2, seed: %(views_seed)d}
resolution: [16, 16]
spp: 1
bounces: 2
repetitions: 3
build_repeat: %(build_repeat)d
methods:
  Binary: {arity: 2}
  Wide4: {arity: 4}
"""


def swept(tmp_path: Path, wbvh: Path, results: str, kind: str = "interior", views_seed: int = 0,
          build_repeat: int = 3) -> Path:
    """A sweep of the config into tmp_path/results; its results folder."""
    config = tmp_path / f"{results}.yaml"
    config.write_text(CONFIG % {"kind": kind, "views_seed": views_seed, "build_repeat": build_repeat})
    summary = run_sweep(load_config(config), SweepOptions(wbvh=wbvh, results_dir=tmp_path / results,
                                                          cache_dir=tmp_path / "cache"),
                        Console(file=io.StringIO(), width=200))
    assert summary.ok
    return tmp_path / results / "small"


def harness(*arguments) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "harness", *map(str, arguments)], cwd=REPO, capture_output=True,
                          text=True, timeout=300)


def test_the_views_are_a_column_and_the_report_refuses_two_sets_of_one_scene(tmp_path, fake_wbvh):
    first, second = swept(tmp_path, fake_wbvh.path, "a"), swept(tmp_path, fake_wbvh.path, "b", views_seed=5)
    one, other = (load_results([folder]) for folder in (first, second))
    assert one[VIEWS_SHA256].nunique() == 1 and other[VIEWS_SHA256].nunique() == 1
    assert one[VIEWS_SHA256].iloc[0] != other[VIEWS_SHA256].iloc[0]
    with pytest.raises(ValueError, match="scene 'room' has runs of 2 different camera views") as refused:
        load_results([first, second])
    for folder, frame in ((first, one), (second, other)):  # both named: hash and table
        assert f"views_sha256 {frame[VIEWS_SHA256].iloc[0][:12]} in {folder / 'results.parquet'}" in str(refused.value)
    report = harness("report", first, second, "-o", tmp_path / "mixed.pdf")
    assert report.returncode == 1 and "different camera views" in report.stderr and "Traceback" not in report.stderr
    assert not (tmp_path / "mixed.pdf").exists()


def test_a_device_measured_in_two_ways_is_refused(tmp_path, fake_wbvh):
    first = swept(tmp_path, fake_wbvh.path, "a")
    second = swept(tmp_path, fake_wbvh.path, "b", build_repeat=2)
    with pytest.raises(ValueError, match=r"source 'llvmpipe.*' has runs of 2 different measurement settings "
                                         r"\(build_repeat 3 in .*a/small/results.parquet; build_repeat 2 in "):
        load_results([first, second])


def test_the_drivers_environment_is_in_the_key_and_in_the_rows(tmp_path, fake_wbvh, monkeypatch):
    swept(tmp_path, fake_wbvh.path, "a")
    first = expand(load_config(tmp_path / "a.yaml"))[0]
    assert keyed(first, "0" * 64, "1" * 64, {"LP_NUM_THREADS": None}).run_key == \
        keyed(first, "0" * 64, "1" * 64, {}).run_key  # unset: keys stay as they were
    assert keyed(first, "0" * 64, "1" * 64, {"LP_NUM_THREADS": "4"}).run_key != \
        keyed(first, "0" * 64, "1" * 64, {}).run_key
    monkeypatch.setenv("LP_NUM_THREADS", "4")
    calls = len(fake_wbvh.calls())
    threaded = swept(tmp_path, fake_wbvh.path, "a")  # the same folder: measured again, not skipped
    assert len(fake_wbvh.calls()) == calls + 2
    with pytest.raises(ValueError, match="different measurement settings .machine_before_lp_num_threads none in"):
        load_results([threaded])  # both runs of each key in one table: refused, not pooled


def printed(regression) -> str:
    output = io.StringIO()
    print_regression(regression, Console(file=output, width=300))
    return output.getvalue()


def test_regress_names_a_changed_scene_and_blames_no_counter(tmp_path, fake_wbvh):
    baseline = load_results([swept(tmp_path, fake_wbvh.path, "a")])
    results = load_results([swept(tmp_path, fake_wbvh.path, "b", kind="forest")])
    results["build_stats_internal_nodes"] += 1  # what a different mesh does to the counters
    regression = compare(results, baseline)
    assert not regression.compared and not regression.passed and regression.failures == []
    # The views are placed from the geometry: they changed with it.
    assert [difference.split(":")[0] for difference in regression.differences] == [
        "scene room mesh (scene_sha256)", "scene room views (views_sha256)"]
    text = printed(regression)
    assert "INPUT CHANGED scene room mesh" in text and "not comparable: 2 input difference" in text
    assert "FAIL" not in text and "build_stats_internal_nodes" not in text
    # Asked to go on, it compares, having said first what changed.
    anyway = compare(results, baseline, anyway=True)
    assert anyway.compared and not anyway.passed
    assert any("build_stats_internal_nodes 100 → 101" in failure for failure in anyway.failures)
    text = printed(anyway)
    assert text.index("INPUT CHANGED scene room mesh") < text.index("FAIL")
    assert "may be theirs, not the core's" in text


def test_regress_names_changed_views_and_measurement_settings(tmp_path, fake_wbvh):
    baseline = load_results([swept(tmp_path, fake_wbvh.path, "a")])
    views = load_results([swept(tmp_path, fake_wbvh.path, "b", views_seed=5)])
    regression = compare(views, baseline)
    assert not regression.compared
    assert [d.split(":")[0] for d in regression.differences] == ["scene room views (views_sha256)"]
    builds = load_results([swept(tmp_path, fake_wbvh.path, "c", build_repeat=2)])
    regression = compare(builds, baseline)
    # The config file differs too (build_repeat: 2), but no method's parameters do.
    assert regression.differences == ["build_repeat: baseline 3, results 2"]
    # A method edited in the config is a config difference, not a missing and a new run.
    edited = builds.assign(build_repeat=3, ct=1.0)
    assert compare(edited, baseline).differences == ["method Binary ct: baseline 2, results 1",
                                                     "method Wide4 ct: baseline 2, results 1"]


def test_regress_of_equal_inputs_compares_and_a_baseline_without_views_is_noted(tmp_path, fake_wbvh):
    folder = swept(tmp_path, fake_wbvh.path, "a")
    results = load_results([folder])
    regression = compare(results, results)
    assert regression.compared and regression.passed and regression.differences == []
    old = results.assign(**{VIEWS_SHA256: None})  # a baseline written before views were recorded
    regression = compare(results, old)
    assert regression.compared and regression.differences == []
    assert any("the baseline does not record its views" in note for note in regression.notes)
    command = harness("regress", folder, "--baseline", folder / "results.parquet")
    assert command.returncode == 0 and "regression check passed" in command.stdout

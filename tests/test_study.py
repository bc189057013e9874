"""Staged studies (harness.study): the best-value rules on hand-computed examples, the
config's checks, and a small study end to end on this machine's device (lavapipe in CI):
stage 2 at stage 1's best c_t, a kill -9 between stages resumed without rerunning a
finished run, and its report with our row in each of Tables 1 to 5."""

import json
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from harness.config import ConfigError, load_config
from harness.report.contents import generated_dir
from harness.report.document import build_report
from harness.report.paper import paper_workgroups
from harness.results_query import load_results, run_throughput
from harness.study import best_value, pick_best

pytestmark = pytest.mark.slow  # minutes on lavapipe: started first (conftest.py)

REPO = Path(__file__).resolve().parent.parent


def mrps(table: dict[str, list[float]], values: list) -> pd.DataFrame:
    """scene -> MRps per value, as best_value takes them (index scene, columns values)."""
    return pd.DataFrame(table, index=values).T


def test_the_average_rule_picks_the_highest_average_relative_mrps():
    # Relative to each scene's best: a [0.90, 1.00, 0.95], b [1.00, 0.90, 0.99]; averages 0.95, 0.95, 0.97.
    assert best_value(mrps({"a": [90, 100, 95], "b": [100, 90, 99]}, [1, 2, 3]), "average") == 3


def test_the_average_rule_breaks_ties_by_the_listed_order():
    table = mrps({"a": [100, 50], "b": [50, 100]}, [4, 2])  # both average 0.75
    assert best_value(table, "average") == 4
    assert best_value(table, "average", order=[2, 4]) == 2


def test_the_minimum_rule_picks_the_greatest_minimum_not_the_greatest_average():
    # Relative: A [1, 0.7] (min 0.7, avg 0.85), B [0.8, 1] (min 0.8, avg 0.9), C [1, 0.75] (min 0.75).
    table = mrps({"a": [100, 80, 100], "b": [70, 100, 75]}, ["32x2", "32x4", "32x8"])
    assert best_value(table, "minimum") == "32x4"
    # A higher average does not win against a greater minimum: D [0.95, 0.95] vs E [1, 0.94].
    assert best_value(mrps({"a": [95, 100], "b": [100, 94]}, ["D", "E"]), "minimum") == "D"


def test_the_minimum_rule_breaks_equal_minima_by_the_average_then_the_listed_order():
    # Relative: A [1, .9, 1, .95] (min .9, avg .9625), B [.9, 1, 1, 1] (min .9, avg .975),
    # C [1, .9, .9, 1] (min .9, avg .95): equal minima, B has the greatest average.
    table = mrps({"a": [100, 90, 100], "b": [90, 100, 90], "c": [100, 100, 90], "d": [95, 100, 100]},
                 ["A", "B", "C"])
    assert best_value(table, "minimum") == "B"
    # Equal minima and equal averages: the first listed.
    tied = mrps({"a": [100, 90], "b": [90, 100]}, ["32x4", "32x2"])
    assert best_value(tied, "minimum") == "32x4"
    assert best_value(tied, "minimum", order=["32x2", "32x4"]) == "32x2"


def test_a_value_lacking_a_scene_does_not_compete():
    table = mrps({"a": [90, 100], "b": [95, np.nan]}, [1, 2])
    assert best_value(table, "average") == 1


def test_the_minimum_rule_on_the_papers_table_3_gives_its_bold_sizes():
    """The paper's bold references: 32x32 for Wide6; 32x2 where 32x2 and 32x4 tie at min
    and avg 1.00 (Binary, Wide4); Wide8's 32x2, 32x4 and 32x12 tie at 1.00, 32x2 first."""
    paper = paper_workgroups()
    for method, expected in (("Wide6", "32x32"), ("Binary", "32x2"), ("Wide4", "32x2"), ("Wide8", "32x2")):
        rows = paper[paper["method"] == method].pivot_table(index="stat", columns="workgroup", values="rel")
        listed = ["32x2", "32x4", "32x8", "32x12", "32x16", "32x20", "32x24", "32x28", "32x32"]
        assert pick_best(rows.loc["avg"][listed], rows.loc["min"][listed], "minimum") == expected, method


def write_config(folder: Path, stages: str, extra: str = "") -> Path:
    path = folder / "study.yaml"
    path.write_text(textwrap.dedent("""\
        name: study
        scenes:
          - {kind: interior, triangles: 2000, seed: 1}
        views: {count: 1, seed: 0}
        resolution: [32, 32]
        spp: 1
        bounces: 1
        repetitions: 2
        timeout_s: 120
        methods:
          Binary: {arity: 2}
          Wide4: {arity: 4}
          Wide6: {arity: 6, workgroup: 32x4}
          Embree: {arity: 2, backend: embree}
        """) + stages + extra)
    return path


STAGES = """\
stages:
  - {name: ct, vary: {ct: [1, 4]}}
  - {name: workgroup, vary: {workgroup: [32x2, 32x4]}, best: minimum, using: [ct]}
  - {name: kernel, vary: {kernel: [separated, single]}, using: [ct, workgroup]}
"""


@pytest.mark.parametrize("stages, message", [
    ("stages:\n  - {name: ct, vary: {ct: [1, 2], workgroup: [32x2]}}\n", "exactly one parameter, not 2"),
    ("stages:\n  - {name: wg, vary: {workgroup: [32x2]}, using: [ct]}\n  - {name: ct, vary: {ct: [1, 2]}}\n",
     "'ct' is not an earlier stage"),
    ("stages:\n  - {name: ct, vary: {ct: [1, 2]}, methods: {Wide9: {ct: 1}}}\n", "no method 'Wide9'"),
    ("stages:\n  - {name: ct, vary: {ct: [1, 2]}}\nsweep: {kernel: [single]}\n", "stages: or sweep:/zip:, not both"),
    ("stages:\n  - {name: ct, vary: {ct: [1, 2]}, best: median}\n", "best"),
])
def test_bad_stages_are_refused_with_the_key(tmp_path, stages, message):
    with pytest.raises(ConfigError) as error:
        load_config(write_config(tmp_path, stages))
    assert message in str(error.value) and "study.yaml:" in str(error.value)


def test_dry_run_counts_each_stage(tmp_path):
    done = subprocess.run([sys.executable, "-m", "harness", "sweep", str(write_config(tmp_path, STAGES)), "--dry-run"],
                          cwd=REPO, capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    # Binary and Wide4 vary; Wide6 fixes its workgroup; Embree varies nothing: 1 scene.
    assert "stage ct: 7 runs" in done.stdout
    assert "stage workgroup: 6 runs (values after stage ct)" in done.stdout
    assert "stage kernel: 7 runs (values after stage ct, workgroup)" in done.stdout


def status_parts(results: Path) -> dict[str, float]:
    return {path.name: path.stat().st_mtime_ns for path in (results / "study" / "status").glob("*.parquet")}


@pytest.fixture(scope="module")
def study(wbvh, tmp_path_factory):
    """The study run once, killed with -9 once stage ct is stored, then resumed."""
    folder = tmp_path_factory.mktemp("study")
    config = write_config(folder, STAGES, "pictures: {spp: 4}\n")
    command = [sys.executable, "-m", "harness", "sweep", str(config), "--wbvh", str(wbvh),
               "--results-dir", str(folder / "results"), "--cache-dir", str(folder / "cache")]
    first = subprocess.Popen(command, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    stage_ct = 7  # Binary, Wide4, Wide6 at c_t 1 and 4; Embree once
    deadline = time.monotonic() + 300
    while len(status_parts(folder / "results")) < stage_ct and first.poll() is None:
        assert time.monotonic() < deadline, "stage ct did not finish"
        time.sleep(0.2)
    first.send_signal(signal.SIGKILL)
    first.wait()
    before = status_parts(folder / "results")
    assert len(before) >= stage_ct
    again = subprocess.run(command, cwd=REPO, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stdout[-3000:] + again.stderr[-3000:]
    return folder / "results" / "study", before, again.stdout


def test_resuming_after_kill_runs_no_finished_run_again(study):
    results, before, output = study
    after = status_parts(results.parent)
    assert all(after[name] == mtime for name, mtime in before.items())  # no status rewritten: not run again
    assert "study, stage ct (ct): 7 runs; with this wbvh" in output and "7 done before" in output
    statuses = pd.read_parquet(results / "status.parquet")
    assert (statuses["status"] == "done").all() and statuses["run_key"].is_unique
    # Unique runs: ct 7; workgroup adds Binary's and Wide4's other size (2); kernel adds every
    # GPU method's single kernel (3).
    assert len(statuses) == 7 + 2 + 3


def test_the_later_stages_run_at_the_earlier_stages_best(study):
    results, _, _ = study
    record = json.loads((results / "study.json").read_text())
    ct, workgroup, kernel = record["stages"]
    frame = load_results([results])
    throughput = run_throughput(frame[frame["run_key"].isin([run["run_key"] for run in ct["runs"]])])
    for method in ("Binary", "Wide4"):
        rows = throughput[throughput["method"] == method].set_index("ct")["mrps"]
        tie = ct["ties"].get(method)
        if tie is None:
            assert ct["chosen"][method] == rows.idxmax()  # one scene: the highest MRps
        else:  # not separated from the runner-up: the tie rule's value, the first listed (study.TIE_RULE)
            assert tie["values"][0] == pytest.approx(rows.idxmax()) and tie["interval"][1] >= 1
            assert ct["chosen"][method] == tie["resolved"] == pytest.approx(min(tie["values"], key=[1, 4].index))
        assert workgroup["held"][method]["ct"] == ct["chosen"][method]
        measured = frame[(frame["method"] == method) & frame["run_key"].isin(
            [run["run_key"] for run in workgroup["runs"]])]
        assert set(measured["ct"]) == {ct["chosen"][method]} and set(measured["workgroup"]) == {"32x2", "32x4"}
        assert kernel["held"][method]["workgroup"] == workgroup["chosen"][method]
    assert workgroup["chosen"]["Wide6"] == "32x4" and "Wide6" not in workgroup["varied"]  # fixed by the method
    assert "Embree" not in ct["varied"] and record["reference"]["Wide4"]["ct"] == ct["chosen"]["Wide4"]


def test_the_studys_report_has_our_row_in_every_table(study, tmp_path, monkeypatch):
    results, _, _ = study
    monkeypatch.chdir(REPO)
    [pdf] = build_report([results], [tmp_path / "study.pdf"])
    source = (generated_dir(pdf) / "main.typ").read_text()
    device = load_results([results])["device_name"].iloc[0]
    for number in range(1, 6):
        figure = source.split(f"*Table {number}.*", 1)[1].split("#figure(", 1)[0]
        body = figure.split("results-table(", 1)[1]
        assert f'"{device}"' in body, f"Table {number} has no row of {device}"
        assert "Settings held:" in figure
    table5 = source.split("*Table 5.*", 1)[1].split("#figure(", 1)[0]
    assert "Embree's own BVH: no statistics" in table5 and "(Embree, host)" in table5
    assert "best values from the study (stage ct, workgroup; study.json)" in table5
    assert (generated_dir(pdf) / "renders" / "interior.png").is_file()
    assert "many samples per pixel, untimed" in source
    assert "Every planned run is done" in source

"""The report's setup section on its own: the instability flag on run-level samples (all
rays of all views over their total time, per repetition), the list of the worst unstable
runs capped with the CSV of all of them, and the compile and build times per kernel."""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from harness.config import expand, load_config
from harness.config.runs import keyed
from harness.report.setup_section import (UNSTABLE_LISTED, compile_table, unstable_runs, unstable_table,
                                          write_unstable_csv)
from harness.report.table_model import magnitude
from harness.results_query import load_results, run_stability
from harness.runner import Outcome, Status
from harness.store import Provenance, flatten_run

REPO = Path(__file__).resolve().parent.parent
FIXTURE = REPO / "tests" / "fixtures" / "results"
PROVENANCE = Provenance("f" * 64, "0123abc", False, "c" * 64, "testhost")
CONFIG = """\
name: setup
scenes: [{kind: interior, triangles: 2000}]
views: {count: 2}
repetitions: 3
methods:
  Wide4: {arity: 4}
"""
RAYS = 100_000


def rows_of(tmp_path: Path, view_ms: dict[str, list[float]]) -> pd.DataFrame:
    """The stored rows of a run whose views took these times per sample (primary rays)."""
    config = tmp_path / "setup.yaml"
    config.write_text(CONFIG)
    run = keyed(expand(load_config(config))[0], "5c" * 32, "7e" * 32)
    views = [{"view": name, "primary": {"rays": RAYS, "ms": ms, "mrps": [RAYS / (m * 1e3) for m in ms]}}
             for name, ms in view_ms.items()]
    document = {"schema_version": 1, "device": {"name": "llvmpipe", "type": "cpu"},
                "scene": {"path": "s.ply", "sha256": "ab" * 32, "triangles": 2000},
                "trace": {"language": "glsl", "views": views}}
    outcome = Outcome(run, Status.DONE, 0, "", "", document, 1.0, "2026-12-13T10:00:00+00:00")
    return pd.DataFrame(flatten_run(outcome, PROVENANCE, unstable_threshold=0.25))


def test_views_that_vary_against_each_other_leave_the_run_stable(tmp_path):
    # Each view's speed spreads 40% between repetitions, their total not at all: the paper's
    # figure (all rays over the total time) did not change within the execution.
    rows = rows_of(tmp_path, {"view0": [10.0, 14.0, 10.0], "view1": [14.0, 10.0, 14.0]})
    assert rows["spread"].tolist() == [0.0, 0.0] and not rows["unstable"].any()
    assert rows["unstable_threshold"].eq(0.25).all()


def test_a_run_whose_total_speed_changes_is_unstable_on_every_row(tmp_path):
    # The second repetition 40% slower over both views: 1.4 / 1 - 1 over the median's 1/1.
    rows = rows_of(tmp_path, {"view0": [10.0, 14.0, 10.0], "view1": [10.0, 14.0, 10.0]})
    assert rows["spread"].iloc[0] == pytest.approx(1 - 1 / 1.4) and rows["unstable"].all()
    assert run_stability(rows, unstable_threshold=0.3).unstable is False  # the threshold decides
    just_over = rows_of(tmp_path, {"view0": [10.0, 13.5, 10.0], "view1": [10.0, 13.5, 10.0]})
    assert just_over["spread"].iloc[0] == pytest.approx(0.259, abs=1e-3) and just_over["unstable"].all()


def flagged_fixture(count: int) -> pd.DataFrame:
    """The results fixture with its first count runs flagged (and only those), the spread
    growing with each."""
    frame = load_results([FIXTURE]).assign(unstable=False)
    keys = list(dict.fromkeys(frame["run_key"]))[:count]
    spreads = {key: 0.3 + 0.01 * index for index, key in enumerate(keys)}
    flagged = frame["run_key"].isin(keys) & (frame["ray_kind"] == "secondary")
    frame.loc[flagged, "spread"] = frame.loc[flagged, "run_key"].map(spreads)
    frame.loc[flagged, "unstable"] = True
    return frame


def test_the_report_lists_the_ten_worst_and_the_csv_holds_every_unstable_run(tmp_path):
    frame = flagged_fixture(14)
    table = unstable_table(frame, "demo_unstable.csv")
    assert len(table.rows) == UNSTABLE_LISTED == 10
    assert table.caption.startswith("14 of 100 runs unstable.")
    assert "`demo_unstable.csv` beside this report" in table.caption
    spreads = [row.cells[-2].text for row in table.rows]
    assert spreads[0] == "43%" and spreads[-1] == "34%"  # the widest first
    assert {row.cells[-1].text for row in table.rows} == {"spread"}  # results from before reasons were recorded
    with_reason = frame.assign(unstable_reason=None)
    with_reason.loc[with_reason["run_key"] == unstable_runs(frame)["run_key"].iloc[0], "unstable_reason"] = \
        "steal 31% > 20%"
    assert unstable_table(with_reason, "demo_unstable.csv").rows[0].cells[-1].text == "steal 31% > 20%"
    csv = pd.read_csv(write_unstable_csv(frame, tmp_path / "demo_unstable.csv"))
    assert len(csv) == 14 and set(csv["run_key"]) == set(unstable_runs(frame)["run_key"])
    assert csv["secondary_spread"].tolist() == pytest.approx(sorted((0.3 + 0.01 * i for i in range(14)), reverse=True))
    assert (csv["unstable_ray_kinds"] == "secondary").all() and (csv["unstable_threshold"] == 0.25).all()
    assert {"scene", "method", "ct", "workgroup", "kernel", "primary_spread"} <= set(csv.columns)


def test_no_unstable_run_says_so():
    frame = load_results([FIXTURE]).assign(unstable=False)
    table = unstable_table(frame, "r_unstable.csv")
    assert table.rows == () and table.caption.startswith("0 of 100 runs unstable.")
    assert "r_unstable.csv" not in table.caption


def test_compile_time_per_kernel_and_language_with_the_cold_build_apart():
    table = compile_table(load_results([FIXTURE]))
    shown = {(row.cells[1].text, row.cells[2].text): (row.cells[3].text, row.cells[4].text) for row in table.rows}
    # The fixture's kernels compile in 12 and 40 ms in GLSL, 1.5 times that in Slang: 80 GLSL runs, 20 Slang.
    assert shown[("glsl", "bvh/ploc_nearest")] == ("80", "12.0")
    assert shown[("slang", "bvh/ploc_nearest")] == ("20", "18.0")
    assert shown[("glsl", "trace/traverse_single")] == ("8", "40.0")
    frame = load_results([FIXTURE]).drop_duplicates("run_key")
    glsl = frame[frame["language"] == "glsl"]
    cold, warm = shown[("glsl", "whole build, cold (host: its first build)")], \
        shown[("glsl", "whole build, warm (host: median of its warm builds)")]
    assert cold == ("80", magnitude(np.median(glsl["build_cold_host_ms"])))
    assert warm == ("80", magnitude(np.median(glsl["build_host_ms"]))) and float(cold[1]) > float(warm[1]) + 800

"""A staged study on several devices (harness.study, harness.sweep): each device's stages
choose from that device's results only. Two devices are hard to have on one machine, so
the choice is checked on constructed results tables; tests/test_dask_study.py runs a
study per device end to end on this machine's one device."""

import dataclasses
import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pandas as pd
import pytest

from harness.config import load_config
from harness.config.runs import keyed
from harness.core_output import DEVICE_NAME, VIEW_MS, VIEW_RAYS
from harness.results_query import load_studies, run_throughput, study_settings, with_identity_columns
from harness.study import MixedDevices, choose, choose_on_device, plan_stage
from harness.sweep.devices import pinned_to

REPO = Path(__file__).resolve().parent.parent
DEVICES = {"GPU A": "Vendor GPU A (driver 1)", "GPU B": "Vendor GPU B (driver 2)"}  # selector -> the core's name
RAYS = 1_000_000


def write_config(folder: Path) -> Path:
    path = folder / "devices.yaml"
    path.write_text(textwrap.dedent("""\
        name: devices
        scenes:
          - {kind: interior, triangles: 2000, seed: 1}
          - {kind: street, triangles: 2000, seed: 1}
        views: {count: 1, seed: 0}
        devices: [GPU A, GPU B]
        methods:
          Binary: {arity: 2}
          Wide4: {arity: 4}
        stages:
          - {name: ct, vary: {ct: [1, 2, 4]}}
          - {name: workgroup, vary: {workgroup: [32x2, 32x4]}, best: minimum, using: [ct]}
        """))
    return path


def stored_rows(runs, device_name: str, mrps) -> pd.DataFrame:
    """Results rows (as load_results gives them) of runs done on device_name, one view and
    ray kind each, at mrps(run) MRays/s."""
    rows = [{**run.columns(), "source": device_name, DEVICE_NAME: device_name, "ray_kind": "primary",
             VIEW_RAYS: RAYS, VIEW_MS: [RAYS / (mrps(run) * 1e3)] * 2} for run in runs]
    return with_identity_columns(pd.DataFrame(rows))


def keyed_runs(plan):
    return [keyed(run, "0" * 64, "1" * 64) for run in plan.runs]


def test_each_device_runs_its_later_stages_at_its_own_best(tmp_path):
    loaded = load_config(write_config(tmp_path))
    stage_ct, stage_workgroup = loaded.config.stages
    on = {device: pinned_to(loaded, device) for device in DEVICES}
    plans = {device: plan_stage(on[device], stage_ct, {}) for device in DEVICES}
    plans = {device: dataclasses.replace(plan, runs=keyed_runs(plan)) for device, plan in plans.items()}
    assert all(run.device == device for device, plan in plans.items() for run in plan.runs)
    # Device A is fastest at c_t 1, device B at c_t 4 (every scene and method).
    fastest = {"GPU A": {1.0: 100, 2.0: 90, 4.0: 60}, "GPU B": {1.0: 60, 2.0: 90, 4.0: 100}}
    rows = pd.concat([stored_rows(plan.runs, DEVICES[device], lambda run, d=device: fastest[d][run.parameters.ct])
                      for device, plan in plans.items()], ignore_index=True)

    chosen = {}
    for device, plan in plans.items():
        name, chosen[device] = choose_on_device(plan, rows)
        assert name == DEVICES[device]
    assert chosen == {"GPU A": {"Binary": 1.0, "Wide4": 1.0}, "GPU B": {"Binary": 4.0, "Wide4": 4.0}}
    # Both devices' rows pooled would have chosen c_t 2 (75, 90 and 75 MRps over both).
    assert choose(plans["GPU A"], run_throughput(rows.assign(source="pooled", run_key=None))) == {
        "Binary": 2.0, "Wide4": 2.0}

    later = {device: plan_stage(on[device], stage_workgroup, {"ct": chosen[device]}) for device in DEVICES}
    for device, plan in later.items():
        assert not plan.waiting
        assert {(run.method, run.parameters.ct) for run in plan.runs} == {
            (method, chosen[device][method]) for method in ("Binary", "Wide4")}
        assert {run.parameters.workgroup for run in plan.runs} == {"32x2", "32x4"}
        assert {run.device for run in plan.runs} == {device}
    assert {run.parameters.ct for run in later["GPU A"].runs}.isdisjoint(
        {run.parameters.ct for run in later["GPU B"].runs})


def test_a_device_without_results_yet_chooses_nothing_and_its_next_stage_waits(tmp_path):
    loaded = load_config(write_config(tmp_path))
    stage_ct, stage_workgroup = loaded.config.stages
    plan = plan_stage(pinned_to(loaded, "GPU B"), stage_ct, {})
    plan = dataclasses.replace(plan, runs=keyed_runs(plan))
    other = plan_stage(pinned_to(loaded, "GPU A"), stage_ct, {})
    rows = stored_rows(keyed_runs(other), DEVICES["GPU A"], lambda run: 100)  # only device A's runs are done
    assert choose_on_device(plan, rows) == (None, {})
    waiting = plan_stage(pinned_to(loaded, "GPU B"), stage_workgroup, {"ct": {}})
    assert not waiting.runs and set(waiting.waiting) == {"Binary", "Wide4"}


def test_runs_of_one_device_on_devices_of_two_names_are_not_pooled(tmp_path):
    loaded = load_config(write_config(tmp_path))
    plan = plan_stage(pinned_to(loaded, "GPU A"), loaded.config.stages[0], {})
    runs = keyed_runs(plan)
    plan = dataclasses.replace(plan, runs=runs)
    half = len(runs) // 2
    rows = pd.concat([stored_rows(runs[:half], "Vendor GPU A (driver 1)", lambda run: 100),
                      stored_rows(runs[half:], "Vendor GPU A2 (driver 1)", lambda run: 100)], ignore_index=True)
    with pytest.raises(MixedDevices, match=r"on device 'GPU A' ran on 2 devices \(Vendor GPU A \(driver 1\), "
                                           r"Vendor GPU A2"):
        choose_on_device(plan, rows)


def test_the_report_reads_each_devices_study_under_its_device(tmp_path):
    folder = tmp_path / "results"
    folder.mkdir()
    pd.DataFrame({DEVICE_NAME: [DEVICES["GPU A"]]}).to_parquet(folder / "results.parquet")
    study = {"stages": [], "reference_from": {}}
    (folder / "study.json").write_text(json.dumps({"devices": [
        {"device": "GPU A", "device_name": DEVICES["GPU A"], **study, "reference": {"Binary": {"ct": 1.0}}},
        {"device": "GPU B", "device_name": DEVICES["GPU B"], **study, "reference": {"Binary": {"ct": 4.0}}},
        {"device": "GPU C", "device_name": None, **study, "reference": {}},  # nothing done on it yet
    ]}))
    studies = load_studies([folder])
    assert [study.source for study in studies] == [DEVICES["GPU A"], DEVICES["GPU B"]]
    assert study_settings(studies) == {(DEVICES["GPU A"], "Binary"): {"ct": 1.0},
                                       (DEVICES["GPU B"], "Binary"): {"ct": 4.0}}


def test_dry_run_counts_each_stage_per_device(tmp_path):
    done = subprocess.run([sys.executable, "-m", "harness", "sweep", str(write_config(tmp_path)), "--dry-run"],
                          cwd=REPO, capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert "stage ct: 12 runs on each of 2 devices (GPU A, GPU B)" in done.stdout
    assert "stage workgroup: 8 runs on each of 2 devices (GPU A, GPU B) (values after stage ct)" in done.stdout

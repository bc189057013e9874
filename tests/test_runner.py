"""Runs as wbvh subprocesses (against the fake wbvh of conftest.py) and sweeps over them:
statuses, time limits, fail-fast, and resuming after a sweep was killed."""

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pandas as pd
import pytest
from rich.console import Console

from harness.config import expand, load_config
from harness.core_parameters import CORE_PARAMETERS
from harness.runner import Status, Task, core_command, execute, wbvh_command
from harness.scenes.scene_cache import prepare
from harness.sweep.batch import SweepOptions
from harness.sweep.run import run_sweep

REPO = Path(__file__).resolve().parent.parent

CONFIG = """\
name: small
scenes:
  - {kind: interior, triangles: 2000, seed: 1}
  - {kind: forest, triangles: 2000, seed: 1}
views: {count: 2}
resolution: [16, 16]
spp: 1
bounces: 2
repetitions: 3
timeout_s: %(timeout)s
methods:
  Binary: {arity: 2}
  Wide4: {arity: 4}
  Wide8: {arity: 8}
"""


def config_file(tmp_path: Path, timeout: float = 30) -> Path:
    path = tmp_path / "small.yaml"
    path.write_text(CONFIG % {"timeout": timeout})
    return path


def first_task(tmp_path: Path, timeout: float = 30) -> Task:
    run = expand(load_config(config_file(tmp_path, timeout)))[0]
    return Task(run, prepare(run.scene, run.views, tmp_path / "cache"))


def alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def test_the_command_carries_every_parameter(tmp_path):
    task = first_task(tmp_path)
    command = wbvh_command(Path("/bin/wbvh"), task)
    assert command[:5] == ["/bin/wbvh", "--timeout-s", "30.0", "--json", "run"]
    flags = dict(zip(command[5::2], command[6::2]))
    assert flags["--arity"] == "2" and flags["--workgroup"] == "32x2" and flags["--resolution"] == "16x16"
    assert flags["--repeat"] == "3" and flags["--max-leaf-size"] == "15" and flags["--ploc-radius"] == "16"
    assert flags["--scene"] == str(task.scene.ply) and flags["--views"] == str(task.scene.views)
    assert flags["--language"] == "glsl" and flags["--nodes"] == "full" and "--counters" in command


def test_run_and_verify_take_the_same_variant_and_reals_exactly(tmp_path):
    path = tmp_path / "reals.yaml"
    path.write_text(CONFIG.replace("Binary: {arity: 2}", "Binary: {arity: 2, ct: 0.30000000000000004, ci: 1.0e-7}")
                    % {"timeout": 30})
    task = Task(expand(load_config(path))[0], first_task(tmp_path).scene)
    run = wbvh_command(Path("/bin/wbvh"), task)
    verify = core_command(Path("/bin/wbvh"), task, "verify", {**task.run.core_parameters(), "spp": 1},
                          json_output=False)
    run_flags, verify_flags = dict(zip(run[5::2], run[6::2])), dict(zip(verify[4::2], verify[5::2]))
    # The float32 the core computes with, as its shortest text (0.30000000000000004 is 0.3 there).
    assert run_flags["--ct"] == "0.3" and run_flags["--ci"] == "1e-07"
    run_only = {p.flag for p in CORE_PARAMETERS.values() if "verify" not in p.commands}  # --repeat, --backend
    shared = {flag: value for flag, value in run_flags.items() if flag not in (*run_only, "--spp", "--image-dir")}
    assert {flag: verify_flags.get(flag) for flag in shared} == shared
    assert verify_flags["--spp"] == "1" and "--repeat" not in verify and "--counters" not in verify


def test_a_finished_run_is_done_with_its_json(tmp_path, fake_wbvh):
    outcome = execute(fake_wbvh.path, first_task(tmp_path))
    assert outcome.status == Status.DONE and outcome.exit_code == 0
    assert [v["view"] for v in outcome.document["trace"]["views"]] == ["view0", "view1"]


@pytest.mark.parametrize("plan, status, reason", [
    ({"exit_by_arity": {"2": 3}}, Status.UNSUPPORTED, "exit 3 (unsupported): wbvh: error: arity 2 refused"),
    ({"exit_by_arity": {"2": 11}}, Status.FAILED, "exit 11 (device lost): wbvh: error: arity 2 refused"),
    ({"garbage": True}, Status.FAILED, "exit 0 but stdout is not JSON"),
])
def test_failures_carry_their_exit_code_and_stderr(tmp_path, fake_wbvh, plan, status, reason):
    fake_wbvh.plan(**plan)
    outcome = execute(fake_wbvh.path, first_task(tmp_path))
    assert outcome.status == status and outcome.reason.startswith(reason)
    assert outcome.document is None


def test_a_hanging_run_times_out_and_is_killed(tmp_path, fake_wbvh):
    fake_wbvh.plan(hang=True)
    started = time.monotonic()
    outcome = execute(fake_wbvh.path, first_task(tmp_path, timeout=1))
    assert outcome.status == Status.TIMEOUT and time.monotonic() - started < 10
    assert not alive(fake_wbvh.calls()[0]["pid"])


def test_a_sweep_goes_on_after_failures_and_stores_every_outcome(tmp_path, fake_wbvh):
    fake_wbvh.plan(exit_by_arity={"8": 3, "4": 1})
    options = SweepOptions(wbvh=fake_wbvh.path, results_dir=tmp_path / "results", cache_dir=tmp_path / "cache")
    console = Console(file=open(os.devnull, "w"))
    summary = run_sweep(load_config(config_file(tmp_path)), options, console)
    assert summary.counts == {"done": 2, "failed": 2, "unsupported": 2, "skipped": 0}
    assert not summary.ok
    statuses = pd.read_parquet(tmp_path / "results" / "small" / "status.parquet")
    assert sorted(statuses["status"]) == ["done", "done", "failed", "failed", "unsupported", "unsupported"]
    results = pd.read_parquet(tmp_path / "results" / "small" / "results.parquet")
    assert len(results) == 2 * 2 * 2 and set(results["method"]) == {"Binary"}

    # Failures are not retried unless asked; then only they are.
    fake_wbvh.plan()
    again = run_sweep(load_config(config_file(tmp_path)), options, console)
    assert again.counts["skipped"] == 6 and len(fake_wbvh.calls()) == 6
    retried = run_sweep(load_config(config_file(tmp_path)),
                        SweepOptions(**{**options.__dict__, "rerun_failed": True}), console)
    assert retried.counts == {"done": 4, "skipped": 2} and len(fake_wbvh.calls()) == 10


def test_fail_fast_stops_at_the_first_failure(tmp_path, fake_wbvh):
    fake_wbvh.plan(exit_by_arity={"4": 1})
    options = SweepOptions(wbvh=fake_wbvh.path, results_dir=tmp_path / "results", cache_dir=tmp_path / "cache",
                           fail_fast=True)
    summary = run_sweep(load_config(config_file(tmp_path)), options, Console(file=open(os.devnull, "w")))
    # Wide4 fails as the first scene's round set is prepared: the sweep stops before any
    # run of it is finished (a round set is stored when it finished).
    assert summary.counts == {"failed": 1, "skipped": 0}
    assert summary.stopped


def sweep_process(tmp_path: Path, fake_wbvh, *extra: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "harness", "sweep", str(config_file(tmp_path)), "--wbvh", str(fake_wbvh.path),
         "--results-dir", str(tmp_path / "results"), "--cache-dir", str(tmp_path / "cache"), *extra],
        cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_a_killed_sweep_resumes_without_losing_or_repeating_runs(tmp_path, fake_wbvh):
    # Runs are measured in round sets, one per scene (harness.rounds): calls 1-3 are the
    # first scene's, stored once its rounds finished; the sweep is killed while the
    # second scene's round set hangs in its first round.
    fake_wbvh.plan(hang_on_call=4)
    sweep = sweep_process(tmp_path, fake_wbvh)
    deadline = time.monotonic() + 60
    while len(fake_wbvh.calls()) < 6:
        assert time.monotonic() < deadline and sweep.poll() is None, sweep.communicate()
        time.sleep(0.1)
    sweep.send_signal(signal.SIGKILL)
    sweep.communicate()
    hanging = fake_wbvh.calls()[3]["pid"]
    deadline = time.monotonic() + 10
    while alive(hanging):  # the serve process in flight dies with its sweep: it would disturb the next one
        assert time.monotonic() < deadline
        time.sleep(0.05)

    fake_wbvh.plan()
    resumed = sweep_process(tmp_path, fake_wbvh)
    output, errors = resumed.communicate(timeout=120)
    assert resumed.returncode == 0, output + errors
    assert "3 done before, 0 failed before" in output
    calls = fake_wbvh.calls()
    assert len(calls) == 6 + 3  # the round set in flight was lost, the finished one was kept
    rerun = {(c["scene"], c["arity"]) for c in calls[6:]}
    assert not rerun & {(c["scene"], c["arity"]) for c in calls[:3]}
    assert rerun == {(c["scene"], c["arity"]) for c in calls[3:6]}
    results = pd.read_parquet(tmp_path / "results" / "small" / "results.parquet")
    assert len(results) == 6 * 2 * 2
    assert not results.duplicated(["run_key", "view", "ray_kind"]).any()


def test_dry_run_lists_the_runs_and_their_count(tmp_path):
    result = subprocess.run([sys.executable, "-m", "harness", "sweep", str(config_file(tmp_path)), "--dry-run"],
                            cwd=REPO, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip().endswith("6 runs") and "Wide8" in result.stdout


def test_a_bad_config_exits_2_naming_the_line(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(textwrap.dedent("""\
        name: bad
        scenes: [{kind: interior, triangles: 1000}]
        methods:
          Wide4: {arity: 5}
        """))
    result = subprocess.run([sys.executable, "-m", "harness", "sweep", str(path), "--dry-run"],
                            cwd=REPO, capture_output=True, text=True)
    assert result.returncode == 2
    assert f"{path}:4: methods.Wide4.arity: input should be 2, 4, 6 or 8 (got 5)" in result.stderr


def test_scenes_commands_write_a_scene_and_its_views(tmp_path):
    ply, views = tmp_path / "forest.ply", tmp_path / "forest.views.json"
    for command in (["generate", "forest", "--triangles", "5000", "--seed", "2", "-o", str(ply)],
                    ["views", str(ply), "--count", "3"]):
        result = subprocess.run([sys.executable, "-m", "harness", "scenes", *command], cwd=REPO,
                                capture_output=True, text=True)
        assert result.returncode == 0, result.stderr
    assert len(json.loads(views.read_text())["views"]) == 3

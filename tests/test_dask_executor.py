"""Sweeps through Dask workers (harness.dask_executor) on lavapipe: the same rows as a local
sweep, nothing lost or doubled when a worker dies mid-run, a worker with another wbvh
refused by name, and `devices:` repeating the study per device."""

import dataclasses
import io
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import psutil
import pytest
import yaml
from distributed import Client, LocalCluster
from rich.console import Console

from harness.config import ConfigError, expand, load_config
from harness.dask_executor import GPU, DaskExecutor
from harness.hashing import sha256_file
from harness.results_query import load_results, scene_method_summary, sources
from harness.config.runs import keyed
from harness.sweep.batch import SweepOptions
from harness.sweep.devices import expand_on_devices
from harness.sweep.run import run_sweep

REPO = Path(__file__).resolve().parent.parent
CONFIG = REPO / "tests" / "fixtures" / "dask_sweep.yaml"  # configs/ci.yaml's methods, one small scene
# What differs between two sweeps of the same runs: the timings, when they ran, where images went.
TIMED = ("ms", "mrps", "spread", "unstable", "started_at", "finished_at", "recorded_ns", "wall_s", "image_path",
         "machine_", "pipeline_compile")  # the machine's state around it; compile times


def _timed(column: str) -> bool:
    return column.startswith((*TIMED, "build_times_ms_", "build_samples_ms_", "build_host_ms", "build_cold_host_ms",
                              "view_timestamps_ms_", "view_total_ms", "view_renders_per_sample",
                              # a sample's rays: as many renders as min_sample_ms takes
                              "trace_primary_rays", "trace_secondary_rays", "trace_rays_",
                              # the interference around each sample
                              "trace_interference_", "steal_share", "process_cpu_share",
                              # the clocks' agreement and the traversal launches: as many as the renders
                              "trace_clock_check_", "clock_suspect", "trace_dispatch_participating_subgroups_launches",
                              "trace_dispatch_participating_workgroups_launches"
                              )) or "mrps" in column


def _sorted(table: pd.DataFrame) -> pd.DataFrame:
    return table.sort_values(["run_key", "view", "ray_kind"]).reset_index(drop=True)


def _sweep(wbvh: Path, results: Path, cache: Path, executor: str, interleave: bool = False) -> pd.DataFrame:
    output = io.StringIO()
    options = SweepOptions(wbvh=wbvh, results_dir=results, cache_dir=cache, executor=executor)
    loaded = load_config(CONFIG)
    # Interleaved: the minimum of rounds only (the rule's budget is harness.rounds's to test).
    update = {"interleave": True, "round_budget_s": 0.0} if interleave else {"interleave": False}
    loaded = dataclasses.replace(loaded, config=loaded.config.model_copy(update=update))
    summary = run_sweep(loaded, options, Console(file=output, width=200))
    assert summary.ok and summary.counts["done"] == 5, output.getvalue()
    return pd.read_parquet(results / "dask-ci" / "results.parquet")


def test_dask_sweep_gives_the_rows_of_a_local_sweep(wbvh, tmp_path):
    local = _sorted(_sweep(wbvh, tmp_path / "local", tmp_path / "cache", "local"))
    dask = _sorted(_sweep(wbvh, tmp_path / "dask", tmp_path / "cache", "dask"))

    assert len(dask) == len(local) == 5 * 2 * 2  # runs x views x ray kinds
    assert list(dask.columns) == list(local.columns)
    compared = [column for column in local.columns if not _timed(column)]
    assert {"arity", "build_stats_sah_cost", "counters_nodes_visited", "verify_passed", "device_name"} <= set(compared)
    pd.testing.assert_frame_equal(dask[compared], local[compared])
    assert dask["verify_passed"].all()
    # The images the workers rendered came back into the results folder, as a local sweep's do.
    for path in dask["image_path"]:
        assert Path(path).is_file() and Path(path).is_relative_to(tmp_path / "dask" / "dask-ci" / "images")

    # One results table holding two devices: the report compares them side by side, as two tables.
    other = dask.assign(device_name="Another GPU", run_key=dask["run_key"] + "x")
    merged = tmp_path / "merged" / "results.parquet"
    merged.parent.mkdir()
    pd.concat([dask, other]).to_parquet(merged)
    frame = load_results([merged.parent])
    device = dask["device_name"][0]
    assert set(sources(frame)) == {device, "Another GPU"}
    summary = scene_method_summary(frame)
    assert summary.groupby("source")["method"].nunique().to_dict() == {device: 5, "Another GPU": 5}


def test_an_interleaved_dask_sweep_measures_a_round_set_on_one_worker(wbvh, tmp_path):
    dask = _sweep(wbvh, tmp_path / "dask", tmp_path / "cache", "dask", interleave=True)
    runs = dask.drop_duplicates("run_key")
    assert len(runs) == 5 and runs["rounds_round_set"].nunique() == 1  # one scene: one round set, one task
    assert runs["host"].nunique() == 1
    # The 2 repetitions as rounds, and at least one round in each of the 3 serve processes.
    assert all(list(rounds) == [0, 1, 2] for rounds in runs["rounds_rounds"])
    assert all(list(processes) == [0, 1, 2] for processes in runs["rounds_processes"])
    binary = runs.loc[runs["method"] == "Binary", "run_key"].item()
    assert set(runs.loc[runs["method"] != "Binary", "rounds_reference"]) == {binary}
    assert runs["rounds_own_half_width_primary"].notna().all()
    assert dask["verify_passed"].all()
    for path in dask["image_path"]:
        assert Path(path).is_file() and Path(path).is_relative_to(tmp_path / "dask" / "dask-ci" / "images")
    # The same trees and counters as the runs measured alone.
    alone = _sorted(_sweep(wbvh, tmp_path / "alone", tmp_path / "cache", "local")).set_index(["method", "view", "ray_kind"])
    exact = ["build_stats_sah_cost", "counters_nodes_visited", "counters_triangles_tested"]
    pd.testing.assert_frame_equal(_sorted(dask).set_index(["method", "view", "ray_kind"])[exact].sort_index(),
                                  alone[exact].sort_index())


def _runs_on_workers(driver: psutil.Process, wbvh: Path) -> list[psutil.Process]:
    """The wbvh processes that measure under the driver's worker processes (runs, or the
    serve processes of round sets; not the driver's own wbvh calls, nor the workers'
    checks)."""
    found = []
    for child in driver.children(recursive=True):
        try:
            command = child.cmdline()
            if (command and Path(command[0]).resolve() == wbvh.resolve() and ("--scene" in command or "serve" in command)
                    and child.ppid() != driver.pid):
                found.append(child)
        except psutil.NoSuchProcess:
            continue
    return found


def test_a_worker_killed_mid_run_loses_nothing_and_doubles_nothing(wbvh, tmp_path):
    command = [sys.executable, "-m", "harness", "sweep", str(CONFIG), "--executor", "dask", "--wbvh", str(wbvh),
               "--results-dir", str(tmp_path / "results"), "--cache-dir", str(tmp_path / "cache")]
    driver = subprocess.Popen(command, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    driver_process = psutil.Process(driver.pid)
    deadline = time.monotonic() + 120
    killed = None
    while killed is None and time.monotonic() < deadline and driver.poll() is None:
        runs = _runs_on_workers(driver_process, wbvh)
        if runs:
            killed = runs[0].parent()  # the worker process running it
            os.kill(killed.pid, signal.SIGKILL)
        time.sleep(0.1)
    output, _ = driver.communicate(timeout=300)
    assert killed is not None, "no run was seen running: " + output[-3000:]
    assert driver.returncode == 0, output[-3000:]

    statuses = pd.read_parquet(tmp_path / "results" / "dask-ci" / "status.parquet")
    assert len(statuses) == 5 and (statuses["status"] == "done").all(), statuses[["method", "status", "reason"]]
    table = pd.read_parquet(tmp_path / "results" / "dask-ci" / "results.parquet")
    assert len(table) == 5 * 2 * 2
    assert not table.duplicated(["run_key", "view", "ray_kind"]).any()


def test_a_worker_with_another_wbvh_is_refused_by_name(wbvh, tmp_path):
    odd = tmp_path / "odd" / "wbvh"
    odd.parent.mkdir()
    shutil.copy2(wbvh, odd)
    with odd.open("ab") as binary:
        binary.write(b"\0")  # still runs; another sha256
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, resources={GPU: 1},
                      env={"WBVH": str(wbvh)}, dashboard_address=None) as cluster:
        worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", cluster.scheduler_address,
                                   "--name", "odd-one", "--resources", f"{GPU}=1", "--nworkers", "1",
                                   "--nthreads", "1", "--no-dashboard"],
                                  cwd=REPO, env={**os.environ, "WBVH": str(odd)},
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            with Client(cluster) as client:
                client.wait_for_workers(2, timeout=120)
            output = io.StringIO()
            with DaskExecutor(wbvh, cluster.scheduler_address, Console(file=output, width=400)) as executor:
                assert [w.name for w in executor.workers] == ["0"]
            text = output.getvalue()
            assert "refused worker odd-one" in text
            assert sha256_file(odd) in text and sha256_file(wbvh) in text, text
        finally:
            worker.terminate()
            worker.wait(timeout=60)


def test_devices_repeat_the_study_on_each_device(tmp_path):
    config = yaml.safe_load(CONFIG.read_text())
    path = tmp_path / "devices.yaml"
    path.write_text(yaml.safe_dump({**config, "devices": ["GPU A", "GPU B"]}))
    study = expand(load_config(CONFIG))
    pinned = expand_on_devices(load_config(path), device_names=[])
    assert [run.device for run in pinned] == ["GPU A"] * len(study) + ["GPU B"] * len(study)
    # The device is part of a run's key (keyed once its scene is prepared).
    assert len({keyed(run, "0" * 64, "1" * 64).run_key for run in pinned}) == 2 * len(study)
    assert [run.method for run in pinned] == [run.method for run in study] * 2

    path.write_text(yaml.safe_dump({**config, "devices": "all"}))
    every = expand_on_devices(load_config(path), device_names=["GPU A", "GPU B", "GPU C"])
    assert sorted({run.device for run in every}) == ["GPU A", "GPU B", "GPU C"]

    path.write_text(yaml.safe_dump({**config, "devices": ["GPU A"], "device": 0}))
    with pytest.raises(ConfigError, match="device and devices exclude each other"):
        load_config(path)


class _AnsweringClient:
    """A Dask client whose workers answer describe_worker with the given answers."""

    def __init__(self, answers: dict[str, dict]):
        self.answers = answers

    def run(self, function, on_error=None):
        return self.answers

    def scheduler_info(self):
        return {"workers": {address: {"name": address.rsplit(":", 1)[-1]} for address in self.answers}}


def test_two_workers_bound_to_one_gpu_are_refused_and_runs_go_by_uuid(wbvh):
    from harness.dask_executor import core_identity
    from harness.machine_state import result_environment

    binary_sha256, schema_version = core_identity(wbvh)
    h100 = {"wbvh": str(wbvh), "binary_sha256": binary_sha256, "schema_version": schema_version,
            "device_index": 0, "device_name": "NVIDIA H100 80GB HBM3", "device_type": "discrete_gpu",
            "device_uuid": "0aa1b2c3-0000-1111-2222-333344445555", "environment": result_environment()}
    other = {**h100, "device_index": 1, "device_uuid": "0aa1b2c3-0000-1111-2222-666677778888"}
    output = io.StringIO()
    executor = DaskExecutor(wbvh, "tcp://nowhere:8786", Console(file=output, width=400))
    executor._client = _AnsweringClient({"tcp://a:1": h100, "tcp://a:2": h100, "tcp://a:3": other})
    executor._check_workers()
    assert [worker.address for worker in executor.workers] == ["tcp://a:1", "tcp://a:3"]
    assert ("refused worker 2 (tcp://a:2): bound to the same GPU as worker 1 (NVIDIA H100 80GB HBM3, uuid "
            "0aa1b2c3-0000-1111-2222-333344445555)") in output.getvalue()
    # A run pinned by UUID (nvidia-smi's spelling) goes to that GPU's worker only; by name, to both.
    assert executor._workers_for("GPU-0AA1B2C3-0000-1111-2222-666677778888") == ["tcp://a:3"]
    assert executor._workers_for("H100") == ["tcp://a:1", "tcp://a:3"]
    # Workers sharing the CPU driver (the local cluster's) are not refused.
    cpu = {**h100, "device_type": "cpu", "device_name": "llvmpipe"}
    executor.workers = []
    executor._client = _AnsweringClient({"tcp://b:1": cpu, "tcp://b:2": cpu})
    executor._check_workers()
    assert len(executor.workers) == 2

"""A staged study through Dask (the embedded LocalCluster, two workers, on this machine's
device: lavapipe in CI): its stages run in order, each device's later stage at that
device's best from the earlier one, and the rows name the machine their worker ran on."""

import io
import json
import socket
import subprocess
import textwrap
from datetime import datetime, timedelta
from pathlib import Path

import pandas as pd
import pytest
from distributed import Client, LocalCluster
from rich.console import Console

from harness.config import load_config
from harness.dask_executor import GPU
from harness.results_query import run_throughput
from harness.sweep.batch import SweepOptions
from harness.sweep.run import run_sweep

# started_at is in milliseconds and wall_s rounded to them: the end of a run is known to 2 ms.
CLOCK_RESOLUTION = timedelta(milliseconds=2)


def device_name(wbvh: Path) -> str:
    info = json.loads(subprocess.run([str(wbvh), "--json", "info"], capture_output=True, text=True, check=True,
                                     timeout=120).stdout)
    return info["devices"][info["selected_device"]]["name"]


def write_config(folder: Path, name: str, devices: list[str] | None = None, stages: str = "") -> Path:
    path = folder / f"{name}.yaml"
    path.write_text(textwrap.dedent(f"""\
        name: {name}
        scenes:
          - {{kind: interior, triangles: 2000, seed: 1}}
        views: {{count: 1, seed: 0}}
        resolution: [32, 32]
        spp: 1
        bounces: 1
        repetitions: 2
        min_sample_ms: 1
        build_repeat: 1
        timeout_s: 120
        methods:
          Binary: {{arity: 2}}
          Wide4: {{arity: 4}}
        """) + ("" if devices is None else f"devices: {json.dumps(devices)}\n") + stages)
    return path


def sweep(config: Path, folder: Path, wbvh: Path, scheduler: str | None = None) -> str:
    output = io.StringIO()
    options = SweepOptions(wbvh=wbvh, results_dir=folder / "results", cache_dir=folder / "cache", executor="dask",
                           scheduler=scheduler)
    summary = run_sweep(load_config(config), options, Console(file=output, width=200))
    assert summary.ok, output.getvalue()
    return output.getvalue()


@pytest.fixture(scope="module")
def study(wbvh, tmp_path_factory):
    """Two stages on two "devices" that are this machine's one device under two of its
    names (each a study of its own, with its own runs), through the embedded LocalCluster."""
    folder = tmp_path_factory.mktemp("dask-study")
    name = device_name(wbvh)
    devices = [name, name.split()[0]]
    config = write_config(folder, "dask-study", devices, textwrap.dedent("""\
        stages:
          - {name: ct, vary: {ct: [1, 4]}}
          - {name: workgroup, vary: {workgroup: [32x2, 32x4]}, best: minimum, using: [ct]}
        """))
    output = sweep(config, folder, wbvh)
    results = folder / "results" / "dask-study"
    return results, devices, json.loads((results / "study.json").read_text()), output


def test_a_later_stage_starts_after_every_run_of_the_earlier_one_finished(study):
    results, devices, record, output = study
    assert "2 Dask workers" in output
    statuses = pd.read_parquet(results / "status.parquet")
    assert (statuses["status"] == "done").all() and statuses["run_key"].is_unique
    # Per device: c_t 1 and 4 for both methods; then each method's other workgroup (32x2 ran in stage ct).
    assert len(statuses) == len(devices) * (4 + 2)
    started = statuses.set_index("run_key")["started_at"].map(datetime.fromisoformat)
    ended = started + pd.to_timedelta(statuses.set_index("run_key")["wall_s"], unit="s")
    first = {run["run_key"] for device in record["devices"] for run in device["stages"][0]["runs"]}
    second = {run["run_key"] for device in record["devices"] for run in device["stages"][1]["runs"]} - first
    assert len(first) == 8 and len(second) == 4
    assert started[list(second)].min() >= ended[list(first)].max() - CLOCK_RESOLUTION


def test_each_device_runs_the_later_stage_at_its_own_best(study):
    results, devices, record, output = study
    # Read as stored: load_results would pool the two names' runs as one device's.
    frame = pd.read_parquet(results / "results.parquet")
    frame = frame.assign(source=frame["device_name"])
    assert [entry["device"] for entry in record["devices"]] == devices
    assert f"devices {devices[0]!r} and {devices[1]!r} are one device" in output
    for entry in record["devices"]:
        ct, workgroup = entry["stages"]
        mine = frame[frame["run_key"].isin([run["run_key"] for run in ct["runs"]])]
        assert set(mine["device_selector"]) == {entry["device"]}
        assert entry["device_name"] == devices[0]  # the core's name of the one device
        throughput = run_throughput(mine)
        for method in ("Binary", "Wide4"):
            measured = throughput[throughput["method"] == method].set_index("ct")["mrps"]
            tie = ct["ties"].get(method)
            if tie is None:
                assert ct["chosen"][method] == measured.idxmax()  # one scene: this device's highest MRps
            else:  # not separated by their intervals: the first listed of the two (study.TIE_RULE)
                assert tie["values"][0] == measured.idxmax() and ct["chosen"][method] == tie["resolved"]
                assert tie["resolved"] == next(v for v in ct["values"] if v in tie["values"])
            later = frame[frame["run_key"].isin([run["run_key"] for run in workgroup["runs"]])
                          & (frame["method"] == method)]
            assert set(later["ct"]) == {ct["chosen"][method]} and set(later["workgroup"]) == {"32x2", "32x4"}
            assert set(later["device_selector"]) == {entry["device"]}


def test_rows_name_the_host_of_the_worker_that_ran_them(study):
    results, *_ = study
    for table in ("results.parquet", "status.parquet"):
        assert set(pd.read_parquet(results / table)["host"]) == {socket.gethostname()}


def _pretend_to_be_another_machine() -> None:
    """Runs in a worker process: its host name as another machine's would be."""
    socket.gethostname = lambda: "worker-machine"


def test_the_host_comes_from_the_worker_not_the_driver(wbvh, tmp_path):
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, resources={GPU: 1},
                      env={"WBVH": str(wbvh)}, dashboard_address=None) as cluster, Client(cluster) as client:
        client.run(_pretend_to_be_another_machine)
        sweep(write_config(tmp_path, "host"), tmp_path, wbvh, scheduler=cluster.scheduler_address)
    assert socket.gethostname() != "worker-machine"
    for table in ("results.parquet", "status.parquet"):
        assert set(pd.read_parquet(tmp_path / "results" / "host" / table)["host"]) == {"worker-machine"}

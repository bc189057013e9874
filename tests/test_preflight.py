"""Issue 24, 3: what is knowable before the first run is checked before it: the devices a
config names against those there are (here, or the Dask workers'), the core binary's
parameter table against the harness's copy, and every method against the core's
constraints. A config that fails is refused naming the key, and no run starts."""

import io
import json
import re
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pytest
from rich.console import Console

from harness.config import ConfigError, load_config
from harness.core_parameters import Constraint
from harness.preflight import CoreUnusable, Device, device_problems
from harness.sweep.batch import SweepOptions
from harness.sweep.run import run_sweep

REPO = Path(__file__).resolve().parent.parent

CONFIG = """\
name: small
scenes:
  - {kind: interior, triangles: 2000, seed: 1}
views: {count: 2}
resolution: [16, 16]
spp: 1
bounces: 2
repetitions: 3
methods:
  Binary: {arity: 2}
  Wide4: {arity: 4}
"""


def config_file(tmp_path: Path, extra: str = "") -> Path:
    path = tmp_path / "small.yaml"
    path.write_text(CONFIG + extra)
    return path


def sweep(tmp_path: Path, wbvh: Path, config: Path):
    return run_sweep(load_config(config), SweepOptions(wbvh=wbvh, results_dir=tmp_path / "results",
                                                       cache_dir=tmp_path / "cache"),
                     Console(file=io.StringIO(), width=200))


@pytest.mark.parametrize("extra, line", [
    ("devices: [nonexistent-gpu]\n", r":12: devices\[0\]: no device name contains 'nonexistent-gpu' \(the devices "
                                     r"here \(wbvh info\): GPU A; GPU B\)"),
    ("device: nonexistent-gpu\n", r":12: device: no device name contains 'nonexistent-gpu'"),
    ("device: 2\n", r":12: device: no device has index 2 \(indices 0, 1;"),
    ("devices: [GPU A, GPU]\n", r":12: devices\[1\]: 'GPU' is in the names of 2 different devices \(GPU A, GPU B\)"),
])
def test_a_device_that_is_not_there_is_refused_before_any_run(tmp_path, fake_wbvh, extra, line):
    fake_wbvh.plan(devices=["GPU A", "GPU B"])
    config = config_file(tmp_path, extra)
    with pytest.raises(ConfigError) as refused:
        sweep(tmp_path, fake_wbvh.path, config)
    assert len(refused.value.problems) == 1 and re.search(line, refused.value.problems[0]), refused.value.problems
    assert refused.value.problems[0].startswith(str(config))
    assert fake_wbvh.calls() == [] and not (tmp_path / "results").exists()  # nothing ran, no store made
    # From the command line: one line, the config's exit code, no traceback.
    result = subprocess.run([sys.executable, "-m", "harness", "sweep", str(config), "--wbvh", str(fake_wbvh.path),
                             "--results-dir", str(tmp_path / "results"), "--cache-dir", str(tmp_path / "cache")],
                            cwd=REPO, capture_output=True, text=True, timeout=120)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1 and re.search(line, result.stderr)


def test_the_devices_that_are_there_run(tmp_path, fake_wbvh):
    fake_wbvh.plan(devices=["GPU A", "GPU B"])
    assert sweep(tmp_path, fake_wbvh.path, config_file(tmp_path, "devices: [A, GPU B]\n")).ok
    assert sorted({call["device"] for call in fake_wbvh.calls()}) == ["A", "GPU B"]


def test_dask_workers_devices_are_checked_alike():
    """The Dask executor gives the checked workers' devices (DaskExecutor.devices); two
    workers of one device name are one device, not an ambiguous name."""
    workers = [Device(0, "NVIDIA A100"), Device(0, "NVIDIA A100"), Device(1, "NVIDIA L4")]
    config = load_config(REPO / "tests" / "fixtures" / "dask_sweep.yaml")

    def pinned(**update):
        return replace(config, config=config.config.model_copy(update=update))

    assert device_problems(pinned(devices=["A100", "L4"]), workers, "workers") == []
    [ambiguous] = device_problems(pinned(devices=["NVIDIA"]), workers, "workers")
    assert ambiguous.path == ("devices", 0) and "2 different devices (NVIDIA A100, NVIDIA L4)" in ambiguous.message
    [missing] = device_problems(pinned(device=3), workers, "the checked Dask workers' devices")
    assert missing.message == ("no device has index 3 (indices 0, 0, 1; the checked Dask workers' devices: "
                               "NVIDIA A100; NVIDIA L4)")


def test_a_core_of_another_parameter_table_is_refused_before_any_run(tmp_path, fake_wbvh):
    table = json.loads((fake_wbvh.path.parent / "params.json").read_text())
    next(p for p in table["parameters"] if p["name"] == "ct")["default"] = 1.0
    (fake_wbvh.path.parent / "params.json").write_text(json.dumps(table))
    with pytest.raises(CoreUnusable, match=r"its parameter table \(wbvh --json params\) is not the harness's .*"
                                           r"core_parameters.json \(parameter 'ct' differs\)"):
        sweep(tmp_path, fake_wbvh.path, config_file(tmp_path))
    assert fake_wbvh.calls() == [] and not (tmp_path / "results").exists()


def test_every_method_is_checked_against_the_cores_constraints(tmp_path, monkeypatch):
    """A constraint over method parameters (the core's table may carry any) is checked for
    each method at its own values and at each value a sweep or stage gives it."""
    monkeypatch.setattr("harness.config.schema.CONSTRAINTS",
                        (Constraint("narrow", "arity * spp <= 6", "at most six children per sample"),))
    path = config_file(tmp_path, "sweep: {arity: [2, 8]}\n").read_text().replace("Wide4: {arity: 4}",
                                                                               "Wide8: {arity: 8}")
    (tmp_path / "small.yaml").write_text(path)
    with pytest.raises(ConfigError) as refused:
        load_config(tmp_path / "small.yaml")
    # The sweep's arity overrides Wide8's own: its value 8 is refused, at the sweep.
    assert [problem.split(": ", 1)[1] for problem in refused.value.problems] == [
        "sweep.arity[1]: method 'Binary', arity 8: the core requires arity * spp <= 6 (at most six children "
        "per sample)",
        "sweep.arity[1]: method 'Wide8', arity 8: the core requires arity * spp <= 6 (at most six children "
        "per sample)"]
    monkeypatch.setattr("harness.config.schema.CONSTRAINTS",
                        (Constraint("leaves", "arity * ct <= 16", "a leaf's cost bound"),))
    stages = CONFIG.replace("Wide4: {arity: 4}", "Wide4: {arity: 4}\n  Wide8: {arity: 8}") + (
        "stages:\n  - {name: ct, vary: {ct: [1, 3]}}\n")
    (tmp_path / "small.yaml").write_text(stages)
    with pytest.raises(ConfigError) as refused:
        load_config(tmp_path / "small.yaml")
    assert [problem.split(": ", 1)[1] for problem in refused.value.problems] == [
        "stages[0].vary.ct[1]: method 'Wide8', ct 3.0: the core requires arity * ct <= 16 (a leaf's cost bound)"]
    # A config that keeps to it loads.
    (tmp_path / "small.yaml").write_text(CONFIG)
    assert load_config(tmp_path / "small.yaml")

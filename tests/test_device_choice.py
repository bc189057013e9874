"""Issue 25, 2: the right device or a refusal. The core records which device a run used
(deviceUUID, driverUUID, PCI bus), takes a UUID for --device, never falls back to another
device than the one asked for, and a sweep whose config asks for a device type that is not
there is refused naming the devices found and the Vulkan drivers that gave none. The
drivers here are lavapipe's real ICD manifest beside fake ones (a library that does not
exist, one the loader cannot open), given to the loader with VK_DRIVER_FILES."""

import io
import json
import os
import re
import subprocess
from pathlib import Path

import pandas as pd
import pytest
from rich.console import Console

from harness.config import ConfigError, load_config
from harness.preflight import Device, device_problems
from harness.sweep.batch import SweepOptions
from harness.sweep.run import run_sweep
from harness.vulkan_drivers import driver_report, manifests

UUID = re.compile(r"^[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}$")
CONFIG = """\
name: typed
scenes:
  - {kind: interior, triangles: 500, seed: 1}
views: {count: 1}
resolution: [8, 8]
spp: 1
bounces: 1
repetitions: 1
methods:
  Binary: {arity: 2}
"""


@pytest.fixture
def drivers(tmp_path) -> dict[str, str]:
    """An environment whose loader sees lavapipe and two drivers that give no device."""
    lavapipe = next((m for m in manifests(os.environ) if "lvp" in m.name), None)
    assert lavapipe is not None, "lavapipe's ICD manifest (mesa-vulkan-drivers) is not installed"
    missing = tmp_path / "icd" / "fake_missing.json"
    unloadable = tmp_path / "icd" / "fake_unloadable.json"
    missing.parent.mkdir()
    missing.write_text(json.dumps({"file_format_version": "1.0.0",
                                   "ICD": {"library_path": "/nonexistent/libvulkan_fake_gpu.so", "api_version": "1.3.0"}}))
    unloadable.write_text(json.dumps({"file_format_version": "1.0.0",
                                      "ICD": {"library_path": "libvulkan_no_such_driver.so", "api_version": "1.3.0"}}))
    return {**os.environ, "VK_DRIVER_FILES": os.pathsep.join(map(str, (missing, lavapipe, unloadable)))}


def core(wbvh: Path, environment: dict[str, str], *arguments: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(wbvh), *arguments], capture_output=True, text=True, timeout=120, env=environment)


def test_every_device_says_which_it_is_and_a_uuid_selects_it(wbvh, drivers):
    info = json.loads(core(wbvh, drivers, "--json", "info").stdout)
    [lavapipe] = info["devices"]  # the fake drivers gave none
    assert UUID.match(lavapipe["uuid"]) and UUID.match(lavapipe["driver_uuid"])
    assert lavapipe["pci_bus"] is None or re.match(r"^[0-9a-f]{4}:[0-9a-f]{2}:[0-9a-f]{2}\.[0-9a-f]$", lavapipe["pci_bus"])
    for spelling in (lavapipe["uuid"], "GPU-" + lavapipe["uuid"].upper()):
        chosen = json.loads(core(wbvh, drivers, "--device", spelling, "--json", "info").stdout)
        assert chosen["selected_device"] == 0 and "selection_error" not in chosen
    # The run's own document records the device it used, UUIDs included.
    selftest = json.loads(core(wbvh, drivers, "--device", lavapipe["uuid"], "--json", "selftest").stdout)
    assert selftest["device"]["uuid"] == lavapipe["uuid"]


@pytest.mark.parametrize("arguments, environment, message", [
    (["--device-type", "discrete"], {}, r"--device-type discrete: no device of that type \(present: \[0\] llvmpipe"),
    (["--device", "00000000-1111-2222-3333-444444444444"], {}, r"no device has that UUID \(present: \[0\] llvmpipe"),
    ([], {"WBVH_DEVICE": "NVIDIA"}, r"--device 'NVIDIA': no device name contains it \(present: \[0\] llvmpipe"),
    ([], {"WBVH_DEVICE_TYPE": "integrated"}, r"--device-type integrated: no device of that type"),
])
def test_the_core_refuses_rather_than_falls_back(wbvh, drivers, arguments, environment, message):
    environment = {**drivers, **environment}
    result = core(wbvh, environment, *arguments, "--json", "selftest")
    assert result.returncode == 1 and re.search(message, result.stderr), result.stderr
    assert result.stdout == ""  # no document of a run on another device
    listed = core(wbvh, environment, *arguments, "--json", "info")
    assert listed.returncode == 1 and re.search(message, listed.stderr), listed.stderr
    info = json.loads(listed.stdout)  # the devices are listed all the same
    assert info["selected_device"] is None and re.search(message, info["selection_error"])
    assert [device["name"] for device in info["devices"]] == [info["devices"][0]["name"]]  # still listed


def test_a_sweep_for_a_discrete_gpu_is_refused_naming_the_devices_and_the_drivers_that_failed(
        wbvh, drivers, tmp_path, monkeypatch):
    for name, value in drivers.items():
        monkeypatch.setenv(name, value)
    config = tmp_path / "typed.yaml"
    config.write_text(CONFIG + "device_type: discrete\n")
    with pytest.raises(ConfigError) as refused:
        run_sweep(load_config(config), SweepOptions(wbvh=wbvh, results_dir=tmp_path / "results",
                                                    cache_dir=tmp_path / "cache"), Console(file=io.StringIO()))
    message = str(refused.value)
    print(message)  # the evidence for the note
    assert re.search(r"typed\.yaml:11: device_type: no discrete device \(the devices here \(wbvh info\): "
                     r"llvmpipe [^;]*\(cpu, uuid [0-9a-f-]{36}\)\)", message), message
    assert "fake_missing.json (its library /nonexistent/libvulkan_fake_gpu.so does not exist)" in message
    assert re.search(r"fake_unloadable\.json \(library libvulkan_no_such_driver\.so gave no device: ", message), message
    assert re.search(r"Drivers that gave devices: \S*lvp\S*\.json \(llvmpipe", message), message
    assert not (tmp_path / "results" / "typed").exists()  # nothing ran


def test_a_sweep_for_the_cpu_runs_there_and_passes_the_type_to_the_core(wbvh, drivers, tmp_path, monkeypatch,
                                                                         fake_wbvh):
    for name, value in drivers.items():
        monkeypatch.setenv(name, value)
    config = tmp_path / "typed.yaml"
    config.write_text(CONFIG + "device_type: cpu\n")
    summary = run_sweep(load_config(config), SweepOptions(wbvh=wbvh, results_dir=tmp_path / "results",
                                                          cache_dir=tmp_path / "cache"), Console(file=io.StringIO()))
    assert summary.ok and summary.counts["done"] == 1
    rows = pd.read_parquet(tmp_path / "results" / "typed" / "results.parquet")
    assert (rows["device_type"] == "cpu").all() and rows["device_uuid"].map(UUID.match).all()
    # Each run hands the type to the core, which refuses another device itself.
    run_sweep(load_config(config), SweepOptions(wbvh=fake_wbvh.path, results_dir=tmp_path / "fake",
                                                cache_dir=tmp_path / "cache"), Console(file=io.StringIO()))
    assert [call["device_type"] for call in fake_wbvh.calls() if call["command"] == "run"] == ["cpu"]


def test_a_selector_of_the_wrong_type_and_a_uuid_are_checked_against_the_devices_listed(tmp_path):
    gpus = [Device(0, "NVIDIA H100 80GB HBM3", "discrete_gpu", "0aa1b2c3-0000-1111-2222-333344445555"),
            Device(1, "NVIDIA H100 80GB HBM3", "discrete_gpu", "0aa1b2c3-0000-1111-2222-666677778888"),
            Device(2, "llvmpipe (LLVM 19.1.7, 256 bits)", "cpu", "6c6c766d-7069-7065-5555-494400000000")]

    def problems(extra: str) -> list[str]:
        config = tmp_path / "typed.yaml"
        config.write_text(CONFIG + extra)
        return [problem.message for problem in device_problems(load_config(config), gpus, "here")]

    assert problems("device_type: discrete\ndevice: GPU-0AA1B2C3-0000-1111-2222-666677778888\n") == []
    [wrong] = problems("device_type: discrete\ndevice: llvmpipe\n")
    assert wrong == "'llvmpipe' selects llvmpipe (LLVM 19.1.7, 256 bits), a cpu device, where device_type asks for discrete"
    [unknown] = problems("device: 0aa1b2c3-0000-1111-2222-999999999999\n")
    assert unknown.startswith("no device has the UUID 0aa1b2c3-0000-1111-2222-999999999999 (here: NVIDIA H100 80GB HBM3 "
                              "(discrete_gpu, uuid 0aa1b2c3-0000-1111-2222-333344445555); ")
    [none] = problems("device_type: integrated\n")
    assert none.startswith("no integrated device (here: ")


def test_the_driver_report_without_any_manifest_says_so(wbvh, tmp_path):
    empty = tmp_path / "none"
    empty.mkdir()
    assert driver_report(wbvh, {"VK_DRIVER_FILES": str(empty)}).startswith("no Vulkan driver manifest found")

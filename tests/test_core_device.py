"""The core's device layer seen from outside: `wbvh info` against vulkaninfo,
the fence timeout, and the CLI conventions (JSON on stdout, exit codes)."""
import json
import re
import subprocess
import time


def run(wbvh, *args, timeout=60):
    return subprocess.run([str(wbvh), *args], capture_output=True, text=True, timeout=timeout)


def vulkaninfo_summary():
    out = subprocess.run(["vulkaninfo", "--summary"], capture_output=True, text=True, check=True).stdout
    devices = []
    for block in re.split(r"\nGPU\d+:\n", out)[1:]:
        fields = dict(re.findall(r"^\s+(\w+)\s+=\s+(.*)$", block, re.M))
        devices.append(fields)
    return devices


def test_info_json_matches_vulkaninfo(wbvh):
    result = run(wbvh, "info", "--json")
    assert result.returncode == 0, result.stderr
    doc = json.loads(result.stdout)
    assert doc["schema_version"] == 1
    expected = vulkaninfo_summary()
    assert len(doc["devices"]) == len(expected)
    for ours, theirs in zip(doc["devices"], expected):
        assert ours["name"] == theirs["deviceName"]
        assert ours["api_version"] == theirs["apiVersion"]
        assert ours["driver_info"] == theirs["driverInfo"]
        assert ours["vendor_id"] == int(theirs["vendorID"], 16)
        assert ours["type"] == theirs["deviceType"].removeprefix("PHYSICAL_DEVICE_TYPE_").lower()
    selected = doc["devices"][doc["selected_device"]]
    assert selected["subgroup_size"] > 0 and selected["max_workgroup_invocations"] >= 128


def test_the_tests_device_is_lavapipe_from_mesa_25(wbvh):
    # The tests pin the CPU driver (conftest.py: WBVH_DEVICE_TYPE=cpu), also where a GPU is the default.
    doc = json.loads(run(wbvh, "info", "--json").stdout)
    device = doc["devices"][doc["selected_device"]]
    assert device["type"] == "cpu" and device["driver"] == "llvmpipe"
    mesa = re.search(r"Mesa (\d+)\.", device["driver_info"])
    assert mesa and int(mesa.group(1)) >= 25, device["driver_info"]


def test_selftest_passes_under_validation(wbvh):
    result = run(wbvh, "--validate", "selftest", "--json")
    assert result.returncode == 0, result.stderr
    assert "validation" not in result.stderr
    assert json.loads(result.stdout)["selftest"] == "passed"


def test_hung_dispatch_is_stopped_by_the_fence_timeout(wbvh):
    start = time.monotonic()
    result = run(wbvh, "--timeout-s", "5", "selftest", "--hang", timeout=60)
    elapsed = time.monotonic() - start
    assert result.returncode == 10, result.stderr
    assert "test/spin" in result.stderr and "fence timeout" in result.stderr
    assert 4.5 < elapsed < 30


def test_unknown_flag_and_device_are_errors(wbvh):
    assert run(wbvh, "info", "--no-such-flag").returncode == 2
    result = run(wbvh, "--device", "no-such-device", "info")
    assert result.returncode == 1 and "no-such-device" in result.stderr

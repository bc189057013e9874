"""The machine's state around a run, read without root: the GPU's clocks where nvidia-smi or
rocm-smi is on PATH, and always the host's CPU model, frequency governor and frequency, load
average and the CPU driver's threads. The runner records it before and after every run (the
run document's `machine` block); the store keeps the run's GPU of it as machine_before_* and
machine_after_* columns (docs/measurement.md, "Machine state").

Each GPU's `clock_control` says what sets its clocks: NVIDIA's active clocks-event reasons
(a bitmask, hex), AMD's performance level. Its clocks count as locked when the driver says
it holds them at a user's setting: for NVIDIA the "applications clocks setting" reason
(NVML's user-defined clocks, what `nvidia-smi -lgc` or `-ac` set) is active, for AMD the
performance level is not auto.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
from pathlib import Path
from typing import Any, Mapping

MACHINE = "machine"  # the run document's block (the harness's own, beside the core's)
# Environment variables that change what a run measures (lavapipe's threads and vector width):
# part of a run's key where set, and of "the same run" in the results (ENVIRONMENT_COLUMNS).
RESULT_ENVIRONMENT = ("LP_NUM_THREADS", "LP_NATIVE_VECTOR_WIDTH")
ENVIRONMENT_COLUMNS = tuple(f"{MACHINE}_before_{name.lower()}" for name in RESULT_ENVIRONMENT)
TOOL_TIMEOUT_S = 20.0
# nvidia-smi --query-gpu fields, in the order of our keys; the clocks-event reasons were
# named clocks_throttle_reasons before driver 535 (the older name is tried when the newer fails).
NVIDIA_FIELDS = {"index": "index", "name": "name", "uuid": "uuid", "pci_bus": "pci.bus_id", "sm_mhz": "clocks.sm", "mem_mhz": "clocks.mem",
                 "sm_application_mhz": "clocks.applications.graphics",
                 "mem_application_mhz": "clocks.applications.memory", "sm_max_mhz": "clocks.max.sm",
                 "mem_max_mhz": "clocks.max.mem", "clock_control": "clocks_event_reasons.active"}
NVIDIA_OLD_REASONS_FIELD = "clocks_throttle_reasons.active"
NVIDIA_USER_DEFINED_CLOCKS = 0x2  # nvmlClocksEventReasonApplicationsClocksSetting
AMD_UNLOCKED_LEVEL = "auto"
GPU_KEYS = ("sm_mhz", "mem_mhz", "sm_application_mhz", "mem_application_mhz", "sm_max_mhz", "mem_max_mhz",
            "clock_control", "clocks_locked")


def record(environment: Mapping[str, str] | None = None, root: Path = Path("/")) -> dict[str, Any]:
    """The machine's state now: {"gpu_tool", "gpus" or "gpu_unavailable", and the host's CPU
    keys}. The tools are looked up on environment's PATH and the CPU read under root (both
    for tests); whatever cannot be read says why instead of failing the run."""
    environment = os.environ if environment is None else environment
    return {**gpu_state(environment), **cpu_state(environment, root)}


def gpu_state(environment: Mapping[str, str]) -> dict[str, Any]:
    path = environment.get("PATH", "")
    for tool, read in (("nvidia-smi", _nvidia_gpus), ("rocm-smi", _amd_gpus)):
        executable = shutil.which(tool, path=path)
        if executable is None:
            continue
        try:
            return {"gpu_tool": tool, "gpus": read(executable)}
        except (OSError, subprocess.SubprocessError, ValueError) as error:
            return {"gpu_tool": tool, "gpu_unavailable": f"{tool} failed: {_one_line(error)}"}
    return {"gpu_tool": None, "gpu_unavailable": "neither nvidia-smi nor rocm-smi on PATH"}


def _nvidia_gpus(executable: str) -> list[dict[str, Any]]:
    fields = list(NVIDIA_FIELDS.values())
    try:
        text = _output([executable, f"--query-gpu={','.join(fields)}", "--format=csv,noheader,nounits"])
    except subprocess.CalledProcessError:
        fields[-1] = NVIDIA_OLD_REASONS_FIELD
        text = _output([executable, f"--query-gpu={','.join(fields)}", "--format=csv,noheader,nounits"])
    gpus = []
    for line in filter(str.strip, text.splitlines()):
        values = [value.strip() for value in line.split(",")]
        if len(values) != len(fields):
            raise ValueError(f"expected {len(fields)} fields, got {line!r}")
        gpu = {key: _reading(value) for key, value in zip(NVIDIA_FIELDS, values)}
        gpu["index"], gpu["name"], gpu["uuid"], gpu["pci_bus"] = int(values[0]), values[1], values[2], values[3]
        reasons = gpu["clock_control"]
        gpu["clocks_locked"] = (None if not isinstance(reasons, str) or not reasons.startswith("0x")
                                else bool(int(reasons, 16) & NVIDIA_USER_DEFINED_CLOCKS))
        gpus.append(gpu)
    return gpus


def _amd_gpus(executable: str) -> list[dict[str, Any]]:
    cards = json.loads(_output([executable, "--showclocks", "--showperflevel", "--showproductname", "--showbus",
                                "--json"]))
    gpus = []
    for card, fields in sorted((name, fields) for name, fields in cards.items() if name.startswith("card")):
        level = _field(fields, r"^performance level")
        # rocm-smi's unique ID is not the Vulkan deviceUUID (RADV derives that from the PCI
        # address): AMD GPUs are matched by their PCI bus.
        gpus.append({"index": int(card.removeprefix("card")), "name": _field(fields, r"^card (series|model)") or card,
                     "uuid": None, "pci_bus": _field(fields, r"^pci bus"),
                     "sm_mhz": _mhz(_field(fields, r"^sclk clock speed")),
                     "mem_mhz": _mhz(_field(fields, r"^mclk clock speed")),
                     "sm_application_mhz": None, "mem_application_mhz": None, "sm_max_mhz": None, "mem_max_mhz": None,
                     "clock_control": level,
                     "clocks_locked": None if level is None else level.lower() != AMD_UNLOCKED_LEVEL})
    return gpus


def _field(fields: Mapping[str, Any], pattern: str) -> str | None:
    """A rocm-smi field by its name (the names' case and trailing colons vary by version)."""
    return next((str(value) for name, value in fields.items() if re.search(pattern, name, re.IGNORECASE)), None)


def _mhz(text: str | None) -> float | None:
    """'(1900Mhz)' -> 1900.0."""
    match = re.search(r"(\d+(?:\.\d+)?)\s*mhz", text or "", re.IGNORECASE)
    return float(match[1]) if match else None


def _reading(value: str) -> float | str | None:
    """A number as float; '[N/A]' and '[Not Supported]' as None; anything else as text."""
    if value.startswith("["):
        return None
    try:
        return float(value)
    except ValueError:
        return value


def _output(command: list[str]) -> str:
    return subprocess.run(command, capture_output=True, text=True, check=True, timeout=TOOL_TIMEOUT_S).stdout


def cpu_state(environment: Mapping[str, str], root: Path) -> dict[str, Any]:
    """CPU model, governor(s), mean current frequency, load averages, CPUs, and the
    lavapipe variables that set its threads and vector width (None where unset: then
    lavapipe runs one thread per CPU)."""
    cpuinfo = _read(root / "proc" / "cpuinfo") or ""
    models = re.findall(r"^model name\s*:\s*(.+)$", cpuinfo, re.MULTILINE)
    cpus = sorted((root / "sys" / "devices" / "system" / "cpu").glob("cpu[0-9]*"))
    governors = sorted({text for cpu in cpus if (text := _read(cpu / "cpufreq" / "scaling_governor"))})
    frequencies_khz = [float(text) for cpu in cpus if (text := _read(cpu / "cpufreq" / "scaling_cur_freq"))]
    if frequencies_khz:
        mhz, mhz_source = sum(frequencies_khz) / len(frequencies_khz) / 1e3, "cpufreq scaling_cur_freq"
    elif listed := [float(x) for x in re.findall(r"^cpu MHz\s*:\s*([\d.]+)$", cpuinfo, re.MULTILINE)]:
        mhz, mhz_source = sum(listed) / len(listed), "/proc/cpuinfo"
    else:
        mhz, mhz_source = None, "unavailable: neither cpufreq nor /proc/cpuinfo gives it"
    load = _read(root / "proc" / "loadavg")
    load_1m, load_5m, load_15m = (float(x) for x in load.split()[:3]) if load else (None, None, None)
    return {
        "cpu_model": models[0].strip() if models else "unavailable: no model name in /proc/cpuinfo",
        "cpu_governor": ", ".join(governors) if governors else
        "unavailable: no cpufreq scaling_governor in /sys (a VM, or a kernel without cpufreq)",
        "cpu_mhz": mhz, "cpu_mhz_source": mhz_source,
        "load_1m": load_1m, "load_5m": load_5m, "load_15m": load_15m,
        "cpu_count": os.cpu_count(), "cpus_usable": len(os.sched_getaffinity(0)),
        **{name.lower(): environment.get(name) for name in RESULT_ENVIRONMENT},
    }


def result_environment(environment: Mapping[str, str] | None = None) -> dict[str, str | None]:
    """The values (None: unset) of the variables that change what a run measures."""
    environment = os.environ if environment is None else environment
    return {name: environment.get(name) for name in RESULT_ENVIRONMENT}


def environment_text(environment: Mapping[str, str | None]) -> str:
    """'LP_NUM_THREADS=4, LP_NATIVE_VECTOR_WIDTH=unset'."""
    return ", ".join(f"{name}={'unset' if value is None else value}" for name, value in environment.items())


def _read(path: Path) -> str | None:
    try:
        return path.read_text().strip()
    except OSError:
        return None


def _one_line(error: BaseException) -> str:
    stderr = getattr(error, "stderr", None)
    return " ".join(f"{error} {stderr or ''}".split())


def run_columns(machine: Mapping[str, Any], device: Mapping[str, Any]) -> dict[str, Any]:
    """The results columns of a run's `machine` block: machine_before_* and machine_after_*,
    the CPU's keys and, on a GPU device, the clocks of the SMI record that is the run's
    device (the core's `device` block): the one with its deviceUUID (NVIDIA's is the GPU
    UUID), else its PCI bus (machine_*_gpu_matched_by says which). Never by name: two
    cards of one model are named alike. Where no record matches, machine_*_gpu_unavailable
    says so and no GPU's clocks are taken."""
    columns = {}
    for when in ("before", "after"):
        state = dict(machine[when])
        gpus = state.pop("gpus", None) or []
        columns.update({f"{MACHINE}_{when}_{key}": value for key, value in state.items()})
        if device.get("type") == "cpu" or not gpus:
            continue
        gpu, matched_by = matching_gpu(gpus, device)
        if gpu is None:
            columns[f"{MACHINE}_{when}_gpu_unavailable"] = (
                f"no {state.get('gpu_tool')} record is the device (uuid {device.get('uuid')}, "
                f"pci bus {device.get('pci_bus')}): {len(gpus)} GPUs listed, none with its UUID or PCI bus")
            continue
        columns.update({f"{MACHINE}_{when}_gpu_name": gpu["name"], f"{MACHINE}_{when}_gpu_index": gpu["index"],
                        f"{MACHINE}_{when}_gpu_matched_by": matched_by,
                        **{f"{MACHINE}_{when}_gpu_{key}": gpu[key] for key in GPU_KEYS}})
    return columns


def matching_gpu(gpus: list[Mapping[str, Any]], device: Mapping[str, Any]) -> tuple[Mapping[str, Any] | None, str]:
    """The SMI record of the device and what matched ("uuid" or "pci_bus"), or (None, "")."""
    uuid, bus = normalized_uuid(device.get("uuid")), normalized_bus(device.get("pci_bus"))
    for key, wanted, normalize in (("uuid", uuid, normalized_uuid), ("pci_bus", bus, normalized_bus)):
        if wanted is not None:
            for gpu in gpus:
                if normalize(gpu.get(key)) == wanted:
                    return gpu, key
    return None, ""


def normalized_uuid(text: Any) -> str | None:
    """32 lowercase hex digits from 'GPU-xxxxxxxx-...' (nvidia-smi) or 'xxxxxxxx-...' (wbvh info)."""
    if not isinstance(text, str):
        return None
    digits = text.removeprefix("GPU-").replace("-", "").lower()
    return digits if re.fullmatch(r"[0-9a-f]{32}", digits) else None


def normalized_bus(text: Any) -> tuple[int, int, int, int] | None:
    """(domain, bus, device, function) from '00000000:01:00.0' (nvidia-smi), '0000:03:00.0'
    (rocm-smi, wbvh info)."""
    match = re.fullmatch(r"\s*([0-9a-fA-F]+):([0-9a-fA-F]+):([0-9a-fA-F]+)\.([0-9a-fA-F])\s*", text or "") \
        if isinstance(text, str) else None
    return tuple(int(part, 16) for part in match.groups()) if match else None  # type: ignore[return-value]

"""What a sweep checks before its first run, against the core binary and the devices it
will run on: everything the harness can know before a run, so that a config that cannot
run is refused whole (a ConfigError naming the key) and no run starts.

- The core's parameter table (`wbvh --json params`) is the harness's checked copy
  (harness/core_parameters.json): the config was checked against the copy when it loaded
  (the parameters' choices and limits, and every method against the table's constraints),
  so that check holds for this binary only where the two are one table.
- The config's `device:` and every name in `devices:` select a device that is there: on
  this machine (`wbvh --json info`) or, with Dask, on a checked worker. A name that more
  than one different device contains is refused too: its runs would land on whichever
  the core or the scheduler takes first.
- A config's `device_type:` is a device of that type being there (and each device it
  selects being one): a sweep for a discrete GPU never runs on lavapipe because the GPU's
  driver did not load. The refusal names the devices found and, here, the Vulkan drivers
  that gave none (harness.vulkan_drivers).
"""

from __future__ import annotations

import json
import os
import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import yaml

from harness.config import ConfigError
from harness.config.schema import LoadedConfig
from harness.config.source import Problem, located, read_source
from harness.core_parameters import TABLE_FILE
from harness.machine_state import normalized_uuid

CORE_TIMEOUT_S = 120
SELECTION_VARIABLES = ("WBVH_DEVICE", "WBVH_DEVICE_TYPE")  # the core's defaults of --device, --device-type


class CoreUnusable(Exception):
    """The core binary cannot describe itself, or is another build than the harness's table."""


# A config's device_type -> the type `wbvh info` names.
DEVICE_TYPES = {"discrete": "discrete_gpu", "integrated": "integrated_gpu", "cpu": "cpu"}


@dataclass(frozen=True)
class Device:
    """A device the runs may be placed on: its index (as `--device` takes it), name, type
    (as `wbvh info` names it) and deviceUUID (None where its source does not say)."""

    index: int
    name: str
    type: str | None = None
    uuid: str | None = None

    def text(self) -> str:
        return self.name + (f" ({self.type}, uuid {self.uuid})" if self.type and self.uuid else "")


def core_json(wbvh: Path, *arguments: str, environment: dict[str, str] | None = None) -> dict:
    """A `wbvh --json` command's document; CoreUnusable naming the command where it fails."""
    command = [str(wbvh), "--json", *arguments]
    try:
        result = subprocess.run(command, capture_output=True, text=True, timeout=CORE_TIMEOUT_S, env=environment)
    except (OSError, subprocess.TimeoutExpired) as error:
        raise CoreUnusable(f"{' '.join(command)}: {error}") from None
    if result.returncode != 0:
        last = (result.stderr.strip().splitlines() or [""])[-1]
        raise CoreUnusable(f"{' '.join(command)}: exit {result.returncode}: {last}")
    try:
        return json.loads(result.stdout)
    except ValueError as error:
        raise CoreUnusable(f"{' '.join(command)}: not JSON ({error})") from None


def local_devices(wbvh: Path) -> list[Device]:
    """Every device this machine's wbvh sees, whatever WBVH_DEVICE and WBVH_DEVICE_TYPE
    select (a selection that matches none fails each run, naming the devices, as this
    check cannot know which of them the variables meant)."""
    listing = {name: value for name, value in os.environ.items() if name not in SELECTION_VARIABLES}
    return [Device(int(device["index"]), str(device["name"]), device.get("type"), device.get("uuid"))
            for device in core_json(wbvh, "info", environment=listing)["devices"]]


def check_core_table(wbvh: Path) -> None:
    """Raises CoreUnusable where the binary's parameter table is not the checked copy."""
    difference = table_difference(wbvh)
    if difference is not None:
        raise CoreUnusable(f"{wbvh}: its parameter table (wbvh --json params) is not the harness's {TABLE_FILE} "
                           f"({difference}), against which the config was checked: build the core of this checkout "
                           "(make build), or give its binary with --wbvh")


def table_difference(wbvh: Path) -> str | None:
    """Where the binary's parameter table differs from the checked copy: the first
    parameter or constraint that does, None where none does."""
    core = core_json(wbvh, "params")
    copy = json.loads(TABLE_FILE.read_text())
    for section in ("parameters", "constraints"):
        ours = {entry["name"]: entry for entry in copy.get(section, [])}
        theirs = {entry.get("name"): entry for entry in core.get(section, [])}
        for name in sorted(set(ours) | set(theirs), key=str):
            if ours.get(name) != theirs.get(name):
                where = "only in the copy" if name not in theirs else "only in the binary's" if name not in ours \
                    else "differs"
                return f"{section[:-1]} {name!r} {where}"
    return None


def device_problems(loaded: LoadedConfig, devices: list[Device], where: str,
                    drivers: Callable[[], str] | None = None) -> list[Problem]:
    """The config's device selectors that select no device, or several different ones,
    of the devices there are (where: whose they are, for the message), and a device_type
    that no device there, or a device selected, is not of. drivers(), where given, says
    which Vulkan drivers gave no device; it is asked only where a device is missing."""
    config = loaded.config
    names = list(dict.fromkeys(device.name for device in devices))
    present = f"{where}: {'; '.join(dict.fromkeys(device.text() for device in devices)) or 'none'}"
    wanted = DEVICE_TYPES.get(config.device_type) if config.device_type else None
    problems = []
    selectors = [(("device",), config.device)] if config.device is not None else []
    if isinstance(config.devices, list):
        selectors += [(("devices", index), name) for index, name in enumerate(config.devices)]
    elif config.devices == "all" and not devices:
        problems.append(Problem(("devices",), f"no device to run on ({present})"))
    if wanted and not any(device.type == wanted for device in devices):
        problems.append(Problem(("device_type",), f"no {config.device_type} device ({present})"))
    for key, selector in selectors:
        if isinstance(selector, int):
            selected = [device for device in devices if device.index == selector]
            if not selected:
                indices = ", ".join(str(device.index) for device in devices) or "none"
                problems.append(Problem(key, f"no device has index {selector} (indices {indices}; {present})"))
        elif (uuid := normalized_uuid(selector)) is not None:
            selected = [device for device in devices if normalized_uuid(device.uuid) == uuid]
            if not selected:
                problems.append(Problem(key, f"no device has the UUID {selector} ({present})"))
        else:
            matching = [name for name in names if selector in name]
            selected = [device for device in devices if selector in device.name]
            if not matching:
                problems.append(Problem(key, f"no device name contains {selector!r} ({present})"))
            elif len(matching) > 1:
                problems.append(Problem(key, f"{selector!r} is in the names of {len(matching)} different devices "
                                             f"({', '.join(matching)}): give a part of the name that only one has"))
                continue
        for device in selected[:1]:
            if wanted and device.type != wanted:
                problems.append(Problem(key, f"{selector!r} selects {device.name}, a {device.type} device, where "
                                             f"device_type asks for {config.device_type}"))
    if problems and drivers is not None:
        report = drivers()
        problems = [Problem(problem.path, f"{problem.message}; {report}", problem.line) for problem in problems]
    return problems


def refuse(loaded: LoadedConfig, problems: list[Problem]) -> ConfigError:
    """The problems as the config's loading reports them: FILE:LINE: key: message."""
    try:
        source, _ = read_source(yaml.compose(loaded.path.read_text(encoding="utf-8"), Loader=yaml.SafeLoader))
    except (OSError, ValueError, yaml.YAMLError):  # the file changed since it loaded: no lines to give
        source, _ = read_source(yaml.compose("{}", Loader=yaml.SafeLoader))
    return ConfigError(located(loaded.path, problems, source))

"""A config's devices (`devices:`): the study once per device, each run pinned to its
device by name."""

from __future__ import annotations

import json
import subprocess
from dataclasses import replace
from pathlib import Path
from typing import Callable

from rich.markup import escape

from harness.config.runs import Run, expand
from harness.config.schema import LoadedConfig

def expand_on_devices(loaded: LoadedConfig, device_names: Callable[[], list[str]]) -> list[Run]:
    """The config's runs; with `devices:`, the whole study once per device, each run pinned
    to its device by name (its run key, and the device_selector column, tell them apart)."""
    devices = study_devices(loaded, device_names)
    if devices is None:
        return expand(loaded)
    return [run for name in devices for run in expand(pinned_to(loaded, name))]


def study_devices(loaded: LoadedConfig, device_names: Callable[[], list[str]]) -> list[str] | None:
    """The devices a config runs on, each by its name or a substring of it: those it lists,
    or with `devices: all` every device there is (device_names); None without devices:."""
    devices = loaded.config.devices
    return device_names() if devices == "all" else devices


def local_device_names(wbvh: Path) -> list[str]:
    """The names of the devices this machine's wbvh sees."""
    result = subprocess.run([str(wbvh), "--json", "info"], capture_output=True, text=True, timeout=120, check=True)
    return [device["name"] for device in json.loads(result.stdout)["devices"]]


def pinned_to(loaded: LoadedConfig, device: str | None) -> LoadedConfig:
    """The config pinned to one device of its devices (None: as it is, without devices:)."""
    if device is None:
        return loaded
    return replace(loaded, config=loaded.config.model_copy(update={"device": device, "devices": None}))


def on_device(device: str | None) -> str:
    """" on DEVICE" for messages, "" without devices:."""
    return "" if device is None else f" on {escape(device)}"

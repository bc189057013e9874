"""Which Vulkan drivers (ICDs) the loader would try, and which of them give no device:
what a refusal names when the device a config needs is not there (a container whose NVIDIA
ICD did not load would otherwise run on lavapipe).

Each ICD manifest is tried alone: `wbvh --json info` with VK_DRIVER_FILES set to that one
manifest (so the loader loads nothing else) lists the devices the driver gives. That tells
a missing library, a driver that loads but finds no GPU, and a broken manifest apart,
whatever the loader version; the loader's own VK_LOADER_DEBUG lines differ between loader
versions and mix every driver's messages. It runs only where a sweep is refused.

The manifests are those the loader reads (the Vulkan-Loader's LoaderDriverInterface,
"Driver Discovery on Linux", https://vulkan.lunarg.com/doc/view/latest/mac/LoaderDriverInterface.html): VK_DRIVER_FILES, else its older name VK_ICD_FILENAMES (colon-separated files or
folders), replacing the search; else VK_ADD_DRIVER_FILES and the folders vulkan/icd.d under
XDG_CONFIG_DIRS (/etc/xdg), /etc, XDG_DATA_HOME (~/.local/share) and XDG_DATA_DIRS
(/usr/local/share:/usr/share).
"""

from __future__ import annotations

import json
import os
import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

from harness.preflight import SELECTION_VARIABLES

TRY_TIMEOUT_S = 60
# What a process that tries one driver must not inherit: other driver lists and our own device choice.
NOT_INHERITED = ("VK_DRIVER_FILES", "VK_ICD_FILENAMES", "VK_ADD_DRIVER_FILES", *SELECTION_VARIABLES)


@dataclass(frozen=True)
class DriverTry:
    """One ICD manifest tried alone: the devices it gave (names), or why it gave none."""

    manifest: Path
    devices: tuple[str, ...]
    failure: str | None

    def text(self) -> str:
        return f"{self.manifest} ({self.failure})" if self.failure else \
            f"{self.manifest} ({', '.join(self.devices)})"


def manifests(environment: Mapping[str, str]) -> list[Path]:
    """The ICD manifests the loader reads, in its order, each once."""
    replacing = environment.get("VK_DRIVER_FILES") or environment.get("VK_ICD_FILENAMES")
    if replacing:
        return _expanded(replacing.split(os.pathsep))
    home = environment.get("HOME", str(Path.home()))
    config_dirs = (environment.get("XDG_CONFIG_DIRS") or "/etc/xdg").split(os.pathsep)
    data_home = environment.get("XDG_DATA_HOME") or f"{home}/.local/share"
    data_dirs = (environment.get("XDG_DATA_DIRS") or "/usr/local/share:/usr/share").split(os.pathsep)
    folders = [*config_dirs, "/etc", data_home, *data_dirs]
    added = (environment.get("VK_ADD_DRIVER_FILES") or "").split(os.pathsep)
    return _expanded([*added, *(f"{folder}/vulkan/icd.d" for folder in folders if folder)])


def _expanded(entries: list[str]) -> list[Path]:
    found: list[Path] = []
    for entry in filter(None, entries):
        path = Path(entry)
        found += sorted(path.glob("*.json")) if path.is_dir() else [path] if path.suffix == ".json" else []
    return list(dict.fromkeys(found))


def try_driver(wbvh: Path, manifest: Path, environment: Mapping[str, str]) -> DriverTry:
    """The devices the driver of one manifest gives, with it alone loaded."""
    try:
        library = json.loads(manifest.read_text())["ICD"]["library_path"]
    except (OSError, ValueError, KeyError, TypeError) as error:
        return DriverTry(manifest, (), f"not a readable ICD manifest: {error}")
    if "/" in library and not (manifest.parent / library).exists():  # relative paths are the manifest's
        return DriverTry(manifest, (), f"its library {library} does not exist")
    alone = {name: value for name, value in environment.items() if name not in NOT_INHERITED}
    try:
        result = subprocess.run([str(wbvh), "--json", "info"], capture_output=True, text=True, timeout=TRY_TIMEOUT_S,
                                env={**alone, "VK_DRIVER_FILES": str(manifest)})
    except (OSError, subprocess.TimeoutExpired) as error:
        return DriverTry(manifest, (), f"wbvh info failed: {error}")
    if result.returncode != 0:
        last = (result.stderr.strip().splitlines() or [f"exit {result.returncode}"])[-1]
        return DriverTry(manifest, (), f"library {library} gave no device: {last.removeprefix('wbvh: error: ')}")
    devices = tuple(str(device["name"]) for device in json.loads(result.stdout)["devices"])
    return DriverTry(manifest, devices, None if devices else f"library {library} gave no device")


def driver_report(wbvh: Path, environment: Mapping[str, str] | None = None) -> str:
    """'Vulkan drivers that gave no device: A (why); B (why). Drivers that did: C (NAME).'"""
    environment = os.environ if environment is None else environment
    tries = [try_driver(wbvh, manifest, environment) for manifest in manifests(environment)]
    if not tries:
        return "no Vulkan driver manifest found (VK_DRIVER_FILES, VK_ICD_FILENAMES or the icd.d folders)"
    failed = "; ".join(t.text() for t in tries if t.failure) or "none"
    worked = "; ".join(t.text() for t in tries if not t.failure) or "none"
    return f"Vulkan drivers (ICDs) that gave no device: {failed}. Drivers that gave devices: {worked}"

"""A study once per device: `devices:` expands the config's runs per device, each pinned to
it by name."""

from __future__ import annotations

from dataclasses import replace

from rich.markup import escape

from harness.config.runs import Run, expand
from harness.config.schema import LoadedConfig


def expand_on_devices(loaded: LoadedConfig, device_names: list[str]) -> list[Run]:
    """The config's runs; with `devices:`, the whole study once per device, each run pinned
    to its device by name (its run key, and the device_selector column, tell them apart)."""
    devices = study_devices(loaded, device_names)
    if devices is None:
        return expand(loaded)
    return [run for name in devices for run in expand(pinned_to(loaded, name))]


def study_devices(loaded: LoadedConfig, device_names: list[str]) -> list[str] | None:
    """The devices a config runs on, each by its name or a substring of it: those it lists,
    or with `devices: all` every device there is (device_names); None without devices:."""
    devices = loaded.config.devices
    return device_names if devices == "all" else devices


def pinned_to(loaded: LoadedConfig, device: str | None) -> LoadedConfig:
    """The config pinned to one device of its devices (None: as it is, without devices:)."""
    if device is None:
        return loaded
    return replace(loaded, config=loaded.config.model_copy(update={"device": device, "devices": None}))


def on_device(device: str | None) -> str:
    return "" if device is None else f" on {escape(device)}"

"""A sweep: the runs of a config that are not done yet, run one by one through an
executor, every outcome stored as it arrives."""

from __future__ import annotations

import contextlib
import dataclasses
from pathlib import Path
from typing import ContextManager

import pandas as pd
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from harness.batch import Batch, SweepOptions, SweepSummary
from harness.config.runs import Run, expand
from harness.config.schema import METHOD_PARAMETERS, LoadedConfig, Stage
from harness.core_output import DEVICE_NAME
from harness.devices import expand_on_devices, local_device_names, on_device, pinned_to, study_devices
from harness.hashing import sha256_file
from harness.pictures import render_pictures, study_reference_of
from harness.results_query import RUN_IDENTITY, results_file
from harness.runner import Executor, LocalExecutor, find_wbvh
from harness.store import Provenance, ResultStore
from harness.study import (MixedDevices, StagePlan, choose_on_device, plan_stage, stage_count, stage_parameter,
                           study_record, write_study)

__all__ = ["SweepOptions", "SweepSummary", "print_plan", "run_sweep"]


def print_runs(runs: list[Run], console: Console) -> None:
    table = Table(title=f"{len(runs)} runs")
    # No run keys: they cover the prepared scenes' content, which a dry run does not make.
    for column in ("#", "scene", "method", *METHOD_PARAMETERS):
        table.add_column(column, overflow="fold")
    for index, run in enumerate(runs, 1):
        values = run.parameters.model_dump()
        table.add_row(str(index), run.scene.label, run.method, *(f"{values[name]:g}" if isinstance(values[name], float)
                                                                  else str(values[name]) for name in METHOD_PARAMETERS))
    console.print(table)
    console.print(f"{len(runs)} runs")


def print_plan(loaded: LoadedConfig, console: Console) -> None:
    """--dry-run: the runs of a product; of a study, the first stage's runs and each
    stage's count (a later stage's values are known after the stages it uses), on each
    device of devices:."""
    config = loaded.config
    if not config.stages:
        print_runs(expand(loaded), console)
        return
    first = config.stages[0]
    print_runs(plan_stage(loaded, first, {}).runs, console)
    devices = config.devices
    per_device = "" if devices is None else (" on each device" if devices == "all" else
                                             f" on each of {len(devices)} devices ({', '.join(devices)})")
    total = 0
    for stage in config.stages:
        count = stage_count(config, stage)
        total += count
        after = f" (values after stage {', '.join(stage.using)})" if stage.using else ""
        console.print(f"stage {stage.name}: {count} runs{per_device}{after}")
    console.print(f"study: at most {total} runs{per_device} (a run that an earlier stage made already runs once)")


def run_sweep(loaded: LoadedConfig, options: SweepOptions, console: Console) -> SweepSummary:
    """The config's runs not done yet: one product (sweep:), or the stages of a study in
    order (stages:); then Figure 4's pictures where the config asks for them."""
    config = loaded.config
    wbvh = find_wbvh(options.wbvh)
    provenance = Provenance.collect(sha256_file(wbvh), loaded.sha256)
    summary = SweepSummary()
    with _open_executor(options, wbvh, console) as executor, ResultStore(options.results_dir / config.name) as store:
        batch = Batch(store, executor, wbvh, provenance, options, config.unstable_threshold, console, summary)
        try:
            device_names = getattr(executor, "device_names", lambda: local_device_names(wbvh))
            if config.stages:
                _run_study(loaded, batch, study_devices(loaded, device_names))
            else:
                batch.run(config.name, expand_on_devices(loaded, device_names))
            if config.pictures is not None and not summary.stopped:
                render_pictures(loaded, batch, study_reference_of(store))
        finally:
            store.consolidate()  # also after a sweep that was killed before it could
    console.print(", ".join(f"{count} {status}" for status, count in sorted(summary.counts.items()) if count))
    if summary.not_done:
        console.print(f"{len(summary.not_done)} of {len(summary.run_keys)} runs failed or timed out (now or before); "
                      "--rerun-failed runs them again")
    return summary


def _open_executor(options: SweepOptions, wbvh: Path, console: Console) -> ContextManager[Executor]:
    if options.executor == "dask":
        from harness.dask_executor import DaskExecutor  # distributed loads slowly: only when asked for
        return DaskExecutor(wbvh, options.scheduler, console, worker_cache=options.cache_dir / "by-sha256")
    return contextlib.nullcontext(LocalExecutor(wbvh))


def _run_study(loaded: LoadedConfig, batch: Batch, devices: list[str] | None) -> None:
    """Each stage once the stages it uses have chosen; study.json after each (a study
    killed between stages goes on from the stored runs). With devices, the study once per
    device, each choosing from its own device's runs only; a stage's runs of every device
    run together, and the next stage starts once they all finished (a device whose runs
    failed waits for them in later stages, the others go on)."""
    config = loaded.config
    on = {device: pinned_to(loaded, device) for device in ([None] if devices is None else devices)}
    chosen: dict[str | None, dict[str, dict]] = {device: {} for device in on}  # device -> stage -> method -> value
    plans: dict[str | None, list] = {device: [] for device in on}
    device_names: dict[str | None, str | None] = dict.fromkeys(on)  # the core's name of each one's device
    try:
        for stage in config.stages:
            stage_plans = {device: plan_stage(on[device], stage, chosen[device]) for device in on}
            for device, plan in stage_plans.items():
                plans[device].append(plan)
                for reason in plan.waiting.values():
                    batch.console.print(f"[yellow]stage {stage.name}{on_device(device)}[/]: {escape(reason)}")
            keyed = iter(batch.run(f"{config.name}, stage {stage.name} ({stage_parameter(stage)})",
                                   [run for plan in stage_plans.values() for run in plan.runs]))
            for device, plan in stage_plans.items():  # batch.run keeps the order: each device's runs, keyed
                stage_plans[device] = plans[device][-1] = dataclasses.replace(
                    plan, runs=[next(keyed) for _ in plan.runs])
            if batch.summary.stopped:
                break
            _choose(batch, stage, stage_plans, chosen, device_names)
    finally:
        attempted = batch.store.attempted(batch.provenance.binary_sha256)
        records = {device: study_record(config, plans[device], chosen[device], attempted) for device in on}
        write_study(batch.store.directory, records[None] if devices is None else {"devices": [
            {"device": device, "device_name": device_names[device], **records[device]} for device in devices]})


def _choose(batch: Batch, stage: Stage, plans: dict[str | None, StagePlan], chosen: dict[str | None, dict],
            device_names: dict[str | None, str | None]) -> None:
    """Each device's choices of a stage (into chosen: device -> stage -> method -> value),
    each from its own runs' stored rows; device_names learns the core's name of each
    device from its first done runs."""
    rows = _stored_rows(batch, [run for plan in plans.values() for run in plan.runs])
    for device, plan in plans.items():
        try:
            name, chosen[device][stage.name] = choose_on_device(plan, rows)
        except MixedDevices as error:
            batch.console.print(f"[red]stage {stage.name}{on_device(device)}[/]: {escape(str(error))}")
            chosen[device][stage.name] = {}
            continue
        if device_names[device] is None and name is not None:
            device_names[device] = name
            twin = next((other for other, known in device_names.items() if other != device and known == name), None)
            if twin is not None:
                batch.console.print(f"[yellow]devices {escape(repr(twin))} and {escape(repr(device))}[/] are one "
                                    f"device ({escape(name)}): each chooses from its own runs, but the report pools "
                                    "their rows as that device's; list it once", highlight=False)
        batch.console.print(f"stage {stage.name}{on_device(device)}: best {plan.parameter} " + ", ".join(
            f"{method} {value}" for method, value in chosen[device][stage.name].items() if method in plan.varied))


def _stored_rows(batch: Batch, runs: list[Run]) -> pd.DataFrame:
    """The stored rows of the given runs measured by this wbvh, each labelled with its
    device as `source` (as load_results does, but not pooling runs of one configuration on
    two devices of one name: each device of a study chooses from its own runs)."""
    path = results_file(batch.store.directory)
    if not path.is_file():  # nothing done yet
        return pd.DataFrame(columns=["run_key", "binary_sha256", DEVICE_NAME, *RUN_IDENTITY])
    frame = pd.read_parquet(path)
    keys = {run.run_key for run in runs}
    mine = frame[frame["run_key"].isin(keys) & (frame["binary_sha256"] == batch.provenance.binary_sha256)]
    return mine.assign(source=mine[DEVICE_NAME])

"""The stages of a study, in order: each runs once the stages it uses have chosen, and
chooses per method (and per device) from its stored runs; study.json is true at every
moment."""

from __future__ import annotations

import dataclasses

import pandas as pd
from rich.console import Console
from rich.markup import escape

from harness.config.runs import Run
from harness.config.schema import LoadedConfig, Stage
from harness.core_output import DEVICE_NAME
from harness.results_query import (RUN_IDENTITY, read_study_file, results_file, study_records,
                                   with_identity_columns)
from harness.runner import Outcome
from harness.store import ResultStore
from harness.study import (STUDY_FILE, MixedDevices, StagePlan, choose_on_device, plan_stage, resolve_ties,
                           stage_parameter, study_record, study_reference, write_study)
from harness.sweep.batch import Batch
from harness.sweep.devices import on_device, pinned_to


def run_study(loaded: LoadedConfig, batch: Batch, devices: list[str] | None) -> None:
    """Each stage once the stages it uses have chosen. study.json is true at every moment:
    written (atomically) before a stage runs, with its runs keyed, after each of its runs
    is stored, and after its choices (a study killed at any point goes on from the stored
    runs). With devices, the study once per device, each choosing from its own device's
    runs only; a stage's runs of every device run together, and the next stage starts once
    they all finished (a device whose runs failed waits for them in later stages, the
    others go on)."""
    config = loaded.config
    on = {device: pinned_to(loaded, device) for device in ([None] if devices is None else devices)}
    chosen: dict[str | None, dict[str, dict]] = {device: {} for device in on}  # device -> stage -> method -> value
    ties: dict[str | None, dict[str, dict]] = {device: {} for device in on}  # device -> stage -> method -> tie
    plans: dict[str | None, list] = {device: [] for device in on}
    device_names: dict[str | None, str | None] = dict.fromkeys(on)  # the core's name of each one's device
    attempted = batch.store.attempted(batch.provenance.binary_sha256)  # run_key -> status, as the store holds them

    def write() -> None:
        records = {device: study_record(config, plans[device], chosen[device], attempted, ties[device]) for device in on}
        write_study(batch.store.directory, records[None] if devices is None else {"devices": [
            {"device": device, "device_name": device_names[device], **records[device]} for device in devices]})

    def stored(outcome: Outcome) -> None:
        attempted[outcome.run.run_key] = str(outcome.status)
        write()

    try:
        for stage in config.stages:
            stage_plans = {device: plan_stage(on[device], stage, chosen[device]) for device in on}
            runs, scenes = batch.prepare([run for plan in stage_plans.values() for run in plan.runs])
            keyed = iter(runs)
            for device, plan in stage_plans.items():  # prepare keeps the order: each device's runs, keyed
                stage_plans[device] = dataclasses.replace(plan, runs=[next(keyed) for _ in plan.runs])
                plans[device].append(stage_plans[device])
                for reason in plan.waiting.values():
                    batch.console.print(f"[yellow]stage {stage.name}{on_device(device)}[/]: {escape(reason)}")
            write()
            batch.run(f"{config.name}, stage {stage.name} ({stage_parameter(stage)})", runs, scenes, stored)
            if batch.summary.stopped:
                break
            _choose(batch, stage, stage_plans, chosen, device_names, ties)
            write()
    finally:
        attempted = batch.store.attempted(batch.provenance.binary_sha256)
        write()


def _choose(batch: Batch, stage: Stage, plans: dict[str | None, StagePlan], chosen: dict[str | None, dict],
            device_names: dict[str | None, str | None], ties: dict[str | None, dict]) -> None:
    """Each device's choices of a stage (into chosen: device -> stage -> method -> value),
    each from its own runs' stored rows, ties resolved by study.TIE_RULE (into ties:
    device -> stage -> method -> tie); device_names learns the core's name of each device
    from its first done runs."""
    rows = _stored_rows(batch, [run for plan in plans.values() for run in plan.runs])
    for device, plan in plans.items():
        try:
            name, chosen[device][stage.name] = choose_on_device(plan, rows)
        except MixedDevices as error:
            batch.console.print(f"[red]stage {stage.name}{on_device(device)}[/]: {escape(str(error))}")
            chosen[device][stage.name] = {}
            continue
        ties[device][stage.name] = resolve_ties(plan, rows, chosen[device][stage.name])
        for method, tie in ties[device][stage.name].items():
            batch.console.print(f"[yellow]stage {stage.name}{on_device(device)}[/]: {escape(method)}: {plan.parameter} "
                                f"{tie['values'][0]} and {tie['values'][1]} tie (ratio {tie['ratio']:.3f}, 95% "
                                f"interval {tie['interval'][0]:.3f}-{tie['interval'][1]:.3f}): chose "
                                f"{tie['resolved']}, the first listed", highlight=False)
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
    return with_identity_columns(mine).assign(source=mine[DEVICE_NAME])


def chosen_reference(store: ResultStore, console: Console) -> dict[str, dict] | None:
    """The study's best values (with devices: the first device's, as the pictures are
    rendered here); None without a study, or with a broken study.json (said on console)."""
    record = store.directory / STUDY_FILE
    if not record.is_file():
        return None
    try:
        return study_reference(study_records(read_study_file(record))[0])
    except ValueError as error:
        console.print(f"[yellow]warning[/]: {escape(str(error))}; pictures at the methods' own values", highlight=False)
        return None

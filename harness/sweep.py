"""A sweep: the runs of a config that are not done yet, run one by one through an
executor, every outcome stored as it arrives."""

from __future__ import annotations

import contextlib
import dataclasses
import json
import subprocess
from collections import Counter
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable, ContextManager, Iterator, Literal

import pandas as pd
from rich.console import Console
from rich.markup import escape
from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn,
                           TimeRemainingColumn)
from rich.table import Table

from harness.atomic_files import atomic_write
from harness.config.runs import Run, expand, keyed
from harness.config.schema import METHOD_PARAMETERS, Config, LoadedConfig, Stage
from harness.core_output import DEVICE_NAME
from harness.hashing import sha256_file
from harness.preflight import DEVICE_TYPES, check_core_table, device_problems, local_devices, refuse
from harness.rounds import InterleavingExecutor, RoundPolicy
from harness.results_query import (PICTURES_FILE, RUN_IDENTITY, read_pictures_file, read_study_file, resolve,
                                   results_file, study_records, with_identity_columns)
from harness.runner import Executor, LocalExecutor, Outcome, Status, Task, core_command, find_wbvh
from harness.scenes import DEFAULT_CACHE_DIR
from harness.scenes.scene_cache import PreparedScene, prepare
from harness.stats import DEFAULT_MAX_STEAL_SHARE
from harness.store import Provenance, ResultStore, flatten_run
from harness.study import (STUDY_FILE, MixedDevices, StagePlan, choose_on_device, is_cpu_backend, method_values,
                           plan_stage, resolve_ties, runs_core_traversal, stage_count, stage_parameter, study_record,
                           study_reference, write_study)
from harness.vulkan_drivers import driver_report

FAILURES = (Status.FAILED, Status.TIMEOUT)


@dataclass(frozen=True)
class SweepOptions:
    wbvh: Path | None = None
    results_dir: Path = Path("results")
    cache_dir: Path = DEFAULT_CACHE_DIR
    fail_fast: bool = False
    rerun_failed: bool = False
    executor: Literal["local", "dask"] = "local"
    scheduler: str | None = None  # dask: tcp://HOST:PORT; None starts a LocalCluster here


@dataclass
class SweepSummary:
    counts: Counter = field(default_factory=Counter)  # status (and "skipped") -> runs
    stopped: bool = False  # by --fail-fast: later stages do not run
    run_keys: set[str] = field(default_factory=set)  # every run of the config
    not_done: set[str] = field(default_factory=set)  # run keys that failed or timed out with this binary, now or before

    @property
    def ok(self) -> bool:
        return not self.not_done


def describe(run: Run) -> str:
    p = run.parameters
    if is_cpu_backend(p.model_dump()):
        return f"{run.scene.label} / {run.method}: Embree on the host CPU"
    if not runs_core_traversal(p.model_dump()):
        return f"{run.scene.label} / {run.method}: the driver's ray queries, {p.kernel}, wg {p.workgroup}"
    return (f"{run.scene.label} / {run.method}: arity {p.arity}, {p.language}, {p.nodes} nodes, {p.kernel}, "
            f"wg {p.workgroup}, ct {p.ct:g}, ci {p.ci:g}")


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
    check_core_table(wbvh)
    provenance = Provenance.collect(sha256_file(wbvh), loaded.sha256)
    summary = SweepSummary()
    with _open_executor(options, wbvh, console, config) as executor:
        # The devices the runs may use, known before the first run: the checked workers', else this machine's.
        devices = getattr(executor, "devices", None)
        if devices is not None:
            device_list, where = devices(), "the checked Dask workers' devices"
        else:
            selects = config.device is not None or config.devices is not None or config.device_type is not None
            device_list, where = (local_devices(wbvh) if selects else []), "the devices here (wbvh info)"
        drivers = None if devices is not None else lambda: driver_report(wbvh)  # a worker's drivers are its own
        problems = device_problems(loaded, device_list, where, drivers)
        if problems:
            raise refuse(loaded, problems)
        names = list(dict.fromkeys(device.name for device in device_list
                                   if config.device_type is None or device.type == DEVICE_TYPES[config.device_type]))
        with ResultStore(options.results_dir / config.name) as store:
            batch = _Batch(store, executor, wbvh, provenance, options, config.unstable_threshold, console, summary,
                           config.max_steal_share)
            try:
                if config.stages:
                    _run_study(loaded, batch, study_devices(loaded, names))
                else:
                    batch.run(config.name, *batch.prepare(expand_on_devices(loaded, names)))
                if config.pictures is not None and not summary.stopped:
                    render_pictures(loaded, batch, _study_reference(store, console))
            finally:
                store.consolidate()  # also after a sweep that was killed before it could
    console.print(", ".join(f"{count} {status}" for status, count in sorted(summary.counts.items()) if count))
    if summary.not_done:
        console.print(f"{len(summary.not_done)} of {len(summary.run_keys)} runs failed or timed out (now or before); "
                      "--rerun-failed runs them again")
    return summary


def _open_executor(options: SweepOptions, wbvh: Path, console: Console, config: Config) -> ContextManager[Executor]:
    """Dask runs each run alone (its repetitions back to back, docs/several_machines.md);
    here, interleaved rounds by `wbvh serve` unless the config says interleave: false."""
    if options.executor == "dask":
        from harness.dask_executor import DaskExecutor  # distributed loads slowly: only when asked for
        return DaskExecutor(wbvh, options.scheduler, console, worker_cache=options.cache_dir / "by-sha256")
    if config.interleave:
        return InterleavingExecutor(wbvh, RoundPolicy.of(config))
    return contextlib.nullcontext(LocalExecutor(wbvh))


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


@dataclass(frozen=True)
class _Batch:
    """Runs lists of runs into one store, skipping those done before."""

    store: ResultStore
    executor: Executor
    wbvh: Path
    provenance: Provenance
    options: SweepOptions
    unstable_threshold: float
    console: Console
    summary: SweepSummary
    max_steal_share: float = DEFAULT_MAX_STEAL_SHARE

    def prepare(self, runs: list[Run]) -> tuple[list[Run], dict[tuple[str, str], PreparedScene]]:
        """The runs keyed by their prepared scenes (in the same order), and those scenes."""
        # A run's key covers its scene's content: every scene is prepared (or found in the
        # cache) before the store can tell which runs are done.
        scenes = _prepare_scenes(runs, self.options.cache_dir, self.console)
        return [keyed(run, *scenes[_scene_key(run)][1:]) for run in runs], \
            {key: scene for key, (scene, *_) in scenes.items()}

    def run(self, label: str, runs: list[Run], scenes: dict[tuple[str, str], PreparedScene],
            on_outcome: Callable[[Outcome], None] | None = None) -> None:
        """Runs those of the keyed runs not done before; on_outcome hears of each outcome
        once the store holds it."""
        attempted = self.store.attempted(self.provenance.binary_sha256, self.console)
        pending = [run for run in runs
                   if attempted.get(run.run_key) is None
                   or (self.options.rerun_failed and attempted[run.run_key] != Status.DONE)]
        self.summary.counts["skipped"] += len(runs) - len(pending)
        done = sum(attempted.get(run.run_key) == Status.DONE for run in runs)
        failed = sum(attempted.get(run.run_key) not in (None, Status.DONE) for run in runs)
        retry = "run again" if self.options.rerun_failed else "kept; --rerun-failed runs them again"
        self.console.print(f"{label}: {len(runs)} runs; with this wbvh ({self.provenance.binary_sha256[:12]}) {done} "
                           f"done before, {failed} failed before ({retry}); {len(pending)} to run")
        try:
            if pending:
                _run_all(pending, scenes, self.executor, self.store, self.provenance, self.options,
                         (self.unstable_threshold, self.max_steal_share), self.console, self.summary, on_outcome)
        finally:
            self.store.consolidate()  # also after a sweep that was killed before it could
        final = self.store.attempted(self.provenance.binary_sha256)
        self.summary.run_keys.update(run.run_key for run in runs)
        self.summary.not_done.update(run.run_key for run in runs if final.get(run.run_key) in FAILURES)


def _run_study(loaded: LoadedConfig, batch: _Batch, devices: list[str] | None) -> None:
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
                    batch.console.print(f"[yellow]stage {stage.name}{_on(device)}[/]: {escape(reason)}")
            write()
            batch.run(f"{config.name}, stage {stage.name} ({stage_parameter(stage)})", runs, scenes, stored)
            if batch.summary.stopped:
                break
            _choose(batch, stage, stage_plans, chosen, device_names, ties)
            write()
    finally:
        attempted = batch.store.attempted(batch.provenance.binary_sha256)
        write()


def _choose(batch: _Batch, stage: Stage, plans: dict[str | None, StagePlan], chosen: dict[str | None, dict],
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
            batch.console.print(f"[red]stage {stage.name}{_on(device)}[/]: {escape(str(error))}")
            chosen[device][stage.name] = {}
            continue
        ties[device][stage.name] = resolve_ties(plan, rows, chosen[device][stage.name])
        for method, tie in ties[device][stage.name].items():
            batch.console.print(f"[yellow]stage {stage.name}{_on(device)}[/]: {escape(method)}: {plan.parameter} "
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
        batch.console.print(f"stage {stage.name}{_on(device)}: best {plan.parameter} " + ", ".join(
            f"{method} {value}" for method, value in chosen[device][stage.name].items() if method in plan.varied))


def pinned_to(loaded: LoadedConfig, device: str | None) -> LoadedConfig:
    """The config pinned to one device of its devices (None: as it is, without devices:)."""
    if device is None:
        return loaded
    return replace(loaded, config=loaded.config.model_copy(update={"device": device, "devices": None}))


def _on(device: str | None) -> str:
    return "" if device is None else f" on {escape(device)}"


def _stored_rows(batch: _Batch, runs: list[Run]) -> pd.DataFrame:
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


def _study_reference(store: ResultStore, console: Console) -> dict[str, dict] | None:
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


def render_pictures(loaded: LoadedConfig, batch: _Batch, reference: dict[str, dict] | None) -> None:
    """Figure 4: per scene one untimed `wbvh run` of the first view at the pictures' spp
    and resolution (the config's bounces), at the method's study reference where there is
    one; PICTURES_FILE lists them. A scene pictured before is not rendered again."""
    config = loaded.config
    settings = config.pictures
    method = settings.method or next((name for name in config.methods
                                      if method_values(config, name)["arity"] == 4
                                      and not is_cpu_backend(method_values(config, name))), None)
    if method is None or method not in config.methods:
        batch.console.print(f"[red]pictures[/]: no method {settings.method or '(4-ary)'} to render with")
        return
    folder = batch.store.directory / "pictures"
    index_path = batch.store.directory / PICTURES_FILE
    try:
        index = read_pictures_file(index_path) if index_path.is_file() else {}
    except ValueError as error:  # rebuilt: every scene rendered again
        batch.console.print(f"[yellow]warning[/]: {escape(str(error))}: rendering every picture again",
                            highlight=False)
        index = {}
    values = {**method_values(config, method), **((reference or {}).get(method) or {})}
    runs = [run for run in expand(loaded) if run.method == method]
    for run in {run.scene.label: run for run in runs}.values():
        scene = run.scene.label
        resolution = settings.resolution or config.resolution
        entry = {"method": method, "spp": settings.spp, "resolution": f"{resolution[0]}x{resolution[1]}",
                 "parameters": values}
        if index.get(scene, {}).get("entry") == entry and resolve(index[scene].get("image")) is not None:
            continue
        prepared, *_ = _prepare_scenes([run], batch.options.cache_dir, batch.console)[_scene_key(run)]
        first_view = folder / f"{scene}.views.json"
        first_view.parent.mkdir(parents=True, exist_ok=True)
        views = json.loads(prepared.views.read_text())
        first_view.write_text(json.dumps({**views, "views": views["views"][:1]}))
        task = Task(run, PreparedScene(scene, prepared.ply, first_view), folder / scene)
        parameters = {**run.core_parameters(), **values, "spp": settings.spp, "resolution": entry["resolution"],
                      "repeat": 1, "counters": False}
        command = core_command(batch.wbvh, task, "run", parameters, json_output=True) + ["--image-dir",
                                                                                          str(task.image_dir)]
        with batch.console.status(f"rendering {scene} for Figure 4 ({settings.spp} spp, {method})"):
            try:
                done = subprocess.run(command, capture_output=True, text=True, timeout=run.timeout_s)
            except subprocess.TimeoutExpired:
                batch.console.print(f"[red]pictures[/]: {scene}: no image within {run.timeout_s:g} s")
                continue
        if done.returncode != 0:
            batch.console.print(f"[red]pictures[/]: {scene}: exit {done.returncode}: "
                                f"{escape(done.stderr.strip().splitlines()[-1] if done.stderr.strip() else '')}")
            continue
        index[scene] = {"entry": entry, "image": json.loads(done.stdout)["trace"]["images"][0]}
        atomic_write(index_path, (json.dumps(index, indent=1, sort_keys=True) + "\n").encode())


def _scene_key(run: Run) -> tuple[str, str]:
    return run.scene.label, repr(run.views)


def _prepare_scenes(runs: list[Run], cache_dir: Path,
                    console: Console) -> dict[tuple[str, str], tuple[PreparedScene, str, str]]:
    """Each scene (with its views) made once, before the first run, with the sha256 of its
    PLY and views file."""
    prepared: dict[tuple[str, str], tuple[PreparedScene, str, str]] = {}
    for run in runs:
        key = _scene_key(run)
        if key not in prepared:
            with console.status(f"preparing scene {run.scene.label}"):
                scene = prepare(run.scene, run.views, cache_dir)
                prepared[key] = (scene, sha256_file(scene.ply), sha256_file(scene.views))
    return prepared


def _run_all(runs: list[Run], scenes: dict[tuple[str, str], PreparedScene], executor: Executor, store: ResultStore,
             provenance: Provenance, options: SweepOptions, limits: tuple[float, float], console: Console,
             summary: SweepSummary, on_outcome: Callable[[Outcome], None] | None) -> None:
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
               TextColumn("ETA"), TimeRemainingColumn())
    with Progress(*columns, console=console) as progress:
        bar = progress.add_task("", total=len(runs))

        def tasks() -> Iterator[Task]:
            # The executor takes the next task when it starts it: show it as the current run.
            for run in runs:
                progress.update(bar, description=describe(run))
                yield Task(run, scenes[_scene_key(run)], store.directory / "images" / run.run_key)

        worker_bars: dict[str, int] = {}  # runs done per Dask worker
        ran_on = getattr(executor, "ran_on", None)  # a Dask executor's: run_key -> where it ran
        for outcome in executor.run(tasks()):
            placed = None if ran_on is None else ran_on.get(outcome.run.run_key)
            # The host is the machine that ran the run: a worker's, unknown where no worker finished it.
            ran = provenance if ran_on is None else replace(provenance, host=placed.host if placed else None)
            rows = None
            if outcome.status == Status.DONE:
                try:
                    rows = flatten_run(outcome, ran, *limits)  # (unstable_threshold, max_steal_share)
                except (KeyError, TypeError, ValueError) as error:
                    outcome = outcome.failed_instead(f"unreadable wbvh JSON: {type(error).__name__}: {error}")
            store.record(outcome, ran, rows)
            if on_outcome is not None:
                on_outcome(outcome)
            summary.counts[str(outcome.status)] += 1
            progress.advance(bar)
            if placed is not None:
                if placed.worker not in worker_bars:
                    worker_bars[placed.worker] = progress.add_task(f"  worker {escape(placed.worker)}", total=None)
                progress.advance(worker_bars[placed.worker])
            if outcome.status != Status.DONE:
                style = "yellow" if outcome.status == Status.UNSUPPORTED else "red"
                progress.console.print(f"[{style}]{outcome.status}[/]: {escape(describe(outcome.run))}: "
                                       f"{escape(outcome.reason)}", highlight=False)
            if options.fail_fast and outcome.status in FAILURES:
                progress.console.print("stopping: --fail-fast")
                summary.stopped = True
                break

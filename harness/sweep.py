"""A sweep: the runs of a config that are not done yet, run one by one through an
executor, every outcome stored as it arrives."""

from __future__ import annotations

import contextlib
import json
import subprocess
from collections import Counter
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable, ContextManager, Iterator, Literal

from rich.console import Console
from rich.markup import escape
from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn,
                           TimeRemainingColumn)
from rich.table import Table

from harness.config.runs import Run, expand
from harness.config.schema import METHOD_PARAMETERS, LoadedConfig
from harness.hashing import sha256_file
from harness.runner import Executor, LocalExecutor, Status, Task, find_wbvh
from harness.scenes import DEFAULT_CACHE_DIR
from harness.scenes.scene_cache import PreparedScene, prepare
from harness.store import Provenance, ResultStore, flatten_run

FAILURES = (Status.FAILED, Status.TIMEOUT)


class ExecutorUnavailable(Exception):
    """The executor cannot run anything (no scheduler, or no worker fit to run)."""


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

    @property
    def ok(self) -> bool:
        return not any(self.counts[status] for status in FAILURES)


def describe(run: Run) -> str:
    p = run.parameters
    return (f"{run.scene.label} / {run.method}: arity {p.arity}, {p.language}, {p.nodes} nodes, {p.kernel}, "
            f"wg {p.workgroup}, ct {p.ct:g}, ci {p.ci:g}")


def print_runs(runs: list[Run], console: Console) -> None:
    table = Table(title=f"{len(runs)} runs")
    for column in ("#", "scene", "method", *METHOD_PARAMETERS, "run_key"):
        table.add_column(column, overflow="fold")
    for index, run in enumerate(runs, 1):
        values = run.parameters.model_dump()
        table.add_row(str(index), run.scene.label, run.method, *(f"{values[name]:g}" if isinstance(values[name], float)
                                                                  else str(values[name]) for name in METHOD_PARAMETERS),
                      run.run_key)
    console.print(table)
    console.print(f"{len(runs)} runs")


def run_sweep(loaded: LoadedConfig, options: SweepOptions, console: Console) -> SweepSummary:
    config = loaded.config
    wbvh = find_wbvh(options.wbvh)
    provenance = Provenance.collect(sha256_file(wbvh), loaded.sha256)
    summary = SweepSummary()
    with _open_executor(options, wbvh, console) as executor, ResultStore(options.results_dir / config.name) as store:
        runs = expand_on_devices(loaded, getattr(executor, "device_names", lambda: local_device_names(wbvh)))
        attempted = store.attempted(provenance.binary_sha256)
        pending = [run for run in runs
                   if attempted.get(run.run_key) is None
                   or (options.rerun_failed and attempted[run.run_key] != Status.DONE)]
        summary.counts["skipped"] = len(runs) - len(pending)
        done = sum(attempted.get(run.run_key) == Status.DONE for run in runs)
        failed = sum(attempted.get(run.run_key) not in (None, Status.DONE) for run in runs)
        retry = "run again" if options.rerun_failed else "kept; --rerun-failed runs them again"
        console.print(f"{config.name}: {len(runs)} runs; with this wbvh ({provenance.binary_sha256[:12]}) {done} done "
                      f"before, {failed} failed before ({retry}); {len(pending)} to run")
        try:
            if pending:
                scenes = _prepare_scenes(pending, options.cache_dir, console)
                _run_all(pending, scenes, executor, store, provenance, options, config.unstable_threshold, console,
                         summary)
        finally:
            store.consolidate()  # also after a sweep that was killed before it could
    console.print(", ".join(f"{count} {status}" for status, count in sorted(summary.counts.items()) if count))
    return summary


def _open_executor(options: SweepOptions, wbvh: Path, console: Console) -> ContextManager[Executor]:
    if options.executor == "dask":
        from harness.dask_executor import DaskExecutor  # distributed loads slowly: only when asked for
        return DaskExecutor(wbvh, options.scheduler, console, worker_cache=options.cache_dir / "by-sha256")
    return contextlib.nullcontext(LocalExecutor(wbvh))


def expand_on_devices(loaded: LoadedConfig, device_names: Callable[[], list[str]]) -> list[Run]:
    """The config's runs; with `devices:`, the whole study once per device, each run pinned
    to its device by name (its run key, and the device_selector column, tell them apart)."""
    devices = loaded.config.devices
    if devices is None:
        return expand(loaded)
    names = device_names() if devices == "all" else devices
    return [run for name in names
            for run in expand(replace(loaded, config=loaded.config.model_copy(update={"device": name,
                                                                                      "devices": None})))]


def local_device_names(wbvh: Path) -> list[str]:
    """The names of the devices this machine's wbvh sees."""
    result = subprocess.run([str(wbvh), "--json", "info"], capture_output=True, text=True, timeout=120, check=True)
    return [device["name"] for device in json.loads(result.stdout)["devices"]]


def _scene_key(run: Run) -> tuple[str, str]:
    return run.scene.label, repr(run.views)


def _prepare_scenes(runs: list[Run], cache_dir: Path, console: Console) -> dict[tuple[str, str], PreparedScene]:
    """Each scene (with its views) made once, before the first run."""
    prepared: dict[tuple[str, str], PreparedScene] = {}
    for run in runs:
        key = _scene_key(run)
        if key not in prepared:
            with console.status(f"preparing scene {run.scene.label}"):
                prepared[key] = prepare(run.scene, run.views, cache_dir)
    return prepared


def _run_all(runs: list[Run], scenes: dict[tuple[str, str], PreparedScene], executor: Executor, store: ResultStore,
             provenance: Provenance, options: SweepOptions, unstable_threshold: float, console: Console,
             summary: SweepSummary) -> None:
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
        for outcome in executor.run(tasks()):
            rows = None
            if outcome.status == Status.DONE:
                try:
                    rows = flatten_run(outcome, provenance, unstable_threshold)
                except (KeyError, TypeError, ValueError) as error:
                    outcome = outcome.failed_instead(f"unreadable wbvh JSON: {type(error).__name__}: {error}")
            store.record(outcome, provenance, rows)
            summary.counts[str(outcome.status)] += 1
            progress.advance(bar)
            worker = getattr(executor, "worker_of", {}).get(outcome.run.run_key)
            if worker is not None:
                if worker not in worker_bars:
                    worker_bars[worker] = progress.add_task(f"  worker {escape(worker)}", total=None)
                progress.advance(worker_bars[worker])
            if outcome.status != Status.DONE:
                style = "yellow" if outcome.status == Status.UNSUPPORTED else "red"
                progress.console.print(f"[{style}]{outcome.status}[/]: {escape(describe(outcome.run))}: "
                                       f"{escape(outcome.reason)}", highlight=False)
            if options.fail_fast and outcome.status in FAILURES:
                progress.console.print("stopping: --fail-fast")
                break

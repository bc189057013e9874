"""A sweep: the runs of a config that are not done yet, run one by one through an
executor, every outcome stored as it arrives."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterator

from rich.console import Console
from rich.markup import escape
from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn,
                           TimeRemainingColumn)
from rich.table import Table

from harness.config.runs import Run, expand, keyed
from harness.config.schema import METHOD_PARAMETERS, LoadedConfig
from harness.hashing import sha256_file
from harness.runner import Executor, LocalExecutor, Status, Task, find_wbvh
from harness.scenes import DEFAULT_CACHE_DIR
from harness.scenes.scene_cache import PreparedScene, prepare
from harness.store import Provenance, ResultStore, flatten_run

FAILURES = (Status.FAILED, Status.TIMEOUT)


@dataclass(frozen=True)
class SweepOptions:
    wbvh: Path | None = None
    results_dir: Path = Path("results")
    cache_dir: Path = DEFAULT_CACHE_DIR
    fail_fast: bool = False
    rerun_failed: bool = False
    make_executor: Callable[[Path], Executor] = LocalExecutor


@dataclass
class SweepSummary:
    counts: Counter = field(default_factory=Counter)  # status (and "skipped") -> runs
    not_done: int = 0  # runs of the config that failed or timed out with this binary, now or before

    @property
    def ok(self) -> bool:
        return not self.not_done


def describe(run: Run) -> str:
    p = run.parameters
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


def run_sweep(loaded: LoadedConfig, options: SweepOptions, console: Console) -> SweepSummary:
    config = loaded.config
    wbvh = find_wbvh(options.wbvh)
    provenance = Provenance.collect(sha256_file(wbvh), loaded.sha256)
    summary = SweepSummary()
    with ResultStore(options.results_dir / config.name) as store:
        # A run's key covers its scene's content: every scene is prepared (or found in the
        # cache) before the store can tell which runs are done.
        runs = expand(loaded)
        scenes = _prepare_scenes(runs, options.cache_dir, console)
        runs = [keyed(run, *scenes[_scene_key(run)][1:]) for run in runs]
        attempted = store.attempted(provenance.binary_sha256, console)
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
                _run_all(pending, {key: scene for key, (scene, *_) in scenes.items()}, wbvh, store, provenance,
                         options, config.unstable_threshold, console, summary)
        finally:
            store.consolidate()  # also after a sweep that was killed before it could
        final = store.attempted(provenance.binary_sha256)
        summary.not_done = sum(final.get(run.run_key) in FAILURES for run in runs)
    console.print(", ".join(f"{count} {status}" for status, count in sorted(summary.counts.items()) if count))
    if summary.not_done:
        console.print(f"{summary.not_done} of {len(runs)} runs failed or timed out (now or before); "
                      "--rerun-failed runs them again")
    return summary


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


def _run_all(runs: list[Run], scenes: dict[tuple[str, str], PreparedScene], wbvh: Path, store: ResultStore,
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

        for outcome in options.make_executor(wbvh).run(tasks()):
            rows = None
            if outcome.status == Status.DONE:
                try:
                    rows = flatten_run(outcome, provenance, unstable_threshold)
                except (KeyError, TypeError, ValueError) as error:
                    outcome = outcome.failed_instead(f"unreadable wbvh JSON: {type(error).__name__}: {error}")
            store.record(outcome, provenance, rows)
            summary.counts[str(outcome.status)] += 1
            progress.advance(bar)
            if outcome.status != Status.DONE:
                style = "yellow" if outcome.status == Status.UNSUPPORTED else "red"
                progress.console.print(f"[{style}]{outcome.status}[/]: {escape(describe(outcome.run))}: "
                                       f"{escape(outcome.reason)}", highlight=False)
            if options.fail_fast and outcome.status in FAILURES:
                progress.console.print("stopping: --fail-fast")
                break

"""The regression check of a sweep's results against a baseline (results/baselines/ci.parquet,
rewritten only deliberately, by `make baseline`):

- exact: the BVH statistics (`build_stats_*`: node counts, children per node, primitives
  per leaf, SAH cost, ...), the traversal counters (`counters_*`: nodes visited, boxes and
  triangles tested, per ray kind) and the rays of each view are deterministic, so any
  change is a real one: integers must be equal, other numbers equal to 1e-6 relative;
  they are never measured again;
- correctness: Embree agreement (`wbvh verify`, column `verify_passed`) where present;
- speed: MRays/s relative to Binary (same scene, ray kind and swept parameters), compared
  with the baseline's by a bootstrap of the repetition samples. A CPU driver swings by
  ±30%, so a drop counts only when large (below 0.6 of the baseline's) and significant
  (p < 0.01); every comparison is logged. A run's MRays/s pools its views per
  repetition (as the report's Table 5): the core times the repetitions of one view back to
  back, so a few milliseconds of interference slow all of them alike, and per-view samples
  would call that significant. Repetitions share their run's conditions all the same, so p
  understates the swings between runs (two sweeps of one binary on lavapipe differ by
  ±30% at p = 0.0005): the 40% floor is what absorbs them.

A drop is measured again before it fails: the method's run and its Binary run were made
seconds or minutes apart in the sweep, so a burst of load on a shared machine that lands
on one of them looks like a drop (forest Wide6/Binary 1.18 → 0.34 at p = 0.0005 while
another job ran). The re-measurement runs the same two `wbvh run` commands as the sweep
(rebuilt from the results' rows, checked against their run keys) interleaved, method then
Binary, for REMEASURE_ROUNDS rounds. Each round's ratio of the two (each the median of its
repetitions) compares runs made seconds apart, under the same load; the re-measured
relative speed is the median of the rounds' ratios, and the drop reproduces, and fails,
when that is below the same floor of the baseline's. Five rounds, so a burst of load that
spoils one or two rounds cannot decide either way, at about ten runs' time (a minute on
lavapipe at CI size) for each drop; a paired test over five rounds could not reach p < 0.01
(the sign test's least p is 1/32), so the floor decides alone, as it is what absorbs the
swings between runs in any case. A drop that cannot be measured again (no core binary,
another binary than the results', no scene or views file) fails as first measured, saying
why.
"""

from __future__ import annotations

import io
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable

import numpy as np
import pandas as pd
from rich.console import Console
from rich.table import Table

from harness.atomic_files import atomic_write
from harness.config.runs import Run, keyed
from harness.config.schema import METHOD_PARAMETERS, Config, MethodParameters
from harness.core_output import BUILD_STATS, COUNTERS_OF_KIND, DEVICE_NAME, SCENE_SHA256, VIEW_RAYS
from harness.hashing import sha256_file
from harness.machine_state import ENVIRONMENT_COLUMNS, RESULT_ENVIRONMENT, environment_text, result_environment
from harness.results_query import (CONFIGURATION, MEASUREMENT, VIEWS_SHA256, configuration_text, load_results,
                                   pooled_mrps, reference_method, resolve, varied_parameters)
from harness.runner import Status, Task, execute, find_wbvh
from harness.scenes.scene_cache import PreparedScene
from harness.stats import BOOTSTRAP_RESAMPLES, BOOTSTRAP_SEED
from harness.store import Provenance, flatten_run

RUN_KEY = ("scene", "method", *CONFIGURATION)
ROW_KEY = (*RUN_KEY, "view", "ray_kind")
METHOD_IDENTITY = ("arity", "language", "nodes", "stack_size")  # what makes a method, not varied against Binary
SPEED_KEY = (*RUN_KEY, "ray_kind")
PAIR_KEY = tuple(column for column in SPEED_KEY if column not in ("method", *METHOD_IDENTITY))
# Each exact figure at the level the core defines it: build statistics per run, counters per
# run and ray kind (totals over the views, repeated on each view's row), rays per view.
EXACT = ((re.compile(rf"{BUILD_STATS}_.+"), RUN_KEY), (re.compile(rf"{COUNTERS_OF_KIND}_.+"), (*RUN_KEY, "ray_kind")),
         (re.compile(VIEW_RAYS), ROW_KEY))
RELATIVE_TOLERANCE = 1e-6
SPEED_FLOOR = 0.6  # a relative speed below 0.6 of the baseline's: a drop of more than 40%
SIGNIFICANCE = 0.01
REMEASURE_ROUNDS = 5  # interleaved rounds of a drop's re-measurement (the module's docstring says why)


class RemeasureError(Exception):
    """Why a drop could not be measured again."""


# (the method's run rows, its reference's run rows, rounds) -> ray kind -> (the method's
# MRays/s of each round, the reference's of each round), measured interleaved.
Remeasure = Callable[[pd.DataFrame, pd.DataFrame, int], dict[str, tuple[np.ndarray, np.ndarray]]]
SPEED_COLUMNS = (*SPEED_KEY, "where", "baseline", "now", "p", "dropped", "remeasured", "rounds", "verdict", "failed")


@dataclass
class Regression:
    """differences: how the results' inputs differ from the baseline's (then, unless
    compared anyway, nothing else is compared and the check fails as not comparable);
    failures: what moved (where, figure, baseline -> now); notes: what was not compared
    and why; speed: every speed comparison (SPEED_COLUMNS: where, baseline and now relative
    speeds, p, whether that is a drop; for a drop measured again the re-measured relative
    speed, each round's ratio and the verdict; failed)."""

    failures: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    speed: pd.DataFrame = field(default_factory=lambda: pd.DataFrame(columns=SPEED_COLUMNS))
    differences: list[str] = field(default_factory=list)  # of the inputs (input_differences), said first
    compared: bool = True  # False: the inputs differ and nothing was compared

    @property
    def passed(self) -> bool:
        return self.compared and not self.failures


def check(results: Path, baseline: Path, remeasure: Remeasure | None = None, anyway: bool = False) -> Regression:
    """Compares a results table (file or results/<sweep> folder) with a baseline file."""
    if not Path(baseline).is_file():
        raise FileNotFoundError(f"no baseline at {baseline}: write one with --write-baseline (make baseline)")
    return compare(load_results([results]), load_results([baseline]), remeasure, anyway)


# What a config sets for all of its runs, and the environment they ran in: results that differ
# in any of these are not a measurement of the baseline's runs.
CONFIG_KEYS = ("sweep", "resolution", "spp", "bounces", *MEASUREMENT)


def input_differences(results: pd.DataFrame, baseline: pd.DataFrame) -> tuple[list[str], list[str]]:
    """(differences, notes): 'WHAT: baseline VALUES, results VALUES' for each config key,
    method parameter, scene mesh and set of views that differ; notes for what the
    baseline does not record. Method parameters are compared where the config files
    differ (config_sha256): of one config file, a value only one side has is a missing
    or new run, which the comparison names."""
    differences, notes = [], []

    def differ(what: str, old: pd.Series, new: pd.Series) -> None:
        before, now = (sorted({_short(value) for value in values}) for values in (old, new))
        if before != now:
            differences.append(f"{what}: baseline {', '.join(before)}, results {', '.join(now)}")

    for key in CONFIG_KEYS:
        differ(key, baseline[key], results[key])
    configs = [sorted(set(frame["config_sha256"].dropna())) if "config_sha256" in frame else [] for frame in
               (baseline, results)]
    if configs[0] != configs[1]:
        for method in sorted(set(baseline["method"]) | set(results["method"])):
            old, new = baseline[baseline["method"] == method], results[results["method"] == method]
            if old.empty or new.empty:
                differences.append(f"method {method}: in the {'results' if old.empty else 'baseline'} only")
                continue
            for parameter in METHOD_PARAMETERS:
                differ(f"method {method} {parameter}", old[parameter], new[parameter])
    for scene in sorted(set(baseline["scene"]) & set(results["scene"])):
        old, new = baseline[baseline["scene"] == scene], results[results["scene"] == scene]
        differ(f"scene {scene} mesh ({SCENE_SHA256})", old[SCENE_SHA256], new[SCENE_SHA256])
        if old[VIEWS_SHA256].isna().all():
            notes.append(f"scene {scene}: the baseline does not record its views ({VIEWS_SHA256}; written before "
                         "they were recorded): views not compared")
        else:
            differ(f"scene {scene} views ({VIEWS_SHA256})", old[VIEWS_SHA256], new[VIEWS_SHA256])
    return differences, notes


def _short(value: object) -> str:
    if _missing(value):
        return "unset"
    text = _show(value)
    return text[:12] if len(text) == 64 else text


def compare(results: pd.DataFrame, baseline: pd.DataFrame, remeasure: Remeasure | None = None,
            anyway: bool = False) -> Regression:
    """The inputs first (input_differences): where they differ, the results do not
    measure the baseline's runs, and nothing else is compared unless anyway. remeasure
    measures each speed drop again (`harness regress` gives CoreRemeasurer); with none,
    the first measurement decides."""
    differences, notes = input_differences(results, baseline)
    regression = Regression(differences=differences, notes=notes, compared=anyway or not differences)
    if not regression.compared:
        return regression
    where = _describer(baseline)
    _missing_rows(results, baseline, where, regression)
    for pattern, key in EXACT:
        _exact_changes(results, baseline, pattern, key, where, regression)
    if "verify_passed" in results:
        failed = results[results["verify_passed"].map(lambda passed: isinstance(passed, (bool, np.bool_))
                                                      and not passed)]
        regression.failures += [f"{where(run)}: Embree agreement (wbvh verify) failed"
                                for _, run in failed.drop_duplicates(list(RUN_KEY)).iterrows()]
    if set(results[DEVICE_NAME]) != set(baseline[DEVICE_NAME]):
        regression.notes.append(f"baseline measured on {', '.join(sorted(set(baseline[DEVICE_NAME])))}, the "
                                f"results on {', '.join(sorted(set(results[DEVICE_NAME])))}: speed compared anyway")
    _speed(results, baseline, where, regression, remeasure)
    return regression


def write_baseline(results: Path, baseline: Path) -> int:
    """Replaces the baseline with the results (each configuration's latest run); its rows."""
    frame = load_results([results]).drop(columns=["source"])
    buffer = io.BytesIO()
    frame.to_parquet(buffer, index=False)
    atomic_write(Path(baseline), buffer.getvalue())
    return len(frame)


def print_regression(regression: Regression, console: Console) -> None:
    """What differs in the inputs first; the speed comparisons as a table, the re-measured
    drops as another, then notes and failures, then the verdict."""
    for difference in regression.differences:
        console.print(f"INPUT CHANGED {difference}", markup=False, highlight=False, style="yellow")
    if not regression.compared:
        for note in regression.notes:
            console.print(f"note: {note}", markup=False, highlight=False)
        console.print(f"not comparable: {len(regression.differences)} input difference(s) from the baseline, so a "
                      "changed figure could not be blamed on the core; regress a sweep of the baseline's config and "
                      "inputs, or --compare-anyway", style="bold red")
        return
    speed = regression.speed
    if not speed.empty:
        table = Table(title="MRays/s relative to Binary: baseline and now")
        for column in ("scene / method (configuration) / ray kind", "baseline", "now", "change", "p", ""):
            table.add_column(column, justify="left" if column.startswith("scene") else "right")
        for row in speed.itertuples():
            mark = "[red]FAIL[/]" if row.failed else "re-measured: passes" if row.dropped else ""
            table.add_row(row.where, f"{row.baseline:.3f}", f"{row.now:.3f}", f"{row.now / row.baseline - 1:+.0%}",
                          f"{row.p:.4f}", mark)
        console.print(table)
    dropped = speed[speed["dropped"].astype(bool)]
    if not dropped.empty:
        table = Table(title=f"Drops measured again: method and Binary interleaved, {REMEASURE_ROUNDS} rounds each "
                            "(MRays/s relative to Binary; re-measured: the median of the rounds' ratios)")
        for column in ("scene / method (configuration) / ray kind", "baseline", "first measurement", "re-measured",
                       "rounds", "verdict"):
            table.add_column(column, justify="left" if column in ("rounds", "verdict") or column.startswith("scene")
                             else "right")
        for row in dropped.itertuples():
            remeasured = "" if math.isnan(row.remeasured) else f"{row.remeasured:.3f}"
            rounds = " ".join(f"{ratio:.3f}" for ratio in row.rounds)
            table.add_row(row.where, f"{row.baseline:.3f}", f"{row.now:.3f}", remeasured, rounds, row.verdict)
        console.print(table)
    for note in regression.notes:
        console.print(f"note: {note}", markup=False, highlight=False)
    for failure in regression.failures:
        console.print(f"FAIL {failure}", markup=False, highlight=False, style="red")
    if regression.differences:
        console.print(f"compared although {len(regression.differences)} input(s) differ from the baseline's "
                      "(--compare-anyway): a change above may be theirs, not the core's", style="yellow")
    if regression.passed:
        console.print("regression check passed")
    else:
        console.print(f"regression check failed: {len(regression.failures)} change(s)", style="bold red")


def drop_test(method: np.ndarray, reference: np.ndarray, method_baseline: np.ndarray,
              reference_baseline: np.ndarray) -> tuple[float, float, float]:
    """(baseline relative speed, current relative speed, p): relative speed is the ratio of
    the median MRays/s of the method and of the reference; p is the share of bootstrap
    resamples (of all four sample sets) whose change of relative speed is no drop."""
    rng = np.random.Generator(np.random.PCG64(BOOTSTRAP_SEED))

    def medians(samples: np.ndarray) -> np.ndarray:
        return np.median(rng.choice(samples, size=(BOOTSTRAP_RESAMPLES, samples.size)), axis=1)

    before = np.median(method_baseline) / np.median(reference_baseline)
    now = np.median(method) / np.median(reference)
    changes = (medians(method) / medians(reference)) / (medians(method_baseline) / medians(reference_baseline))
    p = (np.count_nonzero(changes >= 1.0) + 1) / (BOOTSTRAP_RESAMPLES + 1)
    return float(before), float(now), float(p)


def _describer(baseline: pd.DataFrame) -> Callable[[pd.Series], str]:
    """Names a row by scene and method, the parameters the baseline varies within a
    method, and its view and ray kind where it has them."""
    varied = varied_parameters(baseline)

    def where(row: pd.Series) -> str:
        configuration = configuration_text(row, varied)
        text = f"{row['scene']} / {row['method']}" + (f" ({configuration})" if configuration else "")
        return " / ".join([text, *(str(row[column]) for column in ("view", "ray_kind") if column in row.index)])

    return where


def _missing_rows(results: pd.DataFrame, baseline: pd.DataFrame, where, regression: Regression) -> None:
    """A run of the baseline that the results lack fails (the check would silently cover
    less); a new run is only noted."""
    rows = baseline[list(ROW_KEY)].drop_duplicates().merge(results[list(ROW_KEY)].drop_duplicates(), how="outer",
                                                            indicator=True)
    for side, text in (("left_only", "in the baseline, missing from the results"),
                       ("right_only", "new, not in the baseline (not compared)")):
        for _, run in rows[rows["_merge"] == side].groupby(list(RUN_KEY), dropna=False, sort=False):
            views = ", ".join(f"{view} {kind}" for view, kind in zip(run["view"], run["ray_kind"]))
            message = f"{where(run.iloc[0].drop(['view', 'ray_kind']))}: {text} ({views})"
            (regression.failures if side == "left_only" else regression.notes).append(message)


def _exact_changes(results: pd.DataFrame, baseline: pd.DataFrame, pattern: re.Pattern, key: tuple[str, ...],
                   where, regression: Regression) -> None:
    columns = [column for column in baseline.columns if pattern.fullmatch(column)]
    regression.failures += [f"{column}: in the baseline, not in the results" for column in columns
                            if column not in results]
    regression.notes += [f"{column}: new in the results, not compared" for column in results.columns
                         if pattern.fullmatch(column) and column not in baseline]
    columns = [column for column in columns if column in results]
    if not columns:
        return
    pairs = baseline.drop_duplicates(list(key))[[*key, *columns]].merge(
        results.drop_duplicates(list(key))[[*key, *columns]], on=list(key), suffixes=("@baseline", "@now"))
    for _, row in pairs.iterrows():
        for column in columns:
            old, new = row[f"{column}@baseline"], row[f"{column}@now"]
            if not _same(old, new):
                regression.failures.append(f"{where(row)}: {column} {_show(old)} → {_show(new)}{_change(old, new)}")


def _same(old: object, new: object) -> bool:
    """Integers (and lists of them) exactly, other numbers to RELATIVE_TOLERANCE, missing
    values equal to missing ones."""
    if isinstance(old, (list, tuple, np.ndarray)) or isinstance(new, (list, tuple, np.ndarray)):
        return (isinstance(old, Iterable) and isinstance(new, Iterable) and len(old) == len(new)
                and all(_same(a, b) for a, b in zip(old, new)))
    if _missing(old) or _missing(new):
        return _missing(old) and _missing(new)
    if isinstance(old, (int, float, np.number)) and isinstance(new, (int, float, np.number)):
        if float(old).is_integer() and float(new).is_integer():
            return float(old) == float(new)
        return math.isclose(float(old), float(new), rel_tol=RELATIVE_TOLERANCE, abs_tol=0.0)
    return old == new


def _missing(value: object) -> bool:
    return value is None or (isinstance(value, (float, np.floating)) and math.isnan(value))


def _show(value: object) -> str:
    if isinstance(value, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_show(item) for item in value) + "]"
    if isinstance(value, (float, np.floating)) and not _missing(value):
        return str(int(value)) if float(value).is_integer() else f"{value:.8g}"
    return str(value)


def _change(old: object, new: object) -> str:
    numbers = all(isinstance(value, (int, float, np.number)) and not _missing(value) for value in (old, new))
    return f" ({float(new) / float(old) - 1:+.4%})" if numbers and old else ""


def _relative_pairs(frame: pd.DataFrame, reference: str) -> pd.DataFrame:
    """Per run and ray kind of each non-reference method: its MRays/s samples pooled over
    the views, and the reference method's of the same scene, ray kind and swept parameters."""
    runs = [{**dict(zip(SPEED_KEY, key)), "mrps": pooled_mrps(rows)}
            for key, rows in frame.groupby(list(SPEED_KEY), sort=False, dropna=False)]
    runs = pd.DataFrame(runs, columns=[*SPEED_KEY, "mrps"])
    reference_runs = runs.loc[runs["method"] == reference, [*PAIR_KEY, "mrps"]]
    return runs[runs["method"] != reference].merge(reference_runs.rename(columns={"mrps": "reference_mrps"}),
                                                    on=list(PAIR_KEY))


def _speed(results: pd.DataFrame, baseline: pd.DataFrame, where, regression: Regression,
           remeasure: Remeasure | None) -> None:
    reference = reference_method(baseline)
    if reference is None:
        regression.notes.append("no binary method in the baseline: relative speed not compared")
        return
    pairs = _relative_pairs(baseline, reference).merge(_relative_pairs(results, reference), on=list(SPEED_KEY),
                                                       suffixes=("_baseline", ""))
    compared = []
    for _, row in pairs.iterrows():
        samples = [row[column] for column in ("mrps", "reference_mrps", "mrps_baseline", "reference_mrps_baseline")]
        if any(sample.size == 0 for sample in samples):
            regression.notes.append(f"{where(row)}: no timed repetition, speed not compared")
            continue
        before, now, p = drop_test(*samples)
        dropped = now < SPEED_FLOOR * before and p < SIGNIFICANCE
        compared.append({**{column: row[column] for column in SPEED_KEY}, "where": where(row), "baseline": before,
                         "now": now, "p": p, "dropped": dropped, "remeasured": math.nan, "rounds": [],
                         "verdict": "drop, not measured again" if dropped else "", "failed": dropped})
    speed = pd.DataFrame(compared, columns=list(SPEED_COLUMNS)).sort_values("where", ignore_index=True)
    speed = speed.astype({"dropped": bool, "failed": bool})
    if remeasure is not None:
        _remeasure_drops(results, reference, speed, remeasure)
    for row in speed[speed["failed"]].itertuples():
        first = (f"{row.where}: MRays/s relative to {reference} {row.baseline:.3f} → {row.now:.3f} "
                 f"({row.now / row.baseline - 1:+.0%}, p = {row.p:.4f})")
        regression.failures.append(first if remeasure is None else f"{first}; {row.verdict}")
    regression.speed = speed


def reproduced_drop(baseline: float, method_rounds: np.ndarray,
                    reference_rounds: np.ndarray) -> tuple[float, np.ndarray, bool]:
    """(re-measured relative speed, each round's ratio, reproduced): the median over the
    rounds of the method's MRays/s over its reference's of the same round; the drop
    reproduces when that is below SPEED_FLOOR of the baseline's relative speed."""
    ratios = np.asarray(method_rounds, dtype=float) / np.asarray(reference_rounds, dtype=float)
    remeasured = float(np.median(ratios))
    return remeasured, ratios, remeasured < SPEED_FLOOR * baseline


def _remeasure_drops(results: pd.DataFrame, reference: str, speed: pd.DataFrame, remeasure: Remeasure) -> None:
    """Measures each run with a drop again beside its reference run (once for all its ray
    kinds) and sets the drop's verdict: failed only where it reproduces."""
    drops = speed[speed["dropped"]]
    for run, comparisons in drops.groupby(list(RUN_KEY), sort=False, dropna=False):
        values = dict(zip(RUN_KEY, run))
        shared = {column: values[column] for column in PAIR_KEY if column in values}
        try:
            rounds = remeasure(_rows_where(results, values), _rows_where(results, {**shared, "method": reference}),
                               REMEASURE_ROUNDS)
        except RemeasureError as error:
            speed.loc[comparisons.index, "verdict"] = f"not measured again ({error})"
            continue
        for index, comparison in comparisons.iterrows():
            if comparison["ray_kind"] not in rounds:
                speed.at[index, "verdict"] = "not measured again (the re-measurement has no such rays)"
                continue
            remeasured, ratios, reproduced = reproduced_drop(comparison["baseline"], *rounds[comparison["ray_kind"]])
            speed.at[index, "remeasured"] = remeasured
            speed.at[index, "rounds"] = list(ratios)
            speed.at[index, "failed"] = reproduced
            speed.at[index, "verdict"] = (
                f"reproduced: {remeasured:.3f} ({remeasured / comparison['baseline'] - 1:+.0%}) over "
                f"{len(ratios)} interleaved rounds" if reproduced else
                f"not reproduced ({remeasured:.3f} over {len(ratios)} interleaved rounds): passes")


def _rows_where(frame: pd.DataFrame, values: dict[str, Any]) -> pd.DataFrame:
    selected = pd.Series(True, index=frame.index)
    for column, value in values.items():
        selected &= frame[column] == value
    return frame[selected]


@dataclass(frozen=True)
class _StoredScene:
    """A scene as its results name it: by label (a run's key and columns use only that;
    the core reads the prepared PLY, the task's)."""

    label: str


class CoreRemeasurer:
    """Measures two runs again with the core, interleaved: each the `wbvh run` the sweep
    made (runner.execute of the run rebuilt from its rows, on its prepared scene and views
    from the scene cache), by the binary that measured the results."""

    def __init__(self, wbvh: Path | None, console: Console):
        """wbvh: the core binary; None: found as the sweep finds it ($WBVH, build/wbvh,
        PATH) when a drop needs it. A given path that is not an executable is an error now."""
        self.wbvh = None if wbvh is None else find_wbvh(wbvh)
        self.console = console

    def __call__(self, method_rows: pd.DataFrame, reference_rows: pd.DataFrame,
                 rounds: int) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        try:
            wbvh = self.wbvh or find_wbvh(None)
        except FileNotFoundError as error:
            raise RemeasureError(str(error)) from None
        binary = sha256_file(wbvh)
        tasks = [self._task(rows, binary) for rows in (method_rows, reference_rows)]
        provenance = Provenance(binary, None, None, "", "")
        measured: dict[str, tuple[list[float], list[float]]] = {}
        for round_index in range(rounds):
            for side, task in enumerate(tasks):
                with self.console.status(f"measuring again: {task.scene.name} / {task.run.method}, round "
                                         f"{round_index + 1} of {rounds}"):
                    outcome = execute(wbvh, task)
                if outcome.status != Status.DONE:
                    raise RemeasureError(f"{task.run.method}: {outcome.reason}")
                rows = pd.DataFrame(flatten_run(outcome, provenance, Config.model_fields["unstable_threshold"].default))
                for ray_kind, of_kind in rows.groupby("ray_kind", sort=False):
                    samples = pooled_mrps(of_kind)
                    if samples.size == 0:
                        raise RemeasureError(f"{task.run.method}: no timed repetition of its {ray_kind} rays")
                    measured.setdefault(ray_kind, ([], []))[side].append(float(np.median(samples)))
        return {kind: (np.array(method), np.array(reference)) for kind, (method, reference) in measured.items()}

    @staticmethod
    def _task(rows: pd.DataFrame, binary: str) -> Task:
        """The run of the rows as the sweep ran it, on its prepared scene and the views
        file of the scene cache that gives the rows' run key."""
        if rows.empty:
            raise RemeasureError("the reference run is not in the results")
        row = rows.iloc[0]
        if row["binary_sha256"] != binary:
            raise RemeasureError(f"{row['method']} was measured by wbvh {row['binary_sha256'][:12]}, this wbvh is "
                                 f"{binary[:12]}")
        ply = resolve(row["scene_path"])
        if ply is None:
            raise RemeasureError(f"the scene file {row['scene_path']} is gone")
        recorded = {name: None if _missing(row[column]) else str(row[column])
                    for name, column in zip(RESULT_ENVIRONMENT, ENVIRONMENT_COLUMNS)}
        if recorded != result_environment():
            raise RemeasureError(f"{row['method']} was measured with {environment_text(recorded)}, this process has "
                                 f"{environment_text(result_environment())}")
        run = _run_of(row)
        ply_sha256 = sha256_file(ply)
        for views in sorted(ply.parent.glob(f"{ply.stem}-views-*.views.json")):
            candidate = keyed(run, ply_sha256, sha256_file(views))
            if candidate.run_key == row["run_key"]:
                return Task(candidate, PreparedScene(row["scene"], ply, views))
        raise RemeasureError(f"no views file beside {ply} gives {row['method']}'s run key {row['run_key']}")


def _run_of(row: pd.Series) -> Run:
    """The run that made a results row: its method's parameters and render settings (the
    rows hold what the core ran; the run's key checks them). The fence timeout is not
    recorded: the configs' default."""
    def plain(value: Any) -> Any:
        return value.item() if isinstance(value, np.generic) else value

    width, height = (int(size) for size in row["resolution"].split("x"))
    selector = row["device_selector"]
    device = None if _missing(selector) else int(selector) if str(selector).isdigit() else str(selector)
    # Runs without a device BVH (Embree's) record no build repetitions; older results no
    # requested sample length: those ran at the run's defaults.
    recorded = {field: int(row[column]) for field, column in (("min_sample_ms", "trace_min_sample_ms_requested"),
                                                              ("build_repeat", "build_repetitions"))
                if column in row.index and not _missing(row[column])}
    return Run(sweep=row["sweep"], method=row["method"], scene=_StoredScene(row["scene"]), views=(),
               parameters=MethodParameters(**{name: plain(row[name]) for name in METHOD_PARAMETERS}),
               resolution=(width, height), spp=int(row["spp"]), bounces=int(row["bounces"]),
               repetitions=int(row["repetitions"]), device=device, timeout_s=Config.model_fields["timeout_s"].default,
               verify=False, **recorded)

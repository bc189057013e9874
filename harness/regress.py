"""The regression check of a sweep's results against a baseline (results/baselines/ci.parquet,
rewritten only deliberately, by `make baseline`):

- exact: the BVH statistics (`build_stats_*`: node counts, children per node, primitives
  per leaf, SAH cost, ...), the traversal counters (`counters_*`: nodes visited, boxes and
  triangles tested, per ray kind) and the rays of each view are deterministic, so any
  change is a real one: integers must be equal, other numbers equal to 1e-6 relative;
- correctness: Embree agreement (`wbvh verify`, column `verify_passed`) where present;
- speed: MRays/s relative to Binary (same scene, ray kind and swept parameters), compared
  with the baseline's by a bootstrap of the repetition samples. A CPU driver swings by
  ±30%, so speed fails only on a large drop (below 0.6 of the baseline's) that is also
  significant (p < 0.01); every comparison is logged. A run's MRays/s pools its views per
  repetition (as the report's Table 5): the core times the repetitions of one view back to
  back, so a few milliseconds of interference slow all of them alike, and per-view samples
  would call that significant. Repetitions share their run's conditions all the same, so p
  understates the swings between runs (two sweeps of one binary on lavapipe differ by
  ±30% at p = 0.0005): the 40% floor is what absorbs them.
"""

from __future__ import annotations

import io
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable

import numpy as np
import pandas as pd
from rich.console import Console
from rich.table import Table

from harness.atomic_files import atomic_write
from harness.core_output import BUILD_STATS, COUNTERS_OF_KIND, DEVICE_NAME, VIEW_RAYS
from harness.results_query import (CONFIGURATION, configuration_text, load_results, pooled_mrps, reference_method,
                                   varied_parameters)
from harness.stats import BOOTSTRAP_RESAMPLES, BOOTSTRAP_SEED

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


@dataclass
class Regression:
    """failures: what moved (where, figure, baseline -> now); notes: what was not compared
    and why; speed: every speed comparison (SPEED_KEY, where, baseline and now relative
    speeds, p, failed)."""

    failures: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    speed: pd.DataFrame = field(default_factory=pd.DataFrame)

    @property
    def passed(self) -> bool:
        return not self.failures


def check(results: Path, baseline: Path) -> Regression:
    """Compares a results table (file or results/<sweep> folder) with a baseline file."""
    if not Path(baseline).is_file():
        raise FileNotFoundError(f"no baseline at {baseline}: write one with --write-baseline (make baseline)")
    return compare(load_results([results]), load_results([baseline]))


# What a config sets for all of its runs: results of a config that differs in any of these
# are not a measurement of the baseline's runs.
CONFIG_KEYS = ("sweep", "resolution", "spp", "bounces", "repetitions")


def config_differences(results: pd.DataFrame, baseline: pd.DataFrame) -> list[str]:
    """'KEY: baseline VALUES, results VALUES' for each config key whose values differ."""
    differences = []
    for key in CONFIG_KEYS:
        if key in results and key in baseline:
            old, new = (sorted(map(str, frame[key].dropna().unique())) for frame in (baseline, results))
            if old != new:
                differences.append(f"{key}: baseline {', '.join(old)}, results {', '.join(new)}")
    return differences


def compare(results: pd.DataFrame, baseline: pd.DataFrame) -> Regression:
    """Raises ValueError where the results come from another config than the baseline's."""
    differences = config_differences(results, baseline)
    if differences:
        raise ValueError("the results and the baseline come from different configs (" + "; ".join(differences)
                         + "): regress a sweep of the baseline's config")
    regression = Regression()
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
    _speed(results, baseline, where, regression)
    return regression


def write_baseline(results: Path, baseline: Path) -> int:
    """Replaces the baseline with the results (each configuration's latest run); its rows."""
    frame = load_results([results]).drop(columns=["source"])
    buffer = io.BytesIO()
    frame.to_parquet(buffer, index=False)
    atomic_write(Path(baseline), buffer.getvalue())
    return len(frame)


def print_regression(regression: Regression, console: Console) -> None:
    """The speed comparisons as a table, then notes and failures, then the verdict."""
    if not regression.speed.empty:
        table = Table(title="MRays/s relative to Binary: baseline and now")
        for column in ("scene / method (configuration) / ray kind", "baseline", "now", "change", "p", ""):
            table.add_column(column, justify="left" if column.startswith("scene") else "right")
        for row in regression.speed.itertuples():
            table.add_row(row.where, f"{row.baseline:.3f}", f"{row.now:.3f}", f"{row.now / row.baseline - 1:+.0%}",
                          f"{row.p:.4f}", "[red]FAIL[/]" if row.failed else "")
        console.print(table)
    for note in regression.notes:
        console.print(f"note: {note}", markup=False, highlight=False)
    for failure in regression.failures:
        console.print(f"FAIL {failure}", markup=False, highlight=False, style="red")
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


def _speed(results: pd.DataFrame, baseline: pd.DataFrame, where, regression: Regression) -> None:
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
        failed = now < SPEED_FLOOR * before and p < SIGNIFICANCE
        compared.append({**{column: row[column] for column in SPEED_KEY}, "where": where(row), "baseline": before,
                         "now": now, "p": p, "failed": failed})
        if failed:
            regression.failures.append(f"{where(row)}: MRays/s relative to {reference} {before:.3f} → {now:.3f} "
                                       f"({now / before - 1:+.0%}, p = {p:.4f})")
    regression.speed = pd.DataFrame(compared, columns=[*SPEED_KEY, "where", "baseline", "now", "p", "failed"]
                                    ).sort_values("where", ignore_index=True)

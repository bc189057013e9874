"""The regression check of a sweep's results against a baseline: the inputs first (where
they differ the results do not measure the baseline's runs), then the exact figures, Embree
agreement and speed; and its report."""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np
import pandas as pd
from rich.console import Console
from rich.table import Table

from harness.atomic_files import atomic_write
from harness.config.schema import METHOD_PARAMETERS
from harness.core_output import DEVICE_NAME, SCENE_SHA256
from harness.regress.exact import EXACT, exact_changes, missing, missing_rows, show
from harness.regress.regression import Regression
from harness.regress.rows import RUN_KEY, describer
from harness.regress.speed import REMEASURE_ROUNDS, Remeasure, compare_speed
from harness.results_query import MEASUREMENT, VIEWS_SHA256, load_results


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
    if missing(value):
        return "unset"
    text = show(value)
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
    where = describer(baseline)
    missing_rows(results, baseline, where, regression)
    for pattern, key in EXACT:
        exact_changes(results, baseline, pattern, key, where, regression)
    if "verify_passed" in results:
        failed = results[results["verify_passed"].map(lambda passed: isinstance(passed, (bool, np.bool_))
                                                      and not passed)]
        regression.failures += [f"{where(run)}: Embree agreement (wbvh verify) failed"
                                for _, run in failed.drop_duplicates(list(RUN_KEY)).iterrows()]
    if set(results[DEVICE_NAME]) != set(baseline[DEVICE_NAME]):
        regression.notes.append(f"baseline measured on {', '.join(sorted(set(baseline[DEVICE_NAME])))}, the "
                                f"results on {', '.join(sorted(set(results[DEVICE_NAME])))}: speed compared anyway")
    compare_speed(results, baseline, where, regression, remeasure)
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

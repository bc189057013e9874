"""- exact: the BVH statistics (`build_stats_*`: node counts, children per node, primitives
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

import math
from typing import Callable

import numpy as np
import pandas as pd

from harness.regress.regression import SPEED_COLUMNS, Regression
from harness.regress.rows import PAIR_KEY, RUN_KEY, SPEED_KEY, rows_where
from harness.results_query import pooled_mrps, reference_method
from harness.stats import BOOTSTRAP_RESAMPLES, BOOTSTRAP_SEED

SPEED_FLOOR = 0.6  # a relative speed below 0.6 of the baseline's: a drop of more than 40%
SIGNIFICANCE = 0.01
REMEASURE_ROUNDS = 5  # interleaved rounds of a drop's re-measurement (the module's docstring says why)


class RemeasureError(Exception):
    """Why a drop could not be measured again."""


# (the method's run rows, its reference's run rows, rounds) -> ray kind -> (the method's
# MRays/s of each round, the reference's of each round), measured interleaved.
Remeasure = Callable[[pd.DataFrame, pd.DataFrame, int], dict[str, tuple[np.ndarray, np.ndarray]]]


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


def _relative_pairs(frame: pd.DataFrame, reference: str) -> pd.DataFrame:
    """Per run and ray kind of each non-reference method: its MRays/s samples pooled over
    the views, and the reference method's of the same scene, ray kind and swept parameters."""
    runs = [{**dict(zip(SPEED_KEY, key)), "mrps": pooled_mrps(rows)}
            for key, rows in frame.groupby(list(SPEED_KEY), sort=False, dropna=False)]
    runs = pd.DataFrame(runs, columns=[*SPEED_KEY, "mrps"])
    reference_runs = runs.loc[runs["method"] == reference, [*PAIR_KEY, "mrps"]]
    return runs[runs["method"] != reference].merge(reference_runs.rename(columns={"mrps": "reference_mrps"}),
                                                    on=list(PAIR_KEY))


def compare_speed(results: pd.DataFrame, baseline: pd.DataFrame, where, regression: Regression,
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
            rounds = remeasure(rows_where(results, values), rows_where(results, {**shared, "method": reference}),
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

"""The deterministic figures (BVH statistics, traversal counters, rays per view): any change
is a real one, so integers must be equal and other numbers equal to RELATIVE_TOLERANCE."""

from __future__ import annotations

import math
import re
from typing import Iterable

import numpy as np
import pandas as pd

from harness.core_output import BUILD_STATS, COUNTERS_OF_KIND, VIEW_RAYS
from harness.regress.regression import Regression
from harness.regress.rows import ROW_KEY, RUN_KEY

# Each exact figure at the level the core defines it: build statistics per run, counters per
# run and ray kind (totals over the views, repeated on each view's row), rays per view.
EXACT = ((re.compile(rf"{BUILD_STATS}_.+"), RUN_KEY), (re.compile(rf"{COUNTERS_OF_KIND}_.+"), (*RUN_KEY, "ray_kind")),
         (re.compile(VIEW_RAYS), ROW_KEY))
RELATIVE_TOLERANCE = 1e-6


def missing_rows(results: pd.DataFrame, baseline: pd.DataFrame, where, regression: Regression) -> None:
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


def exact_changes(results: pd.DataFrame, baseline: pd.DataFrame, pattern: re.Pattern, key: tuple[str, ...],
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
                regression.failures.append(f"{where(row)}: {column} {show(old)} → {show(new)}{_change(old, new)}")


def _same(old: object, new: object) -> bool:
    """Integers (and lists of them) exactly, other numbers to RELATIVE_TOLERANCE, missing
    values equal to missing ones."""
    if isinstance(old, (list, tuple, np.ndarray)) or isinstance(new, (list, tuple, np.ndarray)):
        return (isinstance(old, Iterable) and isinstance(new, Iterable) and len(old) == len(new)
                and all(_same(a, b) for a, b in zip(old, new)))
    if missing(old) or missing(new):
        return missing(old) and missing(new)
    if isinstance(old, (int, float, np.number)) and isinstance(new, (int, float, np.number)):
        if float(old).is_integer() and float(new).is_integer():
            return float(old) == float(new)
        return math.isclose(float(old), float(new), rel_tol=RELATIVE_TOLERANCE, abs_tol=0.0)
    return old == new


def missing(value: object) -> bool:
    return value is None or (isinstance(value, (float, np.floating)) and math.isnan(value))


def show(value: object) -> str:
    if isinstance(value, (list, tuple, np.ndarray)):
        return "[" + ", ".join(show(item) for item in value) + "]"
    if isinstance(value, (float, np.floating)) and not missing(value):
        return str(int(value)) if float(value).is_integer() else f"{value:.8g}"
    return str(value)


def _change(old: object, new: object) -> str:
    numbers = all(isinstance(value, (int, float, np.number)) and not missing(value) for value in (old, new))
    return f" ({float(new) / float(old) - 1:+.4%})" if numbers and old else ""

"""How the instability flag reads a results folder measured in interleaved rounds
(docs/measurement.md, "The instability flag"): per run and ray kind, the range of its
run-level samples over their median, the same after dividing each sample by its round's
level (the median over the round set's runs of that round, relative to each run's
median: the drift the round set shares), and the robust coefficient of variation
(1.4826 MAD / median) of those drift-free samples, an estimate that does not grow with
the number of samples. `python tools/stability_study.py RESULTS...` prints their
quartiles and the shares above the flag's thresholds."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from harness.results_query import load_results, rounds_of, sample_mrps  # noqa: E402

RANGE_THRESHOLD = 0.25  # the flag's default unstable_threshold
# A 25% range of 5 normal samples is about 2.3 standard deviations: 11% of the median.
CV_THRESHOLD = RANGE_THRESHOLD / 2.3


def spread(values: np.ndarray) -> float:
    return float((values.max() - values.min()) / np.median(values))


def robust_cv(values: np.ndarray) -> float:
    return float(1.4826 * np.median(np.abs(values - np.median(values))) / np.median(values))


def study(folder: Path) -> pd.DataFrame:
    rows = []
    for kind, of_kind in load_results([folder]).groupby("ray_kind"):
        samples: dict[str, tuple[str, dict[int, float]]] = {}
        for key, run in of_kind.groupby("run_key"):
            rounds = rounds_of(run)
            if rounds is not None:
                samples[key] = (rounds[0], dict(zip(rounds[1], sample_mrps(run))))
        round_sets: dict[str, list[str]] = {}
        for key, (round_set, _) in samples.items():
            round_sets.setdefault(round_set, []).append(key)
        for keys in round_sets.values():
            median = {key: np.median(list(samples[key][1].values())) for key in keys}
            rounds = set().union(*(samples[key][1] for key in keys))
            level = {r: np.exp(np.median([np.log(samples[key][1][r] / median[key]) for key in keys
                                          if r in samples[key][1]])) for r in rounds}
            for key in keys:
                raw = np.array(list(samples[key][1].values()))
                drift_free = np.array([value / level[r] for r, value in samples[key][1].items()])
                rows.append({"ray_kind": kind, "samples": raw.size, "range": spread(raw),
                             "drift_free_range": spread(drift_free), "drift_free_robust_cv": robust_cv(drift_free)})
    return pd.DataFrame(rows)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("results", nargs="+", type=Path, help="results/<sweep> folders")
    for folder in parser.parse_args().results:
        table = study(folder)
        if table.empty:
            print(f"{folder}: no runs measured in interleaved rounds")
            continue
        print(f"{folder}: {len(table)} runs x ray kinds, {table['samples'].min()}-{table['samples'].max()} samples")
        print(table.describe().loc[["25%", "50%", "75%", "max"]].round(3).to_string())
        print(f"range > {RANGE_THRESHOLD:.0%}: {(table['range'] > RANGE_THRESHOLD).mean():.0%}; drift-free range > "
              f"{RANGE_THRESHOLD:.0%}: {(table['drift_free_range'] > RANGE_THRESHOLD).mean():.0%}; drift-free robust CV > "
              f"{CV_THRESHOLD:.0%}: {(table['drift_free_robust_cv'] > CV_THRESHOLD).mean():.0%}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Statistics over the repetitions of one measurement: the median, a bootstrap confidence
interval of the median, and a flag for runs too noisy to compare (given a run's run-level
samples, harness.results_query.run_stability)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

# The range of a run's run-level samples over their median above which it is unstable
# (docs/measurement.md, "The instability flag", says why 25%).
DEFAULT_UNSTABLE_THRESHOLD = 0.25
# The share of the machine's CPU time stolen by the hypervisor over a run's samples above
# which it is unstable (docs/measurement.md, "Interference").
DEFAULT_MAX_STEAL_SHARE = 0.2
# The half-width of the 95% interval of an interleaved run's drift-free median (relative)
# above which it is unstable (docs/measurement.md, "The instability flag", says why 10%).
DEFAULT_UNSTABLE_HALF_WIDTH = 0.10
# How long an interleaved run's timed sample lasts at least, on every device (ms): short
# samples make short rounds, whose drift the paired ratios cancel (docs/measurement.md,
# "Samples long enough to time"). Runs measured alone take the core's default.
DEFAULT_ROUND_SAMPLE_MS = 20
CONFIDENCE = 0.95
BOOTSTRAP_RESAMPLES = 2000
# Fixed, so that the same samples always give the same interval (results are reproducible).
BOOTSTRAP_SEED = 20250405


@dataclass(frozen=True)
class Summary:
    samples: int
    median: float
    ci_low: float
    ci_high: float
    spread: float  # (max - min) / median
    unstable: bool


def summarize(samples: Sequence[float], unstable_threshold: float = DEFAULT_UNSTABLE_THRESHOLD) -> Summary:
    """Median and its percentile-bootstrap 95% interval. The samples are unstable when
    their range exceeds unstable_threshold relative to the median (the range, not the
    interval: a bootstrap interval of the median lies within the range, and with the few
    repetitions a benchmark affords it says little more)."""
    values = np.asarray(samples, dtype=np.float64)
    if values.size == 0:
        nan = float("nan")
        return Summary(0, nan, nan, nan, nan, True)
    median = float(np.median(values))
    if values.size == 1:
        return Summary(1, median, median, median, 0.0, False)
    rng = np.random.Generator(np.random.PCG64(BOOTSTRAP_SEED))
    resampled = np.median(rng.choice(values, size=(BOOTSTRAP_RESAMPLES, values.size)), axis=1)
    tail = (1 - CONFIDENCE) / 2 * 100
    ci_low, ci_high = (float(x) for x in np.percentile(resampled, [tail, 100 - tail]))
    if median == 0:
        spread = 0.0 if values.max() == values.min() else float("inf")
    else:
        spread = float((values.max() - values.min()) / abs(median))
    return Summary(int(values.size), median, ci_low, ci_high, spread, spread > unstable_threshold)


def ratio_interval(samples: Sequence[float], reference: Sequence[float]) -> tuple[float, float]:
    """A percentile-bootstrap 95% interval of median(samples) / median(reference), each
    resampled on its own (the runs were timed apart, so their repetitions are not
    paired); (nan, nan) when either has no samples."""
    values, base = np.asarray(samples, dtype=np.float64), np.asarray(reference, dtype=np.float64)
    if values.size == 0 or base.size == 0:
        return float("nan"), float("nan")
    rng = np.random.Generator(np.random.PCG64(BOOTSTRAP_SEED))
    ratios = (np.median(rng.choice(values, size=(BOOTSTRAP_RESAMPLES, values.size)), axis=1)
              / np.median(rng.choice(base, size=(BOOTSTRAP_RESAMPLES, base.size)), axis=1))
    tail = (1 - CONFIDENCE) / 2 * 100
    low, high = np.percentile(ratios, [tail, 100 - tail])
    return float(low), float(high)


@dataclass(frozen=True)
class Ratio:
    """A ratio of two runs' speeds with its percentile-bootstrap 95% interval; paired: from
    samples of the same rounds (the median of per-round ratios, rounds resampled), else
    the ratio of the medians, each run's samples resampled on their own."""

    value: float
    low: float
    high: float
    paired: bool
    rounds: int  # paired rounds, or the fewer samples of the two

    @property
    def half_width(self) -> float:
        """The interval's half-width relative to the ratio (nan without one)."""
        return (self.high - self.low) / 2 / abs(self.value) if self.value else float("nan")

    def contains(self, value: float) -> bool:
        return bool(self.low <= value <= self.high)


def median_interval(values: Sequence[float], clusters: Sequence[int] | None = None) -> tuple[float, float]:
    """A percentile-bootstrap 95% interval of the median of values. With clusters (the
    serve process each value was measured in: harness.rounds), a two-stage bootstrap:
    the clusters resampled, then the values within each cluster drawn, so that the
    interval also covers how much the processes differ (docs/measurement.md,
    "Per-process offsets"); one cluster, or none: the values resampled."""
    values = np.asarray(values, dtype=np.float64)
    rng = np.random.Generator(np.random.PCG64(BOOTSTRAP_SEED))
    tail = (1 - CONFIDENCE) / 2 * 100
    labels = np.unique(clusters) if clusters is not None else np.empty(0)
    if labels.size < 2:
        resampled = np.median(rng.choice(values, size=(BOOTSTRAP_RESAMPLES, values.size)), axis=1)
    else:
        groups = [values[np.asarray(clusters) == label] for label in labels]
        sizes = np.array([group.size for group in groups])
        padded = np.full((len(groups), sizes.max()), np.nan)
        for row, group in enumerate(groups):
            padded[row, :group.size] = group
        chosen = rng.integers(0, len(groups), size=(BOOTSTRAP_RESAMPLES, len(groups)))
        # Within a chosen cluster, its own number of draws (the rest of its row left out).
        draws = (rng.random((BOOTSTRAP_RESAMPLES, len(groups), sizes.max())) * sizes[chosen][..., None]).astype(np.int64)
        picked = padded[chosen[..., None], draws]
        picked[np.arange(sizes.max()) >= sizes[chosen][..., None]] = np.inf  # sorted last, never counted
        picked = np.sort(picked.reshape(BOOTSTRAP_RESAMPLES, -1), axis=1)
        counts = sizes[chosen].sum(axis=1)  # each resample's values (np.nanmedian is several times slower)
        rows = np.arange(BOOTSTRAP_RESAMPLES)
        resampled = (picked[rows, (counts - 1) // 2] + picked[rows, counts // 2]) / 2
    low, high = np.percentile(resampled, [tail, 100 - tail])
    return float(low), float(high)


def paired_ratio(samples: Sequence[float], reference: Sequence[float], clusters: Sequence[int] | None = None) -> Ratio:
    """The median over rounds of samples[i] / reference[i] (both taken in round i, so
    that interference of that round falls on both), with a percentile-bootstrap 95%
    interval resampling whole rounds (within clusters: the serve process of each round,
    median_interval); rounds where either is not a finite number are left out."""
    values, base = np.asarray(samples, dtype=np.float64), np.asarray(reference, dtype=np.float64)
    if values.shape != base.shape:
        raise ValueError(f"paired samples of different lengths ({values.size} and {base.size})")
    if clusters is not None and len(clusters) != values.size:
        raise ValueError(f"{len(clusters)} clusters for {values.size} paired samples")
    ratios = values / base
    finite = np.isfinite(ratios)
    ratios = ratios[finite]
    nan = float("nan")
    if ratios.size == 0:
        return Ratio(nan, nan, nan, True, 0)
    median = float(np.median(ratios))
    if ratios.size == 1:
        return Ratio(median, median, median, True, 1)
    low, high = median_interval(ratios, None if clusters is None else np.asarray(clusters)[finite])
    return Ratio(median, low, high, True, int(ratios.size))


def unpaired_ratio(samples: Sequence[float], reference: Sequence[float]) -> Ratio:
    """median(samples) / median(reference) with ratio_interval: for runs that were not
    interleaved (results from before rounds, the paper's reference data)."""
    values, base = np.asarray(samples, dtype=np.float64), np.asarray(reference, dtype=np.float64)
    if values.size == 0 or base.size == 0:
        nan = float("nan")
        return Ratio(nan, nan, nan, False, 0)
    low, high = ratio_interval(values, base)
    return Ratio(float(np.median(values) / np.median(base)), low, high, False, int(min(values.size, base.size)))

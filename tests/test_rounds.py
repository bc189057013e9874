"""Interleaved rounds: the order of each round, the ratios a round set feeds, the stopping
rule, paired ratio intervals and the tie rule (harness.rounds, harness.stats,
harness.study.resolve_ties)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from harness.rounds import (_Member, compared_pairs, drift_free_samples, own_half_widths, reached_half_widths,
                            round_order, should_stop)
from harness.stats import median_interval, paired_ratio, unpaired_ratio


def test_round_order_is_a_permutation_decided_by_seed_and_round_alone():
    orders = [round_order(6, r, seed=0) for r in range(8)]
    assert all(sorted(order) == list(range(6)) for order in orders)
    assert orders == [round_order(6, r, seed=0) for r in range(8)]  # the same sweep again: the same order
    assert len({tuple(order) for order in orders}) > 1  # shuffled per round
    assert [round_order(6, r, seed=1) for r in range(8)] != orders


def _task(method: str, backend: str = "gpu") -> SimpleNamespace:
    return SimpleNamespace(run=SimpleNamespace(method=method, parameters=SimpleNamespace(backend=backend)))


def test_a_round_set_feeds_ratios_to_the_reference_and_within_each_method():
    tasks = [_task("Wide4"), _task("Binary"), _task("Wide4"), _task("Binary"), _task("Embree", "embree")]
    pairs = compared_pairs(tasks)
    assert (0, 1) in pairs and (2, 1) in pairs and (3, 1) in pairs and (4, 1) in pairs  # Figure 5: over Binary
    assert (2, 0) in pairs  # Wide4's second value over its first: the stage's choice
    assert all(denominator != numerator for numerator, denominator in pairs)
    assert compared_pairs([_task("Wide4"), _task("Wide8")]) == [(1, 0)]  # no Binary: the first run


def test_paired_ratio_cancels_what_falls_on_both_runs_of_a_round():
    rng = np.random.default_rng(3)
    drift = rng.uniform(0.5, 1.5, 12)  # interference per round, shared by both runs
    reference = 10 * drift
    samples = 11 * drift * rng.normal(1, 0.005, 12)
    paired = paired_ratio(samples, reference)
    unpaired = unpaired_ratio(samples, reference)
    assert paired.paired and not unpaired.paired
    assert paired.value == pytest.approx(1.1, rel=0.01)
    assert paired.low <= 1.1 <= paired.high and paired.half_width < 0.01
    assert unpaired.half_width > 5 * paired.half_width  # resampled apart, the drift widens it
    with pytest.raises(ValueError):
        paired_ratio([1, 2], [1, 2, 3])
    gap = paired_ratio([1.0, np.nan, 2.0], [1.0, 1.0, 1.0])  # a round one could not time is left out
    assert gap.rounds == 2


def test_a_ratio_s_interval_covers_how_much_its_serve_processes_differ():
    rng = np.random.default_rng(4)
    processes = [r % 3 for r in range(36)]
    noise = rng.normal(1, 0.005, 36)
    offset = np.array([0.96, 1.0, 1.04])[processes]  # each process's own offset of the run
    apart = paired_ratio(1.1 * offset * noise, np.ones(36), processes)
    pooled = paired_ratio(1.1 * offset * noise, np.ones(36))
    assert apart.value == pooled.value  # the estimate is the same median
    assert apart.half_width > 2 * pooled.half_width  # the processes resampled: their offsets widen it
    assert apart.low < 1.1 * 0.97 and apart.high > 1.1 * 1.03
    alike = paired_ratio(1.1 * noise, np.ones(36), processes)  # processes that agree: no wider than rounds alone
    assert alike.half_width < 1.5 * paired_ratio(1.1 * noise, np.ones(36)).half_width
    assert median_interval([1.0, 2.0, 3.0], [0, 0, 0]) == median_interval([1.0, 2.0, 3.0])  # one process
    with pytest.raises(ValueError):
        paired_ratio([1, 2], [1, 2], [0])


def test_the_stopping_rule_takes_the_minimum_then_precision_or_budget():
    widths = {0: 0.0, 1: 0.02, 2: 0.05}
    assert not should_stop(2, 3, {0: 0.0}, 0.03, 0.0, 10)  # before the minimum: never
    assert not should_stop(3, 3, widths, 0.03, 1.0, 10)  # one ratio too wide, budget left
    assert should_stop(3, 3, widths, 0.03, 10.0, 10)  # budget spent
    assert should_stop(3, 3, {0: 0.0, 1: 0.02}, 0.03, 0.0, 10)  # converged
    assert not should_stop(3, 3, {0: float("nan")}, 0.03, 0.0, 10)  # no interval yet


def test_drift_free_samples_take_out_what_the_other_runs_of_a_round_share():
    rng = np.random.default_rng(5)
    drift = rng.uniform(0.6, 1.4, 20)  # the machine's speed per round, shared by every run
    own = rng.normal(1, 0.01, (3, 20))  # each run's own scatter: 1%
    samples = [list(speed * drift * own[i]) for i, speed in enumerate((10.0, 20.0, 5.0))]
    rounds = [list(range(20))] * 3
    leveled = drift_free_samples(samples, rounds)
    raw_cv = np.std(samples[0]) / np.mean(samples[0])
    assert raw_cv > 0.15  # the drift dominates the raw samples
    for values, raw in zip(leveled, samples):
        assert np.median(values) == pytest.approx(np.median(raw), rel=0.03)  # the level is relative
        assert np.std(values) / np.mean(values) < 0.03  # about the 1% the run scatters on its own
    # Leave-one-out: a run does not level itself, and a run alone keeps its samples.
    assert list(drift_free_samples([samples[0]], [rounds[0]])[0]) == samples[0]
    # A round only one run took part in keeps that run's sample as it is.
    gappy = drift_free_samples([[1.0, 2.0, 4.0], [1.0, 2.0]], [[0, 1, 2], [0, 1]])
    assert gappy[0][2] == 4.0 and gappy[0][0] == pytest.approx(1.0 / (1.0 / 1.5))


def test_own_half_widths_shrink_with_rounds_and_grow_with_a_runs_own_scatter():
    rng = np.random.default_rng(6)

    def members(rounds: int, scatter: float) -> list:
        drift = rng.uniform(0.6, 1.4, rounds)
        out = []
        for i, own in enumerate((0.01,) * 6 + (scatter,)):  # the median level of six steady runs
            member = _Member(i, None, str(i))
            member.mrps = {"primary": list(10 * drift * rng.normal(1, own, rounds)), "secondary": [np.nan] * rounds}
            member.rounds = list(range(rounds))
            member.processes = [0] * rounds
            out.append(member)
        return out

    few, many = own_half_widths(members(6, 0.1)), own_half_widths(members(60, 0.1))
    assert few[0]["secondary"] is None  # a ray kind the runs did not time
    assert many[6]["primary"] < few[6]["primary"]  # more rounds, a narrower interval
    assert many[6]["primary"] > 3 * many[0]["primary"]  # the noisy run, not the shared drift, is wide
    assert many[0]["primary"] < 0.01


def test_reached_half_widths_are_the_widest_over_ray_kinds():
    steady = {"primary": [1.0, 1.0, 1.0, 1.0], "secondary": [1.0, 1.0, 1.0, 1.0]}
    noisy = {"primary": [2.0, 2.0, 2.0, 2.0], "secondary": [0.5, 1.5, 0.8, 1.2]}
    widths = reached_half_widths({0: steady, 1: noisy}, [(1, 0)])
    assert widths[0] == 0.0 and widths[1] > 0.1


def _plan(values, runs):
    from harness.study import StagePlan
    stage = SimpleNamespace(best="average", vary=SimpleNamespace(model_dump=lambda exclude_none: {"ct": values}))
    return StagePlan(stage, "ct", runs, {"Wide4": {}}, {"Wide4"}, {})


def _run(key, scene, ct):
    return SimpleNamespace(run_key=key, method="Wide4", scene=SimpleNamespace(label=scene),
                           parameters=SimpleNamespace(ct=ct))


def _rows(mrps_by_key, rounds=True):
    """Stored rows of one view and ray kind per run: samples as view times of 1e6 rays."""
    from harness.results_query import RUN_IDENTITY
    rows = []
    for key, (scene, ct, mrps) in mrps_by_key.items():
        row = {column: None for column in RUN_IDENTITY}
        row.update({"run_key": key, "scene": scene, "method": "Wide4", "ct": ct, "source": "dev", "ray_kind": "primary",
                    "rays": 1_000_000, "ms": [1e3 / x for x in mrps], "renders_per_sample": 1,
                    "rounds_round_set": f"set-{scene}" if rounds else None,
                    "rounds_rounds": list(range(len(mrps))) if rounds else None})
        rows.append(row)
    return pd.DataFrame(rows)


def test_a_tie_is_resolved_by_the_first_listed_value_and_a_clear_best_is_kept():
    from harness.study import resolve_ties
    runs = [_run("a2", "s", 2.0), _run("a4", "s", 4.0)]
    drift = [1.0, 0.6, 1.4, 0.9, 1.2]
    close = _rows({"a2": ("s", 2.0, [10 * d for d in drift]),
                   "a4": ("s", 4.0, [10 * d * f for d, f in zip(drift, [1.02, 0.99, 1.03, 0.98, 1.01])])})
    chosen = {"Wide4": 4.0}  # the higher median
    ties = resolve_ties(_plan([2.0, 4.0], runs), close, chosen)
    assert ties["Wide4"]["values"] == [4.0, 2.0] and ties["Wide4"]["paired"]
    low, high = ties["Wide4"]["interval"]
    assert low <= 1 <= high
    assert chosen == {"Wide4": 2.0}  # the first listed
    float32 = float(np.float32(1.1))  # c_t as the core computed with it; the stage lists 1.1
    close = _rows({"a1": ("s", float32, [10 * d for d in drift]),
                   "a4": ("s", 4.0, [10 * d * f for d, f in zip(drift, [1.02, 0.99, 1.03, 0.98, 1.01])])})
    chosen = {"Wide4": 4.0}
    ties = resolve_ties(_plan([1.1, 4.0], [_run("a1", "s", 1.1), _run("a4", "s", 4.0)]), close, chosen)
    assert ties["Wide4"]["values"] == [4.0, float32] and chosen == {"Wide4": float32}
    clear = _rows({"a2": ("s", 2.0, [10 * d for d in drift]), "a4": ("s", 4.0, [13 * d for d in drift])})
    chosen = {"Wide4": 4.0}
    assert resolve_ties(_plan([2.0, 4.0], runs), clear, chosen) == {}
    assert chosen == {"Wide4": 4.0}


SWEEP = """\
name: small
scenes:
  - {kind: interior, triangles: 2000, seed: 1}
  - {kind: forest, triangles: 2000, seed: 1}
views: {count: 2}
resolution: [16, 16]
spp: 1
bounces: 2
repetitions: 3
timeout_s: 30
methods:
  Binary: {arity: 2}
  Wide4: {arity: 4}
  Wide8: {arity: 8}
"""


def _sweep(tmp_path, fake_wbvh, results):
    import os

    from rich.console import Console

    from harness.config import load_config
    from harness.sweep.batch import SweepOptions
    from harness.sweep.run import run_sweep
    config = tmp_path / "small.yaml"
    config.write_text(SWEEP)
    options = SweepOptions(wbvh=fake_wbvh.path, results_dir=tmp_path / results, cache_dir=tmp_path / "cache")
    summary = run_sweep(load_config(config), options, Console(file=open(os.devnull, "w")))
    return summary, pd.read_parquet(tmp_path / results / "small" / "results.parquet").drop_duplicates("run_key")


def test_a_sweep_measures_each_scene_in_rounds_whose_order_the_seed_decides(tmp_path, fake_wbvh):
    import json
    summary, runs = _sweep(tmp_path, fake_wbvh, "a")
    assert summary.counts["done"] == 6
    assert runs.groupby("scene")["rounds_round_set"].nunique().eq(1).all()  # one round set per scene
    assert runs["rounds_round_set"].nunique() == 2
    for run in runs.itertuples():
        assert list(run.rounds_rounds) == [0, 1, 2]  # the fake's samples do not vary: the minimum converges
        assert list(run.rounds_processes) == [0, 1, 2] and run.rounds_process_count == 3
        assert run.repetitions_used == 3 and run.rounds_converged
        orders = json.loads(run.rounds_orders)
        assert [sorted(order) for order in orders] == [[0, 1, 2]] * 3
    # Each run prepared in 3 serve processes of its round set: the first judges its renders, 2 replicas take them.
    first, replicas = fake_wbvh.calls(), fake_wbvh.calls("replicas")
    assert len(first) == 6 and len(replicas) == 12
    assert len({call["pid"] for call in first + replicas}) == 3
    binary = runs[runs["method"] == "Binary"]
    assert binary["rounds_reference"].isna().all()  # the reference method is every other run's reference
    assert set(runs.loc[runs["method"] != "Binary", "rounds_reference"]) == set(binary["run_key"])
    _, again = _sweep(tmp_path, fake_wbvh, "b")
    assert (runs.set_index("run_key")["rounds_orders"] == again.set_index("run_key")["rounds_orders"]).all()


def test_a_run_that_lost_more_than_the_allowed_steal_is_unstable_saying_so(tmp_path, fake_wbvh):
    fake_wbvh.plan(steal=0.3)
    _, runs = _sweep(tmp_path, fake_wbvh, "a")
    assert runs["steal_share"].round(6).eq(0.3).all() and runs["unstable"].all()
    assert set(runs["unstable_reason"]) == {"steal 30% > 20%"}
    fake_wbvh.plan(steal=0.1)
    _, runs = _sweep(tmp_path, fake_wbvh, "b")
    assert not runs["unstable"].any() and runs["unstable_reason"].isna().all()

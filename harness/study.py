"""Staged studies: a config's `stages:` run in order, each a sweep of one parameter, with
the parameters it does not vary at the methods' values or at the best values that earlier
stages chose. The paper's design: c_t 1..6 at each method's reference workgroup, then the
workgroup sizes at each method's best c_t, then both kernel modes at the best of both.

"Best" follows the paper's rules, over the MRps of primary and secondary rays together per
scene, each scene relative to its best value:
  average (Table 2): the value with the highest average over the scenes;
  minimum (Table 3): the value with the greatest minimum over the scenes; of equal minima
                     the one with the greater average, then the first listed.
Values equal within TIE_TOLERANCE (relative) are equal; of equal averages the first listed
wins. A value lacking some scene's result (a failed run) does not compete.

A method that fixes a stage's parameter itself (methods: {Wide6: {workgroup: 32x32}}), or
runs on the Embree or ray query backend (whose BVH and traversal are not the core's), is not
varied: it runs once per scene at its own values, and that value is its "best".

With `devices:`, the study runs once per device: each device's stages choose from that
device's runs only (the device is part of a run's key; their rows' device_name is the
device's), never from another device's.

The choices are written to results/<sweep>/study.json for the report (STUDY_FILE): one
study_record, or with devices {"devices": [...]}, one record per device naming it
(results_query.study_records reads both).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pandas as pd

from harness.atomic_files import atomic_write
from harness.config.runs import Run, expand
from harness.config.schema import BUILTIN_DEFAULTS, Config, LoadedConfig, Stage
from harness.config.stages import stage_parameter
from harness.core_output import DEVICE_NAME
from harness.results_query import CORE_BACKEND, CPU_BACKEND, STUDY_FILE, run_ratio, run_throughput

TIE_TOLERANCE = 1e-9


def _values(stage: Stage) -> list[Any]:
    return next(iter(stage.vary.model_dump(exclude_none=True).values()))


@dataclass(frozen=True)
class StagePlan:
    """A stage's runs, once the stages it uses have chosen for every method."""

    stage: Stage
    parameter: str
    runs: list[Run]
    held: dict[str, dict[str, Any]]  # method -> its parameters in this stage, the varied one left out
    varied: set[str]  # the methods this stage varies
    waiting: dict[str, str]  # method -> why it cannot run yet (no choice of an earlier stage)


def method_values(config: Config, method: str) -> dict[str, Any]:
    """A method's parameters outside any stage: built-in defaults, defaults, its own."""
    return {**BUILTIN_DEFAULTS, **config.defaults.model_dump(exclude_none=True),
            **config.methods[method].model_dump(exclude_none=True)}


def plan_stage(loaded: LoadedConfig, stage: Stage, chosen: dict[str, dict[str, Any]]) -> StagePlan:
    """The runs of a stage, given chosen: stage name -> method -> the value it chose."""
    config = loaded.config
    parameter, values = stage_parameter(stage), _values(stage)
    runs, held, varied, waiting = [], {}, set(), {}
    for method, own in config.methods.items():
        fixed = own.model_dump(exclude_none=True)
        missing = [used for used in stage.using if method not in chosen.get(used, {})]
        if missing:
            waiting[method] = f"waiting for stage {', '.join(missing)} to choose for {method}"
            continue
        from_stages = {stage_parameter(_stage(config, used)): chosen[used][method] for used in stage.using}
        overrides = {**config.defaults.model_dump(exclude_none=True), **from_stages,
                     **(stage.methods[method].model_dump(exclude_none=True) if method in stage.methods else {}),
                     **fixed}
        vary = parameter not in fixed and runs_core_traversal({**BUILTIN_DEFAULTS, **overrides})
        if vary:
            varied.add(method)
        held[method] = {name: value for name, value in {**BUILTIN_DEFAULTS, **overrides}.items() if name != parameter}
        single = config.model_copy(update={
            "methods": {method: own.model_copy(update=overrides)},
            "sweep": config.sweep.model_copy(update={parameter: values if vary else None}),
        })
        runs += expand(LoadedConfig(single, loaded.path, loaded.sha256))
    return StagePlan(stage, parameter, runs, held, varied, waiting)


def _stage(config: Config, name: str) -> Stage:
    return next(stage for stage in config.stages if stage.name == name)


def is_cpu_backend(parameters: dict[str, Any]) -> bool:
    return parameters.get("backend") == CPU_BACKEND


def runs_core_traversal(parameters: dict[str, Any]) -> bool:
    """Whether a method traces with the core's own BVH and kernels (backend gpu): Embree
    and the driver's ray queries build and traverse their own structures."""
    return parameters.get("backend") == CORE_BACKEND


def stage_count(config: Config, stage: Stage) -> int:
    """A stage's run count (its choices do not change it; some runs may be an earlier
    stage's, done once)."""
    count = 0
    for method, own in config.methods.items():
        values = method_values(config, method)
        fixed = own.model_dump(exclude_none=True)
        varies = stage_parameter(stage) not in fixed and runs_core_traversal(values)
        count += len(_values(stage)) if varies else 1
    return count * len(config.scenes)


def relative_to_scene_best(per_scene: pd.DataFrame) -> pd.DataFrame:
    """MRps (index scene, columns the values) relative to each scene's best; values
    lacking a scene dropped."""
    complete = per_scene.dropna(axis=1)
    return complete.div(complete.max(axis=1), axis=0)


def best_value(per_scene: pd.DataFrame, rule: str, order: Sequence[Any] | None = None) -> Any:
    """The best column of per_scene (index scene, columns the values, MRps) by the rule
    (average: Table 2, minimum: Table 3); order: the listed order for ties (default: the
    columns'). None when no value has every scene."""
    relative = relative_to_scene_best(per_scene)
    if relative.shape[1] == 0:
        return None
    listed = [value for value in (order if order is not None else relative.columns) if value in relative.columns]
    return pick_best(relative.mean()[listed], relative.min()[listed], rule)


def pick_best(average: pd.Series, minimum: pd.Series, rule: str) -> Any:
    """Of values (the index, in listed order) with their average and minimum over the
    scenes: the highest average (rule average), or the greatest minimum and of equal
    minima the greatest average (rule minimum); the first listed of equals."""
    candidates = list(average.index)
    if rule == "minimum":
        candidates = [v for v in candidates if _equal(minimum[v], minimum.max())]
    best = max(average[v] for v in candidates)
    return next(v for v in candidates if _equal(average[v], best))


def _equal(a: float, b: float) -> bool:
    return bool(np.isclose(a, b, rtol=TIE_TOLERANCE, atol=0))


def choose(plan: StagePlan, throughput: pd.DataFrame) -> dict[str, Any]:
    """method -> the stage's best value, from the per-run MRps of the stage's done runs
    (results_query.run_throughput rows: method, scene, the parameter, mrps)."""
    chosen = {}
    for method in plan.held:
        rows = throughput[throughput["method"] == method]
        if method not in plan.varied:
            if not rows.empty:
                chosen[method] = _plain(rows[plan.parameter].iloc[0])
            continue
        per_scene = rows.pivot_table(index="scene", columns=plan.parameter, values="mrps")
        best = best_value(per_scene, plan.stage.best, _values(plan.stage))
        if best is not None:
            chosen[method] = _plain(best)
    return chosen


class MixedDevices(Exception):
    """One device's runs ran on devices of different names: its name (a substring) is in
    several devices' names, whose results a choice must not pool."""


def choose_on_device(plan: StagePlan, rows: pd.DataFrame) -> tuple[str | None, dict[str, Any]]:
    """A stage's choices on one device, from the stored rows (with `source`, as
    results_query.run_throughput reads them) of the plan's runs only, which are that
    device's (the device is part of each run's key): the core's name of the device they
    ran on (their device_name) and method -> best value; (None, {}) before any is done.
    Raises MixedDevices where they name several."""
    mine = rows[rows["run_key"].isin({run.run_key for run in plan.runs})]
    if mine.empty:
        return None, {}
    names = sorted(mine[DEVICE_NAME].unique())
    if len(names) > 1:
        raise MixedDevices(f"the runs on device {plan.runs[0].device!r} ran on {len(names)} devices "
                           f"({', '.join(names)}): no choice from their results together; list each device by a "
                           "name that only it has")
    return names[0], choose(plan, run_throughput(mine))


TIE_RULE = ("the best value and the runner-up tie when the runner-up's MRps over the best's (primary and secondary "
            "rays together; per scene the paired ratio of the rounds both took part in, else the ratio of the medians; "
            "averaged over the scenes, the interval the average of the scenes' 95% intervals) has an interval "
            "reaching 1; a tie is resolved by the first of the two in the stage's listed values")


def resolve_ties(plan: StagePlan, rows: pd.DataFrame, chosen: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """The ties among chosen (method -> the stage's best value, as choose gives it), from
    the stored rows of the plan's runs: method -> {values: [best, runner-up], ratio,
    interval, paired, resolved}; chosen then holds each tie's resolution (TIE_RULE)."""
    ties = {}
    listed = _values(plan.stage)
    for method in sorted(plan.varied):
        if method not in chosen:
            continue
        mine = rows[rows["run_key"].isin({run.run_key for run in plan.runs if run.method == method})]
        if mine.empty:
            continue
        # By the stored values, as choose saw them (c_t as the core computed with it, float32).
        runs = {(scene, _plain(value)): key for scene, value, key in
                mine.drop_duplicates("run_key")[["scene", plan.parameter, "run_key"]].itertuples(index=False)}
        per_scene = run_throughput(mine).pivot_table(index="scene", columns=plan.parameter, values="mrps")
        best = chosen[method]
        # The stored columns in the stage's listed order, the best left out.
        others = [column for value in listed for column in per_scene.columns
                  if _same(value, column) and not _same(value, best)]
        runner_up = best_value(per_scene[others], plan.stage.best, others) if others else None
        if runner_up is None:
            continue
        ratios = []
        for scene in per_scene.index:
            top, bottom = runs.get((scene, _plain(runner_up))), runs.get((scene, best))
            if top is None or bottom is None:
                continue
            ratios.append(run_ratio(mine[mine["run_key"] == top], mine[mine["run_key"] == bottom]))
        if not ratios:
            continue
        ratio = float(np.mean([r.value for r in ratios]))
        low, high = float(np.mean([r.low for r in ratios])), float(np.mean([r.high for r in ratios]))
        if not high >= 1:
            continue
        listed_best = next((value for value in listed if _same(value, best)), best)
        resolved = next((value for value in listed if _same(value, best) or _same(value, runner_up)), listed_best)
        resolved = best if _same(resolved, best) else runner_up  # as choose gives values (float32 c_t)
        ties[method] = {"values": [_plain(best), _plain(runner_up)], "ratio": ratio, "interval": [low, high],
                        "paired": all(r.paired for r in ratios), "resolved": _plain(resolved)}
        chosen[method] = _plain(resolved)
    return ties


def _same(listed: Any, stored: Any) -> bool:
    """A stage's listed value and a stored one (c_t as float32) are the same value."""
    if isinstance(listed, (int, float)) and isinstance(stored, (int, float, np.number)):
        return bool(np.isclose(float(listed), float(stored), rtol=1e-6, atol=0))
    return listed == stored


def _plain(value: Any) -> Any:
    """A value as JSON and the config models hold it (numpy scalars to Python)."""
    return value.item() if isinstance(value, np.generic) else value


def study_record(config: Config, plans: list[StagePlan], chosen: dict[str, dict[str, Any]],
                 attempted: dict[str, str], ties: dict[str, dict[str, Any]] | None = None) -> dict[str, Any]:
    """What study.json holds: per stage its parameter, rule, values, what each method
    held fixed, what it chose, and its runs with their status (missing: not attempted);
    the ties its choices resolved (stage -> method -> resolve_ties' record, with the rule);
    and each method's reference: its values with the choices of the stages that later
    stages use (the paper's best c_t and workgroup), and which stage each came from."""
    used = {name for stage in config.stages for name in stage.using}
    reference, origin = {}, {}
    for method in config.methods:
        reference[method] = method_values(config, method)
        origin[method] = {}
        for stage in config.stages:
            if stage.name in used and method in chosen.get(stage.name, {}):
                reference[method][stage_parameter(stage)] = chosen[stage.name][method]
                origin[method][stage_parameter(stage)] = stage.name
    stages = []
    for plan in plans:
        stages.append({
            "name": plan.stage.name, "parameter": plan.parameter, "rule": plan.stage.best,
            "values": _values(plan.stage), "using": plan.stage.using, "varied": sorted(plan.varied),
            "held": plan.held, "chosen": chosen.get(plan.stage.name, {}), "waiting": plan.waiting,
            "ties": (ties or {}).get(plan.stage.name, {}), "tie_rule": TIE_RULE,
            "runs": [{"run_key": run.run_key, "method": run.method, "scene": run.scene.label,
                      plan.parameter: getattr(run.parameters, plan.parameter),
                      "status": attempted.get(run.run_key, "missing")} for run in plan.runs],
        })
    return {"stages": stages, "reference": reference, "reference_from": origin}


def study_reference(record: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """method -> its reference parameters, from a study.json record."""
    return record["reference"]


def write_study(directory: Path, record: dict[str, Any]) -> None:
    atomic_write(directory / STUDY_FILE, (json.dumps(record, indent=1, sort_keys=True) + "\n").encode())

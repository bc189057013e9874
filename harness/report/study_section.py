"""A staged study's choices (study.json) as tables: what each stage chose per method, and
the runs behind each choice with their MRps (primary and secondary rays together, the
study's measure) relative to the scene's best value of the stage."""

from __future__ import annotations

from typing import Sequence

import numpy as np
import pandas as pd

from harness.report.table_model import Cell, Row, Table, cells, magnitude, missing, ratio
from harness.results_query import Study, pooled_mrps

RULES = {"average": "highest average over the scenes (Table 2's rule)",
         "minimum": "greatest minimum over the scenes, ties by the average (Table 3's rule)"}


def study_choices_table(studies: Sequence[Study]) -> Table:
    """Per source, stage and method: the value chosen (or why none is), the stage's rule
    and values, and the values the method held of the parameters other stages vary."""
    rows = []
    for study in studies:
        studied = {stage["parameter"] for stage in study.record["stages"]}
        for stage in study.record["stages"]:
            parameter = stage["parameter"]
            varied = set(stage["varied"])
            methods = dict.fromkeys([*stage["held"], *stage["chosen"], *stage["waiting"]])
            for method in methods:
                chosen = stage["chosen"].get(method)
                held = stage["held"].get(method, {})
                rows.append(Row((
                    *cells(study.source, stage["name"], method, parameter),
                    Cell(stage["waiting"][method] if chosen is None and method in stage["waiting"]
                         else "—" if chosen is None else _value(chosen), bold=chosen is not None),
                    Cell(("varied: " + ", ".join(map(_value, stage["values"])) + _tie_text(stage, method))
                         if method in varied else "not varied (fixed by the method or its backend)"),
                    Cell(", ".join(f"{name} {_value(value)}" for name, value in held.items()
                                   if name in studied and name != parameter) or "—"))))
    caption = ("Each stage of the study varies one parameter and chooses each method's best value by its rule "
               + "; ".join(f"{rule}: {text}" for rule, text in RULES.items())
               + "; later stages run at the values of the stages they use (study.json)."
               + "".join(dict.fromkeys(f" Ties: {stage['tie_rule']}." for study in studies
                                       for stage in study.record["stages"] if "tie_rule" in stage))
               if rows else
               "These results hold no staged study (no study.json beside them).")
    return Table("Study", caption, ("Source", "Stage", "Method", "Parameter", "Chosen", "Values", "Held fixed"),
                 tuple(rows), labels=7, merged=2)


def _tie_text(stage: dict, method: str) -> str:
    """"; tie of 2 and 4 (ratio 0.99, 95% 0.96-1.02): the first listed" where a stage resolved one."""
    tie = stage.get("ties", {}).get(method)
    if tie is None:
        return ""
    low, high = tie["interval"]
    return (f"; tie of {_value(tie['values'][0])} and {_value(tie['values'][1])} (ratio {tie['ratio']:.3f}, 95% "
            f"{low:.3f}–{high:.3f}{'' if tie['paired'] else ', unpaired'}): {_value(tie['resolved'])}, the first listed")


def study_runs_table(studies: Sequence[Study], frame: pd.DataFrame) -> Table:
    """Every run of every stage: its value, status and MRps (median over repetitions of
    all rays of all views over their total time), relative to the best value of the same
    method and scene in that stage; the chosen value's runs bold."""
    rows = []
    for study in studies:
        of_source = frame[frame["source"] == study.source]
        mrps = {key: float(np.median(samples)) if (samples := pooled_mrps(rows_of)).size else float("nan")
                for key, rows_of in of_source.groupby("run_key", sort=False)}
        for stage in study.record["stages"]:
            parameter = stage["parameter"]
            runs = pd.DataFrame(stage["runs"], columns=["run_key", "method", "scene", parameter, "status"])
            runs["mrps"] = [mrps.get(key, float("nan")) for key in runs["run_key"]]
            best = runs.groupby(["method", "scene"])["mrps"].transform("max")
            for run, relative in zip(runs.itertuples(index=False), runs["mrps"] / best):
                chosen = stage["chosen"].get(run.method)
                value = getattr(run, parameter)
                rows.append(Row((
                    *cells(study.source, stage["name"], run.method, run.scene),
                    Cell(_value(value), bold=chosen is not None and value == chosen),
                    Cell(run.status), Cell(run.run_key[:12]), Cell(magnitude(run.mrps)),
                    Cell("—" if missing(relative) else ratio(relative)))))
    caption = ("The runs behind each choice: per stage, method and scene, each value's MRps (primary and secondary "
               "rays together, the study's measure) and its ratio to the scene's best value of the stage; the value "
               "chosen bold. Missing: not run yet." if rows else "No staged study: no runs to list.")
    return Table("Study runs", caption, ("Source", "Stage", "Method", "Scene", "Value", "Status", "Run key",
                                         "MRps", "Relative to the best"), tuple(rows), labels=7, merged=2)


def _value(value: object) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)

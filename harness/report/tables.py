"""The paper's Tables 1 to 5 from our results, one function per table. Each device is a
source of rows and the paper one more (its rows beside ours for the methods, and in Table 5
the scenes, that we measured), so that devices and paper compare line by line.

Every table holds the parameters it does not vary at each method's reference
configuration (data.reference_configuration: the harness defaults, kernel separated,
workgroup 32x2, c_t = c_i = 2, where measured)."""

from __future__ import annotations

import json
import re
from typing import Sequence

import numpy as np
import pandas as pd

from harness.core_output import DEVICE_DRIVER, PIPELINE_AVAILABLE, PIPELINE_PIPELINES, RAY_KINDS
from harness.report.paper import (PAPER_SOURCE, paper_ct_sweep, paper_kernel_modes, paper_resources,
                                  paper_scene_methods, paper_workgroups)
from harness.report.table_model import Cell, Row, Table, cells, magnitude, missing, one_decimal, ratio, triangle_count
from harness.results_query import (RUN_IDENTITY, configuration_slice, is_true, method_order, reference_configuration,
                                   reference_method, run_throughput, scene_method_summary, scene_order, sources,
                                   workgroup_order)

ALARM_BELOW = 0.9  # Table 3: the paper's red values
# Statistic names of VK_KHR_pipeline_executable_properties differ by driver (NVIDIA,
# RADV's VGPRs and LDS, ANV's scratch and workgroup memory); the largest over a
# pipeline's executables counts.
RESOURCE_STATISTICS = {
    "registers": re.compile(r"register|^vgprs?$", re.IGNORECASE),
    "local_bytes": re.compile(r"local memory|scratch|private memory", re.IGNORECASE),
    "shared_bytes": re.compile(r"shared memory|\blds\b|workgroup memory", re.IGNORECASE),
}
NOT_REPORTED = "not reported by this driver"


def table1_resources(frame: pd.DataFrame) -> Table:
    """Registers, local and shared memory of the traversal shader per method and kernel
    mode, where the driver reports them; other workgroup sizes only where they differ."""
    chosen = configuration_slice(frame, vary=("kernel", "workgroup"))
    reference = reference_configuration(frame)
    measured = []
    for _, run in chosen.drop_duplicates(list(RUN_IDENTITY)).iterrows():
        resources = pipeline_resources(run)
        if resources is not None:
            measured.append({"source": run["source"], "method": run["method"], "kernel": run["kernel"],
                             "workgroup": run["workgroup"], **resources})
    ours = pd.DataFrame(measured, columns=["source", "method", "kernel", "workgroup", *RESOURCE_STATISTICS])
    shown = []
    for (source, method, kernel), rows in ours.groupby(["source", "method", "kernel"], sort=False):
        at_reference = rows[rows["workgroup"] == reference[(source, method)]["workgroup"]]
        base = at_reference[list(RESOURCE_STATISTICS)].to_numpy()
        differs = [len(base) == 0 or not np.array_equal(values, base[0], equal_nan=True)
                   for values in rows[list(RESOURCE_STATISTICS)].to_numpy()]
        shown.append(pd.concat([at_reference, rows[differs]]).drop_duplicates())
    data = pd.concat([*shown, _paper_rows(paper_resources(), frame)], ignore_index=True)
    data = _ordered(data, frame, ["kernel", "workgroup"], key={"kernel": {"single": 0, "separated": 1}.get,
                                                               "workgroup": workgroup_order(data["workgroup"]).index})
    rows = [Row(cells(row.method, row.kernel, row.workgroup, row.source,
                      *(_integer(getattr(row, name)) for name in RESOURCE_STATISTICS)),
                paper=row.source == PAPER_SOURCE) for row in data.itertuples()]
    for source in sources(frame):
        if source not in set(ours["source"]):
            driver = frame.loc[frame["source"] == source, DEVICE_DRIVER].iloc[0]
            rows.append(Row((*cells("every method", "", "", source), Cell(f"{NOT_REPORTED} ({driver})", colspan=3))))
    return Table(
        "Table 1",
        "Shader usage of registers, local and shared memory of the traversal shader, gathered via the "
        "Pipeline Executable Properties extension (`VK_KHR_pipeline_executable_properties`; the statistic names "
        "differ by driver, the largest value over a pipeline's executables is shown). At each method's reference "
        "workgroup size, and at another size only where the numbers differ.",
        ("Method", "Kernel", "Workgroup", "Source", "Registers", "Local memory (bytes)", "Shared memory (bytes)"),
        tuple(rows), labels=4, merged=2)


def table2_ct(frame: pd.DataFrame) -> Table:
    """Average relative MRays/s over the scenes for each c_t (c_i fixed), per method
    relative to its best c_t."""
    throughput = run_throughput(configuration_slice(frame, vary=("ct",)))
    ours = []
    for (source, method), rows in throughput.groupby(["source", "method"], sort=False):
        per_scene = rows.pivot_table(index="scene", columns="ct", values="mrps").dropna(axis=1)
        if per_scene.shape[1] < 2:
            continue
        relative = per_scene.div(per_scene.max(axis=1), axis=0).mean()
        relative /= relative.max()
        ours += [{"source": source, "method": method, "ci": rows["ci"].iloc[0], "ct": ct, "rel": value}
                 for ct, value in relative.items()]
    data = pd.concat([pd.DataFrame(ours, columns=["source", "method", "ci", "ct", "rel"]),
                      _paper_rows(paper_ct_sweep(), frame)], ignore_index=True)
    cts = sorted(data["ct"].unique())
    rows = []
    for (method, source), group in _ordered(data, frame).groupby(["method", "source"], sort=False):
        values = group.set_index("ct")["rel"]
        best = values.max()
        rows.append(Row((*cells(method, source, f"{group['ci'].iloc[0]:g}"),
                         *(Cell(ratio(values.get(ct)), bold=values.get(ct) == best) for ct in cts)),
                        paper=source == PAPER_SOURCE))
    return Table(
        "Table 2",
        "Average relative MRps of the scenes using varying $c_t$ parameters for leaf node compaction ($c_i$ "
        "fixed). Per scene, MRps of primary and secondary rays together (total rays over total time, over all "
        "views) relative to the scene's best $c_t$, averaged over the scenes and rescaled so that the method's "
        "best $c_t$ is 1.00 (bold)." + _only_paper(ours, "vary no $c_t$"),
        ("Method", "Source", "c_i", *(f"c_t = {ct:g}" for ct in cts)), tuple(rows), labels=3, merged=1)


def table3_workgroups(frame: pd.DataFrame) -> Table:
    """MRays/s per workgroup size relative to the method's reference size (the best
    minimum over the scenes), min and avg over the scenes; values below 0.9 red."""
    throughput = run_throughput(configuration_slice(frame, vary=("workgroup",)))
    ours = []
    for (source, method), rows in throughput.groupby(["source", "method"], sort=False):
        per_scene = rows.pivot_table(index="scene", columns="workgroup", values="mrps").dropna(axis=1)
        if per_scene.shape[1] < 2:
            continue
        reference = per_scene.div(per_scene.max(axis=1), axis=0).min().idxmax()
        relative = per_scene.div(per_scene[reference], axis=0)
        for stat, values in (("min", relative.min()), ("avg", relative.mean())):
            ours += [{"source": source, "method": method, "stat": stat, "workgroup": workgroup, "rel": value}
                     for workgroup, value in values.items()]
    data = pd.concat([pd.DataFrame(ours, columns=["source", "method", "stat", "workgroup", "rel"]),
                      _paper_rows(paper_workgroups(), frame)], ignore_index=True)
    workgroups = workgroup_order(data["workgroup"])
    rows = []
    for (method, source), group in _ordered(data, frame).groupby(["method", "source"], sort=False):
        table = group.pivot_table(index="stat", columns="workgroup", values="rel")
        minimum = table.loc["min"].reindex(workgroups)
        reference = minimum.idxmax()  # the first of equal minima
        for stat in ("min", "avg"):
            values = table.loc[stat]
            rows.append(Row((*cells(method, source, stat),
                             *(Cell(ratio(values.get(w)), bold=w == reference,
                                    alarm=not missing(values.get(w)) and values.get(w) < ALARM_BELOW)
                               for w in workgroups)),
                            paper=source == PAPER_SOURCE))
    return Table(
        "Table 3",
        "Relative MRps (primary and secondary rays together) with different workgroup sizes. The best workgroup "
        "size of each method, the one with the greatest minimum over the scenes (relative to each scene's best), "
        "is the reference and shown bold; sizes below 0.9 are shown red. The min and avg rows are the minimum "
        "and the average of the relative MRps over the scenes." + _only_paper(ours, "vary no workgroup size"),
        ("Method", "Source", "", *workgroups), tuple(rows), labels=3, merged=2)


def table4_kernel_modes(frame: pd.DataFrame) -> Table:
    """Separated over single kernel MRays/s per method, primary and secondary rays,
    averaged over the scenes."""
    chosen = configuration_slice(frame, vary=("kernel",))
    per_kind = []
    for kind in RAY_KINDS:
        per_scene = run_throughput(chosen, (kind,)).pivot_table(index=["source", "method", "scene"],
                                                                 columns="kernel", values="mrps")
        if {"separated", "single"} <= set(per_scene.columns):
            ratios = (per_scene["separated"] / per_scene["single"]).dropna()
            per_kind.append(ratios.groupby(["source", "method"], sort=False).mean().rename(kind))
    ours = pd.concat(per_kind, axis=1).reset_index() if per_kind else pd.DataFrame(columns=["source", "method"])
    data = pd.concat([ours, _paper_rows(paper_kernel_modes(), frame)], ignore_index=True)
    rows = [Row((*cells(row.method, row.source), *(Cell(ratio(getattr(row, kind, np.nan))) for kind in RAY_KINDS)),
                paper=row.source == PAPER_SOURCE) for row in _ordered(data, frame).itertuples()]
    return Table(
        "Table 4",
        "The relative MRps (average over the scenes) of the separated kernel over the single kernel traversal "
        "with the same BVH arity (values > 1: the separated kernel is faster; rows are independent of each "
        "other)." + _only_paper(ours, "have no method in both kernel modes"),
        ("Method", "Source", "Primary rays", "Secondary rays"), tuple(rows), labels=2, merged=1)


def table5_results(frame: pd.DataFrame) -> Table:
    """Per scene and method: build time, tree shape, primary and secondary MRays/s, with
    values relative to Binary in parentheses; the best of each category bold."""
    ours = scene_method_summary(frame)
    paper = paper_scene_methods()
    paper = paper[paper["scene"].isin(ours["scene"])]
    data = pd.concat([ours, _paper_rows(paper, frame)], ignore_index=True)
    # Best of a category within one source and scene: the shortest build, the most MRps.
    best = {column: data[column] == data.groupby(["source", "scene"])[column].transform(pick)
            for column, pick in (("build_ms", "min"), ("primary", "max"), ("secondary", "max"))}
    labels = {scene: f"{scene} ({triangle_count(int(ours.loc[ours['scene'] == scene, 'triangles'].iloc[0]))})"
              for scene in ours["scene"].unique()}
    rows = []
    for scene in scene_order(frame):
        block = _ordered(data[data["scene"] == scene], frame)
        for index, row in block.iterrows():
            rows.append(Row((
                *cells(labels[scene], row["method"], row["source"]),
                Cell(f"{magnitude(row['build_ms'])} ({ratio(row['build_ms_rel'])})", bold=best["build_ms"][index]),
                Cell(one_decimal(row["children"])), Cell(one_decimal(row["prims"])),
                Cell(f"{magnitude(row['primary'])} ({ratio(row['primary_rel'])})", bold=best["primary"][index]),
                Cell(f"{magnitude(row['secondary'])} ({ratio(row['secondary_rel'])})",
                     bold=best["secondary"][index])), paper=row["source"] == PAPER_SOURCE))
    return Table(
        "Table 5",
        f"Results and statistics per scene and method. The numbers in parentheses are relative to the "
        f"{reference_method(frame) or 'binary'} variant of the same source. MRps of a scene and method is the "
        "paper's \"average taken from all path samples and views\": the total rays of all views over their total "
        "traversal time, per repetition, and the median over the repetitions. Build time is the device time of "
        "the whole build (median over its repetitions). The best result of each category (shortest build, most "
        "MRps) within a source and scene is bold. Paper rows are the paper's scene of the same name.",
        ("Scene", "Method", "Source", "Build time (ms)", "Avg. children per node", "Avg. primitives per leaf",
         "Primary rays (MRps)", "Secondary rays (MRps)"), tuple(rows), labels=3, merged=2)


def pipeline_resources(run: pd.Series) -> dict[str, float] | None:
    """Registers, local and shared memory of the run's traversal pipeline from the
    store's pipeline columns; None where the driver reports no statistics."""
    if not is_true(run.get(PIPELINE_AVAILABLE)):
        return None
    executables = [executable for column, value in run.items()
                   if str(column).startswith(f"{PIPELINE_PIPELINES}_") and isinstance(value, str)
                   for executable in json.loads(value)]
    resources = {}
    for name, pattern in RESOURCE_STATISTICS.items():
        found = [float(value) for executable in executables
                 for statistic, value in executable.get("statistics", {}).items()
                 if pattern.search(statistic) and isinstance(value, (int, float)) and not isinstance(value, bool)]
        resources[name] = max(found) if found else float("nan")
    return resources


def _integer(value: float) -> str:
    return "—" if missing(value) else f"{value:.0f}"


def _only_paper(ours: pd.DataFrame | list, lacking: str) -> str:
    """What a caption adds when our results give the table no rows."""
    return "" if len(ours) else f" These results {lacking} (with the rest fixed): the paper's rows only."


def _paper_rows(paper: pd.DataFrame, frame: pd.DataFrame) -> pd.DataFrame:
    """The paper's rows for the methods we measured."""
    return paper[paper["method"].isin(frame["method"].unique())]


def _ordered(data: pd.DataFrame, frame: pd.DataFrame, then: Sequence[str] = (),
             key: dict | None = None) -> pd.DataFrame:
    """Rows by method (data.method_order), then by the columns in then, then by source:
    the devices in the order given, the paper last."""
    ranks = {"method": {m: i for i, m in enumerate(method_order(frame))}.get,
             "source": {s: i for i, s in enumerate([*sources(frame), PAPER_SOURCE])}.get, **(key or {})}
    order = ["method", *then, "source"]
    return data.sort_values(order, key=lambda column: column.map(ranks[column.name]), kind="stable")

"""The paper's Tables 1 to 5 from our results, one function per table. Each device is a
source of rows and the paper one more (its rows beside ours for the methods, and in Table 5
the scenes, that we measured), so that devices and paper compare line by line.

Every table holds the parameters it does not vary at each method's reference
configuration (data.reference_configuration: the harness defaults, kernel separated,
workgroup 32x2, c_t = c_i = 2, where measured)."""

from __future__ import annotations

import functools
import json
from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd

from harness.core_parameters import CORE_PARAMETERS
from harness.core_output import DEVICE_DRIVER, PIPELINE_AVAILABLE, PIPELINE_PIPELINES, RAY_KINDS
from harness.report.paper import (PAPER_SOURCE, paper_ct_sweep, paper_kernel_modes, paper_resources,
                                  paper_scene_methods, paper_workgroups)
from harness.report.table_model import Cell, Row, Table, cells, magnitude, missing, one_decimal, ratio, triangle_count
from harness.results_query import (RUN_IDENTITY, Settings, Study, configuration_slice, is_cpu, is_true, method_order,
                                   reference_configuration, reference_method, relative_runs, run_throughput,
                                   scene_method_summary, scene_order, sources, study_settings, workgroup_order)
from harness.study import best_value, pick_best

ALARM_BELOW = 0.9  # Table 3: the paper's red values
# Table 1's columns from each driver's statistic names (VK_KHR_pipeline_executable_properties),
# with the source of every name; the statistics it does not map are shown raw.
STATISTICS_FILE = Path(__file__).with_name("pipeline_statistics.json")
RESOURCE_COLUMNS = ("registers", "local_bytes", "shared_bytes")
OTHER_STATISTICS = "other_statistics"
NOT_REPORTED = "not reported by this driver"
NO_EXTENSION = "not reported: the driver lacks VK_KHR_pipeline_executable_properties"
CPU_REFERENCE = "CPU reference (Embree)"
DRIVER_BACKEND = "ray_query"  # the driver's acceleration structures, opaque to us
DRIVER_STRUCTURE = "the driver's structure is opaque"
# What the tables name a parameter in their captions.
SETTING_NAMES = {"ct": "$c_t$", "workgroup": "workgroup", "kernel": "kernel"}


def _stack_bytes(row) -> int | None:
    """A traversal's stack per ray as the core ran it (trace.stack_bytes: its entries times
    the entry size of its variant, from the core's registry); None for results of a core
    that did not record it."""
    stack = getattr(row, "trace_stack_bytes", float("nan"))
    return None if pd.isna(stack) else int(stack)


def _stack_text(row) -> str:
    stack = _stack_bytes(row)
    return "the traversal stack: not recorded by this core" if stack is None else (
        f"the traversal stack: {stack} bytes per ray in {row.trace_stack_memory} memory")


def table1_resources(frame: pd.DataFrame, studies: Sequence[Study] = ()) -> Table:
    """Registers, local and shared memory of the traversal shader per method and kernel
    mode, where the driver reports them; other workgroup sizes only where they differ.
    Where a driver reports none, a row per method and kernel mode says why."""
    settings = study_settings(studies)
    chosen = configuration_slice(frame, vary=("kernel", "workgroup"), settings=settings)
    reference = reference_configuration(frame, settings)
    measured = []
    for _, run in chosen.drop_duplicates(list(RUN_IDENTITY)).iterrows():
        resources = pipeline_resources(run)
        if resources is not None:
            measured.append({"source": run["source"], "method": run["method"], "kernel": run["kernel"],
                             "workgroup": run["workgroup"], **resources})
    shown_columns = [*RESOURCE_COLUMNS, OTHER_STATISTICS]
    ours = pd.DataFrame(measured, columns=["source", "method", "kernel", "workgroup", *shown_columns])
    shown = []
    for (source, method, kernel), rows in ours.groupby(["source", "method", "kernel"], sort=False):
        at_reference = rows[rows["workgroup"] == reference[(source, method)]["workgroup"]]
        base = [tuple(map(str, values)) for values in at_reference[shown_columns].to_numpy()]
        differs = [not base or tuple(map(str, values)) != base[0] for values in rows[shown_columns].to_numpy()]
        shown.append(pd.concat([at_reference, rows[differs]]).drop_duplicates())
    data = pd.concat([*shown, _paper_rows(paper_resources(), frame)], ignore_index=True)
    data = _ordered(data, frame, ["kernel", "workgroup"], key={"kernel": {"single": 0, "separated": 1}.get,
                                                               "workgroup": workgroup_order(data["workgroup"]).index})
    rows = [Row(cells(row.method, row.kernel, row.workgroup, row.source,
                      *(_resource(getattr(row, name)) for name in RESOURCE_COLUMNS),
                      _resource(getattr(row, OTHER_STATISTICS, None))),
                paper=row.source == PAPER_SOURCE) for row in data.itertuples()]
    for source in sources(frame):
        if source in set(ours["source"]):
            continue
        rows_of = frame[frame["source"] == source]
        driver = rows_of[DEVICE_DRIVER].iloc[0]
        extension = rows_of.get("device_pipeline_executable_properties")
        why = (NO_EXTENSION.replace("the driver", driver) if extension is not None and not is_true(extension.iloc[0])
               else f"{NOT_REPORTED} ({driver})")
        ran = chosen[chosen["source"] == source].drop_duplicates(["method", "kernel", "workgroup"])
        ran = ran[[row.workgroup == reference[(source, row.method)]["workgroup"] for row in ran.itertuples()]]
        for row in _ordered(ran, frame, ["kernel"], key={"kernel": {"single": 0, "separated": 1}.get}).itertuples():
            if row.backend == "embree":
                rows.append(Row((*cells(row.method, "—", "—", source), Cell(f"{CPU_REFERENCE}: no shader", colspan=4))))
            elif row.backend == DRIVER_BACKEND:
                rows.append(Row((*cells(row.method, row.kernel, row.workgroup, source),
                                 Cell(f"{why} (the driver traverses: no stack of ours)", colspan=4))))
            else:
                rows.append(Row((*cells(row.method, row.kernel, row.workgroup, source),
                                 Cell(f"{why} ({_stack_text(row)})", colspan=4))))
    return Table(
        "Table 1",
        "Shader usage of registers, local and shared memory of the traversal shader the timed runs used, gathered "
        "via the Pipeline Executable Properties extension (`VK_KHR_pipeline_executable_properties`). The statistic "
        "names differ by driver: each column takes only the names mapped for the run's driver in "
        "`harness/report/pipeline_statistics.json` (from the drivers' sources)"
        + _statistics_units(set(ours["source"]), frame) + "; every other statistic is listed as the driver "
        "names it under Other statistics (where a pipeline has several executables, their values are joined by /). "
        "At each method's reference workgroup size, and at another size only where the numbers differ. "
        + settings_caption(frame, studies, None),
        ("Method", "Kernel", "Workgroup", "Source", "Registers", "Local memory (bytes)", "Shared memory (bytes)",
         "Other statistics"),
        tuple(rows), labels=4, merged=2)


def _of(frame: pd.DataFrame, source: str, method: str) -> pd.DataFrame:
    return frame[(frame["source"] == source) & (frame["method"] == method)]


def table2_ct(frame: pd.DataFrame, studies: Sequence[Study] = ()) -> Table:
    """Average relative MRays/s over the scenes for each c_t (c_i fixed), per method
    relative to its best c_t."""
    chosen = configuration_slice(frame, vary=("ct",), settings=study_settings(studies, "ct"))
    throughput = run_throughput(chosen)
    ours = []
    for (source, method), rows in throughput.groupby(["source", "method"], sort=False):
        per_scene = rows.pivot_table(index="scene", columns="ct", values="mrps").dropna(axis=1)
        if per_scene.shape[1] < 2:
            continue
        # Each scene's values over its best one, paired by rounds where they were interleaved.
        relative = relative_runs(_of(chosen, source, method), "ct", per_scene.idxmax(axis=1).to_dict())
        relative = relative.reindex(index=per_scene.index, columns=per_scene.columns).mean()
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
    rows = _with_lacking(rows, frame, ours, "ct", len(cts), labels=lambda method, source, ci: (method, source, ci))
    return Table(
        "Table 2",
        "Average relative MRps of the scenes using varying $c_t$ parameters for leaf node compaction ($c_i$ "
        "fixed). Per scene, MRps of primary and secondary rays together (total rays over total time, over all "
        "views) relative to the scene's best $c_t$ (of runs measured in interleaved rounds, the median of per-round "
        "ratios), averaged over the scenes and rescaled so that the method's best $c_t$ is 1.00 (bold): the study's "
        "choice. " + settings_caption(frame, studies, "ct")
        + _only_paper(ours, "vary no $c_t$"),
        ("Method", "Source", "c_i", *(f"c_t = {ct:g}" for ct in cts)), tuple(rows), labels=3, merged=1)


def table3_workgroups(frame: pd.DataFrame, studies: Sequence[Study] = ()) -> Table:
    """MRays/s per workgroup size relative to the method's reference size (the best
    minimum over the scenes, harness.study's rule), min and avg over the scenes; values
    below 0.9 red."""
    chosen = configuration_slice(frame, vary=("workgroup",), settings=study_settings(studies, "workgroup"))
    throughput = run_throughput(chosen)
    ours = []
    for (source, method), rows in throughput.groupby(["source", "method"], sort=False):
        per_scene = rows.pivot_table(index="scene", columns="workgroup", values="mrps").dropna(axis=1)
        if per_scene.shape[1] < 2:
            continue
        per_scene = per_scene[workgroup_order(per_scene.columns)]
        reference = best_value(per_scene, "minimum")
        # Over the reference, paired by rounds where they were interleaved.
        relative = relative_runs(_of(chosen, source, method), "workgroup", dict.fromkeys(per_scene.index, reference))
        relative = relative.reindex(index=per_scene.index, columns=per_scene.columns)
        for stat, values in (("min", relative.min()), ("avg", relative.mean())):
            ours += [{"source": source, "method": method, "stat": stat, "workgroup": workgroup, "rel": value,
                      "reference": workgroup == reference} for workgroup, value in values.items()]
    data = pd.concat([pd.DataFrame(ours, columns=["source", "method", "stat", "workgroup", "rel", "reference"]),
                      _paper_rows(paper_workgroups(), frame)], ignore_index=True)
    workgroups = workgroup_order(data["workgroup"])
    rows = []
    for (method, source), group in _ordered(data, frame).groupby(["method", "source"], sort=False):
        table = group.pivot_table(index="stat", columns="workgroup", values="rel")
        if source == PAPER_SOURCE:  # the study's rule on the paper's min and avg rows
            measured = [w for w in workgroups if not missing(table.loc["min"].get(w))]
            reference = pick_best(table.loc["avg"][measured], table.loc["min"][measured], "minimum")
        else:
            reference = group.loc[group["reference"].eq(True), "workgroup"].iloc[0]
        for stat in ("min", "avg"):
            values = table.loc[stat]
            rows.append(Row((*cells(method, source, stat),
                             *(Cell(ratio(values.get(w)), bold=w == reference,
                                    alarm=not missing(values.get(w)) and values.get(w) < ALARM_BELOW)
                               for w in workgroups)),
                            paper=source == PAPER_SOURCE))
    rows = _with_lacking(rows, frame, ours, "workgroup", len(workgroups),
                         labels=lambda method, source, ci: (method, source, ""))
    return Table(
        "Table 3",
        "Relative MRps (primary and secondary rays together) with different workgroup sizes. The best workgroup "
        "size of each method, the one with the greatest minimum over the scenes (relative to each scene's best), "
        "is the reference and shown bold; sizes below 0.9 are shown red. The min and avg rows are the minimum "
        "and the average of the relative MRps over the scenes (of runs measured in interleaved rounds, each scene's "
        "the median of per-round ratios); of equal minima the greater average wins. "
        + settings_caption(frame, studies, "workgroup") + _only_paper(ours, "vary no workgroup size"),
        ("Method", "Source", "", *workgroups), tuple(rows), labels=3, merged=2)


def table4_kernel_modes(frame: pd.DataFrame, studies: Sequence[Study] = ()) -> Table:
    """Separated over single kernel MRays/s per method, primary and secondary rays,
    averaged over the scenes."""
    chosen = configuration_slice(frame, vary=("kernel",), settings=study_settings(studies, "kernel"))
    per_kind = []
    for kind in RAY_KINDS:
        ratios = {}
        for (source, method), rows in chosen.groupby(["source", "method"], sort=False):
            if {"separated", "single"} <= set(rows["kernel"]):  # paired by rounds where they were interleaved
                relative = relative_runs(rows, "kernel", dict.fromkeys(rows["scene"], "single"), (kind,))
                ratios[(source, method)] = relative["separated"].mean()
        if ratios:
            per_kind.append(pd.Series(ratios, name=kind).rename_axis(["source", "method"]))
    ours = pd.concat(per_kind, axis=1).reset_index() if per_kind else pd.DataFrame(columns=["source", "method"])
    data = pd.concat([ours, _paper_rows(paper_kernel_modes(), frame)], ignore_index=True)
    rows = [Row((*cells(row.method, row.source), *(Cell(ratio(getattr(row, kind, np.nan))) for kind in RAY_KINDS)),
                paper=row.source == PAPER_SOURCE) for row in _ordered(data, frame).itertuples()]
    rows = _with_lacking(rows, frame, ours, "kernel", len(RAY_KINDS), labels=lambda method, source, ci: (method, source))
    return Table(
        "Table 4",
        "The relative MRps (average over the scenes) of the separated kernel over the single kernel traversal "
        "with the same BVH arity (values > 1: the separated kernel is faster; rows are independent of each "
        "other; of runs measured in interleaved rounds, each scene's the median of per-round ratios). " + settings_caption(frame, studies, "kernel") + _only_paper(ours, "have no method in both kernel modes"),
        ("Method", "Source", "Primary rays", "Secondary rays"), tuple(rows), labels=2, merged=1)


def table5_results(frame: pd.DataFrame, studies: Sequence[Study] = ()) -> Table:
    """Per scene and method: build time, tree shape, primary and secondary MRays/s, with
    values relative to Binary in parentheses; the best of each category bold. The CPU
    reference (Embree) stands beside the device's methods, without tree statistics. Where
    a CWBVH was measured, its encoding stage is a column of its own (ours, not the paper's)."""
    ours = scene_method_summary(frame, study_settings(studies))
    encoded = bool(ours["encode_ms"].notna().any())
    cpu = set(frame.loc[is_cpu(frame), "method"])
    driver = set(frame.loc[frame["backend"] == DRIVER_BACKEND, "method"])
    paper = paper_scene_methods()
    paper = paper[paper["scene"].isin(ours["scene"])]
    data = pd.concat([ours, _paper_rows(paper, frame)], ignore_index=True)
    # Best of a category within one source and scene: the shortest build, the most MRps.
    device = ~data["method"].isin(cpu)  # the CPU reference competes in no category
    best = {column: device & (data[column] == data[device].groupby(["source", "scene"])[column].transform(pick)
                              .reindex(data.index))
            for column, pick in (("build_ms", "min"), ("primary", "max"), ("secondary", "max"))}
    labels = {scene: f"{scene} ({triangle_count(int(ours.loc[ours['scene'] == scene, 'triangles'].iloc[0]))})"
              for scene in ours["scene"].unique()}
    rows = []
    for scene in scene_order(frame):
        block = _ordered(data[data["scene"] == scene], frame)
        for index, row in block.iterrows():
            embree = row["method"] in cpu and row["source"] != PAPER_SOURCE
            build = (f"{magnitude(row['build_ms'])} (Embree, host)" if embree
                     else f"{magnitude(row['build_ms'])} ({ratio(row['build_ms_rel'])})")
            shape = (Cell("— (Embree's own BVH: no statistics)", colspan=2),) if embree else (
                (Cell(f"— ({DRIVER_STRUCTURE}: no statistics)", colspan=2),) if row["method"] in driver else (
                    Cell(one_decimal(row["children"])), Cell(one_decimal(row["prims"]))))
            encode = (Cell(magnitude(row["encode_ms"])),) if encoded else ()
            rows.append(Row((
                *cells(labels[scene], row["method"], row["source"]),
                Cell(build, bold=best["build_ms"][index]), *encode, *shape,
                Cell(f"{magnitude(row['primary'])} ({ratio(row['primary_rel'])})", bold=best["primary"][index]),
                Cell(f"{magnitude(row['secondary'])} ({ratio(row['secondary_rel'])})",
                     bold=best["secondary"][index])), paper=row["source"] == PAPER_SOURCE))
        measured = set(zip(ours.loc[ours["scene"] == scene, "source"], ours.loc[ours["scene"] == scene, "method"]))
        for source, method in frame[["source", "method"]].drop_duplicates().itertuples(index=False):
            if (source, method) not in measured:
                label = labels.get(scene, scene)
                rows.append(Row((*cells(label, method, source),
                                 Cell("no result at the reference settings (see Gaps)", colspan=5 + encoded))))
    return Table(
        "Table 5",
        f"Results and statistics per scene and method. The numbers in parentheses are relative to the "
        f"{reference_method(frame) or 'binary'} variant of the same source. MRps of a scene and method is the "
        "paper's \"average taken from all path samples and views\": the total rays of all views over their total "
        "traversal time, per repetition, and the median over the repetitions. Build time is the device time of "
        "the whole build (median over its repetitions). "
        + ("CWBVH encode is our build stage beyond the paper's: the device time of encoding the built 8-wide tree "
           "into CWBVH nodes (median over the repetitions), part of the CWBVH rows' build time; — for the methods "
           "that read the build's own nodes. " if encoded else "")
        + "The best result of each category (shortest build, most MRps) within a source and scene is bold. "
        "Paper rows are the paper's scene of the same name. "
        + (f"The {', '.join(sorted(cpu))} rows trace the same rays with the same path tracer on the host CPU "
           "(`wbvh run --backend embree`): MRps by host wall time, build time Embree's own; they compete in no "
           "category. " if cpu else "") + settings_caption(frame, studies, None),
        ("Scene", "Method", "Source", "Build time (ms)", *(("CWBVH encode (ms)",) if encoded else ()),
         "Avg. children per node", "Avg. primitives per leaf", "Primary rays (MRps)", "Secondary rays (MRps)"),
        tuple(rows), labels=3, merged=2)


@functools.cache
def statistic_names() -> dict[str, dict[str, dict]]:
    """driverName -> {statistic name -> {column, unit}} from STATISTICS_FILE."""
    drivers = json.loads(STATISTICS_FILE.read_text())["drivers"]
    return {name: driver["statistics"] for driver in drivers.values() for name in driver["driver_names"]}


def pipeline_resources(run: pd.Series) -> dict[str, float | str] | None:
    """Registers, local and shared memory of the run's traversal pipeline from the
    store's pipeline columns, by the names mapped for its driver (NaN where it reports
    none of them), and every other statistic as the driver names it (other_statistics);
    None where the driver reports no statistics. Several executables' values join by /."""
    if not is_true(run.get(PIPELINE_AVAILABLE)):
        return None
    executables = [executable for column, value in run.items()
                   if str(column).startswith(f"{PIPELINE_PIPELINES}_") and isinstance(value, str)
                   for executable in json.loads(value)]
    mapped = statistic_names().get(str(run.get(DEVICE_DRIVER)), {})
    values: dict[str, list[str]] = {column: [] for column in RESOURCE_COLUMNS}
    other: dict[str, list[str]] = {}
    for executable in executables:
        for statistic, value in executable.get("statistics", {}).items():
            text = _statistic_text(value)
            if statistic in mapped:
                values[mapped[statistic]["column"]].append(text)
            else:
                other.setdefault(statistic, []).append(text)
    resources: dict[str, float | str] = {}
    for column, found in values.items():
        distinct = list(dict.fromkeys(found))
        resources[column] = float("nan") if not distinct else float(distinct[0]) if len(distinct) == 1 and \
            _is_number(distinct[0]) else " / ".join(distinct)
    resources[OTHER_STATISTICS] = "; ".join(f"{name} {' / '.join(dict.fromkeys(texts))}"
                                            for name, texts in other.items()) or float("nan")
    return resources


def _statistic_text(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return f"{value:g}" if isinstance(value, float) else str(value)


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _resource(value) -> str:
    """A Table 1 cell: a count as an integer, joined values as they are, — where none."""
    if isinstance(value, str):
        return value
    return _integer(value) if value is not None else "—"


def _statistics_units(measured_sources: set[str], frame: pd.DataFrame) -> str:
    """' (radv: VGPRs: VGPRs allocated per subgroup, ...)' for the drivers of the sources with statistics."""
    drivers = dict.fromkeys(frame[frame["source"].isin(measured_sources)][DEVICE_DRIVER].dropna().astype(str))
    parts = [f"{driver}: " + ", ".join(f"{name} ({entry['unit']})" for name, entry in statistic_names()[driver].items())
             for driver in drivers if statistic_names().get(driver)]
    unmapped = [driver for driver in drivers if not statistic_names().get(driver)]
    text = "; ".join(parts) + ("; " if parts and unmapped else "") + (
        f"none mapped for {', '.join(unmapped)}" if unmapped else "")
    return f" ({text})" if text else ""


def settings_caption(frame: pd.DataFrame, studies: Sequence[Study], parameter: str | None) -> str:
    """Which settings a table holds fixed and where they come from: per source, a study's
    stage (the one varying parameter, or for None each method's best values) or the
    harness defaults."""
    studied = {study.source: study for study in studies}
    parts = []
    for source in sources(frame):
        study = studied.get(source)
        if study is None:
            parts.append(f"{source}: the harness defaults where measured ($c_t$ 2, workgroup 32x2, separated "
                         "kernel), else the value measured most")
            continue
        settings = study.settings(parameter)
        if parameter is not None and not settings:
            parts.append(f"{source}: its study has no stage varying {SETTING_NAMES.get(parameter, parameter)}")
            continue
        if parameter is None:
            origin = study.record.get("reference_from", {})
            where = sorted({stage for values in origin.values() for stage in values.values()})
            intro = (f"{source}: each method's best values from the study (stage {', '.join(where)}; study.json)"
                     if where else f"{source}: the methods' own values (no stage chosen yet)")
        else:
            stage = study.stage_varying(parameter)
            intro = (f"{source}: the runs of the study's stage {stage['name']}"
                     + (f" (at the best values of stage {', '.join(stage['using'])})" if stage["using"] else ""))
        shown = [p for p in SETTING_NAMES if p != parameter]
        methods = [f"{method} " + ", ".join(f"{SETTING_NAMES[p]} {_setting(values.get(p))}" for p in shown)
                   for (_, method), values in settings.items() if values.get("backend") != "embree"]
        parts.append(intro + ": " + "; ".join(methods))
    return "Settings held: " + ". ".join(parts) + "."


def _setting(value: object) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def _with_lacking(rows: list[Row], frame: pd.DataFrame, ours: pd.DataFrame | list, parameter: str, width: int,
                  labels) -> list[Row]:
    """The table's rows, plus one per (source, method) of our results that it lacks,
    saying why in a cell across the numbers: the CPU reference, a method that fixes the
    parameter, or fewer than two values measured."""
    have = {(row["source"], row["method"]) for row in (ours.to_dict("records") if isinstance(ours, pd.DataFrame)
                                                       else ours)}
    extra = []
    for (source, method), group in frame.groupby(["source", "method"], sort=False):
        if (source, method) in have:
            continue
        values = sorted(map(_setting, group[parameter].unique()))
        name = SETTING_NAMES.get(parameter, parameter).replace("$", "")  # cells are plain text
        if is_cpu(group).all():
            why = f"{CPU_REFERENCE}: no {name}"
        elif (group["backend"] == DRIVER_BACKEND).all() and CORE_PARAMETERS[parameter].stage == "build":
            why = f"{DRIVER_STRUCTURE}: no {name}"
        elif len(values) == 1:
            why = f"not varied: {name} {values[0]} only (fixed by the method or config)"
        else:
            why = f"too few results: {name} {', '.join(values)} lack a scene each"
        ci = f"{group['ci'].iloc[0]:g}"
        extra.append((method, source, Row((*cells(*labels(method, source, ci)), Cell(why, colspan=width)))))
    order = {m: i for i, m in enumerate(method_order(frame))}
    if not extra:
        return rows
    # Our lacking rows go after the method's other rows.
    result = list(rows)
    for method, source, row in sorted(extra, key=lambda item: order.get(item[0], 0)):
        positions = [i for i, r in enumerate(result) if r.cells[0].text == method]
        result.insert(positions[-1] + 1 if positions else len(result), row)
    return result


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

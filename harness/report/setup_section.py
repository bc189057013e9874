"""The report's setup section: where the numbers come from (device, driver, commit,
config, dates, sweep size, the machine's state around the runs), the warnings about that
state, the scenes, compile and build times, and the runs flagged unstable (the worst in
the report, all of them in a CSV beside it)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from harness.core_output import (DEVICE_API_VERSION, DEVICE_DRIVER, DEVICE_DRIVER_INFO, DEVICE_NAME, DEVICE_TYPE,
                                 PIPELINE_COMPILE, RAY_KINDS, SCENE_PATH, SCENE_SHA256, SCENE_TRIANGLES, VIEW_NAME)
from harness.report.table_model import Cell, Row, Table, cells, magnitude, triangle_count
from harness.results_query import (RUN_IDENTITY, Study, configuration_text, is_true, scene_order,
                                   sources, varied_parameters)

UNSTABLE_LISTED = 10  # the worst; the CSV beside the report lists them all
GAPS_LISTED = 40
# A CPU driver's run competed for the CPUs when the 1-minute load average before or after
# it exceeds this many runnable tasks per usable CPU. The sweep itself keeps every CPU busy
# (the demo alone read 1.76-2.11 on 2 vCPUs), so only what is well past one per CPU says
# that other work ran beside it.
HIGH_LOAD_PER_CPU = 1.5
MACHINE_BEFORE, MACHINE_AFTER = "machine_before_", "machine_after_"


def setup_table(frame: pd.DataFrame) -> Table:
    """One column per source (device), side by side."""
    columns = [frame[frame["source"] == source] for source in sources(frame)]
    facts = {
        "Device": lambda rows: _values(rows, DEVICE_NAME),
        "Type": lambda rows: _values(rows, DEVICE_TYPE),
        "Driver": lambda rows: " ".join(filter(None, (_values(rows, DEVICE_DRIVER),
                                                       _values(rows, DEVICE_DRIVER_INFO)))),
        "Vulkan": lambda rows: _values(rows, DEVICE_API_VERSION),
        "Host": lambda rows: _values(rows, "host"),
        "Commit": _commits,
        "wbvh binary (sha256)": lambda rows: _values(rows, "binary_sha256", 12),
        "Sweep (config sha256)": lambda rows: ", ".join(
            f"{sweep} ({config[:12]})" for sweep, config in
            rows.drop_duplicates(["sweep", "config_sha256"])[["sweep", "config_sha256"]].itertuples(index=False)),
        "Measured (UTC)": lambda rows: f"{rows['finished_at'].min()[:16]} to {rows['finished_at'].max()[:16]}",
        "Sweep size": lambda rows: (f"{rows.drop_duplicates(list(RUN_IDENTITY)).shape[0]} runs, {len(rows)} rows "
                                    f"(view × ray kind), {_values(rows, 'repetitions')} repetitions"),
        "Unstable runs": lambda rows: f"{len(unstable_runs(rows))} of {_run_count(rows)}",
        "Clock-suspect runs": _clock_suspect_runs,
        "GPU clocks (MHz)": _gpu_clocks,
        "CPU": lambda rows: _values(rows, MACHINE_BEFORE + "cpu_model"),
        "CPU governor": lambda rows: _values(rows, MACHINE_BEFORE + "cpu_governor"),
        "CPU driver threads": _driver_threads,
        "Load average (1 min)": _load_range,
        "CPU stolen (steal)": _steal_range,
        "Own CPU time / wall time": lambda rows: _share_range(rows, "process_cpu_share", "{:.2f}"),
        "Interleaved rounds": _rounds_text,
        "Not converged": _not_converged,
    }
    rows = tuple(Row((Cell(name), *(Cell(fact(source_rows)) for source_rows in columns)))
                 for name, fact in facts.items())
    return Table("Setup", "The devices the results come from, side by side.", ("", *sources(frame)), rows,
                 labels=1 + len(columns))


def scenes_table(frame: pd.DataFrame) -> Table:
    rows = []
    for scene in scene_order(frame):
        scene_rows = frame[frame["scene"] == scene]
        rows.append(Row(cells(scene, triangle_count(int(scene_rows[SCENE_TRIANGLES].iloc[0])),
                              _values(scene_rows, SCENE_PATH, transform=lambda path: Path(path).name),
                              _values(scene_rows, SCENE_SHA256, 12), str(scene_rows[VIEW_NAME].nunique()))))
    return Table("Scenes", "The scenes, as the core loaded them.", ("Scene", "Triangles", "File", "sha256", "Views"),
                 tuple(rows), labels=5)


def _clock_suspect_runs(rows: pd.DataFrame) -> str:
    """How many runs' shader clock disagreed with their timestamps beyond the core's band
    (store.flatten_run's clock_suspect; docs/measurement.md "One clock"), and which."""
    if "clock_suspect" not in rows:
        return "not checked"
    runs = rows.drop_duplicates(list(RUN_IDENTITY))
    suspect = runs[runs["clock_suspect"].map(is_true)]
    named = ", ".join(f"{row['scene']} {row['method']}" for _, row in suspect.head(3).iterrows())
    return f"{len(suspect)} of {len(runs)}" + (f" ({named}{', ...' if len(suspect) > 3 else ''})" if named else "")


def unstable_runs(frame: pd.DataFrame) -> pd.DataFrame:
    """One row per unstable run, the worst first: its identity, run_key, each ray kind's
    spread (the range of its run-level samples over their median; the store puts it on
    every row of the run), the worst, the ray kinds flagged and the threshold."""
    listed = []
    for identity, run in frame.groupby(list(RUN_IDENTITY), sort=False, dropna=False):
        spreads = {kind: run.loc[run["ray_kind"] == kind, "spread"].max() for kind in RAY_KINDS}
        flagged = [kind for kind in RAY_KINDS if run.loc[run["ray_kind"] == kind, "unstable"].map(is_true).any()]
        if flagged:
            listed.append({**dict(zip(RUN_IDENTITY, identity)), "run_key": run["run_key"].iloc[0],
                           **{f"{kind}_spread": spreads[kind] for kind in RAY_KINDS},
                           "spread": max(spreads[kind] for kind in flagged), "unstable_ray_kinds": ", ".join(flagged),
                           "unstable_threshold": run["unstable_threshold"].iloc[0] if "unstable_threshold" in run
                           else np.nan,
                           "reason": "; ".join(dict.fromkeys(run["unstable_reason"].dropna()))
                           if "unstable_reason" in run else "spread"})
    columns = [*RUN_IDENTITY, "run_key", *(f"{kind}_spread" for kind in RAY_KINDS), "spread", "unstable_ray_kinds",
               "unstable_threshold", "reason"]
    return pd.DataFrame(listed, columns=columns).sort_values("spread", ascending=False, kind="stable")


def write_unstable_csv(frame: pd.DataFrame, path: Path) -> Path:
    """Every unstable run (unstable_runs) as CSV at path."""
    path.parent.mkdir(parents=True, exist_ok=True)
    unstable_runs(frame).to_csv(path, index=False)
    return path


def unstable_table(frame: pd.DataFrame, csv_name: str) -> Table:
    """The UNSTABLE_LISTED worst unstable runs (their medians are in the tables all the
    same), with how many there are and the CSV that lists them all."""
    flagged = unstable_runs(frame)
    varied = varied_parameters(frame)
    rows = [Row(cells(row["source"], row["scene"], row["method"], configuration_text(row, varied),
                      row["unstable_ray_kinds"], f"{row['spread']:.0%}", row["reason"] or "spread"))
            for _, row in flagged.head(UNSTABLE_LISTED).iterrows()]
    count = f"{len(flagged)} of {_run_count(frame)} runs unstable"
    caption = (f"{count}. A run measured in interleaved rounds is unstable when the 95% interval of its median, "
               "each sample divided by its round's level (the drift the round set shares), is wider than the sweep's "
               "±unstable_half_width; a run measured alone when the range of its run-level samples (all rays of all "
               "its views over their total time, per repetition, for one ray kind) exceeds the sweep's threshold "
               "relative to their median; either when the hypervisor stole more than the sweep's max_steal_share of "
               "the machine's CPU time during its samples (docs/measurement.md). "
               + (f"Below, the {min(len(flagged), UNSTABLE_LISTED)} of widest spread; every one is in "
                  f"`{csv_name}` beside this report." if len(flagged) else ""))
    return Table("Unstable runs", caption, ("Source", "Scene", "Method", "Configuration", "Ray kind", "Spread", "Why"),
                 tuple(rows), labels=5)


def compile_table(frame: pd.DataFrame) -> Table:
    """Per source and language: each kernel's pipeline creation time (the median over the
    runs of each run's total for that shader), then the cold build's host time apart from
    the warm builds' (medians over the runs)."""
    runs = frame.drop_duplicates(list(RUN_IDENTITY))
    runs = runs[runs[PIPELINE_COMPILE].notna()] if PIPELINE_COMPILE in runs else runs.iloc[0:0]
    rows = []
    for (source, language), of_language in runs.groupby(["source", "language"], sort=False):
        per_run = [pd.DataFrame(json.loads(text)).groupby("shader")["compile_ms"].sum()
                   for text in of_language[PIPELINE_COMPILE]]
        kernels = pd.concat(per_run, axis=1)
        for shader, times in kernels.iterrows():
            rows.append(Row(cells(source, language, shader, str(int(times.notna().sum())),
                                  magnitude(float(times.median())))))
        for label, column in (("whole build, cold (host: its first build)", "build_cold_host_ms"),
                              ("whole build, warm (host: median of its warm builds)", "build_host_ms")):
            if column in of_language:
                times = of_language[column].dropna()
                rows.append(Row(cells(source, language, label, str(len(times)),
                                      magnitude(float(times.median())) if len(times) else "—")))
    caption = ("Compile time of each kernel: the wall time of creating its compute pipelines in a run, the median over "
               "the runs (with the on-disk pipeline cache warm a creation is a cache hit; CPU drivers compile at the "
               "first dispatch, which the cold build holds). The cold build's host time stands apart from the warm "
               "builds' that Table 5's build times come from." if rows else
               "No compile times recorded (results from before the core reported `pipeline_compile`, or Embree "
               "runs only).")
    return Table("Compile and build times", caption, ("Source", "Language", "Kernel", "Runs", "Median (ms)"),
                 tuple(rows), labels=4, merged=2)


def machine_warnings(frame: pd.DataFrame) -> list[str]:
    """What the machine's state says about the runs, per source: GPU clocks that moved
    between before and after a run or were not locked (the paper locked them), GPU clocks
    not recorded, and a CPU driver's runs under a high load average."""
    warnings = []
    for source in sources(frame):
        rows = frame[frame["source"] == source]
        runs = rows.drop_duplicates(list(RUN_IDENTITY))
        total = len(runs)
        if MACHINE_BEFORE + "cpu_model" not in runs or runs[MACHINE_BEFORE + "cpu_model"].isna().all():
            warnings.append(f"{source}: the machine's state was not recorded (results from before the harness "
                            "recorded it).")
            continue
        if (runs[DEVICE_TYPE] == "cpu").all():
            load = runs[[MACHINE_BEFORE + "load_1m", MACHINE_AFTER + "load_1m"]].max(axis=1)
            high = int((load > HIGH_LOAD_PER_CPU * runs[MACHINE_BEFORE + "cpus_usable"]).sum())
            if high:
                warnings.append(f"{source}: the 1-minute load average exceeded {HIGH_LOAD_PER_CPU:g} per usable CPU "
                                f"before or after {high} of {total} runs (up to {load.max():.1f}): other work "
                                "competed for the CPUs the driver runs on.")
            continue
        sm = [MACHINE_BEFORE + "gpu_sm_mhz", MACHINE_AFTER + "gpu_sm_mhz"]
        if sm[0] not in runs or runs[sm[0]].isna().all():
            why = _values(runs, MACHINE_BEFORE + "gpu_unavailable")
            warnings.append(f"{source}: GPU clocks not recorded ({why}).")
            continue
        moved = np.zeros(total, dtype=bool)
        for clock in ("sm_mhz", "mem_mhz"):
            before, after = runs[MACHINE_BEFORE + "gpu_" + clock], runs[MACHINE_AFTER + "gpu_" + clock]
            moved |= (before.notna() & after.notna() & (before != after)).to_numpy()
        if moved.any():
            warnings.append(f"{source}: the GPU clocks moved between before and after {int(moved.sum())} of {total} "
                            "runs.")
        locked = (runs[MACHINE_BEFORE + "gpu_clocks_locked"].map(is_true)
                  & runs[MACHINE_AFTER + "gpu_clocks_locked"].map(is_true))
        if not locked.all():
            warnings.append(f"{source}: the GPU clocks were not locked in {int((~locked).sum())} of {total} runs "
                            "(the paper locked them, with nvidia-smi -lgc; see docs/measurement.md).")
    return warnings


def gaps_table(statuses: pd.DataFrame, studies: list[Study], frame: pd.DataFrame) -> Table:
    """The runs the tables lack: failed, timed out or unsupported (status.parquet, with
    the reason), the study's runs not attempted yet, and the methods a stage waits on."""
    failed = statuses[statuses["status"] != "done"]
    # A run that failed with one binary and was done later counts as done.
    if "run_key" in statuses:
        failed = failed[~failed["run_key"].isin(statuses.loc[statuses["status"] == "done", "run_key"])]
    varied = varied_parameters(frame)
    listed = [cells(row["status"], row["scene"], row["method"], configuration_text(row, [p for p in varied if p in row]),
                    str(row["reason"]) or "—") for _, row in failed.iterrows()]
    for study in studies:
        for stage in study.record["stages"]:
            for run in stage["runs"]:
                if run["status"] == "missing":
                    listed.append(cells("missing", run["scene"], run["method"],
                                        f"stage {stage['name']}: {stage['parameter']} {run[stage['parameter']]}",
                                        "not run yet: run the sweep again"))
            for method, reason in stage["waiting"].items():
                listed.append(cells("missing", "every scene", method, f"stage {stage['name']}", reason))
    rows = [Row(row) for row in listed[:GAPS_LISTED]]
    if len(listed) > GAPS_LISTED:
        rows.append(Row((Cell(f"… and {len(listed) - GAPS_LISTED} more (status.parquet, study.json)", colspan=5),)))
    caption = ("Runs the tables lack, with the reason: failed, timed out or unsupported runs (status.parquet) and "
               "a study's runs not made yet (study.json)." if rows else
               "Every planned run is done: no run failed, timed out or is missing.")
    return Table("Gaps", caption, ("Status", "Scene", "Method", "Configuration", "Reason"), tuple(rows), labels=5)


def _values(rows: pd.DataFrame, column: str, length: int | None = None, transform=str) -> str:
    """The distinct values of a column, comma-separated; — where the table lacks it."""
    if column not in rows:
        return "—"
    values = [transform(value)[:length] for value in dict.fromkeys(rows[column].dropna())]
    return ", ".join(values) or "—"


def _run_count(rows: pd.DataFrame) -> int:
    return rows.drop_duplicates(list(RUN_IDENTITY)).shape[0]


def _range(values: pd.Series, format_value=lambda value: f"{value:g}") -> str:
    values = values.dropna()
    if values.empty:
        return "—"
    low, high = values.min(), values.max()
    return format_value(low) if low == high else f"{format_value(low)}–{format_value(high)}"


def _gpu_clocks(rows: pd.DataFrame) -> str:
    """SM and memory clocks over the readings before and after the runs, and how many
    runs had them locked both times."""
    if (rows[DEVICE_TYPE] == "cpu").all() or MACHINE_BEFORE + "gpu_sm_mhz" not in rows:
        return "—"
    runs = rows.drop_duplicates(list(RUN_IDENTITY))
    readings = {clock: pd.concat([runs[MACHINE_BEFORE + "gpu_" + clock], runs[MACHINE_AFTER + "gpu_" + clock]])
                for clock in ("sm_mhz", "mem_mhz")}
    locked = (runs[MACHINE_BEFORE + "gpu_clocks_locked"].map(is_true)
              & runs[MACHINE_AFTER + "gpu_clocks_locked"].map(is_true))
    return (f"SM {_range(readings['sm_mhz'])}, memory {_range(readings['mem_mhz'])} (before and after each run); "
            f"locked in {int(locked.sum())} of {len(runs)} runs")


def _driver_threads(rows: pd.DataFrame) -> str:
    """A CPU driver's threads: LP_NUM_THREADS where set, else one per usable CPU (lavapipe's
    default), with LP_NATIVE_VECTOR_WIDTH where set and the traversal's dispatch."""
    if not (rows[DEVICE_TYPE] == "cpu").all() or MACHINE_BEFORE + "cpus_usable" not in rows:
        return "—"
    threads, width = MACHINE_BEFORE + "lp_num_threads", MACHINE_BEFORE + "lp_native_vector_width"
    text = (f"LP_NUM_THREADS {_values(rows, threads)}" if _set(rows, threads)
            else f"one per usable CPU ({_values(rows, MACHINE_BEFORE + 'cpus_usable')}; LP_NUM_THREADS unset)")
    if _set(rows, width):
        text += f", LP_NATIVE_VECTOR_WIDTH {_values(rows, width)}"
    if "trace_dispatch_workgroups" in rows:
        text += f"; persistent dispatch {_range(rows['trace_dispatch_workgroups'], lambda v: f'{v:.0f}')} workgroups"
    return text


def _set(rows: pd.DataFrame, column: str) -> bool:
    """Whether a variable recorded in column was set for some run."""
    return column in rows and rows[column].notna().any()


def _per_run(rows: pd.DataFrame, column: str) -> pd.Series:
    return rows.drop_duplicates("run_key")[column] if column in rows else pd.Series(dtype=float)


def _share_range(rows: pd.DataFrame, column: str, form: str = "{:.0%}") -> str:
    values = pd.to_numeric(_per_run(rows, column), errors="coerce")
    return _range(values, lambda value: form.format(value)) if values.notna().any() else "not recorded"


def _steal_range(rows: pd.DataFrame) -> str:
    """The share of the machine's CPU time the hypervisor stole over each run's samples."""
    text = _share_range(rows, "steal_share", "{:.1%}")
    limit = pd.to_numeric(_per_run(rows, "max_steal_share"), errors="coerce").dropna()
    return text + (f" per run (unstable above {limit.iloc[0]:.0%})" if not limit.empty else "")


def _rounds_text(rows: pd.DataFrame) -> str:
    """How many runs were measured in interleaved rounds, their repetitions and precision."""
    runs = rows.drop_duplicates("run_key")
    if "rounds_round_set" not in runs or runs["rounds_round_set"].isna().all():
        return "none (each run's repetitions back to back)"
    interleaved = runs[runs["rounds_round_set"].notna()]
    converged = interleaved["rounds_converged"].map(is_true).sum()
    precision = interleaved["rounds_precision"].dropna()
    target = f" to ±{precision.iloc[0]:.0%}" if not precision.empty else ""
    counts = interleaved["rounds_process_count"].dropna() if "rounds_process_count" in interleaved else pd.Series(dtype=float)
    processes = f", each in {_range(counts, lambda v: f'{v:.0f}')} serve processes" if not counts.empty else ""
    return (f"{len(interleaved)} of {len(runs)} runs in {interleaved['rounds_round_set'].nunique()} round sets"
            f"{processes}; "
            f"{_range(interleaved['repetitions_used'], lambda v: f'{v:.0f}')} repetitions; {converged} converged{target}")


def _not_converged(rows: pd.DataFrame) -> str:
    """The interleaved runs whose ratios' 95% intervals stayed wider than the precision."""
    if "rounds_converged" not in rows:
        return "—"
    runs = rows.drop_duplicates("run_key")
    missed = runs[runs["rounds_round_set"].notna() & ~runs["rounds_converged"].map(is_true)]
    if missed.empty:
        return "none"
    varied = varied_parameters(rows)
    listed = [f"{row['scene']}/{row['method']}" + (f" ({configuration_text(row, varied)})" if varied else "")
              + (f" ±{row['rounds_half_width']:.1%}" if pd.notna(row["rounds_half_width"]) else "")
              for _, row in missed.head(UNSTABLE_LISTED).iterrows()]
    more = f", and {len(missed) - len(listed)} more" if len(missed) > len(listed) else ""
    return f"{len(missed)}: " + "; ".join(listed) + more


def _load_range(rows: pd.DataFrame) -> str:
    columns = [MACHINE_BEFORE + "load_1m", MACHINE_AFTER + "load_1m"]
    if not all(column in rows for column in columns):
        return "—"
    return f"{_range(pd.concat([rows[c] for c in columns]), lambda v: f'{v:.2f}')} (before and after each run)"


def _commits(rows: pd.DataFrame) -> str:
    commits = rows.drop_duplicates(["git_commit", "git_dirty"])
    return ", ".join(f"{str(commit)[:12]}{' (uncommitted changes)' if is_true(dirty) else ''}"
                     for commit, dirty in zip(commits["git_commit"], commits["git_dirty"])) or "—"

"""The report's setup section: where the numbers come from (device, driver, commit,
config, dates, sweep size), the scenes, and the runs flagged unstable."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from harness.core_output import (DEVICE_API_VERSION, DEVICE_DRIVER, DEVICE_DRIVER_INFO, DEVICE_NAME, DEVICE_TYPE,
                                 SCENE_PATH, SCENE_SHA256, SCENE_TRIANGLES, VIEW_NAME)
from harness.report.table_model import Cell, Row, Table, cells, triangle_count
from harness.results_query import (RUN_IDENTITY, Study, configuration_text, is_true, scene_order, sources,
                                   varied_parameters)

UNSTABLE_LISTED = 40  # beyond this many, the table says how many more
GAPS_LISTED = 40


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
        "Unstable rows": lambda rows: f"{int(rows['unstable'].map(is_true).sum())} of {len(rows)}",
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


def unstable_table(frame: pd.DataFrame) -> Table:
    """The rows whose repetitions spread wider than the sweep's threshold (their medians
    are in the tables all the same)."""
    flagged = frame[frame["unstable"].map(is_true)].sort_values("spread", ascending=False)
    varied = varied_parameters(frame)
    rows = [Row(cells(row["source"], row["scene"], row["method"], configuration_text(row, varied), row[VIEW_NAME],
                      row["ray_kind"], f"{row['spread']:.0%}"))
            for _, row in flagged.head(UNSTABLE_LISTED).iterrows()]
    if len(flagged) > UNSTABLE_LISTED:
        rows.append(Row((Cell(f"… and {len(flagged) - UNSTABLE_LISTED} more (the results' `unstable` column)",
                              colspan=7),)))
    caption = ("Rows flagged unstable: the range of their repetitions exceeds the sweep's threshold relative to "
               "the median." if rows else "No row is flagged unstable.")
    return Table("Unstable runs", caption, ("Source", "Scene", "Method", "Configuration", "View", "Ray kind",
                                            "Spread"), tuple(rows), labels=6)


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


def _commits(rows: pd.DataFrame) -> str:
    commits = rows.drop_duplicates(["git_commit", "git_dirty"])
    return ", ".join(f"{str(commit)[:12]}{' (uncommitted changes)' if is_true(dirty) else ''}"
                     for commit, dirty in zip(commits["git_commit"], commits["git_dirty"])) or "—"

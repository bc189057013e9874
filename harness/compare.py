"""`python -m harness compare RESULTS_A RESULTS_B`: whether two sweeps of one config agree
(each a results/<sweep> folder, or a --results-dir holding one sweep's folder)
(docs/measurement.md, "Two sweeps that agree"): the study's choices per stage and method,
each Figure 5 ratio side by side with its difference, whether each lies inside the
other's 95% interval and whether the two intervals overlap, the runs whose ratios lie
outside the other's interval, and each folder's unstable runs, stolen CPU share and spread of one build's time over the runs that
used it. Results from before interleaved rounds (no round data) give unpaired intervals
(the ratio of medians, each run resampled on its own), and the comparison says so.

They disagree (exit 1) when a choice differs, a ratio is missing from one, or a ratio
differs by more than the tolerance (relative, default 5%).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
from rich.console import Console
from rich.table import Table

from harness.core_output import BUILD_TOTAL_MS, SCENE_SHA256
from harness.core_parameters import CORE_PARAMETERS
from harness.report.figures import figure5_data
from harness.results_query import RESULTS_FILE, load_results, load_studies

DEFAULT_TOLERANCE = 0.05
KEY = ["scene", "method", "ray_kind"]
# What makes two runs' BVHs the same build: the scene's content, every build parameter and the
# traversal's node layout (which decides the encodings built beside it), and the backend.
BUILD_IDENTITY = (SCENE_SHA256, "backend", "nodes", "traversal", "build_repeat",
                  *(p.name for p in CORE_PARAMETERS.values() if p.stage == "build"))


@dataclass
class Comparison:
    choices: pd.DataFrame  # stage, method, a, b, agree
    ratios: pd.DataFrame  # scene, method, ray_kind, rel_a, rel_b, difference, a_in_b, b_in_a, overlap, paired_*
    folders: pd.DataFrame  # folder, runs, unstable, reasons, steal_median, steal_max, build_spread_median/max
    tolerance: float
    notes: list[str] = field(default_factory=list)

    @property
    def choices_agree(self) -> bool:
        return bool(self.choices["agree"].all()) if not self.choices.empty else True

    @property
    def ratios_agree(self) -> bool:
        return bool((self.ratios["difference"].abs() <= self.tolerance).all()) if not self.ratios.empty else True

    @property
    def agree(self) -> bool:
        return self.choices_agree and self.ratios_agree

    @property
    def outside(self) -> pd.DataFrame:
        return self.ratios[~(self.ratios["a_in_b"] & self.ratios["b_in_a"])]


def sweep_folder(path: Path) -> Path:
    """A results/<sweep> folder, or a --results-dir that holds exactly one sweep's folder."""
    path = Path(path)
    if path.is_dir() and not (path / RESULTS_FILE).exists():
        inside = sorted(folder for folder in path.iterdir() if (folder / RESULTS_FILE).is_file())
        if len(inside) == 1:
            return inside[0]
        if len(inside) > 1:
            raise ValueError(f"{path} holds the results of {len(inside)} sweeps "
                             f"({', '.join(folder.name for folder in inside)}): name one of them")
    return path


def compare(folder_a: Path, folder_b: Path, tolerance: float = DEFAULT_TOLERANCE) -> Comparison:
    folder_a, folder_b = sweep_folder(folder_a), sweep_folder(folder_b)
    frames, studies = [], []
    for folder in (folder_a, folder_b):
        frames.append(load_results([folder]))
        studies.append(load_studies([folder]))
    notes = []
    choices = _choices(studies[0], studies[1])
    if choices.empty:
        notes.append("no study.json in one or both folders: no choices compared")
    figures = [figure5_data(frame, study) for frame, study in zip(frames, studies)]
    if any(figure is None for figure in figures):
        raise ValueError("no binary reference method in one of the results: no Figure 5 ratios to compare")
    a, b = (figure.set_index(KEY) for figure in figures)
    columns = ["rel", "rel_low", "rel_high", "paired"]
    ratios = a[columns].merge(b[columns], left_index=True, right_index=True, how="outer",
                              suffixes=("_a", "_b")).reset_index()
    ratios["difference"] = ratios["rel_b"] / ratios["rel_a"] - 1  # nan (missing in one) counts as beyond tolerance
    ratios["difference"] = ratios["difference"].fillna(np.inf)
    ratios["a_in_b"] = (ratios["rel_a"] >= ratios["rel_low_b"]) & (ratios["rel_a"] <= ratios["rel_high_b"])
    ratios["b_in_a"] = (ratios["rel_b"] >= ratios["rel_low_a"]) & (ratios["rel_b"] <= ratios["rel_high_a"])
    ratios["overlap"] = (ratios["rel_low_a"] <= ratios["rel_high_b"]) & (ratios["rel_low_b"] <= ratios["rel_high_a"])
    for side, label in (("a", folder_a), ("b", folder_b)):
        unpaired = (~ratios[f"paired_{side}"].fillna(False).astype(bool)).sum()
        if unpaired:
            notes.append(f"{label}: {unpaired} of {len(ratios)} ratios unpaired (the method's and the reference's "
                         "runs at their chosen settings were not measured in one round set: a run an earlier stage "
                         "measured, reused by a later one, or results from before rounds); their intervals "
                         "resample each run on its own")
    folders = pd.DataFrame([_folder_summary(folder, frame) for folder, frame in zip((folder_a, folder_b), frames)])
    return Comparison(choices, ratios, folders, tolerance, notes)


def _choices(studies_a: list, studies_b: list) -> pd.DataFrame:
    rows = []
    if not studies_a or not studies_b:
        return pd.DataFrame(columns=["stage", "method", "a", "b", "agree", "tie_a", "tie_b"])
    stages_a = {stage["name"]: stage for stage in studies_a[0].record["stages"]}
    stages_b = {stage["name"]: stage for stage in studies_b[0].record["stages"]}
    for name in dict.fromkeys([*stages_a, *stages_b]):
        chosen_a = stages_a.get(name, {}).get("chosen", {})
        chosen_b = stages_b.get(name, {}).get("chosen", {})
        varied = set(stages_a.get(name, {}).get("varied", [])) | set(stages_b.get(name, {}).get("varied", []))
        for method in dict.fromkeys([*chosen_a, *chosen_b]):
            if method not in varied:
                continue
            value_a, value_b = chosen_a.get(method), chosen_b.get(method)
            rows.append({"stage": name, "method": method, "a": value_a, "b": value_b, "agree": value_a == value_b,
                         "tie_a": method in stages_a.get(name, {}).get("ties", {}),
                         "tie_b": method in stages_b.get(name, {}).get("ties", {})})
    return pd.DataFrame(rows, columns=["stage", "method", "a", "b", "agree", "tie_a", "tie_b"])


def _folder_summary(folder: Path, frame: pd.DataFrame) -> dict:
    runs = frame.drop_duplicates("run_key")
    unstable = frame.groupby("run_key")["unstable"].any() if "unstable" in frame else pd.Series(dtype=bool)
    reasons = (frame.dropna(subset=["unstable_reason"]).drop_duplicates("run_key")["unstable_reason"]
               if "unstable_reason" in frame else pd.Series(dtype=object))
    steal = runs["steal_share"].dropna() if "steal_share" in runs else pd.Series(dtype=float)
    present = [column for column in BUILD_IDENTITY if column in runs.columns]
    spreads = pd.Series(dtype=float)
    if BUILD_TOTAL_MS in runs and present:
        builds = runs.dropna(subset=[BUILD_TOTAL_MS]).groupby(present, dropna=False)[BUILD_TOTAL_MS]
        spreads = (builds.max() / builds.min())[builds.count() > 1]
    return {"folder": str(folder), "runs": len(runs), "unstable": int(unstable.sum()),
            "reasons": "; ".join(sorted(set(reasons)))[:300],
            "steal_median": float(steal.median()) if not steal.empty else np.nan,
            "steal_max": float(steal.max()) if not steal.empty else np.nan,
            "build_spread_median": float(spreads.median()) if not spreads.empty else np.nan,
            "build_spread_max": float(spreads.max()) if not spreads.empty else np.nan}


def print_comparison(comparison: Comparison, console: Console) -> None:
    choices = Table(title="study choices")
    for column in ("stage", "method", "A", "B", ""):
        choices.add_column(column)
    for row in comparison.choices.itertuples():
        tie = " (tie in " + " and ".join(side for side, tied in (("A", row.tie_a), ("B", row.tie_b)) if tied) + ")" \
            if row.tie_a or row.tie_b else ""
        choices.add_row(row.stage, row.method, str(row.a), str(row.b), ("same" if row.agree else "DIFFERENT") + tie)
    console.print(choices)
    ratios = Table(title=f"Figure 5 ratios (tolerance {comparison.tolerance:.0%})")
    for column in ("scene", "method", "rays", "A [95%]", "B [95%]", "B/A-1", "A in B's", "B in A's"):
        ratios.add_column(column)
    for row in comparison.ratios.itertuples():
        ratios.add_row(row.scene, row.method, row.ray_kind, _interval(row.rel_a, row.rel_low_a, row.rel_high_a),
                       _interval(row.rel_b, row.rel_low_b, row.rel_high_b),
                       "missing" if not np.isfinite(row.difference) else f"{row.difference:+.1%}",
                       "yes" if row.a_in_b else "no", "yes" if row.b_in_a else "no")
    console.print(ratios)
    folders = Table(title="each folder")
    for column in ("folder", "runs", "unstable", "steal median", "steal max", "build max/min median",
                   "build max/min worst", "unstable because"):
        folders.add_column(column, overflow="fold")
    for row in comparison.folders.itertuples():
        folders.add_row(row.folder, str(row.runs), str(row.unstable), _share(row.steal_median), _share(row.steal_max),
                        _number(row.build_spread_median), _number(row.build_spread_max), row.reasons or "—")
    console.print(folders)
    for note in comparison.notes:
        console.print(f"note: {note}", highlight=False)
    outside = comparison.outside
    console.print(f"{len(outside)} of {len(comparison.ratios)} ratios outside the other's interval"
                  + (": " + ", ".join(f"{r.scene}/{r.method}/{r.ray_kind}" for r in outside.itertuples())
                     if len(outside) else ""), highlight=False)
    # Two measurements of one true ratio: each inside the other's 95% interval for about 83% of
    # ratios (equal widths), the intervals overlapping for about 99.4%.
    console.print(f"{int(comparison.ratios['overlap'].sum())} of {len(comparison.ratios)} ratios' intervals overlap",
                  highlight=False)
    beyond = (comparison.ratios["difference"].abs() > comparison.tolerance).sum()
    console.print(f"choices {'agree' if comparison.choices_agree else 'DISAGREE'}; {beyond} of "
                  f"{len(comparison.ratios)} ratios differ by more than {comparison.tolerance:.0%}: the sweeps "
                  f"{'agree' if comparison.agree else 'DISAGREE'}", highlight=False)


def _interval(value: float, low: float, high: float) -> str:
    if not np.isfinite(value):
        return "missing"
    return f"{value:.3f} [{low:.3f}, {high:.3f}]"


def _share(value: float) -> str:
    return "—" if not np.isfinite(value) else f"{value:.1%}"


def _number(value: float) -> str:
    return "—" if not np.isfinite(value) else f"{value:.2f}"

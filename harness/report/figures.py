"""The paper's Figure 5 from our results: its data (figure5_data, which the HTML report
draws too) and its matplotlib drawing, SVG for the PDF, PNG for READMEs."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import matplotlib
import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from harness.config.schema import BUILTIN_DEFAULTS
from harness.core_output import RAY_KINDS
from harness.report.paper import PAPER_SOURCE, paper_scene_methods
from harness.results_query import (CONFIGURATION, RUN_IDENTITY, Study, configuration_slice, configuration_text, is_cpu,
                                   is_true, method_order, pooled_mrps, reference_method, run_ratio,
                                   scene_method_summary, scene_order, sources, study_settings)
from harness.stats import summarize, unpaired_ratio

# Fixed ids and no date in the SVG: the same results give the same file.
_REPRODUCIBLE = {"svg.hashsalt": "widebvh", "svg.fonttype": "path"}
# Shown in a bar's details whatever their value; the other parameters where they differ
# from the harness's defaults.
ALWAYS_SHOWN = ("backend", "arity", "language", "kernel", "workgroup", "ct", "ci")
CAPTION = ("The relative MRps (the ratio of MRps to the {reference} variant's of the same scene) of primary and "
           "secondary rays for the wide BVH variants, at each method's best values of the study; error bars: the "
           "95% bootstrap interval of that ratio: of runs measured in one round set, the median of per-round "
           "ratios with the rounds (and serve processes) resampled; of others (a run an earlier stage measured and a "
           "later one reused, or results from before rounds), the ratio of the medians with each run's repetitions "
           "resampled on their own; black diamonds: "
           "the paper's for its scene of the same name. The CPU reference (Embree) has a panel and scale of its own, "
           "so that it does not squeeze the device's bars.")


def figure5_data(frame: pd.DataFrame, studies: Sequence[Study] = ()) -> pd.DataFrame | None:
    """One row per source, scene, method (the reference method left out) and ray kind:
    MRps and its ratio to the reference method (Table 5's numbers), the ratio's interval,
    the run's samples, instability and parameters, whether it is the CPU reference, and
    the paper's ratio. None when no method is binary."""
    reference = reference_method(frame)
    if reference is None:
        return None
    settings = study_settings(studies)
    summary = scene_method_summary(frame, settings)
    chosen = configuration_slice(frame, settings=settings)
    cpu = set(frame.loc[is_cpu(frame), "method"])
    paper = paper_scene_methods().set_index(["scene", "method"])
    records = []
    for kind in RAY_KINDS:
        runs = {key[:3]: run for key, run in chosen[chosen["ray_kind"] == kind].groupby(
            list(RUN_IDENTITY), sort=False, dropna=False)}
        for row in summary.itertuples():
            if row.method == reference:
                continue
            run = runs[(row.source, row.scene, row.method)]
            samples = pooled_mrps(run)
            base = runs.get((row.source, row.scene, reference))
            relative = run_ratio(run, base) if base is not None else unpaired_ratio(samples, [])
            stats = summarize(samples)
            first = run.iloc[0]
            records.append({
                "source": row.source, "scene": row.scene, "method": row.method, "ray_kind": kind,
                "cpu": row.method in cpu, "mrps": getattr(row, kind), "rel": relative.value,
                "rel_low": relative.low, "rel_high": relative.high, "paired": relative.paired, "mrps_low": stats.ci_low, "mrps_high": stats.ci_high,
                "samples": [float(value) for value in samples], "stability": stability_text(first),
                "unstable": is_true(first.get("unstable")), "parameters": parameters_text(first),
                "run_key": str(first["run_key"]),
                "paper_rel": paper[f"{kind}_rel"].get((row.scene, row.method), np.nan)})
    return pd.DataFrame(records)


def stability_text(run: pd.Series) -> str:
    """Whether a run is unstable and why (the store's flag): an interleaved run's
    drift-free interval against the sweep's unstable_half_width, else its samples' range
    over their median against the sweep's threshold."""
    spread, threshold = run.get("spread"), run.get("unstable_threshold")
    if spread is None or pd.isna(spread):
        return "stability not recorded"
    state = "unstable" if is_true(run.get("unstable")) else "stable"
    width, half_width = run.get(f"rounds_own_half_width_{run.get('ray_kind')}"), run.get("unstable_half_width")
    if width is not None and pd.notna(width):
        limit = "" if half_width is None or pd.isna(half_width) else f" (limit ±{half_width:.0%})"
        return (f"{state}: its median without the round set's drift is known to ±{width:.0%}{limit}; "
                f"the samples' range is {spread:.0%} of their median")
    limit = "" if threshold is None or pd.isna(threshold) else f", threshold {threshold:.0%}"
    return f"{state}: the samples' range is {spread:.0%} of their median{limit}"


def parameters_text(run: pd.Series) -> str:
    """The run's configuration: ALWAYS_SHOWN, then every other parameter not at the
    harness's default."""
    shown = [p for p in CONFIGURATION if p in ALWAYS_SHOWN or (p in BUILTIN_DEFAULTS and run[p] != BUILTIN_DEFAULTS[p])]
    return configuration_text(run, shown)


def figure5_relative_mrps(data: pd.DataFrame, frame: pd.DataFrame, out_dir: Path) -> Path:
    """Grouped bars of primary and secondary MRays/s relative to the reference method
    (figure5_data), per scene and method, with their intervals, a row of plots per source,
    the paper's values as markers; the CPU reference (Embree) hatched in a panel of its
    own scale beside each ray kind's. Writes figure5.svg and figure5.png."""
    cpu = [method for method in method_order(frame) if method in set(data.loc[data["cpu"], "method"])]
    device = [method for method in method_order(frame) if method in set(data.loc[~data["cpu"], "method"])]
    scenes = scene_order(frame)
    colors = dict(zip(method_order(frame), matplotlib.colormaps["tab10"].colors * 3))
    panels = [(kind, group) for kind in RAY_KINDS for group in ([device, cpu] if cpu else [device])]
    with matplotlib.rc_context(_REPRODUCIBLE):
        figure = Figure(figsize=(7.5, 2.8 * len(sources(frame))), layout="constrained")
        axes = figure.subplots(len(sources(frame)), len(panels), squeeze=False,
                               # a CPU panel of one method still as wide as its two-line title
                               gridspec_kw={"width_ratios": [max(len(group), 2) + 1 for _, group in panels]})
        for row, source in enumerate(sources(frame)):
            ours = data[data["source"] == source].set_index(["scene", "method", "ray_kind"])
            for column, (kind, methods) in enumerate(panels):
                plot = axes[row][column]
                width = 0.8 / max(len(methods), 1)
                for index, method in enumerate(methods):
                    x = np.arange(len(scenes)) + (index - (len(methods) - 1) / 2) * width
                    keys = [(scene, method, kind) for scene in scenes]
                    value = np.array([ours["rel"].get(key, np.nan) for key in keys], dtype=float)
                    error = np.array([[value[i] - ours["rel_low"].get(key, np.nan),
                                       ours["rel_high"].get(key, np.nan) - value[i]] for i, key in enumerate(keys)]).T
                    on_cpu = method in cpu
                    plot.bar(x, value, width, yerr=np.clip(error, 0, None), error_kw={"linewidth": 0.6},
                             color=colors[method], label=f"{method} (CPU)" if on_cpu else method,
                             hatch="//" if on_cpu else None, edgecolor="white" if on_cpu else None, capsize=1.5)
                    plot.plot(x, [ours["paper_rel"].get(key, np.nan) for key in keys], "D", color="black",
                              markersize=3)
                plot.axhline(1.0, color="black", linewidth=0.8)
                plot.set_xticks(range(len(scenes)), scenes, rotation=30, ha="right", rotation_mode="anchor",
                                fontsize=6)
                plot.set_title(f"{kind} rays" + ("\nCPU, own scale" if methods is cpu else ""), fontsize=7)
                plot.tick_params(axis="y", labelsize=7)
                if column == 0:
                    plot.set_ylabel(f"{source}\nMRps relative to {reference_method(frame)}", fontsize=7)
            gpu_axes = [axes[row][c] for c, (_, methods) in enumerate(panels) if methods is device]
            for plot in gpu_axes[1:]:
                plot.sharey(gpu_axes[0])
        handles, labels = [], []
        for plot in axes[0]:
            for handle, label in zip(*plot.get_legend_handles_labels()):
                if label not in labels:
                    handles.append(handle)
                    labels.append(label)
        handles.append(Line2D([], [], marker="D", linestyle="", color="black", markersize=3))
        labels.append(PAPER_SOURCE)
        figure.legend(handles, labels, loc="outside lower center", ncols=min(len(labels), 5), fontsize=7,
                      frameon=False)
        out_dir.mkdir(parents=True, exist_ok=True)
        svg = out_dir / "figure5.svg"
        figure.savefig(svg, metadata={"Date": None})
        figure.savefig(out_dir / "figure5.png", dpi=150)
    return svg

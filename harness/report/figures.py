"""The paper's Figure 5 from our results (matplotlib): SVG for the PDF, PNG for READMEs."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import matplotlib
import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from harness.core_output import RAY_KINDS
from harness.report.paper import PAPER_SOURCE, paper_scene_methods
from harness.results_query import (Study, is_cpu, method_order, reference_method, scene_method_summary, scene_order,
                                   sources, study_settings)

# Fixed ids and no date in the SVG: the same results give the same file.
_REPRODUCIBLE = {"svg.hashsalt": "widebvh", "svg.fonttype": "path"}


def figure5_relative_mrps(frame, out_dir: Path, studies: Sequence[Study] = ()) -> Path | None:
    """Grouped bars of primary and secondary MRays/s relative to Binary, per scene and
    method, a row of plots per source, with the paper's values as markers where it has the
    scene, at each method's best values of a study (else the reference configuration);
    the CPU reference (Embree) hatched. Writes figure5.svg and figure5.png; None when no
    method is binary."""
    reference = reference_method(frame)
    if reference is None:
        return None
    summary = scene_method_summary(frame, study_settings(studies))
    cpu = set(frame.loc[is_cpu(frame), "method"])
    paper = paper_scene_methods().set_index(["scene", "method"])
    methods = [method for method in method_order(frame) if method != reference]
    scenes = scene_order(frame)
    colors = matplotlib.colormaps["tab10"].colors
    width = 0.8 / max(len(methods), 1)
    with matplotlib.rc_context(_REPRODUCIBLE):
        figure = Figure(figsize=(7.5, 2.8 * len(sources(frame))), layout="constrained")
        axes = figure.subplots(len(sources(frame)), len(RAY_KINDS), squeeze=False, sharey=True)
        for row, source in enumerate(sources(frame)):
            ours = summary[summary["source"] == source].set_index(["scene", "method"])
            for column, kind in enumerate(RAY_KINDS):
                plot = axes[row][column]
                for index, method in enumerate(methods):
                    x = np.arange(len(scenes)) + (index - (len(methods) - 1) / 2) * width
                    plot.bar(x, [ours[f"{kind}_rel"].get((scene, method), np.nan) for scene in scenes], width,
                             color=colors[index % len(colors)], label=f"{method} (CPU)" if method in cpu else method,
                             hatch="//" if method in cpu else None, edgecolor="white" if method in cpu else None)
                    plot.plot(x, [paper[f"{kind}_rel"].get((scene, method), np.nan) for scene in scenes], "D",
                              color="black", markersize=3)
                plot.axhline(1.0, color="black", linewidth=0.8)
                plot.set_xticks(range(len(scenes)), scenes, rotation=15, fontsize=7)
                plot.set_title(f"{kind} rays, {source}", fontsize=8)
                plot.tick_params(axis="y", labelsize=7)
                if column == 0:
                    plot.set_ylabel(f"MRps relative to {reference}", fontsize=7)
        handles, labels = axes[0][0].get_legend_handles_labels()
        handles.append(Line2D([], [], marker="D", linestyle="", color="black", markersize=3))
        labels.append(PAPER_SOURCE)
        figure.legend(handles, labels, loc="outside lower center", ncols=len(labels), fontsize=7, frameon=False)
        out_dir.mkdir(parents=True, exist_ok=True)
        svg = out_dir / "figure5.svg"
        figure.savefig(svg, metadata={"Date": None})
        figure.savefig(out_dir / "figure5.png", dpi=150)
    return svg

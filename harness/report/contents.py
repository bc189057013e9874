"""What a report shows, computed once from the results: its tables (table_model.Table),
Figure 5's data, the pictures and the study's choices. The PDF (document.py) and the HTML
page (html_page.py) are both written from one ReportContents, so that they show the same
numbers."""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import pandas as pd

from harness.core_output import SCENE_PATH
from harness.report.bvhviz import CAPTION as BVH_CAPTION, bvh_picture
from harness.report.figures import figure5_data, figure5_relative_mrps
from harness.report.render import render_caption, scene_renders
from harness.report.setup_section import (compile_table, gaps_table, machine_warnings, scenes_table, setup_table,
                                          unstable_table, write_unstable_csv)
from harness.report.study_section import study_choices_table, study_runs_table
from harness.report.table_model import Table
from harness.report.tables import (DRIVER_BACKEND, DRIVER_STRUCTURE, table1_resources, table2_ct, table3_workgroups,
                                   table4_kernel_modes, table5_results)
from harness.results_query import (load_pictures, load_results, load_statuses, load_studies, reference_method, resolve,
                                   scene_order, sources)


@dataclass(frozen=True)
class ReportContents:
    name: str  # the report's file stem
    results: tuple[Path, ...]
    sources: list[str]  # the devices, in the order their results were given
    frame: pd.DataFrame
    setup: Table
    warnings: list[str]
    scenes: Table
    compile_times: Table
    unstable: Table
    gaps: Table
    renders: dict[str, Path | None]
    renders_caption: str
    bvh_pictures: dict[str, Path | None]
    bvh_caption: str
    table5: Table
    figure5: pd.DataFrame | None  # figures.figure5_data; None without a binary method
    figure5_svg: Path | None
    reference_method: str | None
    table2: Table
    table3: Table
    table4: Table
    table1: Table
    study_choices: Table
    study_runs: Table


def generated_dir(output: Path) -> Path:
    """reports/NAME.pdf (or .html) -> reports/generated/NAME/."""
    return output.parent / "generated" / output.stem


def unstable_csv(output: Path) -> Path:
    """reports/NAME.pdf (or .html) -> reports/NAME_unstable.csv: every unstable run."""
    return output.with_name(f"{output.stem}_unstable.csv")


def report_contents(results: Sequence[Path], output: Path) -> ReportContents:
    """Reads the results (running nothing), writes the pictures and Figure 5 into the
    generated folder of output (emptied first: no stale figure outlives its results) and
    every unstable run to the CSV beside output."""
    frame = load_results(results)
    studies = load_studies(results)
    folder = generated_dir(output)
    if folder.exists():
        shutil.rmtree(folder)
    folder.mkdir(parents=True)
    figure5 = figure5_data(frame, studies)
    pictures_rendered = load_pictures(results)
    bvh = {}
    for scene in scene_order(frame):
        ply = resolve(frame.loc[frame["scene"] == scene, SCENE_PATH].iloc[0])
        bvh[scene] = None if ply is None else bvh_picture(ply, folder / "bvh" / f"{scene}.png")
    return ReportContents(
        name=output.stem, results=tuple(Path(path) for path in results), sources=sources(frame), frame=frame,
        setup=setup_table(frame), warnings=machine_warnings(frame), scenes=scenes_table(frame),
        compile_times=compile_table(frame),
        unstable=unstable_table(frame, write_unstable_csv(frame, unstable_csv(output)).name),
        gaps=gaps_table(load_statuses(results), studies, frame),
        renders=scene_renders(frame, folder / "renders", pictures_rendered),
        renders_caption=render_caption(bool(pictures_rendered)),
        bvh_pictures=bvh,
        bvh_caption=(f"The scenes with the boxes of one tree level ({BVH_CAPTION}; the core's tree is PLOC++, "
                     "collapsed and widened)." + driver_structures_note(frame)),
        table5=table5_results(frame, studies), figure5=figure5,
        figure5_svg=None if figure5 is None else figure5_relative_mrps(figure5, frame, folder),
        reference_method=reference_method(frame),
        table2=table2_ct(frame, studies), table3=table3_workgroups(frame, studies),
        table4=table4_kernel_modes(frame, studies), table1=table1_resources(frame, studies),
        study_choices=study_choices_table(studies), study_runs=study_runs_table(studies, frame))


def driver_structures_note(frame: pd.DataFrame) -> str:
    """What the BVH caption says of methods whose structure the driver builds (backend
    ray_query): opaque, so there is no picture of it."""
    methods = sorted(frame.loc[frame["backend"] == DRIVER_BACKEND, "method"].unique())
    return f" {', '.join(methods)}: {DRIVER_STRUCTURE} (its acceleration structures), so no picture." if methods else ""

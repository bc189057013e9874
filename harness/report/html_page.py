"""The interactive report: one self-contained HTML file (BokehJS, the page's script, the
data and the pictures inlined; it opens from disk with no server and no network) with
every table of the PDF, sortable and filterable, Figure 5 drawn with Bokeh (error bars,
a run's details on hover, the CPU reference on its own scale), the study's choices and
the runs behind them, and a toggle per device (source).

Bokeh, because its wheel ships BokehJS and inlines it (Resources(mode="inline")) in about
1.3 MB: Plotly's offline bundle alone is 4.8 MB, which would leave nothing of the demo's
5 MB for data and pictures. The tables are plain HTML (the PDF's cells, bold, red and
colspans kept) sorted and filtered by reports/templates/report.js."""

from __future__ import annotations

import base64
import html
import io
import re
from pathlib import Path

import jinja2
from markupsafe import Markup
import pandas as pd
from bokeh.embed import components
from bokeh.layouts import column, row as bokeh_row
from bokeh.models import ColumnDataSource, FactorRange, HoverTool, Legend, Span, Whisker
from bokeh.plotting import figure as bokeh_figure
from bokeh.resources import Resources
from PIL import Image

from harness.core_output import RAY_KINDS
from harness.report.contents import ReportContents
from harness.report.figures import CAPTION as FIGURE5_CAPTION
from harness.report.paper import PAPER, PAPER_SOURCE
from harness.report.table_model import Table
from harness.results_query import method_order, scene_order

TEMPLATES = Path(__file__).resolve().parents[2] / "reports" / "templates"
PICTURE_WIDTH = 480  # pixels: sharp in a three-column grid, small inlined
PICTURE_QUALITY = 82  # WebP
# A label column gets a filter of its values when it has at least two and at most this many,
# none longer than FILTER_TEXT (long texts, like a configuration, the text filter finds).
MOST_FILTER_VALUES = 60
FILTER_TEXT = 40
PALETTE = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22",
           "#17becf")
TOOLTIP = """
<div class="wbvh-tooltip">
  <b>@method</b> · @scene · @ray_kind rays · @source<br>
  relative to @reference: <b>@rel{0.000}</b> (95% interval @rel_low{0.000}–@rel_high{0.000})<br>
  MRps: @mrps{0.00} (95% interval @mrps_low{0.00}–@mrps_high{0.00})<br>
  samples (MRps, one per repetition): @samples_text<br>
  @stability<br>
  parameters: @parameters<br>
  run key: @run_key_short
</div>"""


def write_html(contents: ReportContents, output: Path) -> Path:
    """Writes the page to output."""
    script, figures = figure5_components(contents)
    environment = jinja2.Environment(loader=jinja2.FileSystemLoader(TEMPLATES), autoescape=True,
                                     undefined=jinja2.StrictUndefined)
    page = environment.get_template("report.html.j2").render(
        title=f"Wide BVH benchmark report: {contents.name}", paper=PAPER, paper_source=PAPER_SOURCE,
        results=[str(path) for path in contents.results], sources=contents.sources,
        warnings=contents.warnings,
        setup_tables=[_section(table, anchor) for table, anchor in (
            (contents.setup, "setup"), (contents.scenes, "scenes"), (contents.compile_times, "compile"),
            (contents.unstable, "unstable"), (contents.gaps, "gaps"))],
        renders=pictures(contents.renders), renders_caption=contents.renders_caption,
        bvh=pictures(contents.bvh_pictures), bvh_caption=contents.bvh_caption,
        table5=_section(contents.table5, "table5"),
        figure5_caption=FIGURE5_CAPTION.format(reference=contents.reference_method),
        figures={source: Markup(div) for source, div in figures.items()},
        study_tables=[_section(contents.study_choices, "study"), _section(contents.study_runs, "study-runs")],
        parameter_tables=[_section(table, anchor) for table, anchor in (
            (contents.table2, "table2"), (contents.table3, "table3"), (contents.table4, "table4"),
            (contents.table1, "table1"))],
        bokeh_js=Markup(Resources(mode="inline", components=["bokeh"]).render_js()),
        figure5_script=Markup(script),
        style=Markup((TEMPLATES / "report.css").read_text()),
        page_script=Markup((TEMPLATES / "report.js").read_text()))
    output.parent.mkdir(parents=True, exist_ok=True)
    output.write_text(page)
    return output


def html_table(table: Table, anchor: str) -> str:
    """The table as a <table> of the model's cells (bold, red, colspans and the paper's
    rows kept; merged columns repeat their value on every row, so that any row sorts and
    filters alone), its caption above. A row carries its source (data-source) where the
    table has a Source column; the setup table's columns are the sources."""
    source_column = table.header.index("Source") if "Source" in table.header else None
    by_column = table.title == "Setup"
    head = "".join(
        f'<th scope="col"{_source_attribute(text) if by_column and index else ""}>{html.escape(text)}</th>'
        for index, text in enumerate(table.header))
    body = []
    for row in table.rows:
        cells, position = [], 0
        for cell in row.cells:
            classes = [name for name, on in (("best", cell.bold), ("alarm", cell.alarm),
                                             ("number", position >= table.labels)) if on]
            attributes = (f' class="{" ".join(classes)}"' if classes else "") + (
                f' colspan="{cell.colspan}"' if cell.colspan > 1 else "") + (
                _source_attribute(table.header[position]) if by_column and position else "")
            cells.append(f"<td{attributes}>{html.escape(cell.text)}</td>")
            position += cell.colspan
        source = (_source_attribute(row.cells[source_column].text)
                  if source_column is not None and source_column < len(row.cells) else "")
        paper = ' class="paper"' if row.paper else ""
        body.append(f"<tr{paper}{source}>{''.join(cells)}</tr>")
    filters = [] if by_column else [index for index in range(min(table.labels, len(table.header)))
                                    if _filterable({row.cells[index].text for row in table.rows
                                                    if index < len(row.cells)})]
    # A table without rows (its caption says why) has nothing to sort or filter.
    interactive = f' data-filters="{",".join(map(str, filters))}"' if table.rows else ""
    return (f'<figure class="report-table" id="{anchor}">'
            f"<figcaption><b>{html.escape(table.title)}.</b> {caption_html(table.caption)}</figcaption>"
            f"<table{interactive}>"
            f"<thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table></figure>")


def _filterable(values: set[str]) -> bool:
    return 2 <= len(values) <= MOST_FILTER_VALUES and max(map(len, values)) <= FILTER_TEXT


def _section(table: Table, anchor: str) -> Markup:
    return Markup(html_table(table, anchor))


def _source_attribute(source: str) -> str:
    return f' data-source="{html.escape(source, quote=True)}"'


def caption_html(caption: str) -> str:
    """A table caption's Typst markup as HTML: `code`, $c_t$ as c with subscript t."""
    text = html.escape(caption)
    text = re.sub(r"`([^`]*)`", r"<code>\1</code>", text)
    text = re.sub(r"\$([A-Za-z])_([A-Za-z])\$", r"\1<sub>\2</sub>", text)
    return text.replace("$", "")


def pictures(images: dict[str, Path | None]) -> list[tuple[str, str | None]]:
    """(scene, data URI or None) per picture: scaled to PICTURE_WIDTH and WebP-encoded."""
    return [(scene, None if path is None else data_uri(path)) for scene, path in images.items()]


def data_uri(path: Path) -> str:
    with Image.open(path) as image:
        image = image.convert("RGB")
        if image.width > PICTURE_WIDTH:
            image = image.resize((PICTURE_WIDTH, round(image.height * PICTURE_WIDTH / image.width)),
                                 Image.Resampling.LANCZOS)
        encoded = io.BytesIO()
        image.save(encoded, "WEBP", quality=PICTURE_QUALITY)
    return "data:image/webp;base64," + base64.b64encode(encoded.getvalue()).decode()


def figure5_sources(contents: ReportContents) -> dict[str, pd.DataFrame]:
    """Figure 5's data per source, in the columns the bars and their hover read."""
    data = contents.figure5
    if data is None:
        return {}
    data = data.assign(
        samples_text=[", ".join(f"{value:.2f}" for value in samples) + f" ({len(samples)})"
                      for samples in data["samples"]],
        run_key_short=data["run_key"].str[:12], reference=contents.reference_method,
        x=list(zip(data["scene"], data["method"])))
    return {source: data[data["source"] == source].drop(columns=["samples"]) for source in contents.sources}


def figure5_components(contents: ReportContents) -> tuple[str, dict[str, str]]:
    """Bokeh's script and one div per source: per ray kind, the device's methods (bars per
    scene and method with their intervals, the paper's values as diamonds, the line at 1)
    and beside it the CPU reference on its own scale."""
    per_source = figure5_sources(contents)
    if not per_source:
        return "", {}
    frame = contents.frame
    scenes = scene_order(frame)
    colors = {method: PALETTE[index % len(PALETTE)] for index, method in enumerate(method_order(frame))}
    layouts = {}
    for source, data in per_source.items():
        rows = []
        for kind in RAY_KINDS:
            of_kind = data[data["ray_kind"] == kind]
            panels = []
            for on_cpu in (False, True):
                bars = of_kind[of_kind["cpu"] == on_cpu]
                if bars.empty:
                    continue
                methods = [method for method in method_order(frame) if method in set(bars["method"])]
                panels.append(_bars(bars.assign(color=bars["method"].map(colors)), scenes, methods,
                                    f"{kind} rays, {'CPU, own scale' if on_cpu else source}",
                                    contents.reference_method, name=f"figure5 {source} {kind} {'cpu' if on_cpu else 'device'}",
                                    width=160 + 70 * len(scenes) * len(methods) if on_cpu else 900))
            rows.append(bokeh_row(*panels))
        layouts[source] = column(*rows)
    return components(layouts)


def _bars(data: pd.DataFrame, scenes: list[str], methods: list[str], title: str, reference: str | None, name: str,
          width: int):
    factors = [(scene, method) for scene in scenes for method in methods]
    plot = bokeh_figure(x_range=FactorRange(*factors), height=340, width=width, title=title, name=name,
                        toolbar_location="right", tools="pan,wheel_zoom,box_zoom,reset,save",
                        y_axis_label=f"MRps relative to {reference}")
    source = ColumnDataSource(_columns(data), name=f"{name} data")
    bars = plot.vbar(x="x", top="rel", width=0.8, source=source, fill_color="color", line_color="color",
                     hatch_pattern="/" if data["cpu"].all() else " ", hatch_color="white", name=f"{name} bars")
    plot.add_layout(Whisker(base="x", lower="rel_low", upper="rel_high", source=source, line_width=1))
    paper = data[data["paper_rel"].notna()]
    if not paper.empty:
        diamonds = plot.scatter(x="x", y="paper_rel", marker="diamond", size=9, color="black",
                                source=ColumnDataSource(_columns(paper[["x", "paper_rel"]])))
        plot.add_layout(Legend(items=[(PAPER_SOURCE, [diamonds])], orientation="horizontal"), "above")
    plot.add_layout(Span(location=1.0, dimension="width", line_color="black", line_width=1))
    plot.add_tools(HoverTool(renderers=[bars], tooltips=TOOLTIP))
    plot.xaxis.major_label_orientation = 1.0
    plot.xgrid.grid_line_color = None
    plot.y_range.start = 0
    return plot


def _columns(data: pd.DataFrame) -> dict[str, list]:
    """A frame's columns as lists: what a ColumnDataSource holds (without the index)."""
    return {name: data[name].tolist() for name in data.columns}

"""The interactive HTML report beside the PDF, on the results fixture with a CPU reference
and a staged study, and a second device: every table of the PDF with the same cells as
the Typst source the PDF is compiled from, Figure 5's bars with Table 5's ratios, one
self-contained file; then the page in a real browser (Debian's chromium, headless, through
chromedriver): no console errors, tables sort and filter, devices toggle, a hover shows
a run's details, screenshots kept under build/test-artifacts/."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
import tempfile
import time
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from harness.report.contents import generated_dir, report_contents
from harness.report.document import write_pdf
from harness.report.html_page import figure5_sources, write_html
from harness.report.table_model import Cell, Row, Table, ratio
from harness.stats import ratio_interval
from tests.report_inputs import EMBREE_SPEEDUP, FIXTURE, LLVMPIPE, second_device, with_embree_and_study

REPO = Path(__file__).resolve().parent.parent
ARTIFACTS = REPO / "build" / "test-artifacts"
FIXTURE_GPU = "Fixture GPU (synthetic numbers)"
CHROMIUM, CHROMEDRIVER = Path("/usr/bin/chromium"), Path("/usr/bin/chromedriver")


@pytest.fixture(scope="module")
def reports(tmp_path_factory):
    """(contents, PDF, HTML page) of one report on the fixture with Embree and a study,
    and the fixture on a CPU driver."""
    folder = tmp_path_factory.mktemp("html")
    results = [with_embree_and_study(folder / "gpu"), second_device(folder / "llvmpipe")]
    with pytest.MonkeyPatch.context() as patch:
        patch.chdir(REPO)  # results name their files relative to where the sweep ran
        contents = report_contents(results, folder / "both.pdf")
        pdf, page = write_pdf(contents, folder / "both.pdf"), write_html(contents, folder / "both.html")
    return contents, pdf, page


class PageTables(HTMLParser):
    """Every report table of a page: title -> (header texts, rows of cell texts)."""

    def __init__(self):
        super().__init__()
        self.tables: dict[str, tuple[list[str], list[list[str]]]] = {}
        self._title = self._text = None
        self._in_bold = False

    def handle_starttag(self, tag, attrs):
        if tag == "figure" and "report-table" in dict(attrs).get("class", ""):
            self._title, self._header, self._rows = "", [], []
        elif self._title is not None:
            if tag == "b" and not self._title:
                self._in_bold = True
            elif tag == "tr":
                self._rows.append([])
            elif tag in ("th", "td"):
                self._text = ""

    def handle_endtag(self, tag):
        if self._title is None:
            return
        if tag == "b":
            self._in_bold = False
        elif tag in ("th", "td") and self._text is not None:
            (self._header if tag == "th" else self._rows[-1]).append(self._text)
            self._text = None
        elif tag == "figure":
            self.tables[self._title.removesuffix(".")] = (self._header, [row for row in self._rows if row])
            self._title = None

    def handle_data(self, data):
        if self._in_bold:
            self._title += data
        elif self._text is not None:
            self._text += data


def typst_tables(source: str) -> dict[str, list[str]]:
    """Every table figure of the Typst source: title -> its string literals in order
    (header, then the cells; a merged column's cell once per span)."""
    tables = {}
    for figure in source.split("#figure(kind: table")[1:]:
        title = re.search(r"caption: \[\*(.+?)\.\*", figure).group(1)
        body = figure.split("results-table(", 1)[1].split("\n\n", 1)[0]  # the document's parts: one a paragraph
        tables[title] = [re.sub(r"\\(.)", lambda m: {"n": "\n"}.get(m.group(1), m.group(1)), text)
                         for text in re.findall(r'"((?:[^"\\]|\\.)*)"', body)]
    return tables


def test_every_table_of_the_pdf_is_in_the_page_with_the_same_cells(reports):
    """The page's cells, with a merged column's repeats dropped as the PDF spans them,
    are the strings the PDF's Typst source holds, table for table."""
    contents, pdf, page = reports
    merged = {table.title: table.merged for table in vars(contents).values() if isinstance(table, Table)}
    typst = typst_tables((generated_dir(pdf) / "main.typ").read_text())
    parser = PageTables()
    parser.feed(page.read_text())
    assert set(typst) == {"Setup", "Scenes", "Compile and build times", "Unstable runs", "Gaps", "Table 5",
                          "Table 2", "Table 3", "Table 4", "Table 1"}
    for title, strings in typst.items():
        header, rows = parser.tables[title]
        shown = list(header)
        for index, row in enumerate(rows):
            for column, text in enumerate(row):
                spanned = column < merged[title] and index and rows[index - 1][:column + 1] == row[:column + 1]
                if not spanned:
                    shown.append(text)
        assert shown == strings, title
    assert len(parser.tables["Table 5"][1]) > 20  # the study's methods, Embree and the paper's, on both devices
    choices = parser.tables["Study"][1]  # the page's own tables: the study's choices and the runs behind them
    assert {row[0] for row in choices} == {FIXTURE_GPU} and {row[1] for row in choices} == {"ct"}
    assert len(parser.tables["Study runs"][1]) == 5 * 2 * 6  # methods x scenes x c_t values


def test_figure5s_bars_are_table5s_ratios_with_intervals_and_embree_on_its_own(reports):
    """Each bar of the page's Figure 5 is the ratio Table 5 shows in parentheses for its
    source, scene and method; its interval holds it; Embree's bars (6x Binary) are in
    panels of their own, apart from the device's."""
    contents, _, page = reports
    table5 = {(row.cells[0].text.split(" (")[0], row.cells[1].text, row.cells[2].text): row
              for row in contents.table5.rows if not row.paper}
    columns = {"primary": contents.table5.header.index("Primary rays (MRps)"),
               "secondary": contents.table5.header.index("Secondary rays (MRps)")}
    bars = 0
    for source, data in figure5_sources(contents).items():
        for bar in data.itertuples():
            cell = logical_cell(table5[(bar.scene, bar.method, source)], columns[bar.ray_kind])
            assert cell.text.endswith(f"({ratio(bar.rel)})"), (bar.scene, bar.method, bar.ray_kind)
            assert bar.rel_low <= bar.rel <= bar.rel_high
            bars += 1
    embree = contents.figure5[contents.figure5["method"] == "Embree"]
    assert embree["cpu"].all() and embree["rel"].round(6).eq(EMBREE_SPEEDUP).all()
    assert bars == len(contents.figure5) > 0
    text = page.read_text()
    assert "figure5 Fixture GPU (synthetic numbers) primary cpu" in text
    assert "figure5 Fixture GPU (synthetic numbers) primary device" in text


def test_a_ratios_interval_holds_the_ratio_of_medians_within_the_samples_extremes():
    samples, reference = [110.0, 121.0, 115.0, 118.0], [100.0, 104.0, 98.0]
    low, high = ratio_interval(samples, reference)
    assert min(samples) / max(reference) <= low <= np.median(samples) / np.median(reference) <= high
    assert high <= max(samples) / min(reference)
    assert ratio_interval(samples, reference) == (low, high)  # a fixed bootstrap seed
    assert ratio_interval([6.0, 6.0], [1.0, 1.0, 1.0]) == (6.0, 6.0)
    assert all(np.isnan(ratio_interval([1.0], [])))


def logical_cell(row: Row, column: int) -> Cell:
    """The cell of a row that covers a header column (a cell may span several)."""
    position = 0
    for cell in row.cells:
        position += cell.colspan
        if column < position:
            return cell
    raise IndexError(column)


def test_the_page_is_one_file_that_needs_no_network(reports):
    _, _, page = reports
    text = page.read_text()
    markup = re.sub(r"<script[^>]*>.*?</script>", "<script></script>", text, flags=re.DOTALL)
    assert not re.search(r"""(src|href)=["'](?!data:|#)""", markup), "the page loads a file"
    assert "<link" not in markup
    assert not any("src=" in tag for tag in re.findall(r"<script\b[^>]*>", text))  # every script inline
    assert "BEGIN bokeh.min.js" in text  # BokehJS inlined (what it would fetch at run time, the browser test sees)
    assert text.count('src="data:image/webp;base64,') == 4  # renders and BVH pictures of both scenes
    assert page.stat().st_size < 5_000_000


def test_the_command_writes_the_page_and_refuses_other_outputs(tmp_path):
    done = subprocess.run([sys.executable, "-m", "harness", "report", str(FIXTURE), "-o", str(tmp_path / "r.html")],
                          cwd=REPO, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "r.html").read_text().startswith("<!DOCTYPE html>") and not (tmp_path / "r.pdf").exists()
    for outputs, message in ((["r.txt"], "a report is .pdf or .html, not .txt"),
                             (["r.pdf", "s.html"], "the outputs of one report differ in their suffix only")):
        refused = subprocess.run([sys.executable, "-m", "harness", "report", str(FIXTURE),
                                  *(part for name in outputs for part in ("-o", str(tmp_path / name)))],
                                 cwd=REPO, capture_output=True, text=True, timeout=120)
        assert refused.returncode == 1 and message in refused.stderr


# --- In a real browser ---------------------------------------------------------------

@pytest.fixture(scope="module")
def browser():
    """Headless chromium through Debian's chromedriver (Selenium Manager never runs: the
    driver and browser are named), with the browser's console log kept."""
    if not (CHROMIUM.is_file() and CHROMEDRIVER.is_file()):
        pytest.fail("chromium and chromium-driver are not installed: make setup installs them (tools/setup.sh)")
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    profile = tempfile.mkdtemp(prefix="wbvh-chromium-")
    options = webdriver.ChromeOptions()
    options.binary_location = str(CHROMIUM)
    for flag in ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync",
                 "--window-size=1400,1000", f"--user-data-dir={profile}"):
        options.add_argument(flag)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(str(CHROMEDRIVER)), options=options)
    yield driver
    driver.quit()
    shutil.rmtree(profile, ignore_errors=True)


@pytest.fixture(scope="module")
def loaded(browser, reports):
    """The page loaded from disk and BokehJS done drawing Figure 5."""
    _, _, page = reports
    browser.get(page.as_uri())
    wait_for(browser, "return window.Bokeh !== undefined && Bokeh.documents.length > 0 && "
                      "Bokeh.index.roots.length > 0")
    return browser


def wait_for(driver, script: str, *arguments, timeout_s: float = 20):
    """The first truthy value the script returns, polled."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = driver.execute_script(script, *arguments)
        if value:
            return value
        time.sleep(0.1)
    raise AssertionError(f"not within {timeout_s} s: {script}")


def keep_screenshot(driver, name: str, capsys) -> Path:
    """Saves a screenshot under ARTIFACTS and prints its path past pytest's capture."""
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    path = ARTIFACTS / name
    driver.save_screenshot(str(path))
    with capsys.disabled():
        print(f"\nscreenshot: {path}")
    return path


def visible_rows(driver, anchor: str) -> list[list[str]]:
    return driver.execute_script(
        "return Array.from(document.querySelectorAll(`#${arguments[0]} tbody tr`)).filter(row => !row.hidden)"
        ".map(row => Array.from(row.cells).map(cell => cell.textContent))", anchor)


def test_the_page_renders_without_console_errors_or_network(loaded, reports, capsys):
    errors = [entry for entry in loaded.get_log("browser") if entry["level"] in ("SEVERE", "WARNING")]
    assert not errors, errors
    fetched = loaded.execute_script("return performance.getEntriesByType('resource').map(entry => entry.name)"
                                    ".filter(name => !name.startsWith('data:'))")
    assert fetched == []
    drawn = loaded.execute_script("""
        return [...Bokeh.documents[0].all_models].filter(model => (model.name || "").endsWith(" bars"))
          .map(model => [model.name, Bokeh.index.find_one(model)?.glyph.sx.length, model.data_source.data.rel.length]);
        """)
    # Per ray kind a panel of the device's methods, and on the fixture GPU one of its CPU reference.
    assert len(drawn) == 2 * 2 + 2 and all(bars == rows > 0 for _, bars, rows in drawn), drawn
    # The bars the browser holds are the report's Figure 5 data, bar for bar.
    shown = loaded.execute_script("""
        return [...Bokeh.documents[0].all_models].filter(model => (model.name || "").endsWith(" bars"))
          .flatMap(model => { const data = model.data_source.data;
                              return data.rel.map((rel, i) => [data.source[i], data.scene[i], data.method[i],
                                                               data.ray_kind[i], rel, data.rel_low[i]]); });""")
    figure5 = reports[0].figure5
    assert sorted(map(tuple, shown)) == sorted(figure5[["source", "scene", "method", "ray_kind", "rel",
                                                        "rel_low"]].itertuples(index=False, name=None))
    loaded.set_window_size(1400, loaded.execute_script("return document.body.scrollHeight"))
    keep_screenshot(loaded, "html-report-page.png", capsys)
    loaded.set_window_size(1400, 1000)


def test_a_table_sorts_by_a_column_and_filters_by_method_and_text(loaded, capsys):
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import Select

    header = loaded.find_element(By.XPATH, "//*[@id='table5']//th[text()='Primary rays (MRps)']")
    loaded.execute_script("arguments[0].scrollIntoView({block: 'center'})", header)
    header.click()
    primary = [float(row[6].split()[0]) for row in visible_rows(loaded, "table5") if len(row) == 8]
    assert primary == sorted(primary) and len(primary) > 10
    header.click()
    primary = [float(row[6].split()[0]) for row in visible_rows(loaded, "table5") if len(row) == 8]
    assert primary == sorted(primary, reverse=True)
    assert header.get_attribute("aria-sort") == "descending"

    Select(loaded.find_element(By.CSS_SELECTOR, "#table5 select[aria-label='Method']")).select_by_value("Wide4")
    rows = visible_rows(loaded, "table5")
    assert rows and {row[1] for row in rows} == {"Wide4"}
    search = loaded.find_element(By.CSS_SELECTOR, "#table5 input[type=search]")
    search.send_keys("san_miguel paper")
    rows = visible_rows(loaded, "table5")
    assert [row[:3] for row in rows] == [["san_miguel (619 tris)", "Wide4", "paper (RTX 4070 Ti)"]]
    assert loaded.find_element(By.CSS_SELECTOR, "#table5 .shown").text.startswith("1 of ")
    keep_screenshot(loaded, "html-report-filtered-table.png", capsys)
    search.clear()
    search.send_keys(" ")  # clear() sends no input event
    Select(loaded.find_element(By.CSS_SELECTOR, "#table5 select[aria-label='Method']")).select_by_value("")
    assert len(visible_rows(loaded, "table5")) > 20


def test_a_device_toggle_hides_its_rows_column_and_figure(loaded):
    from selenium.webdriver.common.by import By

    toggle = loaded.find_element(By.CSS_SELECTOR, f"[data-source-toggle='{LLVMPIPE}']")
    toggle.click()
    assert LLVMPIPE not in {row[2] for row in visible_rows(loaded, "table5")}
    assert not loaded.find_element(By.CSS_SELECTOR, f".figure5-source[data-source='{LLVMPIPE}']").is_displayed()
    assert not loaded.find_element(By.CSS_SELECTOR, f"#setup th[data-source='{LLVMPIPE}']").is_displayed()
    toggle.click()
    assert LLVMPIPE in {row[2] for row in visible_rows(loaded, "table5")}


def test_a_hover_over_a_bar_shows_its_runs_details(loaded, capsys):
    """The pointer moved over Wide4's primary bar on san_miguel (the bar's screen position
    from BokehJS's view of it): the tooltip names the run's parameters, samples and
    stability."""
    from selenium.webdriver.common.actions.action_builder import ActionBuilder

    name = f"figure5 {FIXTURE_GPU} primary device bars"
    loaded.execute_script("document.querySelector('#figure5').scrollIntoView()")
    point = wait_for(loaded, """
        const renderer = Bokeh.documents[0].get_model_by_name(arguments[0]);
        const view = Bokeh.index.find_one(renderer);
        if (!view) return null;
        const data = renderer.data_source.data;
        const index = data.method.findIndex((method, i) => method === "Wide4" && data.scene[i] === "san_miguel");
        const glyph = view.glyph, box = view.parent.canvas_view.el.getBoundingClientRect();
        return {x: box.left + glyph.sx[index], y: box.top + (glyph.stop[index] + glyph.sbottom[index]) / 2,
                rel: data.rel[index]};""", name)
    actions = ActionBuilder(loaded)
    actions.pointer_action.move_to_location(int(point["x"]), int(point["y"]))
    actions.perform()
    tooltip = wait_for(loaded, """
        const texts = [];
        const visit = root => root.querySelectorAll("*").forEach(element => {
          if (element.classList.contains("wbvh-tooltip") && element.offsetParent !== null) texts.push(element.textContent);
          if (element.shadowRoot) visit(element.shadowRoot);
        });
        visit(document);
        return texts.join("\\n");""")
    assert "Wide4" in tooltip and "san_miguel" in tooltip and "primary rays" in tooltip
    assert f"{point['rel']:.3f}" in tooltip
    assert "samples (MRps, one per repetition):" in tooltip and "(3)" in tooltip  # the fixture's 3 repetitions
    assert "stable: the samples' range is" in tooltip and "threshold 25%" in tooltip
    # At the study's c_t for Wide4, the fixture's best (Table 2's bold 1.00).
    assert "parameters: arity 4, ct 3, ci 2, kernel separated, workgroup 32x2, language glsl, backend gpu" in tooltip
    keep_screenshot(loaded, "html-report-figure5-hover.png", capsys)

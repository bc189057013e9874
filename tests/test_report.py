"""The report on the results fixture and on a second device beside it: every paper table
and figure in the PDF, the best values bold in the Typst source and present in the PDF's
text, the paper's values beside ours, 'not reported' where a driver reports no pipeline
statistics; made from the results alone, running nothing."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pypdf
import pytest

from harness import core_output
from harness.report.contents import driver_structures_note, generated_dir
from harness.report.document import build_report, typst_pictures
from harness.report.render import scene_renders
from harness.report.setup_section import gaps_table
from harness.report.tables import table1_resources, table2_ct, table3_workgroups, table4_kernel_modes, table5_results
from harness.results_query import Study, load_results, method_order, reference_method
from tests.report_inputs import FIXTURE, LLVMPIPE, second_device

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    """(Typst source, PDF text, generated folder) of the report on both devices, built
    in-process with the core forbidden: a report runs nothing (pyvista may ask xset)."""
    folder = tmp_path_factory.mktemp("report")
    llvmpipe = second_device(folder / "llvmpipe")
    with pytest.MonkeyPatch.context() as patch:
        patch.chdir(REPO)  # results name their files relative to where the sweep ran

        popen = subprocess.Popen

        def no_core(command, *args, **kwargs):
            assert "wbvh" not in str(command), f"the report ran the core: {command}"
            return popen(command, *args, **kwargs)

        patch.setattr(subprocess, "Popen", no_core)
        [pdf] = build_report([FIXTURE, llvmpipe], [folder / "both.pdf"])
    source = (generated_dir(pdf) / "main.typ").read_text()
    text = " ".join(" ".join(page.extract_text() for page in pypdf.PdfReader(pdf).pages).split())
    return source, text, generated_dir(pdf)


def reference_mrps(scene: str, kind: str) -> pd.Series:
    """Per method, the fixture's MRps of a scene at the reference configuration recomputed
    here: total rays of the views over their total time, per repetition, then the median."""
    frame = pd.read_parquet(FIXTURE / "results.parquet")
    rows = frame[(frame["scene"] == scene) & (frame["ray_kind"] == kind) & (frame["kernel"] == "separated")
                 & (frame["workgroup"] == "32x2") & (frame["ct"] == 2.0)]
    return rows.groupby("method").apply(
        lambda runs: np.median(runs["rays"].sum() / (np.stack(runs["ms"].to_numpy()).sum(axis=0) * 1e3)))


def test_every_paper_table_and_figure_is_in_the_pdf(report):
    _, text, _ = report
    for heading in ("Table 1.", "Table 2.", "Table 3.", "Table 4.", "Table 5.", "Figure 4.", "Figure 5.", "BVH.",
                    "Setup.", "Scenes.", "Unstable runs.", "Compile and build times."):
        assert heading in text
    for header in ("Build time (ms)", "Avg. children per node", "Avg. primitives per leaf", "Primary rays (MRps)",
                   "Secondary rays (MRps)", "c_t = 1", "c_t = 6", "32x2", "32x24", "32x32", "Primary rays",
                   "Registers", "Local memory (bytes)", "Shared memory (bytes)"):
        assert header in text, header


def test_the_best_values_are_bold_in_the_source_and_in_the_pdf(report):
    source, text, _ = report
    for kind in ("primary", "secondary"):
        mrps = reference_mrps("bistro_ext", kind)
        best = f"{mrps.max():.0f} ({mrps.max() / mrps['Binary']:.2f})"
        assert f'best("{best}")' in source and best in text
        slowest = f"{mrps.min():.0f} ({mrps.min() / mrps['Binary']:.2f})"
        assert f'"{slowest}"' in source and f'best("{slowest}")' not in source
    assert 'best("1.00")' in source  # each method's best c_t, and Table 3's reference workgroup
    assert 'alarm("0.76")' in source and "0.76" in text  # Wide4 at 32x24, below 0.9: red


def test_the_paper_stands_beside_ours_and_each_device_beside_the_other(report):
    source, text, _ = report
    assert 'paper(best("1054 (1.18)"))' in source  # the paper's Wide4 primary on bistro_ext, its best
    assert 'paper(alarm("0.74"))' in source  # the paper's red Wide4 32x24 in Table 3
    assert "paper (RTX 4070 Ti)" in text and "Fixture GPU (synthetic numbers)" in text and LLVMPIPE in text
    assert "not reported by this driver (llvmpipe)" in text
    assert "21504" in text  # the fixture GPU's 32x24 shared memory, shown as it differs from 32x2's
    assert "bistro_ext (849 tris)" in source and "san_miguel / Wide8" not in text  # scenes labelled with triangles
    assert "35%" in text  # the unstable run of the setup section


def test_the_unstable_runs_are_counted_and_all_listed_in_the_csv_beside_the_pdf(report):
    _, text, folder = report
    csv = pd.read_csv(folder.parent.parent / "both_unstable.csv")  # reports/generated/both -> reports/
    # The fixture's one unstable run, on each device.
    assert len(csv) == 2 and set(csv["source"]) == {"Fixture GPU (synthetic numbers)", LLVMPIPE}
    assert "2 of 200 runs unstable" in text and "both_unstable.csv beside this report" in text


def test_figures_are_vector_and_renders_are_kept_linear(report):
    _, _, folder = report
    assert (folder / "figure5.svg").read_text().startswith("<?xml") and (folder / "figure5.png").is_file()
    for scene in ("bistro_ext", "san_miguel"):
        assert (folder / "renders" / f"{scene}.exr").is_file() and (folder / "renders" / f"{scene}.png").is_file()
        assert (folder / "bvh" / f"{scene}.png").is_file()


def test_a_scene_without_an_image_says_no_render(monkeypatch, tmp_path):
    monkeypatch.chdir(REPO)
    frame = load_results([FIXTURE])
    frame.loc[frame["scene"] == "san_miguel", "image_path"] = None
    renders = scene_renders(frame, tmp_path)
    assert renders["san_miguel"] is None and renders["bistro_ext"] == tmp_path / "bistro_ext.png"
    assert 'picture(none, "san_miguel", missing: "no render")' in typst_pictures(renders, "Figure 4", "")


def test_results_that_vary_nothing_get_the_papers_rows_and_say_so():
    frame = load_results([FIXTURE])
    plain = frame[(frame["ct"] == 2.0) & (frame["workgroup"] == "32x2") & (frame["kernel"] == "separated")]
    for table, lacking in ((table2_ct, "vary no $c_t$"), (table3_workgroups, "vary no workgroup size"),
                           (table4_kernel_modes, "have no method in both kernel modes")):
        made = table(plain)
        assert lacking in made.caption and any(row.paper for row in made.rows)
        # Our methods keep their rows, saying why they have no numbers.
        ours = [row for row in made.rows if not row.paper]
        assert {row.cells[0].text for row in ours} == set(plain["method"])
        assert all(row.cells[-1].text.startswith("not varied: ") for row in ours)
    assert len(table5_results(plain).rows) == 2 * 5 * 2  # scenes x methods x (ours, the paper's)


def test_the_command_writes_the_pdf_and_refuses_missing_results(tmp_path):
    done = subprocess.run([sys.executable, "-m", "harness", "report", str(FIXTURE), "-o", str(tmp_path / "r.pdf")],
                          cwd=REPO, capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "r.pdf").read_bytes().startswith(b"%PDF")
    assert (tmp_path / "generated" / "r" / "main.typ").is_file()
    missing = subprocess.run([sys.executable, "-m", "harness", "report", str(tmp_path / "nothing"), "-o",
                              str(tmp_path / "x.pdf")], cwd=REPO, capture_output=True, text=True, timeout=60)
    assert missing.returncode == 1 and "no results table" in missing.stderr


def test_rows_from_before_a_parameter_count_with_its_default(tmp_path):
    """A table written before `nodes` existed, then extended by a sweep that has it: the
    old rows ran with the default, so a newer run of the same configuration replaces them
    instead of standing beside them."""
    old = pd.read_parquet(FIXTURE / "results.parquet").drop(columns=["nodes"], errors="ignore")
    new = old.assign(nodes="full", finished_at="2999-01-01T00:00:00+00:00", binary_sha256="f" * 64)
    folder = tmp_path / "mixed"
    folder.mkdir()
    pd.concat([old, new], ignore_index=True).to_parquet(folder / "results.parquet", index=False)
    frame = load_results([folder])
    assert set(frame["nodes"]) == {"full"}
    assert set(frame["binary_sha256"]) == {"f" * 64}
    assert len(frame) == len(old)


def test_the_gaps_table_lists_failed_and_missing_runs_with_their_reason():
    frame = load_results([FIXTURE])
    statuses = pd.DataFrame([
        {"run_key": "a", "status": "failed", "scene": "bistro_ext", "method": "Wide8", "ct": 2.0,
         "reason": "exit 11 (device lost)"},
        {"run_key": "b", "status": "timeout", "scene": "san_miguel", "method": "Wide4", "ct": 2.0,
         "reason": "no result within 900 s: killed"},
        {"run_key": "b", "status": "done", "scene": "san_miguel", "method": "Wide4", "ct": 2.0, "reason": ""},
    ])
    study = Study({"stages": [{"name": "ct", "parameter": "ct", "waiting": {"Wide6": "waiting for stage ct"},
                               "runs": [{"run_key": "c", "method": "Binary", "scene": "san_miguel", "ct": 3.0,
                                         "status": "missing"}]}], "reference": {}}, LLVMPIPE)
    rows = [[cell.text for cell in row.cells] for row in gaps_table(statuses, [study], frame).rows]
    assert rows[0][:3] == ["failed", "bistro_ext", "Wide8"] and rows[0][-1] == "exit 11 (device lost)"
    assert not any(row[0] == "timeout" for row in rows)  # done later with another binary
    assert ["missing", "san_miguel", "Binary", "stage ct: ct 3.0", "not run yet: run the sweep again"] in rows
    assert ["missing", "every scene", "Wide6", "stage ct", "waiting for stage ct"] in rows


def test_a_method_without_a_result_keeps_its_row_and_says_why():
    frame = load_results([FIXTURE])
    lacking = frame[~((frame["method"] == "Wide8") & (frame["scene"] == "san_miguel"))]
    rows = [[cell.text for cell in row.cells] for row in table5_results(lacking).rows if not row.paper]
    wide8 = [row for row in rows if row[1] == "Wide8" and row[0].startswith("san_miguel")]
    assert [row[2:] for row in wide8] == [["Fixture GPU (synthetic numbers)",
                                           "no result at the reference settings (see Gaps)"]]


def test_the_drivers_ray_queries_stand_beside_ours_without_our_statistics():
    """A ray query method (the Binary runs as the driver's): in Table 5 with its build time
    and MRps but no tree statistics, in Table 1 without our stack, never the reference,
    after our methods, and the BVH pictures say its structure is opaque."""
    frame = load_results([FIXTURE])
    ours_only = [c for c in frame.columns if c.startswith(("build_stats_", "counters_"))]
    # The study does not vary the driver's method: it runs at its own values only.
    reference = (frame["ct"] == 2.0) & (frame["workgroup"] == "32x2") & (frame["kernel"] == "separated")
    driver = frame[(frame["method"] == "Binary") & reference].assign(method="Ray query", backend="ray_query",
                                                       **{c: np.nan for c in ours_only})
    both = pd.concat([frame, driver], ignore_index=True)
    assert reference_method(both) == "Binary" and method_order(both)[-1] == "Ray query"
    rows = [[cell.text for cell in row.cells] for row in table5_results(both).rows if not row.paper]
    ray_query = [row for row in rows if row[1] == "Ray query"]
    assert len(ray_query) == both["scene"].nunique()
    for row in ray_query:
        assert row[4] == "— (the driver's structure is opaque: no statistics)"
        assert not row[3].startswith("—") and not row[5].startswith("—")
    table1 = [[cell.text for cell in row.cells] for row in table1_resources(both).rows]
    assert any(row[0] == "Ray query" for row in table1)
    ct = [[cell.text for cell in row.cells] for row in table2_ct(both).rows if row.cells[0].text == "Ray query"]
    assert ct and ct[0][-1] == "the driver's structure is opaque: no c_t"
    assert "Ray query: the driver's structure is opaque" in driver_structures_note(both)
    assert driver_structures_note(frame) == ""


def test_table1_states_the_stack_the_core_ran():
    """Stack bytes per ray as the run's JSON records them (trace.stack_bytes, the core's
    registry: 32 x 8 bytes for the CWBVH, not the 64 x 8 a restated default would give),
    and nothing made up for results that lack them."""
    from types import SimpleNamespace

    from harness.report.tables import _stack_bytes, _stack_text

    def row(**values):
        return SimpleNamespace(**{"stack_size": 0, "language": "glsl", "stack_entry": "node",
                                  "traversal": "sorting_network", "trace_stack_size": float("nan"),
                                  "trace_stack_bytes": float("nan"), "trace_stack_memory": "local", **values})

    assert _stack_bytes(row(traversal="cwbvh", trace_stack_size=32.0, trace_stack_bytes=256.0)) == 256
    assert _stack_bytes(row(trace_stack_bytes=512.0)) == 512
    assert _stack_bytes(row(trace_stack_size=64.0)) is None
    assert _stack_text(row()) == "the traversal stack: not recorded by this core"
    assert _stack_text(row(trace_stack_bytes=4096.0, trace_stack_memory="shared")) == (
        "the traversal stack: 4096 bytes per ray in shared memory")


def test_table5_shows_the_cwbvh_encoding_in_a_column_of_its_own_for_cwbvh_rows_only():
    """The CWBVH's device encoding (build.times_ms.cwbvh_encode) is our stage beyond the
    paper's: a column only where a CWBVH was measured, its value on the CWBVH rows, a dash
    elsewhere (the paper's rows included), and the caption says what it is."""
    frame = load_results([FIXTURE])
    plain = table5_results(frame)
    assert "CWBVH encode (ms)" not in plain.header and "CWBVH encode" not in plain.caption
    reference = (frame["ct"] == 2.0) & (frame["workgroup"] == "32x2") & (frame["kernel"] == "separated")
    cwbvh = frame[(frame["method"] == "Wide8") & reference].assign(
        method="CWBVH", traversal="cwbvh", **{core_output.BUILD_CWBVH_ENCODE_MS: 12.5})
    table = table5_results(pd.concat([frame, cwbvh], ignore_index=True))
    column = table.header.index("CWBVH encode (ms)")
    assert table.header[column - 1] == "Build time (ms)" and "our build stage beyond the paper's" in table.caption
    rows = [[cell.text for cell in row.cells] for row in table.rows]
    encoded = [row for row in rows if row[1] == "CWBVH"]
    assert len(encoded) == frame["scene"].nunique() and all(row[column] == "12.5" for row in encoded)
    assert all(row[column] == "—" for row in rows if row[1] != "CWBVH" and len(row) > column + 1)

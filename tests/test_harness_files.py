"""Issue 24, 4 to 6: every file the harness reads is checked like the configs (study.json,
the stores' tables and parts): a broken or foreign one is one line naming it, never a
traceback, and a sweep rebuilds what it can; a store of only failed runs says so; a
report is all or nothing; study.json is true at every moment of a study (against the fake
wbvh of conftest.py)."""

import io
import json
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rich.console import Console

import harness.sweep.staged as sweep_module
from conftest import make_fake_wbvh
from harness.config import load_config
from harness.report.contents import generated_dir, unstable_csv
from harness.report.document import build_report
from harness.report.study_section import study_choices_table, study_runs_table
from harness.results_query import (STUDY_FILE, Study, load_results, load_statuses, load_studies, read_results_table,
                                   read_status_table, read_study_file, study_records)
from harness.store import ResultStore
from harness.sweep.batch import SweepOptions
from harness.sweep.run import run_sweep

pytestmark = pytest.mark.slow  # minutes on lavapipe: started first (conftest.py)

REPO = Path(__file__).resolve().parent.parent
FIXTURE = REPO / "tests" / "fixtures" / "results"

STUDY = """\
name: study
scenes:
  - {kind: interior, triangles: 2000, seed: 1}
views: {count: 2}
resolution: [16, 16]
spp: 1
bounces: 2
repetitions: 3
methods:
  Binary: {arity: 2}
  Wide4: {arity: 4}
stages:
  - {name: ct, vary: {ct: [1, 2]}}
  - {name: workgroup, vary: {workgroup: [32x2, 32x4]}, using: [ct]}
"""
STUDY_RUNS = 6  # ct: 2 methods x 2 values; workgroup: each method's other size


def sweep(folder: Path, wbvh: Path, text: str = STUDY, **options):
    config = folder / "config.yaml"
    config.write_text(text)
    return run_sweep(load_config(config), SweepOptions(wbvh=wbvh, results_dir=folder / "results",
                                                       cache_dir=folder / "cache", **options),
                     Console(file=io.StringIO(), width=200))


def harness(*arguments) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "harness", *map(str, arguments)], cwd=REPO, capture_output=True,
                          text=True, timeout=300)


def one_line_error(result: subprocess.CompletedProcess) -> str:
    assert result.returncode != 0
    assert "Traceback" not in result.stderr and len(result.stderr.strip().splitlines()) == 1, result.stderr
    return result.stderr.strip()


@pytest.fixture(scope="module")
def study_store(tmp_path_factory) -> Path:
    """A staged study's results folder, swept once with the fake wbvh."""
    folder = tmp_path_factory.mktemp("study")
    assert sweep(folder, make_fake_wbvh(folder / "fake_wbvh").path).ok
    return folder / "results" / "study"


# 5. study.json is true at every moment, and a stage interrupted lists what it has done.

def statuses_on_disk(store: Path) -> dict[str, str]:
    """run_key -> status of each status part there is now."""
    parts = [pd.read_parquet(path) for path in (store / "status").glob("*.parquet")]
    return {row["run_key"]: row["status"] for part in parts for _, row in part.iterrows()}


def listed(record: dict) -> dict[str, str]:
    return {run["run_key"]: run["status"] for stage in record["stages"] for run in stage["runs"]}


def test_study_json_is_true_whenever_it_is_written(tmp_path, fake_wbvh, monkeypatch):
    written = []
    write = sweep_module.write_study

    def checked(directory: Path, record: dict) -> None:
        on_disk = statuses_on_disk(directory)
        runs = listed(record)
        assert None not in runs, "a run listed without its key"
        for key, status in runs.items():
            assert status == on_disk.get(key, "missing"), f"study.json would say {key} is {status}"
        written.append(runs)
        write(directory, record)

    monkeypatch.setattr(sweep_module, "write_study", checked)
    assert sweep(tmp_path, fake_wbvh.path).ok
    # Before each stage, after each of its runs and after its choice, and once at the end.
    assert len(written) == STUDY_RUNS + 2 * 2 + 1
    assert set(listed(read_study_file(tmp_path / "results" / "study" / STUDY_FILE)).values()) == {"done"}


def test_an_interrupted_stage_lists_the_runs_it_made_as_done(tmp_path, fake_wbvh, monkeypatch):
    record = ResultStore.record
    stored = []

    def interrupted(self, outcome, provenance, rows) -> None:
        if len(stored) == 3:
            raise KeyboardInterrupt
        record(self, outcome, provenance, rows)
        stored.append(outcome.run.run_key)

    monkeypatch.setattr(ResultStore, "record", interrupted)
    with pytest.raises(KeyboardInterrupt):
        sweep(tmp_path, fake_wbvh.path)
    runs = listed(read_study_file(tmp_path / "results" / "study" / STUDY_FILE))
    assert {key for key, status in runs.items() if status == "done"} == set(stored)
    assert len(runs) == 4 and None not in runs  # stage ct's four runs, each by its key


# 4. Broken and foreign files: one line naming the file.

@pytest.mark.parametrize("content, message", [
    (b'{"stages": [{"name": "ct", "para', r"not JSON \(Unterminated string starting at: line 1 column 28"),
    (b"{}", r"not a study record \(stages: Field required\)"),
    (b"[1, 2]", r"not a study record \(\(top level\): Input should be a valid dictionary\)"),
    (b"\xff\xfe", r"not JSON"),
    (b'{"devices": [{"device": "x"}]}', r"not a study record \(devices.0.stages: Field required\)"),
])
def test_a_broken_study_json_is_one_line_naming_it(tmp_path, study_store, content, message):
    folder = tmp_path / "study"
    shutil.copytree(study_store, folder)
    (folder / STUDY_FILE).write_bytes(content)
    with pytest.raises(ValueError, match=re.escape(str(folder / STUDY_FILE)) + ": " + message):
        load_studies([folder])
    if content == b"{}":  # the report's traceback of the issue
        assert message.replace("\\", "") in one_line_error(harness("report", folder, "-o", tmp_path / "r.pdf"))
        assert not (tmp_path / "r.pdf").exists() and not generated_dir(tmp_path / "r.pdf").exists()


def test_a_store_of_only_failed_runs_says_so(tmp_path, fake_wbvh):
    fake_wbvh.plan(exit_by_arity={"2": 1, "4": 1})
    assert not sweep(tmp_path, fake_wbvh.path, STUDY.split("stages:")[0]).ok
    folder = tmp_path / "results" / "study"
    expected = (f"{folder / 'results.parquet'}: the results table has no rows: none of its 2 attempted runs is done "
                f"(2 failed; {folder / 'status.parquet'} gives each one's reason)")
    with pytest.raises(ValueError) as refused:
        load_results([folder])
    assert str(refused.value) == expected
    assert one_line_error(harness("report", folder, "-o", tmp_path / "r.pdf")) == expected


def test_a_sweep_rebuilds_the_files_it_can(tmp_path, study_store):
    folder = tmp_path / "results" / "study"
    shutil.copytree(study_store, folder)
    shutil.copytree(study_store.parents[1] / "cache", tmp_path / "cache")
    (folder / "results.parquet").write_bytes(b"garbage")
    (folder / "status.parquet").write_bytes((study_store / "status.parquet").read_bytes()[:100])
    (folder / STUDY_FILE).write_text("{")
    pd.DataFrame({"something": [1]}).to_parquet(folder / "status" / "foreign.parquet")
    output = io.StringIO()
    config = tmp_path / "config.yaml"
    config.write_text(STUDY)
    summary = run_sweep(load_config(config), SweepOptions(wbvh=make_fake_wbvh(tmp_path / "fake").path,
                                                          results_dir=tmp_path / "results",
                                                          cache_dir=tmp_path / "cache"),
                        Console(file=output, width=300))
    assert summary.ok and summary.counts["skipped"] == STUDY_RUNS + 2 and "done" not in summary.counts
    assert f"{folder / 'status' / 'foreign.parquet'}: not a part of this store (no column run_key" in output.getvalue()
    assert len(load_results([folder]).drop_duplicates("run_key")) == STUDY_RUNS
    assert set(listed(study_records(read_study_file(folder / STUDY_FILE))[0]).values()) == {"done"}
    assert len(read_status_table(folder / "status.parquet")) == STUDY_RUNS


# 5. A report is all or nothing.

def test_a_report_that_fails_late_leaves_what_was_there(tmp_path, monkeypatch):
    monkeypatch.chdir(REPO)
    output = tmp_path / "reports" / "fixture.pdf"

    def failing(*args, **kwargs):
        raise RuntimeError("typst: the compile failed")

    monkeypatch.setattr("harness.report.document.typst.compile", failing)
    with pytest.raises(RuntimeError, match="the compile failed"):
        build_report([FIXTURE], [output.with_suffix(".html"), output])  # the page made, then the PDF fails
    assert not (tmp_path / "reports").exists()  # not even the folders made for it

    def compiling(source, output, root, **kwargs):
        Path(output).write_bytes(b"%PDF " + Path(source).read_bytes()[:20])

    monkeypatch.setattr("harness.report.document.typst.compile", compiling)
    assert build_report([FIXTURE], [output, output.with_suffix(".html")]) == [output, output.with_suffix(".html")]
    before = {path: path.read_bytes() for path in (tmp_path / "reports").rglob("*") if path.is_file()}
    assert {output, output.with_suffix(".html"), unstable_csv(output), generated_dir(output) / "main.typ"} <= set(before)
    monkeypatch.setattr("harness.report.document.typst.compile", failing)
    with pytest.raises(RuntimeError):
        build_report([FIXTURE], [output.with_suffix(".html"), output])
    after = {path: path.read_bytes() for path in (tmp_path / "reports").rglob("*") if path.is_file()}
    assert after == before  # the last good report, whole; no partial folder beside it


# 6. Property tests: any content of study.json, and of any file of a store, is read or
# refused in one line naming the file; the store's own rebuild makes its tables readable.

def json_values():
    scalars = st.one_of(st.none(), st.booleans(), st.integers(), st.floats(allow_nan=False), st.text(max_size=8))
    return st.recursive(scalars, lambda children: st.one_of(
        st.lists(children, max_size=4), st.dictionaries(st.text(max_size=8), children, max_size=4)), max_leaves=20)


def edits(document):
    """The document with one value somewhere in it replaced by another or removed."""
    def paths(node, prefix=()):
        yield prefix
        items = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
        for key, child in items:
            yield from paths(child, prefix + (key,))

    every = list(paths(document))[1:]

    def edited(choice):
        path, replacement, remove = choice
        copy = json.loads(json.dumps(document))
        parent = copy
        for key in path[:-1]:
            parent = parent[key]
        if remove:
            del parent[path[-1]]
        else:
            parent[path[-1]] = replacement
        return copy

    return st.tuples(st.sampled_from(every), json_values(), st.booleans()).map(edited)


def study_texts(valid: str):
    document = json.loads(valid)
    cut = st.integers(0, len(valid)).map(lambda end: valid[:end])
    return st.one_of(cut, edits(document).map(json.dumps), json_values().map(json.dumps),
                     st.binary(max_size=64).map(lambda data: data.decode("latin-1")))


def check_one_line(error: Exception, files: list[Path]) -> None:
    text = str(error)
    assert "\n" not in text and any(text.startswith(f"{file}: ") for file in files), text


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_any_study_json_is_read_or_refused_in_one_line(study_store, data):
    text = data.draw(study_texts((study_store / STUDY_FILE).read_text()))
    frame = load_results([study_store])
    with tempfile.TemporaryDirectory() as directory:
        file = Path(directory) / STUDY_FILE
        file.write_text(text, encoding="latin-1")
        try:
            document = read_study_file(file)
        except ValueError as error:
            check_one_line(error, [file])
            return
        studies = [Study(record, "device") for record in study_records(document)]
        for study in studies:  # what the report reads of it
            study.settings()
            for stage in study.record["stages"]:
                assert study.stage_varying(stage["parameter"]) is not None
                study.settings(stage["parameter"])
                assert all(stage["parameter"] in run for run in stage["runs"])
        study_choices_table(studies)
        study_runs_table(studies, frame)


def parquet_contents():
    """What a store's file may turn into: cut short, bytes changed, empty, gone, or
    another table."""
    columns = st.sampled_from(["run_key", "status", "binary_sha256", "reason", "recorded_ns", "view", "x", "scene"])
    value = st.one_of(st.integers(-2**63, 2**63 - 1), st.text(max_size=4))
    foreign = st.dictionaries(columns, st.lists(value, min_size=1, max_size=1), min_size=1, max_size=4)
    return st.one_of(st.tuples(st.just("cut"), st.floats(0, 1)), st.tuples(st.just("flip"), st.floats(0, 1)),
                     st.tuples(st.just("empty"), st.none()), st.tuples(st.just("gone"), st.none()),
                     st.tuples(st.just("foreign"), foreign))


def damage(file: Path, how: tuple) -> None:
    kind, detail = how
    data = file.read_bytes()
    if kind == "cut":
        file.write_bytes(data[:int(detail * len(data))])
    elif kind == "flip":
        position = min(int(detail * len(data)), len(data) - 1)
        file.write_bytes(data[:position] + bytes([data[position] ^ 0xFF]) + data[position + 1:])
    elif kind == "empty":
        file.write_bytes(b"")
    elif kind == "gone":
        file.unlink()
    else:
        pd.DataFrame(detail).to_parquet(file)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_any_damage_to_a_store_is_read_or_refused_in_one_line_and_rebuilt(study_store, data):
    files = sorted(path.relative_to(study_store) for path in study_store.rglob("*.parquet"))
    targets = data.draw(st.lists(st.sampled_from(files), min_size=1, max_size=3, unique=True))
    with tempfile.TemporaryDirectory() as directory:
        store = Path(directory) / "study"
        shutil.copytree(study_store, store)
        for target in targets:
            damage(store / target, data.draw(parquet_contents()))
        tables = [store / "results.parquet", store / "status.parquet"]
        for read in (lambda: load_results([store]), lambda: load_statuses([store]),
                     lambda: read_results_table(tables[0]), lambda: read_status_table(tables[1])):
            try:
                read()
            except (ValueError, FileNotFoundError) as error:
                check_one_line(error, tables)
        warnings = []
        with ResultStore(store) as opened:
            statuses = opened.statuses(warnings.append)
            opened.consolidate()  # what every sweep does, before and after its runs
        for warning in warnings:
            assert "\n" not in warning and warning.startswith(str(store)), warning
        done = statuses[statuses["status"] == "done"] if not statuses.empty else statuses
        assert len(read_status_table(tables[1])) == len(statuses)
        if len(done):
            # A part whose pages were changed under an intact footer may still not read: its run is left out.
            assert set(load_results([store])["run_key"]) <= set(done["run_key"])
        else:
            with pytest.raises(ValueError, match="the results table has no rows"):
                load_results([store])


"""Nothing silently wrong in the harness: each bad input, edit and failure of issue 13 is
refused, retried or reported (against the fake wbvh of conftest.py)."""

import io
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rich.console import Console

from harness.config import ConfigError, expand, load_config
from harness.config.runs import Run, keyed
from harness.core_parameters import CORE_PARAMETERS, Parameter
from harness.regress.check import compare
from harness.results_query import load_results
from harness.runner import Task, execute, find_wbvh, verify_agreement, wbvh_command
from harness.scenes.scene_cache import prepare
from harness.store import Provenance, flatten_run
from harness.sweep.batch import SweepOptions
from harness.sweep.run import run_sweep

REPO = Path(__file__).resolve().parent.parent

CONFIG = """\
name: small
scenes:
  - {kind: interior, triangles: %(triangles)d, seed: 1}
views: {count: 2}
resolution: [16, 16]
spp: 1
bounces: 2
repetitions: 3
timeout_s: %(timeout)s
verify: %(verify)s
methods:
  Binary: {arity: 2}
  Wide4: {arity: 4}
"""


def config_file(tmp_path: Path, triangles: int = 2000, timeout: float = 30, verify: bool = False) -> Path:
    path = tmp_path / "small.yaml"
    path.write_text(CONFIG % {"triangles": triangles, "timeout": timeout, "verify": str(verify).lower()})
    return path


def sweep(tmp_path: Path, wbvh: Path, config: Path | None = None, **options) -> tuple[object, str]:
    output = io.StringIO()
    summary = run_sweep(load_config(config or config_file(tmp_path)),
                        SweepOptions(wbvh=wbvh, results_dir=tmp_path / "results", cache_dir=tmp_path / "cache",
                                     **options), Console(file=output, width=200))
    return summary, output.getvalue()


def harness(*arguments) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "harness", *map(str, arguments)], cwd=REPO, capture_output=True,
                          text=True, timeout=300)


def one_line_error(result: subprocess.CompletedProcess) -> str:
    """The error a command printed: one line, no traceback."""
    assert result.returncode != 0
    assert "Traceback" not in result.stderr and len(result.stderr.strip().splitlines()) == 1, result.stderr
    return result.stderr.strip()


# 1. An explicit wbvh path that is not an executable is an error, not a fallback.

def test_a_mistyped_wbvh_path_is_an_error_not_a_fallback(tmp_path, fake_wbvh, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "build").mkdir()
    shutil.copy(fake_wbvh.path, tmp_path / "build" / "wbvh")  # the fallback is there
    monkeypatch.delenv("WBVH", raising=False)
    with pytest.raises(FileNotFoundError, match="--wbvh build/wbvv: no executable"):
        find_wbvh(Path("build/wbvv"))
    monkeypatch.setenv("WBVH", "build/wbvv")
    with pytest.raises(FileNotFoundError, match=r"\$WBVH build/wbvv: no executable"):
        find_wbvh(None)
    monkeypatch.delenv("WBVH")
    assert find_wbvh(None) == (tmp_path / "build" / "wbvh").resolve()
    result = harness("sweep", config_file(tmp_path), "--wbvh", tmp_path / "wbvv", "--results-dir", tmp_path / "r")
    assert "no executable" in one_line_error(result)


# 2. A run's key covers the scene's content and every parameter off its default; the
#    report refuses one scene label naming meshes of different content.

def test_a_run_key_covers_the_scene_content_and_leaves_defaults_out(tmp_path, monkeypatch):
    run = expand(load_config(config_file(tmp_path)))[0]
    key = keyed(run, "a" * 64, "b" * 64).run_key
    assert key != keyed(run, "c" * 64, "b" * 64).run_key
    assert key != keyed(run, "a" * 64, "d" * 64).run_key
    # A parameter the core gains keeps the keys of runs at its default.
    monkeypatch.setitem(CORE_PARAMETERS, "new_knob", Parameter("new_knob", "--new-knob", "trace", "integer", 5, "",
                                                               ("run",), None, (), False, False))
    gained = Run.core_parameters
    monkeypatch.setattr(Run, "core_parameters", lambda self, value=5: {**gained(self), "new_knob": value})
    assert keyed(run, "a" * 64, "b" * 64).run_key == key
    monkeypatch.setattr(Run, "core_parameters", lambda self: {**gained(self), "new_knob": 6})
    assert keyed(run, "a" * 64, "b" * 64).run_key != key


def test_the_method_parameters_come_from_the_core_table(tmp_path):
    path = config_file(tmp_path)
    path.write_text(path.read_text().replace("Wide4: {arity: 4}", "Wide4: {arity: 4, fetch_threshold: 8}"))
    run = expand(load_config(path))[1]
    assert run.parameters.fetch_threshold == 8
    command = wbvh_command(Path("/bin/wbvh"), Task(run, prepare(run.scene, run.views, tmp_path / "cache")))
    assert command[command.index("--fetch-threshold") + 1] == "8"


def test_an_edited_scene_under_the_same_name_is_refused_by_the_report(tmp_path, fake_wbvh):
    assert sweep(tmp_path, fake_wbvh.path, config_file(tmp_path, triangles=2000))[0].ok
    assert sweep(tmp_path, fake_wbvh.path, config_file(tmp_path, triangles=3000))[0].ok
    assert len(fake_wbvh.calls()) == 4  # the edited scene is measured again
    with pytest.raises(ValueError, match="scene 'interior' names 2 different meshes"):
        load_results([tmp_path / "results" / "small"])
    result = harness("report", tmp_path / "results" / "small", "-o", tmp_path / "report.pdf")
    assert "different meshes" in one_line_error(result)


# 3. Failed runs that remain make the sweep fail, and it says how to run them again.

def test_a_rerun_with_only_failed_runs_left_exits_non_zero(tmp_path, fake_wbvh):
    fake_wbvh.plan(exit_by_arity={"2": 1, "4": 1})
    assert not sweep(tmp_path, fake_wbvh.path)[0].ok
    summary, output = sweep(tmp_path, fake_wbvh.path)
    assert summary.counts["skipped"] == 2 and not summary.ok
    assert "2 of 2 runs failed or timed out" in output and "--rerun-failed" in output
    fake_wbvh.plan()
    assert sweep(tmp_path, fake_wbvh.path, rerun_failed=True)[0].ok


# 4. A failed Embree check fails the run; the check's own children end at its timeout.

def test_a_failed_embree_check_is_a_failed_run(tmp_path, fake_wbvh):
    fake_wbvh.plan(verify={"exit": 4})
    summary, output = sweep(tmp_path, fake_wbvh.path, config_file(tmp_path, verify=True))
    assert not summary.ok and summary.counts["failed"] == 2
    statuses = pd.read_parquet(tmp_path / "results" / "small" / "status.parquet")
    assert set(statuses["status"]) == {"failed"}
    assert statuses["reason"].str.startswith("verify: ").all()
    assert "rays disagree with Embree" in statuses["reason"].iloc[0]


def process_alive(pid: int) -> bool:
    """Running (a zombie, dead but not yet reaped, counts as ended)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except FileNotFoundError:
        return False
    return state != "Z"


def test_the_embree_check_leaves_no_process_behind_at_its_timeout(tmp_path, fake_wbvh):
    fake_wbvh.plan(verify={"hang_with_child": True})
    run = expand(load_config(config_file(tmp_path, timeout=2, verify=True)))[0]
    result = verify_agreement(fake_wbvh.path, Task(run, prepare(run.scene, run.views, tmp_path / "cache")))
    assert not result["passed"] and "no result within 2 s" in result["detail"]
    child = int((fake_wbvh.path.parent / "verify_child.pid").read_text())
    deadline = time.monotonic() + 10
    while process_alive(child) and time.monotonic() < deadline:
        time.sleep(0.1)
    alive = process_alive(child)
    if alive:
        os.kill(child, 9)
    assert not alive, "the verify's child outlived its timeout"


# 5. A done run without a readable run file is run again, with a warning.

def test_a_done_run_whose_run_file_is_gone_or_truncated_runs_again(tmp_path, fake_wbvh):
    assert sweep(tmp_path, fake_wbvh.path)[0].ok
    gone, truncated = sorted((tmp_path / "results" / "small" / "runs").glob("*.parquet"))
    gone.unlink()
    truncated.write_bytes(truncated.read_bytes()[:100])
    summary, output = sweep(tmp_path, fake_wbvh.path)
    assert summary.ok and summary.counts["done"] == 2 and len(fake_wbvh.calls()) == 4
    assert output.count("warning") >= 2 and "missing" in output and "unreadable" in output
    results = pd.read_parquet(tmp_path / "results" / "small" / "results.parquet")
    assert len(results) == 2 * 2 * 2  # runs x views x ray kinds


# 6. c_t and c_i: the float32 the core computes with, in the config and the table.

def test_reals_are_the_core_float32_values(tmp_path):
    path = config_file(tmp_path)
    path.write_text(path.read_text() + "sweep:\n  ct: [1.00000001, 1.00000002]\n")
    with pytest.raises(ConfigError, match=r"sweep\.ct\[1\]: 1\.0 is listed twice \(as 1\.00000001 and "
                                          r"1\.00000002 are the same float32 value\)"):
        load_config(path)
    path.write_text(config_file(tmp_path).read_text() + "defaults: {ct: 1.1, ci: 0.30000000000000004}\n")
    run = keyed(expand(load_config(path))[0], "a" * 64, "b" * 64)
    assert (run.parameters.ct, run.parameters.ci) == (1.1, 0.3)
    assert np.float32(run.parameters.ci) == np.float32(0.30000000000000004)


def test_the_table_holds_the_core_c_t_and_c_i(tmp_path, fake_wbvh):
    run = keyed(expand(load_config(config_file(tmp_path)))[0], "a" * 64, "b" * 64)
    outcome = execute(fake_wbvh.path, Task(run, prepare(run.scene, run.views, tmp_path / "cache")))
    outcome.document["build"].update(ct=1.25, ci=3.5)  # as the core read them
    rows = flatten_run(outcome, Provenance("f" * 64, None, None, "c" * 64, "host"), 0.25)
    assert {(row["ct"], row["ci"]) for row in rows} == {(1.25, 3.5)}


# 7. After a rebuild, results.parquet holds one row per (run, view, ray kind).

def test_results_hold_one_row_set_per_run_after_a_rebuild(tmp_path, fake_wbvh):
    assert sweep(tmp_path, fake_wbvh.path)[0].ok
    rebuilt = fake_wbvh.path.with_name("wbvh-rebuilt")
    rebuilt.write_text(fake_wbvh.path.read_text() + "# rebuilt\n")
    rebuilt.chmod(0o755)
    assert sweep(tmp_path, rebuilt)[0].ok
    results = pd.read_parquet(tmp_path / "results" / "small" / "results.parquet")
    assert len(results) == 2 * 2 * 2 and not results.duplicated(["run_key", "view", "ray_kind"]).any()
    assert results["binary_sha256"].nunique() == 1
    assert len(pd.read_parquet(tmp_path / "results" / "small" / "status.parquet")) == 4  # both binaries' statuses


# 8, 9, 10. The config's errors are one FILE:LINE: key: message line each.

@pytest.mark.parametrize("extra, expected", [
    ("defaults: {ct: .inf}\n", ":14: defaults.ct: input should be a finite number"),
    ("defaults: {ct: 1e300}\n", ":14: defaults.ct: input should be a valid number (got 1e300); YAML 1.1 reads 1e300 "
                                "as text: write 1.0e+300"),
    ("defaults: {ct: 1.0e+39}\n", ":14: defaults.ct: input should be less than or equal to 3402823"),
    ("defaults: {fetch_threshold: 129}\n", ":14: defaults.fetch_threshold: input should be less than or equal to 128"),
    ("views: [{position: [.nan, 0, 0], look_at: [0, 0, 1]}]\n",
     ":4: views[0].position[0]: input should be a finite number"),
    ("views: [{position: [1, 2, 3], look_at: [1, 2, 3]}]\n", ":4: views[0]: look_at equals position"),
    ("views: [{position: [0, 0, 0], look_at: [0, 1, 0]}]\n", ":4: views[0]: up must not be zero nor parallel"),
])
def test_values_the_core_would_reject_are_refused_by_the_config(tmp_path, extra, expected):
    path = config_file(tmp_path)
    text = path.read_text()
    # Explicit views take the place of the generated ones (line 4).
    path.write_text(text.replace("views: {count: 2}\n", extra) if extra.startswith("views:") else text + extra)
    with pytest.raises(ConfigError) as error:
        load_config(path)
    assert f"{path}{expected}" in str(error.value)


@pytest.mark.parametrize("value, expected", [
    (".inf", "timeout_s: input should be less than or equal to 1000000"),
    ("1.0e+10", "timeout_s: input should be less than or equal to 1000000"),
    ("1e-9", "timeout_s: input should be a valid number (got 1e-9); YAML 1.1 reads 1e-9 as text: write 1.0e-9"),
])
def test_the_time_limit_is_bounded_and_hinted(tmp_path, value, expected):
    with pytest.raises(ConfigError, match=re.escape(f"{tmp_path / 'small.yaml'}:9: {expected}")):
        load_config(config_file(tmp_path, timeout=value))


@pytest.mark.parametrize("write, expected", [
    (lambda path: None, ":1: (top level): no such config file"),
    (lambda path: path.mkdir(), ":1: (top level): a folder, not a config file"),
    (lambda path: path.write_bytes(b"name: t\nscenes: \xff\n"), ":2: (top level): not UTF-8 text"),
    (lambda path: path.write_text("name: !!python/object:os.system {}\n"),
     ":1: (top level): YAML not allowed in a config: could not determine a constructor"),
    (lambda path: path.write_text("name: t\n? [a, b]\n: 1\n"),
     ":2: (top level): YAML not allowed in a config: found unhashable key"),
])
def test_unreadable_config_files_are_one_line_errors(tmp_path, write, expected):
    path = tmp_path / "c.yaml"
    write(path)
    with pytest.raises(ConfigError) as error:
        load_config(path)
    assert str(error.value).startswith(f"{path}{expected}")
    assert "Error" not in one_line_error(harness("sweep", path, "--dry-run"))


def test_a_results_dir_that_is_a_file_is_an_error(tmp_path, fake_wbvh):
    (tmp_path / "file").write_text("")
    result = harness("sweep", config_file(tmp_path), "--wbvh", fake_wbvh.path, "--results-dir", tmp_path / "file",
                     "--cache-dir", tmp_path / "cache")
    assert "a file is in its way" in one_line_error(result)


def test_report_and_regress_refuse_what_is_not_a_results_table(tmp_path, fake_wbvh):
    assert sweep(tmp_path, fake_wbvh.path)[0].ok
    folder = tmp_path / "results" / "small"
    (tmp_path / "text.parquet").write_text("not parquet")
    for table, message in ((folder / "status.parquet", "not a results table (no column device_name"),
                           (tmp_path / "text.parquet", "not a readable Parquet table")):
        assert message in one_line_error(harness("report", table, "-o", tmp_path / "r.pdf"))
        assert message in one_line_error(harness("regress", folder, "--baseline", table))
        assert message in one_line_error(harness("regress", table, "--baseline", folder / "results.parquet"))


def test_regress_against_another_configs_baseline_names_what_differs(tmp_path, fake_wbvh):
    assert sweep(tmp_path, fake_wbvh.path)[0].ok
    results = load_results([tmp_path / "results" / "small"])
    other = results.assign(sweep="ci", resolution="128x128")
    regression = compare(results, other)
    assert not regression.compared and not regression.passed and not regression.failures
    assert regression.differences == ["sweep: baseline ci, results small",
                                      "resolution: baseline 128x128, results 16x16"]
    result = harness("regress", tmp_path / "results" / "small", "--baseline",
                     REPO / "results" / "baselines" / "ci.parquet")
    assert result.returncode == 1 and "INPUT CHANGED sweep: baseline ci, results small" in result.stdout
    assert "not comparable" in result.stdout and "FAIL" not in result.stdout


# 11. Any YAML text ends in a clean ConfigError or a correct load.

VALID = CONFIG % {"triangles": 2000, "timeout": 30, "verify": "false"}
YAML_PIECES = st.sampled_from(["name: x\n", "scenes:", " [", "]", "{", "}", ", ", ": ", "- ", "\n", "  ", "? ",
                               "!!python/object:os.system", "!!binary", "&a ", "*a", "kind: interior", "1e-9",
                               ".inf", ".nan", "2024-13-45", "0x3", "~", "'", '"', "#", "|", ">", "%", "@", "\t",
                               "\xff", "arity: 4", "methods:", "views:", "timeout_s: ", "ct: "])


def mutated(text: str):
    """The valid config with a random piece inserted, or a span removed, somewhere."""
    return st.tuples(st.integers(0, len(text)), st.integers(0, 40), st.lists(YAML_PIECES, max_size=4)).map(
        lambda edit: text[:edit[0]] + "".join(edit[2]) + text[edit[0] + edit[1] % 3 * edit[1]:])


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.one_of(mutated(VALID), st.lists(YAML_PIECES, max_size=30).map("".join), st.text(max_size=200)))
def test_any_yaml_text_is_a_config_error_or_a_correct_load(tmp_path, text):
    path = tmp_path / "any.yaml"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    try:
        loaded = load_config(path)
    except ConfigError as error:
        assert error.problems and all(re.match(rf"{re.escape(str(path))}:\d+: \S", line) for line in error.problems)
        return
    assert expand(loaded), "a config that loads has runs"
    assert loaded.config.timeout_s <= 1e6

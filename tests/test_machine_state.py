"""The machine's state around a run: GPU clocks from a fake nvidia-smi or rocm-smi on PATH
(as a driver of each generation answers), the CPU's from /proc and /sys (a fake root, and
this machine's own on a lavapipe run of the real core), into the results columns and the
report's warnings about moved or unlocked clocks and a high load."""

import json
import os
import stat
import sys
import textwrap
from pathlib import Path

import pandas as pd
import pytest

from harness.config import expand, load_config
from harness.config.runs import keyed
from harness.machine_state import MACHINE, cpu_state, record, run_columns
from harness.report.setup_section import machine_warnings, setup_table
from harness.runner import Outcome, Status, Task, execute
from harness.scenes.scene_cache import prepare
from harness.store import Provenance, flatten_run

PROVENANCE = Provenance("f" * 64, "0123abc", False, "c" * 64, "testhost")
H100 = "NVIDIA H100 80GB HBM3"

# A fake nvidia-smi: each call answers with the next of readings.json's readings (one CSV
# line per GPU) and logs its arguments; a "pre-535" driver refuses clocks_event_reasons.
FAKE_NVIDIA_SMI = textwrap.dedent('''
    import json, pathlib, sys
    here = pathlib.Path(__file__).parent
    with open(here / "calls.jsonl", "a") as log:
        log.write(json.dumps(sys.argv[1:]) + "\\n")
    plan = json.loads((here / "plan.json").read_text())
    query = next(a for a in sys.argv[1:] if a.startswith("--query-gpu=")).split("=", 1)[1].split(",")
    assert "--format=csv,noheader,nounits" in sys.argv, sys.argv
    if plan.get("exit"):
        print("NVIDIA-SMI has failed because it couldn't communicate with the NVIDIA driver.", file=sys.stderr)
        sys.exit(plan["exit"])
    if plan.get("before_535") and "clocks_event_reasons.active" in query:
        print('Field "clocks_event_reasons.active" is not a valid field to query.', file=sys.stderr)
        sys.exit(2)
    calls = sum(1 for _ in open(here / "calls.jsonl"))
    readings = plan["readings"]
    print("\\n".join(readings[min(calls, len(readings)) - 1]))
''')


def fake_tool(folder: Path, name: str, source: str) -> Path:
    folder.mkdir(exist_ok=True)
    script = folder / name
    script.write_text(f"#!{sys.executable}\n" + source)
    script.chmod(script.stat().st_mode | stat.S_IEXEC)
    return script


@pytest.fixture
def nvidia_smi(tmp_path):
    """plan(readings=[[line per GPU], ...], before_535=False, exit=0) -> PATH holding the fake."""
    script = fake_tool(tmp_path / "bin", "nvidia-smi", FAKE_NVIDIA_SMI)

    def plan(**plan) -> str:
        (script.parent / "plan.json").write_text(json.dumps(plan))
        return str(script.parent)
    plan.calls = lambda: [json.loads(line) for line in (script.parent / "calls.jsonl").read_text().splitlines()]
    return plan


def gpu_line(sm: int, mem: int = 2619, reasons: str = "0x0000000000000002", index: int = 0, name: str = H100,
             application: str = "1755") -> str:
    return f"{index}, {name}, {gpu_uuid(index)}, 00000000:{index + 1:02X}:00.0, {sm}, {mem}, {application}, 2619, 1980, " \
           f"2619, {reasons}"


def gpu_uuid(index: int) -> str:
    """A GPU's UUID as nvidia-smi prints it (the run's device's is index 0's)."""
    return f"GPU-{index:08x}-aaaa-bbbb-cccc-ddddeeeeffff"


def test_nvidia_smi_clocks_and_their_lock_are_read_without_root(nvidia_smi):
    path = nvidia_smi(readings=[[gpu_line(1755), gpu_line(345, 405, "0x0000000000000001", 1, application="[N/A]")]])
    state = record({"PATH": path})
    assert state["gpu_tool"] == "nvidia-smi"
    locked, idle = state["gpus"]
    assert locked == {"index": 0, "name": H100, "uuid": gpu_uuid(0), "pci_bus": "00000000:01:00.0", "sm_mhz": 1755.0, "mem_mhz": 2619.0, "sm_application_mhz": 1755.0,
                      "mem_application_mhz": 2619.0, "sm_max_mhz": 1980.0, "mem_max_mhz": 2619.0,
                      "clock_control": "0x0000000000000002", "clocks_locked": True}
    # Idle and held by no user setting: not locked; a field the GPU lacks reads None.
    assert idle["index"] == 1 and idle["sm_mhz"] == 345.0 and idle["sm_application_mhz"] is None
    assert idle["clocks_locked"] is False
    assert "uuid,pci.bus_id," in nvidia_smi.calls()[0][0] and "clocks_event_reasons.active" in nvidia_smi.calls()[0][0]


def test_the_run_gets_the_clocks_of_its_own_device_by_uuid_or_pci_bus_never_by_name(nvidia_smi):
    # Two cards of one model: the name tells them apart nowhere; the device is the second.
    path = nvidia_smi(readings=[[gpu_line(1755), gpu_line(1410, index=1)]])
    machine = {when: record({"PATH": path}) for when in ("before", "after")}
    second = {"name": H100, "type": "discrete_gpu", "uuid": gpu_uuid(1).removeprefix("GPU-"), "pci_bus": None}
    columns = run_columns(machine, second)
    assert columns["machine_before_gpu_index"] == 1 and columns["machine_before_gpu_sm_mhz"] == 1410.0
    assert columns["machine_before_gpu_matched_by"] == "uuid"
    by_bus = run_columns(machine, {**second, "uuid": "ffffffff-0000-0000-0000-000000000000", "pci_bus": "0000:02:00.0"})
    assert by_bus["machine_after_gpu_index"] == 1 and by_bus["machine_after_gpu_matched_by"] == "pci_bus"
    # Neither matches (another container's GPU, say): no card's clocks, and why.
    lost = run_columns(machine, {**second, "uuid": "ffffffff-0000-0000-0000-000000000000", "pci_bus": "0000:09:00.0"})
    assert "machine_before_gpu_sm_mhz" not in lost
    assert lost["machine_before_gpu_unavailable"].startswith("no nvidia-smi record is the device (uuid ffffffff-")
    assert "2 GPUs listed, none with its UUID or PCI bus" in lost["machine_before_gpu_unavailable"]


def test_a_driver_before_535_is_asked_for_the_throttle_reasons(nvidia_smi):
    path = nvidia_smi(readings=[[gpu_line(1755)]], before_535=True)
    state = record({"PATH": path})
    assert state["gpus"][0]["clocks_locked"] is True
    first, second = (call[0] for call in nvidia_smi.calls())
    assert first.endswith("clocks_event_reasons.active") and second.endswith("clocks_throttle_reasons.active")


def test_a_failing_or_missing_tool_is_recorded_not_raised(nvidia_smi, tmp_path):
    state = record({"PATH": nvidia_smi(readings=[], exit=9)})
    assert "gpus" not in state and state["gpu_unavailable"].startswith("nvidia-smi failed")
    assert "couldn't communicate with the NVIDIA driver" in state["gpu_unavailable"]
    (tmp_path / "empty").mkdir()
    nothing = record({"PATH": str(tmp_path / "empty")})
    assert nothing["gpu_tool"] is None and nothing["gpu_unavailable"] == "neither nvidia-smi nor rocm-smi on PATH"
    assert nothing["cpu_model"]  # the CPU's state is read all the same


def test_rocm_smi_clocks_and_performance_level(tmp_path):
    answer = {"card0": {"sclk clock speed:": "(2482Mhz)", "mclk clock speed:": "(1249Mhz)",
                        "Performance Level": "manual", "Card Series": "Navi 31 [Radeon RX 7900 XT/7900 XTX]",
                        "PCI Bus": "0000:03:00.0"},
              "card1": {"sclk clock speed:": "(500Mhz)", "mclk clock speed:": "(96Mhz)", "Performance Level": "auto",
                        "Card Series": "Raphael", "PCI Bus": "0000:7C:00.0"}, "system": {"Driver version": "6.8"}}
    fake_tool(tmp_path / "bin", "rocm-smi", f"import json\nprint(json.dumps({answer!r}))\n")
    gpus = record({"PATH": str(tmp_path / "bin")})["gpus"]
    assert [(g["index"], g["sm_mhz"], g["mem_mhz"], g["clock_control"], g["clocks_locked"]) for g in gpus] == [
        (0, 2482.0, 1249.0, "manual", True), (1, 500.0, 96.0, "auto", False)]
    assert gpus[0]["name"] == "Navi 31 [Radeon RX 7900 XT/7900 XTX]"
    # RADV's deviceUUID is not rocm-smi's unique ID: the device is found by its PCI bus.
    machine = {when: {"gpu_tool": "rocm-smi", "gpus": gpus} for when in ("before", "after")}
    integrated = run_columns(machine, {"name": "AMD Radeon Graphics (RADV RAPHAEL_MENDOCINO)", "type": "integrated_gpu",
                                       "uuid": "00000000-7c00-0000-0000-000000000000", "pci_bus": "0000:7c:00.0"})
    assert integrated["machine_before_gpu_index"] == 1 and integrated["machine_before_gpu_matched_by"] == "pci_bus"


def fake_root(tmp_path: Path, cpufreq: bool) -> Path:
    root = tmp_path / "root"
    (root / "proc").mkdir(parents=True)
    (root / "proc" / "cpuinfo").write_text("processor\t: 0\nmodel name\t: AMD Ryzen 9 7950X 16-Core Processor\n"
                                           "cpu MHz\t\t: 3000.000\n\nprocessor\t: 1\nmodel name\t: AMD Ryzen 9 "
                                           "7950X 16-Core Processor\ncpu MHz\t\t: 5000.000\n")
    (root / "proc" / "loadavg").write_text("0.52 0.31 0.20 1/500 12345\n")
    for cpu, (governor, khz) in enumerate((("performance", 4500000), ("powersave", 5500000))):
        folder = root / "sys" / "devices" / "system" / "cpu" / f"cpu{cpu}"
        folder.mkdir(parents=True)
        if cpufreq:
            (folder / "cpufreq").mkdir()
            (folder / "cpufreq" / "scaling_governor").write_text(governor + "\n")
            (folder / "cpufreq" / "scaling_cur_freq").write_text(f"{khz}\n")
    return root


def test_the_cpu_model_governor_frequency_and_load_are_read_from_proc_and_sys(tmp_path):
    state = cpu_state({"LP_NUM_THREADS": "4", "LP_NATIVE_VECTOR_WIDTH": "128"}, fake_root(tmp_path, cpufreq=True))
    assert state["cpu_model"] == "AMD Ryzen 9 7950X 16-Core Processor"
    assert state["cpu_governor"] == "performance, powersave"
    assert state["cpu_mhz"] == 5000.0 and state["cpu_mhz_source"] == "cpufreq scaling_cur_freq"
    assert (state["load_1m"], state["load_5m"], state["load_15m"]) == (0.52, 0.31, 0.20)
    assert state["lp_num_threads"] == "4" and state["lp_native_vector_width"] == "128"


def test_a_vm_without_cpufreq_says_the_governor_is_unavailable_and_why(tmp_path):
    state = cpu_state({}, fake_root(tmp_path / "vm", cpufreq=False))
    assert state["cpu_governor"].startswith("unavailable: no cpufreq scaling_governor in /sys")
    assert state["cpu_mhz"] == 4000.0 and state["cpu_mhz_source"] == "/proc/cpuinfo"
    assert state["lp_num_threads"] is None


SMALL = """\
name: machine
scenes: [{kind: interior, triangles: 2000, seed: 1}]
views: {count: 2}
resolution: [16, 16]
spp: 1
bounces: 2
repetitions: 3
min_sample_ms: 5
methods:
  Wide4: {arity: 4}
"""


def test_a_lavapipe_run_records_the_cpu_state_before_and_after(wbvh, tmp_path, monkeypatch):
    monkeypatch.setenv("LP_NUM_THREADS", "1")
    path = tmp_path / "machine.yaml"
    path.write_text(SMALL)
    run = expand(load_config(path))[0]
    scene = prepare(run.scene, run.views, tmp_path / "cache")
    outcome = execute(wbvh, Task(keyed(run, "5c" * 32, "7e" * 32), scene))
    assert outcome.status == Status.DONE, outcome.reason
    assert set(outcome.document[MACHINE]) == {"before", "after"}
    rows = pd.DataFrame(flatten_run(outcome, PROVENANCE, 0.25))
    model = next(line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
                 if line.startswith("model name"))
    for when in ("before", "after"):
        assert (rows[f"machine_{when}_cpu_model"] == model).all()
        assert (rows[f"machine_{when}_lp_num_threads"] == "1").all()
        assert rows[f"machine_{when}_load_1m"].between(0, 1000).all()
        assert (rows[f"machine_{when}_cpus_usable"] == len(os.sched_getaffinity(0))).all()
        assert rows[f"machine_{when}_cpu_governor"].str.len().gt(0).all()
    assert "machine_before_gpu_sm_mhz" not in rows  # a CPU device: no GPU's clocks, even where a tool lists GPUs
    assert rows["device_type"].eq("cpu").all()
    facts = {row.cells[0].text: row.cells[1].text for row in setup_table(rows.assign(source="lavapipe")).rows}
    assert facts["CPU"] == model and facts["CPU driver threads"].startswith("LP_NUM_THREADS 1")


def gpu_document(machine: dict) -> dict:
    measured = {"rays": 4096, "ms": [2.0, 2.1, 2.2], "mrps": [4096 / (m * 1e3) for m in (2.0, 2.1, 2.2)]}
    return {"schema_version": 1, "device": {"name": H100, "driver": "nvidia", "type": "discrete_gpu",
                                            "uuid": gpu_uuid(0).removeprefix("GPU-"), "pci_bus": "0000:01:00.0"},
            "scene": {"path": "s.ply", "sha256": "ab" * 32, "triangles": 2000},
            "trace": {"language": "glsl", "views": [{"view": "view0", "primary": measured}]}, MACHINE: machine}


def gpu_rows(tmp_path: Path, path: str, count: int) -> pd.DataFrame:
    """count runs, each with the state the fake nvidia-smi gives before and after it."""
    config = tmp_path / "gpu.yaml"
    config.write_text(SMALL.replace("Wide4: {arity: 4}", "Wide4: {arity: 4}\nsweep: {ct: [1, 2, 3, 4]}"))
    rows = []
    for index, run in enumerate(expand(load_config(config))[:count]):
        machine = {"before": record({"PATH": path}), "after": record({"PATH": path})}
        outcome = Outcome(keyed(run, "5c" * 32, "7e" * 32), Status.DONE, 0, "", "", gpu_document(machine), 1.0,
                          f"2026-12-13T10:00:0{index}+00:00")
        rows += flatten_run(outcome, PROVENANCE, 0.25)
    return pd.DataFrame(rows).assign(source=H100)


def test_clocks_that_moved_or_were_not_locked_are_warned_about_with_the_count(nvidia_smi, tmp_path):
    # Two GPUs: the run's (named as its device) and another whose clocks are no concern.
    other = gpu_line(300, 400, "0x0000000000000001", 1, "NVIDIA RTX A2000")
    readings = [[gpu_line(1755), other], [gpu_line(1755), other],  # run 1: locked, steady
                [gpu_line(1755), other], [gpu_line(1590, reasons="0x0000000000000006"), other],  # run 2: power cap
                [gpu_line(345, 405, "0x0000000000000001"), other], [gpu_line(1980, reasons="0x0"), other]]  # run 3
    rows = gpu_rows(tmp_path, nvidia_smi(readings=readings), 3)
    runs = rows.drop_duplicates("run_key")
    assert list(runs["machine_before_gpu_sm_mhz"]) == [1755.0, 1755.0, 345.0]
    assert list(runs["machine_after_gpu_sm_mhz"]) == [1755.0, 1590.0, 1980.0]
    assert list(runs["machine_after_gpu_clocks_locked"]) == [True, True, False]
    assert (runs["machine_before_gpu_matched_by"] == "uuid").all() and (runs["machine_before_gpu_index"] == 0).all()
    warnings = machine_warnings(rows)
    assert f"{H100}: the GPU clocks moved between before and after 2 of 3 runs." in warnings
    assert any(warning.startswith(f"{H100}: the GPU clocks were not locked in 1 of 3 runs (the paper locked them")
               for warning in warnings)
    facts = {row.cells[0].text: row.cells[1].text for row in setup_table(rows).rows}
    assert facts["GPU clocks (MHz)"] == ("SM 345–1980, memory 405–2619 (before and after each run); "
                                         "locked in 2 of 3 runs")


def test_locked_steady_clocks_give_no_warning_and_no_tool_says_why(nvidia_smi, tmp_path):
    assert machine_warnings(gpu_rows(tmp_path, nvidia_smi(readings=[[gpu_line(1755)]]), 2)) == []
    (tmp_path / "empty").mkdir()
    unrecorded = machine_warnings(gpu_rows(tmp_path, str(tmp_path / "empty"), 1))
    assert unrecorded == [f"{H100}: GPU clocks not recorded (neither nvidia-smi nor rocm-smi on PATH)."]


def test_a_high_load_on_a_cpu_driver_is_warned_about_with_its_threshold(tmp_path):
    config = tmp_path / "cpu.yaml"
    config.write_text(SMALL.replace("Wide4: {arity: 4}", "Wide4: {arity: 4}\nsweep: {ct: [1, 2]}"))
    rows = []
    for index, (run, load) in enumerate(zip(expand(load_config(config)), ("2.10", "3.70"))):
        root = fake_root(tmp_path / str(index), cpufreq=False)
        (root / "proc" / "loadavg").write_text(f"{load} 1.0 1.0 1/300 999\n")
        state = {**record({"PATH": ""}, root)}
        document = gpu_document({"before": state, "after": state})
        document["device"] = {"name": "llvmpipe (LLVM 15.0.6, 256 bits)", "driver": "llvmpipe", "type": "cpu"}
        outcome = Outcome(keyed(run, "5c" * 32, "7e" * 32), Status.DONE, 0, "", "", document, 1.0,
                          f"2026-12-13T10:00:0{index}+00:00")
        rows += flatten_run(outcome, PROVENANCE, 0.25)
    frame = pd.DataFrame(rows).assign(source="lavapipe", machine_before_cpus_usable=2, machine_after_cpus_usable=2)
    assert machine_warnings(frame) == [
        "lavapipe: the 1-minute load average exceeded 1.5 per usable CPU before or after 1 of 2 runs (up to 3.7): "
        "other work competed for the CPUs the driver runs on."]

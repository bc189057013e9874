"""Shared pytest fixtures. The core binary comes from $WBVH (make sets it)."""
import json
import os
import shutil
import stat
import sys
import textwrap
from dataclasses import dataclass
from pathlib import Path

import pytest

from harness.core_parameters import TABLE_FILE

REPO = Path(__file__).resolve().parent.parent

# Every test runs the core on the CPU driver (lavapipe), whatever this machine's default
# device is: exact counters, images and Embree agreement assume it (a GPU's approximate
# divides and flushed denormals are no bugs). WBVH_DEVICE_TYPE reaches every wbvh the tests
# start, those of their sweeps and Dask workers too; WBVH_DEVICE, which would point them
# elsewhere, is cleared. Tests of device choice set their own (tests/test_device_choice.py).
os.environ["WBVH_DEVICE_TYPE"] = "cpu"
os.environ.pop("WBVH_DEVICE", None)


def pytest_collection_modifyitems(items):
    """Slow tests first, in their files' order otherwise: pytest-xdist hands the workers whole
    files in this order (make test: --dist loadfile), so the long files start early and the
    workers finish together instead of one waiting on the last long file."""
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)


@pytest.fixture(scope="session")
def wbvh() -> Path:
    path = Path(os.environ.get("WBVH", "build/wbvh"))
    if not path.is_absolute():
        path = REPO / path
    if not path.exists():
        pytest.fail(f"the core binary {path} is missing: run `make build` (or set WBVH)")
    return path


# --- A fake `wbvh` for the harness's runner and store tests --------------------------
# It takes the core's flags (from the parameter table), answers `wbvh ... run ...` with a
# JSON document of the shape the core prints, and can be told (through a plan file) to fail, exit 3, print garbage, or hang.


FAKE_WBVH_SOURCE = textwrap.dedent('''
    import argparse, hashlib, json, os, pathlib, sys, time
    here = pathlib.Path(__file__).parent
    plan = json.loads((here / "plan.json").read_text()) if (here / "plan.json").exists() else {}
    def document_of(args, repeat):
        views = [v["name"] for v in json.loads(pathlib.Path(args.views).read_text())["views"]]
        arity = int(args.arity)
        def kind(base):
            ms = [base * (1 + 0.01 * r) for r in range(repeat)]
            return {"rays": 4096, "ms": ms, "mrps": [4096 / (m * 1e3) for m in ms]}
        document = {
            "schema_version": 1,
            "device": {"name": "llvmpipe (LLVM 15.0.6, 256 bits)", "driver": "llvmpipe",
                       "driver_info": "Mesa 25.0.7-2~bpo12+1 (LLVM 15.0.6)", "api_version": "1.4.305",
                       "type": "cpu", "subgroup_size": 8},
            "scene": {"path": args.scene, "sha256": hashlib.sha256(pathlib.Path(args.scene).read_bytes()).hexdigest(), "triangles": 10000, "degenerate": 0,
                      "bounds": {"min": [0, 0, 0], "max": [1, 1, 1]}},
            "build": {"builder": args.builder, "arity": arity, "ct": float(args.ct), "ci": float(args.ci),
                      "ploc_radius": int(args.ploc_radius), "max_leaf_size": int(args.max_leaf_size),
                      "times_ms": {"morton": 0.1, "sort": 0.2, "ploc": 0.3, "collapse": 0.1, "widen": 0.1, "total": 0.8},
                      "ploc_iterations": 12,
                      "stats": {"internal_nodes": 100, "leaves": 300, "avg_children_per_node": arity - 0.5,
                                "avg_prims_per_leaf": 2.1, "sah_cost": 40.0, "max_leaf_depth": 12, "avg_leaf_depth": 8.5,
                                "node_bytes": 6400, "triangle_bytes": 480000, "leaf_size_histogram": [0, 10, 20, 5]}},
            "trace": {"language": args.language or "glsl", "kernel": args.kernel,
                      "workgroup": [int(x) for x in args.workgroup.split("x")], "stack_size": int(args.stack_size),
                      "spp": int(args.spp), "bounces": int(args.bounces),
                      "resolution": [int(x) for x in args.resolution.split("x")],
                      "views": [{"view": v, "renders_per_sample": 1, "total_ms": [5.0] * repeat, "primary": kind(1.0 + arity / 10),
                                 "secondary": kind(2.0 + arity / 10)} for v in views],
                      "repeat": repeat,
                      "primary": {"rays": 4096 * len(views), "mrps_per_repeat": [1.0] * repeat},
                      "secondary": {"rays": 4096 * len(views), "mrps_per_repeat": [1.0] * repeat},
                      "images_identical_across_repeats": True,
                      "rays_issued": 8192 * len(views) * repeat, "rays_finished": 8192 * len(views) * repeat,
                      "counters": {"primary": {"nodes_visited": 10, "boxes_tested": 40, "triangles_tested": 20},
                                   "secondary": {"nodes_visited": 30, "boxes_tested": 90, "triangles_tested": 50}}},
            "pipeline": {"available": False},
        }
        if repeat:  # plan steal: the share of the machine's CPU time stolen during every sample
            steal = plan.get("steal", 0.0)
            document["trace"]["interference"] = {"cpus": 2, "wall_ms": [5.0] * repeat,
                                                 "process_cpu_ms": [4.0] * repeat,
                                                 "steal_ms": [steal * 5.0 * 2] * repeat, "steal_share": [steal] * repeat}
        return document

    parser = argparse.ArgumentParser()
    # The core's flags: its parameter table's (the harness's checked copy), and the others.
    for parameter in json.loads(pathlib.Path(TABLE_FILE).read_text())["parameters"]:
        if parameter["type"] == "flag":
            parser.add_argument(parameter["flag"], action="store_true")
        else:
            parser.add_argument(parameter["flag"])
    for flag in ("--device", "--device-type", "--timeout-s", "--scene", "--views", "--image-dir"):
        parser.add_argument(flag)
    parser.add_argument("--json", action="store_true")
    parser.add_argument("command")
    args = parser.parse_args()
    if args.command == "serve":  # the run's steps on request, as `wbvh serve` answers them
        prepared = {}
        for line in sys.stdin:
            request = json.loads(line)
            if request["request"] == "quit":
                break
            run_id = request.get("run")
            if request["request"] == "prepare":
                run_args = parser.parse_args([*request["arguments"], "run"])
                run_args.device, run_args.device_type, run_args.timeout_s = args.device, args.device_type, args.timeout_s
                # A run prepared again in another process of its round set (given the first's
                # renders per sample) is a replica, logged apart: calls are the runs.
                replica = "renders_per_sample" in request
                log_file = here / ("replicas.jsonl" if replica else "calls.jsonl")
                with open(log_file, "a") as log:
                    call = sum(1 for _ in open(log_file)) + 1 if log_file.exists() else 1
                    log.write(json.dumps({"call": call, "pid": os.getpid(), **vars(run_args)}) + "\\n")
                call = None if replica else call
                code = plan.get("exit_by_arity", {}).get(run_args.arity)
                if code is not None:
                    print(json.dumps({"ok": False, "run": run_id, "exit_code": code,
                                      "error": f"arity {run_args.arity} refused by the plan"}), flush=True)
                    continue
                prepared[run_id] = {"args": run_args, "call": call, "samples": 0}
                renders = request.get("renders_per_sample") or [1] * len(json.loads(pathlib.Path(run_args.views).read_text())["views"])
                print(json.dumps({"ok": True, "run": run_id, "renders_per_sample": renders}), flush=True)
            elif request["request"] == "drop":
                prepared.pop(run_id)
                print(json.dumps({"ok": True, "run": run_id}), flush=True)
            elif request["request"] == "sample":
                run = prepared[run_id]
                if (run["call"] is not None and plan.get("hang_on_call") == run["call"]) or plan.get("hang"):
                    time.sleep(3600)
                run["samples"] += 1
                arity = int(run["args"].arity)
                print(json.dumps({"ok": True, "run": run_id, "sample": {
                    "primary": {"rays": 4096, "ms": 1.0 + arity / 10},
                    "secondary": {"rays": 4096, "ms": 2.0 + arity / 10},
                    "wall_ms": 5.0, "process_cpu_ms": 4.0, "steal_ms": 0.0}}), flush=True)
            elif request["request"] == "finish":
                run = prepared.pop(run_id)
                if plan.get("garbage"):
                    print("this is not JSON", flush=True)
                    continue
                print(json.dumps({"ok": True, "run": run_id, "document": document_of(run["args"], run["samples"])}),
                      flush=True)
        sys.exit(0)
    # Not logged as calls. params: the fixture's copy of the harness's table, unless a test changed it.
    if args.command == "params":
        print((here / "params.json").read_text())
        sys.exit(0)
    if args.command == "info":
        names = plan.get("devices", ["llvmpipe (LLVM 15.0.6, 256 bits)"])
        print(json.dumps({"selected_device": 0, "devices": [{"index": i, "name": name, "type": "cpu"}
                                                             for i, name in enumerate(names)]}))
        sys.exit(0)
    with open(here / "calls.jsonl", "a") as log:
        call = sum(1 for _ in open(here / "calls.jsonl")) + 1 if (here / "calls.jsonl").exists() else 1
        log.write(json.dumps({"call": call, "pid": os.getpid(), **vars(args)}) + "\\n")
    if plan.get("hang_on_call") == call or plan.get("hang"):
        time.sleep(3600)
    if args.command == "verify":
        verify = plan.get("verify", {"exit": 0})  # {"exit": N} or {"hang_with_child": true}
        if verify.get("hang_with_child"):
            import subprocess
            child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(3600)"])
            (here / "verify_child.pid").write_text(str(child.pid))
            time.sleep(3600)
        print(f"verify: {verify['exit']} rays disagree with Embree" if verify["exit"] else "verify: every ray agrees",
              file=sys.stderr)
        sys.exit(verify["exit"])
    code = plan.get("exit_by_arity", {}).get(args.arity)
    if code is not None:
        print(f"wbvh: error: arity {args.arity} refused by the plan", file=sys.stderr)
        sys.exit(code)
    if plan.get("garbage"):
        print("this is not JSON")
        sys.exit(0)
    print(json.dumps(document_of(args, int(args.repeat))))
''')


@dataclass
class FakeWbvh:
    path: Path

    def plan(self, **plan) -> None:
        """hang_on_call=N, hang=True, exit_by_arity={"8": 3}, garbage=True, steal=SHARE,
        verify={"exit": 4} or {"hang_with_child": True}, devices=[NAME, ...] (`info`'s);
        {} behaves."""
        (self.path.parent / "plan.json").write_text(json.dumps(plan))

    def calls(self, log: str = "calls") -> list[dict]:
        """The runs asked for (log="replicas": their preparations in the other serve
        processes of their round sets)."""
        file = self.path.parent / f"{log}.jsonl"
        return [json.loads(line) for line in file.read_text().splitlines()] if file.exists() else []


@pytest.fixture
def fake_wbvh(tmp_path: Path) -> FakeWbvh:
    return make_fake_wbvh(tmp_path / "fake_wbvh")


def make_fake_wbvh(folder: Path) -> FakeWbvh:
    """The fake wbvh in folder (for fixtures of a wider scope than a test's)."""
    folder.mkdir(parents=True)
    script = folder / "wbvh"
    script.write_text(f"#!{sys.executable}\nTABLE_FILE = {str(TABLE_FILE)!r}\n" + FAKE_WBVH_SOURCE)
    shutil.copyfile(REPO / "harness" / "core_parameters.json", folder / "params.json")
    script.chmod(script.stat().st_mode | stat.S_IEXEC)
    return FakeWbvh(script)

"""The core's stage graph: which folders of vulkan_core/src (scene, bvh, nodes, trace,
measure, params, cli, device, common) include which (`#include "FOLDER/..."` naming a file
of src/FOLDER; tests left out; the shaders' shared layout headers are no stage), against
the stages vulkan_core/CMakeLists.txt declares (`wbvh_stage(NAME STAGES...)`, and the CLI's
`target_link_libraries(wbvh PRIVATE wbvh_...)`).

`python tools/include_graph.py` prints one line per folder with the stages it includes
(`--dot`: Graphviz) and exits non-zero on an include no declaration allows (a stage may
include the stages it declares and theirs) or a cycle among the declarations; `--check`
prints only the problems (the build runs it: the stage_graph target).
"""

from __future__ import annotations

import argparse
import re
import sys
from collections import defaultdict
from pathlib import Path

CORE = Path(__file__).resolve().parents[1] / "vulkan_core"
INCLUDE = re.compile(r'^\s*#include\s+"(([a-z_]+)/[^"]+)"', re.MULTILINE)
STAGE = re.compile(r"^wbvh_stage\((\w+)([^)]*)\)", re.MULTILINE)
CLI = re.compile(r"^target_link_libraries\(wbvh PRIVATE ((?:wbvh_\w+\s*)+)", re.MULTILINE)
KEYWORDS = {"LIBRARIES", "SOURCES"}


def graph(root: Path = CORE / "src") -> dict[str, dict[str, set[str]]]:
    """folder -> included folder -> the including files (relative to src)."""
    folders = {path.name for path in root.iterdir() if path.is_dir()}
    edges: dict[str, dict[str, set[str]]] = {folder: defaultdict(set) for folder in sorted(folders)}
    for path in sorted(root.rglob("*")):
        if path.suffix not in (".h", ".cpp") or path.stem.endswith("_test"):
            continue
        folder = path.relative_to(root).parts[0]
        for header, target in INCLUDE.findall(path.read_text()):
            if target in folders and target != folder and (root / header).exists():
                edges[folder][target].add(str(path.relative_to(root)))
    return edges


def declared(cmake: Path = CORE / "CMakeLists.txt") -> dict[str, set[str]]:
    """stage -> the stages it declares (CMake's wbvh_stage calls and the CLI's link line)."""
    text = cmake.read_text()
    stages: dict[str, set[str]] = {}
    for name, arguments in STAGE.findall(text):
        words = arguments.split()
        cut = next((i for i, word in enumerate(words) if word in KEYWORDS), len(words))
        stages[name] = set(words[:cut])
    stages["common"] = set()  # the interface library every stage builds on
    for libraries in CLI.findall(text):
        stages["cli"] = {library.removeprefix("wbvh_") for library in libraries.split()}
    return stages


def reachable(stages: dict[str, set[str]], start: str) -> set[str]:
    seen: set[str] = set()
    todo = list(stages.get(start, ()))
    while todo:
        stage = todo.pop()
        if stage not in seen:
            seen.add(stage)
            todo.extend(stages.get(stage, ()))
    return seen


def cycles(stages: dict[str, set[str]]) -> list[str]:
    """Stages that reach themselves through their declarations."""
    return sorted(stage for stage in stages if stage in reachable(stages, stage))


def problems(edges: dict[str, dict[str, set[str]]], stages: dict[str, set[str]]) -> list[str]:
    found = [f"{folder}: a folder of src/ with no wbvh_stage declaration in CMakeLists.txt"
             for folder in edges if folder not in stages]
    found += [f"{stage}: declares {', '.join(sorted(stages[stage] - set(stages)))}, which is no stage"
              for stage in sorted(stages) if stages[stage] - set(stages)]
    found += [f"cycle: {stage} depends on itself through its declared stages" for stage in cycles(stages)]
    for folder, targets in edges.items():
        allowed = reachable(stages, folder)
        for target in sorted(set(targets) - allowed):
            found.append(f"{folder} includes {target} ({', '.join(sorted(targets[target]))}), which it does not "
                         f"declare (CMakeLists.txt: wbvh_stage({folder} ...))")
    return found


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    output = parser.add_mutually_exclusive_group()
    output.add_argument("--dot", action="store_true")
    output.add_argument("--check", action="store_true", help="print only the problems")
    args = parser.parse_args()
    edges, stages = graph(), declared()
    if args.dot:
        print("digraph core {")
        for folder, targets in edges.items():
            for target in sorted(targets):
                print(f'  "{folder}" -> "{target}";')
        print("}")
    elif not args.check:
        for folder, targets in edges.items():
            print(f"{folder}: {' '.join(sorted(targets))}  (declares: {' '.join(sorted(stages.get(folder, ())))})")
    found = problems(edges, stages)
    for problem in found:
        print(f"include_graph: {problem}", file=sys.stderr)
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())

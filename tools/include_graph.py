"""The core's stage graph: which folders of vulkan_core/src (scene, bvh, nodes, trace,
measure, params, cli, device, common) include which (`#include "FOLDER/..."`, tests
left out), and the cycles among them. `python tools/include_graph.py` prints one line
per folder with the files behind each edge (`--dot`: Graphviz) and exits non-zero on a
cycle: the evidence for splitting wbvh_core into one CMake library per stage.
"""

from __future__ import annotations

import argparse
import re
import sys
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1] / "vulkan_core" / "src"
INCLUDE = re.compile(r'^\s*#include\s+"([a-z_]+)/[^"]+"', re.MULTILINE)


def graph(root: Path = ROOT) -> dict[str, dict[str, set[str]]]:
    """folder -> included folder -> the including files (relative to src)."""
    folders = {path.name for path in root.iterdir() if path.is_dir()}
    edges: dict[str, dict[str, set[str]]] = {folder: defaultdict(set) for folder in sorted(folders)}
    for path in sorted(root.rglob("*")):
        if path.suffix not in (".h", ".cpp") or path.stem.endswith("_test"):
            continue
        folder = path.relative_to(root).parts[0]
        for target in INCLUDE.findall(path.read_text()):
            if target in folders and target != folder:
                edges[folder][target].add(str(path.relative_to(root)))
    return edges


def cycles(edges: dict[str, dict[str, set[str]]]) -> list[tuple[str, str]]:
    """Pairs of folders that include each other (directly)."""
    return sorted((a, b) for a in edges for b in edges[a] if a < b and a in edges.get(b, {}))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--dot", action="store_true")
    args = parser.parse_args()
    edges = graph()
    if args.dot:
        print("digraph core {")
        for folder, targets in edges.items():
            for target in sorted(targets):
                print(f'  "{folder}" -> "{target}";')
        print("}")
    else:
        for folder, targets in edges.items():
            print(f"{folder}: {' '.join(sorted(targets))}")
    for a, b in cycles(edges):
        print(f"cycle: {a} <-> {b} ({', '.join(sorted(edges[a][b]))} | {', '.join(sorted(edges[b][a]))})",
              file=sys.stderr)
    return 1 if cycles(edges) else 0


if __name__ == "__main__":
    sys.exit(main())

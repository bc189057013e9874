"""The harness's modules import each other in one direction: no cycle, counting imports
inside functions and the packages an import runs (tools/import_graph.py prints the graph)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

TOOL = Path(__file__).resolve().parents[1] / "tools" / "import_graph.py"


def load_tool():
    spec = importlib.util.spec_from_file_location("import_graph", TOOL)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_harness_has_no_import_cycle():
    tool = load_tool()
    edges = tool.graph()
    assert len(edges) > 30 and "harness.sweep" in edges["harness.__main__"]  # the walk sees the package
    assert tool.cycles(edges) == []


def test_the_walk_finds_a_cycle_through_a_lazy_import_and_a_package(tmp_path):
    """What the walk counts: a function's import, a relative import, and importing a.b running a's __init__."""
    tool = load_tool()
    package = tmp_path / "harness"
    (package / "sub").mkdir(parents=True)
    (package / "__init__.py").write_text("")
    (package / "sub" / "__init__.py").write_text("from .leaf import x\n")
    (package / "sub" / "leaf.py").write_text("x = 1\n")
    (package / "top.py").write_text("def f():\n    from harness.sub import leaf\n")
    assert tool.cycles(tool.graph(tmp_path)) == []
    (package / "sub" / "leaf.py").write_text("x = 1\ndef g():\n    import harness.top\n")
    assert tool.cycles(tool.graph(tmp_path)) == [["harness.sub", "harness.sub.leaf", "harness.top"]]
    (package / "sub" / "leaf.py").write_text("x = 1\n")
    (package / "other.py").write_text("from harness.top import f\n")
    (package / "sub" / "__init__.py").write_text("from harness import other\n")
    assert tool.cycles(tool.graph(tmp_path)) == [["harness.other", "harness.sub", "harness.top"]]


def test_the_cores_stage_graph_gains_no_cycle():
    """The core's src/ folders (tools/include_graph.py): the cycles left are the ones the
    CMake split per stage has to cut first (bvh/bvh.h's WideBvh from nodes/, validate() of the
    build and trace configs calling the parameter table, the device build's use of trace/'s
    dispatch sizing); none may be added."""
    spec = importlib.util.spec_from_file_location("include_graph", TOOL.with_name("include_graph.py"))
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    edges = tool.graph()
    assert {"scene", "bvh", "nodes", "trace", "measure", "params", "cli"} <= set(edges)
    assert "trace" in edges["cli"] and "scene" not in edges["common"]
    assert set(tool.cycles(edges)) <= {("bvh", "nodes"), ("bvh", "params"), ("bvh", "trace"), ("params", "trace")}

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
    assert len(edges) > 30 and "harness.sweep.run" in edges["harness.__main__"]  # the walk sees the package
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


def load_include_graph():
    spec = importlib.util.spec_from_file_location("include_graph", TOOL.with_name("include_graph.py"))
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    return tool


def test_the_cores_stages_include_only_what_cmake_declares():
    """The core's src/ folders (tools/include_graph.py, which the build runs): every
    include is allowed by the stages CMakeLists.txt declares, and they form no cycle."""
    tool = load_include_graph()
    edges, stages = tool.graph(), tool.declared()
    assert {"scene", "bvh", "nodes", "trace", "measure", "params", "cli", "device", "common"} <= set(edges)
    assert "trace" in edges["cli"] and "nodes" in edges["trace"]  # the walk sees real includes
    assert stages["nodes"] == {"bvh"} and "measure" in stages["cli"]
    assert tool.problems(edges, stages) == []


def test_the_stage_check_names_an_undeclared_include_and_a_cycle(tmp_path):
    tool = load_include_graph()
    src = tmp_path / "src"
    for folder in ("common", "bvh", "nodes"):
        (src / folder).mkdir(parents=True)
    (src / "common" / "error.h").write_text("")
    (src / "bvh" / "bvh.h").write_text('#include "common/error.h"\n#include "bvh/shared_layout.h"\n')
    (src / "nodes" / "cwbvh.h").write_text('#include "bvh/bvh.h"\n')
    cmake = tmp_path / "CMakeLists.txt"
    cmake.write_text("wbvh_stage(bvh common LIBRARIES embree)\nwbvh_stage(nodes bvh)\n"
                     "target_link_libraries(wbvh PRIVATE wbvh_nodes CLI11::CLI11)\n")
    assert tool.problems(tool.graph(src), tool.declared(cmake)) == []
    (src / "bvh" / "wide.h").write_text('#include "nodes/cwbvh.h"\n')
    assert tool.problems(tool.graph(src), tool.declared(cmake)) == [
        "bvh includes nodes (bvh/wide.h), which it does not declare (CMakeLists.txt: wbvh_stage(bvh ...))"]
    cmake.write_text("wbvh_stage(bvh common nodes)\nwbvh_stage(nodes bvh)\n")
    found = tool.problems(tool.graph(src), tool.declared(cmake))
    assert "cycle: bvh depends on itself through its declared stages" in found
    assert "cycle: nodes depends on itself through its declared stages" in found

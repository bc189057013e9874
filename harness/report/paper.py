"""The paper's numbers (paper_reference/, see its README) in the shapes of our tables'
data, so that each table shows them beside ours as one more source."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

PAPER = "Cezner, Wide Bounding Volume Hierarchies for Ray Tracing (CTU Prague, 2025)"
PAPER_SOURCE = "paper (RTX 4070 Ti)"
REFERENCE_DIR = Path(__file__).parent / "paper_reference"


def _read(name: str) -> pd.DataFrame:
    frame = pd.read_csv(REFERENCE_DIR / f"{name}.csv")
    frame.insert(0, "source", PAPER_SOURCE)
    return frame


def paper_resources() -> pd.DataFrame:
    """Table 1: source, method, kernel, workgroup, registers, local_bytes, shared_bytes."""
    return _read("table1_resources").rename(columns={
        "kernel_mode": "kernel", "register_count": "registers", "local_memory_bytes": "local_bytes",
        "shared_memory_bytes": "shared_bytes"})


def paper_ct_sweep() -> pd.DataFrame:
    """Table 2: source, method, ci, ct, rel."""
    wide = _read("table2_ct_sweep")
    long = wide.melt(id_vars=["source", "method", "ci"], var_name="ct", value_name="rel")
    long["ct"] = long["ct"].str.removeprefix("ct").astype(float)
    long["ci"] = long["ci"].astype(float)
    return long


def paper_workgroups() -> pd.DataFrame:
    """Table 3: source, method, stat (min, avg), workgroup, rel."""
    return _read("table3_workgroups").melt(id_vars=["source", "method", "stat"], var_name="workgroup",
                                           value_name="rel")


def paper_kernel_modes() -> pd.DataFrame:
    """Table 4: source, method, primary, secondary (separated over single)."""
    return _read("table4_kernel_modes").rename(columns={"primary_separated_over_single": "primary",
                                                        "secondary_separated_over_single": "secondary"})


def paper_scene_methods() -> pd.DataFrame:
    """Table 5 (and Figure 5) in the columns of data.scene_method_summary."""
    frame = _read("table5_results")
    frame["triangles"] = (frame.pop("mtris") * 1e6).round().astype(int)
    return frame.rename(columns={"avg_children_per_node": "children", "avg_prims_per_leaf": "prims",
                                 "build_rel": "build_ms_rel", "primary_mrps": "primary",
                                 "secondary_mrps": "secondary"})

"""Issue 25, 4: Table 1 from real drivers. Each column takes only the statistic names mapped
for the run's driver (harness/report/pipeline_statistics.json, every entry with its source);
the rest are shown raw, never dropped, and nothing is chosen by a max() over guessed names."""

import json

import pandas as pd

from harness.report.tables import STATISTICS_FILE, pipeline_resources, statistic_names


def run(driver: str, *executables: dict) -> pd.Series:
    return pd.Series({"device_driver": driver, "pipeline_available": True,
                      "pipeline_pipelines_trace/traverse_separated": json.dumps(list(executables))})


def executable(**statistics) -> dict:
    return {"executable": "compute", "description": "", "subgroup_size": 64, "statistics": statistics}


def test_every_driver_entry_names_its_source_and_maps_onto_table_1_columns():
    data = json.loads(STATISTICS_FILE.read_text())
    assert set(data["drivers"]) == {"radv", "anv", "nvk", "turnip", "nvidia", "lavapipe"}
    for name, driver in data["drivers"].items():
        assert driver["source"] and driver["driver_names"], name
        assert {entry["column"] for entry in driver["statistics"].values()} <= set(data["columns"]), name
    assert statistic_names()["NVIDIA"] == {"Register Count": {"column": "registers", "unit": "registers per thread"}}


def test_radv_statistics_fill_the_columns_and_the_rest_are_shown_raw():
    resources = pipeline_resources(run("radv", executable(**{
        "SGPRs": 48, "VGPRs": 96, "Spilled SGPRs": 0, "Spilled VGPRs": 4, "Scratch size": 2048, "LDS size": 0,
        "Subgroups per SIMD": 10, "Pre-Sched VGPRs": 120})))
    assert (resources["registers"], resources["local_bytes"], resources["shared_bytes"]) == (96.0, 2048.0, 0.0)
    # Pre-Sched VGPRs is larger than VGPRs: a max() over names matching "VGPR" took it.
    assert resources["other_statistics"] == ("SGPRs 48; Spilled SGPRs 0; Spilled VGPRs 4; Subgroups per SIMD 10; "
                                             "Pre-Sched VGPRs 120")


def test_an_unknown_driver_fills_no_column_and_keeps_every_statistic():
    resources = pipeline_resources(run("Some Future Driver", executable(**{"Register Count": 64, "Spills": 2})))
    assert all(pd.isna(resources[column]) for column in ("registers", "local_bytes", "shared_bytes"))
    assert resources["other_statistics"] == "Register Count 64; Spills 2"


def test_several_executables_are_joined_not_maximized():
    # ANV may compile a compute shader at more than one SIMD width: each executable's value is shown.
    resources = pipeline_resources(run("Intel open-source Mesa driver",
                                       executable(**{"GRF registers": 128, "Workgroup Memory Size": 0}),
                                       executable(**{"GRF registers": 256, "Workgroup Memory Size": 0})))
    assert resources["registers"] == "128 / 256" and resources["shared_bytes"] == 0.0
    assert pd.isna(resources["local_bytes"]) and pd.isna(resources["other_statistics"])


def test_a_driver_without_the_extension_gives_none():
    assert pipeline_resources(pd.Series({"device_driver": "llvmpipe", "pipeline_available": False})) is None

"""Results folders the report tests share, made from the results fixture: a second device
(a CPU driver), and the fixture with a CPU reference (Embree) and a staged study."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from harness.results_query import load_results, run_throughput
from harness.study import best_value

REPO = Path(__file__).resolve().parent.parent
FIXTURE = REPO / "tests" / "fixtures" / "results"
LLVMPIPE = "llvmpipe (LLVM 15.0.6, 256 bits)"
EMBREE_SPEEDUP = 6.0  # Embree's rays per second over Binary's: the paper's demo reads 5-7x


def second_device(folder: Path) -> Path:
    """The fixture as measured by a CPU driver: 100 times slower, no pipeline statistics,
    no images."""
    frame = pd.read_parquet(FIXTURE / "results.parquet")
    frame = frame.assign(device_name=LLVMPIPE, device_driver="llvmpipe", device_type="cpu", pipeline_available=False,
                         image_path=None, ms=[np.asarray(ms) * 100 for ms in frame["ms"]])
    frame = frame.drop(columns=[c for c in frame.columns if c.startswith("pipeline_pipelines_")])
    folder.mkdir()
    frame.to_parquet(folder / "results.parquet", index=False)
    return folder


def with_embree_and_study(folder: Path) -> Path:
    """The fixture plus an Embree method (Binary's rows EMBREE_SPEEDUP times faster, on the
    host) and a study.json of one stage, c_t by the average rule, over its runs at 32x2."""
    frame = pd.read_parquet(FIXTURE / "results.parquet")
    binary = frame[(frame["method"] == "Binary") & (frame["ct"] == 2.0) & (frame["workgroup"] == "32x2")
                   & (frame["kernel"] == "separated")]
    embree = binary.assign(method="Embree", backend="embree", run_key=binary["run_key"].str[::-1],
                           ms=[np.asarray(ms) / EMBREE_SPEEDUP for ms in binary["ms"]])
    folder.mkdir()
    pd.concat([frame, embree], ignore_index=True).to_parquet(folder / "results.parquet", index=False)
    staged = load_results([folder])
    stage = staged[(staged["workgroup"] == "32x2") & (staged["kernel"] == "separated") & (staged["backend"] != "embree")]
    throughput = run_throughput(stage)
    chosen = {method: float(best_value(rows.pivot_table(index="scene", columns="ct", values="mrps"), "average"))
              for method, rows in throughput.groupby("method")}
    runs = stage.drop_duplicates("run_key")
    record = {
        "stages": [{"name": "ct", "parameter": "ct", "rule": "average", "values": sorted(set(runs["ct"])), "using": [],
                    "varied": sorted(chosen), "held": {m: {"workgroup": "32x2", "kernel": "separated"} for m in chosen},
                    "chosen": chosen, "waiting": {},
                    "runs": [{"run_key": row.run_key, "method": row.method, "scene": row.scene, "ct": row.ct,
                              "status": "done"} for row in runs.itertuples()]}],
        "reference": {**{m: {"ct": ct, "workgroup": "32x2", "kernel": "separated"} for m, ct in chosen.items()},
                      "Embree": {"backend": "embree"}},
        "reference_from": {m: {"ct": "ct"} for m in chosen}}
    (folder / "study.json").write_text(json.dumps(record))
    return folder

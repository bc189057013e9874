"""The run that made a results row, rebuilt from the row (the re-measurement runs it again)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from harness.config.runs import Run
from harness.config.schema import METHOD_PARAMETERS, Config, MethodParameters
from harness.regress.exact import missing


@dataclass(frozen=True)
class StoredScene:
    """A scene as its results name it: by label (a run's key and columns use only that;
    the core reads the prepared PLY, the task's)."""

    label: str


def run_of(row: pd.Series) -> Run:
    """The run that made a results row: its method's parameters and render settings (the
    rows hold what the core ran; the run's key checks them). The fence timeout is not
    recorded: the configs' default."""
    def plain(value: Any) -> Any:
        return value.item() if isinstance(value, np.generic) else value

    width, height = (int(size) for size in row["resolution"].split("x"))
    selector = row["device_selector"]
    device = None if missing(selector) else int(selector) if str(selector).isdigit() else str(selector)
    # Runs without a device BVH (Embree's) record no build repetitions; older results no
    # requested sample length: those ran at the run's defaults.
    recorded = {field: int(row[column]) for field, column in (("min_sample_ms", "trace_min_sample_ms_requested"),
                                                              ("build_repeat", "build_repetitions"))
                if column in row.index and not missing(row[column])}
    return Run(sweep=row["sweep"], method=row["method"], scene=StoredScene(row["scene"]), views=(),
               parameters=MethodParameters(**{name: plain(row[name]) for name in METHOD_PARAMETERS}),
               resolution=(width, height), spp=int(row["spp"]), bounces=int(row["bounces"]),
               repetitions=int(row["repetitions"]), device=device, timeout_s=Config.model_fields["timeout_s"].default,
               verify=False, **recorded)

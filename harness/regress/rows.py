"""Which rows of a results table are one run, one view, one speed comparison; how a
row is named in the check's messages."""

from __future__ import annotations

from typing import Any, Callable

import pandas as pd

from harness.results_query import CONFIGURATION, configuration_text, varied_parameters

RUN_KEY = ("scene", "method", *CONFIGURATION)
ROW_KEY = (*RUN_KEY, "view", "ray_kind")
METHOD_IDENTITY = ("arity", "language", "nodes", "stack_size")  # what makes a method, not varied against Binary
SPEED_KEY = (*RUN_KEY, "ray_kind")
PAIR_KEY = tuple(column for column in SPEED_KEY if column not in ("method", *METHOD_IDENTITY))


def describer(baseline: pd.DataFrame) -> Callable[[pd.Series], str]:
    """Names a row by scene and method, the parameters the baseline varies within a
    method, and its view and ray kind where it has them."""
    varied = varied_parameters(baseline)

    def where(row: pd.Series) -> str:
        configuration = configuration_text(row, varied)
        text = f"{row['scene']} / {row['method']}" + (f" ({configuration})" if configuration else "")
        return " / ".join([text, *(str(row[column]) for column in ("view", "ray_kind") if column in row.index)])

    return where


def rows_where(frame: pd.DataFrame, values: dict[str, Any]) -> pd.DataFrame:
    selected = pd.Series(True, index=frame.index)
    for column, value in values.items():
        selected &= frame[column] == value
    return frame[selected]

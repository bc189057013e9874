"""What a regression check found."""

from __future__ import annotations

from dataclasses import dataclass, field

import pandas as pd

from harness.regress.rows import SPEED_KEY

SPEED_COLUMNS = (*SPEED_KEY, "where", "baseline", "now", "p", "dropped", "remeasured", "rounds", "verdict", "failed")


@dataclass
class Regression:
    """differences: how the results' inputs differ from the baseline's (then, unless
    compared anyway, nothing else is compared and the check fails as not comparable);
    failures: what moved (where, figure, baseline -> now); notes: what was not compared
    and why; speed: every speed comparison (SPEED_COLUMNS: where, baseline and now relative
    speeds, p, whether that is a drop; for a drop measured again the re-measured relative
    speed, each round's ratio and the verdict; failed)."""

    failures: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    speed: pd.DataFrame = field(default_factory=lambda: pd.DataFrame(columns=SPEED_COLUMNS))
    differences: list[str] = field(default_factory=list)  # of the inputs (input_differences), said first
    compared: bool = True  # False: the inputs differ and nothing was compared

    @property
    def passed(self) -> bool:
        return self.compared and not self.failures

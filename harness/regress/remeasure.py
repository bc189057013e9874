"""Two runs measured again by the core, interleaved (a speed drop's re-measurement,
harness.regress.speed)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from rich.console import Console

from harness.config.runs import keyed
from harness.config.schema import Config
from harness.hashing import sha256_file
from harness.machine_state import ENVIRONMENT_COLUMNS, RESULT_ENVIRONMENT, environment_text, result_environment
from harness.regress.exact import missing
from harness.regress.rebuild import run_of
from harness.regress.speed import RemeasureError
from harness.results_query import pooled_mrps, resolve
from harness.runner import Status, Task, execute, find_wbvh
from harness.scenes.scene_cache import PreparedScene
from harness.store import Provenance, flatten_run


class CoreRemeasurer:
    """Measures two runs again with the core, interleaved: each the `wbvh run` the sweep
    made (runner.execute of the run rebuilt from its rows, on its prepared scene and views
    from the scene cache), by the binary that measured the results."""

    def __init__(self, wbvh: Path | None, console: Console):
        """wbvh: the core binary; None: found as the sweep finds it ($WBVH, build/wbvh,
        PATH) when a drop needs it. A given path that is not an executable is an error now."""
        self.wbvh = None if wbvh is None else find_wbvh(wbvh)
        self.console = console

    def __call__(self, method_rows: pd.DataFrame, reference_rows: pd.DataFrame,
                 rounds: int) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        try:
            wbvh = self.wbvh or find_wbvh(None)
        except FileNotFoundError as error:
            raise RemeasureError(str(error)) from None
        binary = sha256_file(wbvh)
        tasks = [self._task(rows, binary) for rows in (method_rows, reference_rows)]
        provenance = Provenance(binary, None, None, "", "")
        measured: dict[str, tuple[list[float], list[float]]] = {}
        for round_index in range(rounds):
            for side, task in enumerate(tasks):
                with self.console.status(f"measuring again: {task.scene.name} / {task.run.method}, round "
                                         f"{round_index + 1} of {rounds}"):
                    outcome = execute(wbvh, task)
                if outcome.status != Status.DONE:
                    raise RemeasureError(f"{task.run.method}: {outcome.reason}")
                rows = pd.DataFrame(flatten_run(outcome, provenance, Config.model_fields["unstable_threshold"].default))
                for ray_kind, of_kind in rows.groupby("ray_kind", sort=False):
                    samples = pooled_mrps(of_kind)
                    if samples.size == 0:
                        raise RemeasureError(f"{task.run.method}: no timed repetition of its {ray_kind} rays")
                    measured.setdefault(ray_kind, ([], []))[side].append(float(np.median(samples)))
        return {kind: (np.array(method), np.array(reference)) for kind, (method, reference) in measured.items()}

    @staticmethod
    def _task(rows: pd.DataFrame, binary: str) -> Task:
        """The run of the rows as the sweep ran it, on its prepared scene and the views
        file of the scene cache that gives the rows' run key."""
        if rows.empty:
            raise RemeasureError("the reference run is not in the results")
        row = rows.iloc[0]
        if row["binary_sha256"] != binary:
            raise RemeasureError(f"{row['method']} was measured by wbvh {row['binary_sha256'][:12]}, this wbvh is "
                                 f"{binary[:12]}")
        ply = resolve(row["scene_path"])
        if ply is None:
            raise RemeasureError(f"the scene file {row['scene_path']} is gone")
        recorded = {name: None if missing(row[column]) else str(row[column])
                    for name, column in zip(RESULT_ENVIRONMENT, ENVIRONMENT_COLUMNS)}
        if recorded != result_environment():
            raise RemeasureError(f"{row['method']} was measured with {environment_text(recorded)}, this process has "
                                 f"{environment_text(result_environment())}")
        run = run_of(row)
        ply_sha256 = sha256_file(ply)
        for views in sorted(ply.parent.glob(f"{ply.stem}-views-*.views.json")):
            candidate = keyed(run, ply_sha256, sha256_file(views))
            if candidate.run_key == row["run_key"]:
                return Task(candidate, PreparedScene(row["scene"], ply, views))
        raise RemeasureError(f"no views file beside {ply} gives {row['method']}'s run key {row['run_key']}")

"""Whether a round set should be measured in several serve processes (docs/measurement.md,
"Per-process offsets"): the same small sweep (four methods on the demo's dense room, one
round set) again and again, with `round_processes` 1 and 3 in turn, each into its own
results folder. Printed per setting: each method's ratio over Binary (primary rays) in
every sweep, how far the sweeps' ratios scatter (max/min), the median half-width of their
95% intervals, and how many pairs of sweeps have each other's ratio inside their interval.
A per-process offset shows as a scatter between sweeps that the single process's
intervals do not cover.

    .venv/bin/python tools/bench_round_processes.py --sweeps 4 --budget-s 10
"""

from __future__ import annotations

import argparse
import itertools
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from harness.results_query import load_results, run_ratio  # noqa: E402  (the harness is not installed)

CONFIG = """\
name: processes
scenes:
  - {{kind: dense_room, triangles: 20000, seed: 1, name: lynxsdesign}}
views: {{count: 2, seed: 0}}
resolution: [128, 128]
spp: 1
bounces: 3
repetitions: 3
timeout_s: 120
round_budget_s: {budget}
round_processes: {processes}
defaults: {{workgroup: 32x2, ct: 2}}
methods:
  Binary: {{arity: 2}}
  Wide4: {{arity: 4}}
  Wide8: {{arity: 8}}
  Wide8 CWBVH: {{arity: 8, traversal: cwbvh}}
"""


def sweep(folder: Path, processes: int, budget_s: float) -> dict[str, tuple[float, float, float]]:
    """Each method's primary-ray ratio over Binary: (value, low, high)."""
    folder.mkdir(parents=True)
    config = folder / "config.yaml"
    config.write_text(CONFIG.format(budget=budget_s, processes=processes))
    subprocess.run([sys.executable, "-m", "harness", "sweep", str(config), "--results-dir", str(folder / "results")],
                   cwd=REPO, check=True, stdout=subprocess.DEVNULL)
    frame = load_results([folder / "results" / "processes"])
    primary = frame[frame["ray_kind"] == "primary"]
    runs = {method: run for method, run in primary.groupby("method", sort=False)}
    ratios = {}
    for method, run in runs.items():
        if method != "Binary":
            ratio = run_ratio(run, runs["Binary"])
            ratios[method] = (ratio.value, ratio.low, ratio.high)
    return ratios


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sweeps", type=int, default=4, help="sweeps per setting, the settings in turn")
    parser.add_argument("--budget-s", type=float, default=10, help="the round set's budget beyond 3 rounds")
    parser.add_argument("--settings", default="1,3", help="round_processes values, comma-separated")
    args = parser.parse_args()
    settings = [int(x) for x in args.settings.split(",")]
    found: dict[int, list[dict]] = {k: [] for k in settings}
    with tempfile.TemporaryDirectory() as scratch:
        for index in range(args.sweeps):
            for processes in settings:
                started = time.monotonic()
                ratios = sweep(Path(scratch) / f"{processes}-{index}", processes, args.budget_s)
                found[processes].append(ratios)
                print(json.dumps({"round_processes": processes, "sweep": index,
                                  "seconds": round(time.monotonic() - started, 1),
                                  "ratios": {m: [round(x, 4) for x in r] for m, r in ratios.items()}}), flush=True)
    for processes, sweeps in found.items():
        methods = list(sweeps[0])
        scatter = {m: max(s[m][0] for s in sweeps) / min(s[m][0] for s in sweeps) for m in methods}
        widths = [(s[m][2] - s[m][1]) / 2 / s[m][0] for s in sweeps for m in methods]
        pairs = list(itertools.combinations(range(len(sweeps)), 2))
        inside = sum(a[m][1] <= b[m][0] <= a[m][2] and b[m][1] <= a[m][0] <= b[m][2]
                     for i, j in pairs for m in methods for a, b in [(sweeps[i], sweeps[j])])
        print(json.dumps({"round_processes": processes, "sweeps": len(sweeps),
                          "max_over_min": {m: round(v, 4) for m, v in scatter.items()},
                          "half_width_median": round(float(np.median(widths)), 4),
                          "inside_each_other": f"{inside}/{len(pairs) * len(methods)}"}), flush=True)


if __name__ == "__main__":
    main()

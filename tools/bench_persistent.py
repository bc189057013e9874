"""Persistent separated traversal, resident launch vs one invocation per ray
(docs/measurement.md, "Persistent traversal in both modes"): MRays/s of the
separated kernels launched as the core sizes them (what the device holds
resident) and with --persistent-workgroups ceil(rays / workgroup) (the
launch GPUs got before: one invocation per ray, the workgroups after the
resident ones finding the pool empty). Per bounce: bounce 0 (primary rays),
bounce 1 alone (the secondary rays of a --bounces 1 run) and bounces 1 to N
pooled (of a --bounces N run, late bounces with few rays included). Both
launches alternate within every round, so a shared machine's load falls on
both; the medians over rounds and their ratio are printed, with the load
average. Not a test: it prints figures.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
from pathlib import Path

import numpy as np
import trimesh

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "tools"))
from wbvh_json import wbvh_json  # noqa: E402  (beside this script)


def make_scene(folder: Path) -> list[str]:
    """A ground, spheres and boxes (about 45k triangles): rays that bounce a few times."""
    rng = np.random.default_rng(7)
    parts = [trimesh.creation.box(extents=[12, 0.1, 12]).apply_translation([0, -0.05, 0])]
    for _ in range(10):
        radius = rng.uniform(0.3, 1.0)
        parts.append(trimesh.creation.icosphere(subdivisions=4, radius=radius)
                     .apply_translation([rng.uniform(-4, 4), radius, rng.uniform(-4, 4)]))
    for centre in rng.uniform([-5, 0, -5], [5, 2, 5], (300, 3)):
        parts.append(trimesh.creation.box(extents=rng.uniform(0.1, 0.6, 3)).apply_translation(centre))
    folder.mkdir(parents=True, exist_ok=True)
    path, views = folder / "persistent.ply", folder / "persistent.views.json"
    trimesh.util.concatenate(parts).export(path, encoding="binary")
    views.write_text(json.dumps({"views": [
        {"name": "front", "position": [0, 2.0, 8], "look_at": [0, 0.5, 0], "up": [0, 1, 0], "fov_y_deg": 55}]}))
    return ["--scene", str(path), "--views", str(views)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--wbvh", type=Path, default=REPO / "build" / "wbvh")
    parser.add_argument("--resolution", default="128x128")
    parser.add_argument("--workgroup", default="32x2")
    parser.add_argument("--bounces", type=int, default=6, help="N of the pooled bounces 1..N")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--arity", type=int, default=4)
    args = parser.parse_args()
    scene = make_scene(REPO / "scenes" / "cache" / "bench_persistent")
    width, height = map(int, args.resolution.split("x"))
    wx, wy = map(int, args.workgroup.split("x"))
    per_ray = -(-width * height // (wx * wy))
    launches = {"resident": [], "per_ray": ["--persistent-workgroups", str(per_ray)]}
    figures: dict[tuple[str, str], list[float]] = {}
    dispatch = {}
    loads = []
    checks = []
    for round_index in range(args.rounds):
        for bounces in (1, args.bounces):
            for name, flags in launches.items():
                loads.append(os.getloadavg()[0])
                doc = wbvh_json(args.wbvh, "run", [*scene, "--resolution", args.resolution, "--workgroup",
                                                   args.workgroup, "--spp", "1", "--bounces", str(bounces),
                                                   "--arity", str(args.arity), "--kernel", "separated",
                                                   "--repeat", "3", *flags], 600)
                trace = doc["trace"]
                dispatch[name] = trace["dispatch"]
                # Per ray kind: the shader clock's MRays/s (participants only) and the
                # timestamps' (the whole dispatch, empty workgroups included).
                kinds = {"primary": "bounce 0", "secondary": "bounce 1"} if bounces == 1 else \
                    {"secondary": f"bounces 1-{bounces}"}
                for kind, what in kinds.items():
                    figures.setdefault((what, name), []).append(trace[kind]["mrps"])
                    (view,) = trace["views"]  # one view: its samples' rays over their timestamps
                    figures.setdefault((what + " (timestamps)", name), []).append(
                        statistics.median(view[kind]["rays"] / ms / 1e3 for ms in view["timestamps_ms"][kind]))
                check = trace.get("clock_check", {})
                checks.append(check)
                print(f"round {round_index + 1} bounces {bounces} {name}: primary {trace['primary']['mrps']:.3f}, "
                      f"secondary {trace['secondary']['mrps']:.3f} MRays/s ({trace['clock']}); clock_check ratio "
                      f"{check.get('ratio', 0):.3f}, best {check.get('best_ratio', 0):.3f}, ok {check.get('ok')}",
                      file=sys.stderr)
    print(f"device: {doc['device']['name']}; {args.resolution}, workgroup {args.workgroup}, arity {args.arity}, "
          f"{args.rounds} rounds; load average (1 min) {min(loads):.1f} to {max(loads):.1f}")
    for name, d in dispatch.items():
        print(f"  {name}: {d['workgroups']} workgroups launched ({d['launched_subgroups']} subgroups), "
              f"participating subgroups {d['participating_subgroups']['min']}..{d['participating_subgroups']['max']}")
    if checks and "ratio" in checks[0]:
        ratios = [c["ratio"] for c in checks]
        best = [c["best_ratio"] for c in checks]
        print(f"clock_check over {len(checks)} runs: ratio {min(ratios):.3f} to {max(ratios):.3f} (median "
              f"{statistics.median(ratios):.3f}), best dispatch {min(best):.3f} to {max(best):.3f}, "
              f"{sum(c['ok'] for c in checks)} ok; tick_ns {checks[0]['tick_ns']} ({checks[0]['source']})")
    print(f"{'':26} {'resident':>10} {'per ray':>10} {'resident / per ray':>20}")
    for what in dict.fromkeys(k for k, _ in figures):
        resident = statistics.median(figures[(what, "resident")])
        per_ray_mrps = statistics.median(figures[(what, "per_ray")])
        ratios = [a / b for a, b in zip(figures[(what, "resident")], figures[(what, "per_ray")])]
        print(f"{what:26} {resident:10.3f} {per_ray_mrps:10.3f} {statistics.median(ratios):20.2f}")


if __name__ == "__main__":
    main()

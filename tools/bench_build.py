"""Build benchmark (`make bench-build`): the device BVH build against Embree's
own build of the same mesh and thread count, and the SAH cost of the PLOC++
tree against a CPU binned-SAH build. Not a test: it prints figures.

Meshes are uniformly random triangles (the build's cost hardly depends on
the scene's look) plus, when the harness can make one, a procedural scene.

The build parameters' flags come from the core's parameter table
(harness.core_parameters), those the script does not choose at the harness's defaults,
as a sweep's run gets them. Build times are warm, as a run's: device timestamps per
stage, the median of --repeat builds after a warm-up build that compiles the kernels
(that one's host time is printed beside them).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from harness.config.schema import BUILTIN_DEFAULTS, Config  # noqa: E402  (the harness is not installed)
from harness.core_parameters import wbvh_flags  # noqa: E402
from harness.scenes.ply import write_ply  # noqa: E402
from wbvh_json import wbvh_json  # noqa: E402  (beside this script)


def write_random_mesh(path: Path, triangles: int, seed: int = 1) -> None:
    """Binary little-endian PLY of random small triangles in the unit cube."""
    rng = np.random.default_rng(seed)
    centres = rng.random((triangles, 1, 3), dtype=np.float32)
    size = np.float32(2.0 / np.cbrt(triangles))
    vertices = (centres + size * (rng.random((triangles, 3, 3), dtype=np.float32) - 0.5)).reshape(-1, 3)
    write_ply(path, vertices, np.arange(3 * triangles, dtype=np.int32).reshape(-1, 3))


def run_build(wbvh: Path, scene: Path, values: dict, extra: list[str], timeout: float) -> dict:
    """`wbvh build` with the given parameter values, the others at the harness's defaults;
    extra: the build command's own flags (--repeat, --compare, --check)."""
    flags = wbvh_flags({**BUILTIN_DEFAULTS, **values}, "build")
    return wbvh_json(wbvh, "build", ["--scene", str(scene), *flags, *extra], timeout)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--wbvh", type=Path, default=REPO / "build" / "wbvh")
    parser.add_argument("--sizes", default="100000,1000000,10000000", help="triangle counts, comma-separated")
    parser.add_argument("--large", type=int, default=15_000_000, help="memory check: build once at this size (0: skip)")
    parser.add_argument("--repeat", type=int, default=Config.model_fields["build_repeat"].default,
                        help="timed warm builds after the warm-up (as a run's build_repeat)")
    parser.add_argument("--cache", type=Path, default=REPO / "scenes" / "cache" / "bench")
    args = parser.parse_args()
    args.cache.mkdir(parents=True, exist_ok=True)

    rows = []
    for size in [int(s) for s in args.sizes.split(",")]:
        scene = args.cache / f"random_{size}.ply"
        if not scene.exists():
            write_random_mesh(scene, size)
        for arity in (2, 4, 6, 8):
            compare = "embree,binned-sah" if arity == 4 else "embree"
            doc = run_build(args.wbvh, scene, {"arity": arity}, ["--repeat", str(args.repeat), "--compare", compare],
                            timeout=600)
            rows.append((size, arity, doc))
    device = rows[0][2]["device"]
    print(f"device: {device['name']} ({device['driver_info']}); build times: device timestamps per stage, medians of "
          f"{args.repeat} warm builds after a warm-up (cold: that one's host time, kernels compiled); Embree: median "
          f"of its builds\n")
    stages = ["bounds", "morton", "sort", "ploc", "collapse", "widen", "total"]
    print(f"{'triangles':>10} {'k':>2} " + " ".join(f"{s:>9}" for s in stages) +
          f" {'cold':>9} {'embree':>9} {'ratio':>6} {'ch/node':>7} {'tri/leaf':>8} {'SAH':>8} {'SAH/binned':>10}")
    for size, arity, doc in rows:
        b = doc["build"]
        t = b["times_ms"]
        e = doc["compare"]["embree"]
        binned = doc["compare"].get("binned_sah")
        print(f"{size:>10} {arity:>2} " + " ".join(f"{t.get(s, 0):9.1f}" for s in stages) +
              f" {b['cold_host_ms']:9.1f} {e['build_ms']:9.1f} {e['device_over_embree']:6.2f} {b['stats']['avg_children_per_node']:7.2f}"
              f" {b['stats']['avg_prims_per_leaf']:8.2f} {b['stats']['binary_sah_cost']:8.2f}"
              f" {binned['ours_over_binned'] if binned else float('nan'):10.3f}")
    if args.large:
        scene = args.cache / f"random_{args.large}.ply"
        if not scene.exists():
            write_random_mesh(scene, args.large)
        doc = run_build(args.wbvh, scene, {"arity": 8}, ["--check"], timeout=600)
        print(f"\n{args.large} triangles, arity 8: built and checked, total {doc['build']['times_ms']['total']:.0f} ms "
              f"(first build, kernels compiled), {doc['build']['stats']['node_bytes'] / 2**20:.0f} MiB of nodes")


if __name__ == "__main__":
    main()

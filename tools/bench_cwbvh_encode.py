"""CWBVH encode benchmark (`make bench-cwbvh`): the device encoder (the build stage
cwbvh_encode) against the host encoder it reproduces (nodes/cwbvh.cpp) on the same
8-wide tree, side by side in one `wbvh build --cwbvh --compare host-cwbvh` per scene and
device loop. Not a test: it prints figures.

Device times are warm, as a run's: device timestamps of the stage, the median of --repeat
builds after a warm-up build; host times are the host encoder's wall time, the median of
--repeat encodings of the last build's tree.
"""
from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from bench_build import run_build, write_random_mesh  # noqa: E402  (beside this script)
from harness.config.schema import Config  # noqa: E402  (the harness is not installed)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--wbvh", type=Path, default=REPO / "build" / "wbvh")
    parser.add_argument("--scene", type=Path, action="append", default=[],
                        help="binary PLY meshes (repeatable); none: random triangles of --triangles")
    parser.add_argument("--triangles", type=int, default=1_000_000)
    parser.add_argument("--loops", default="recorded,persistent", help="device loops, comma-separated")
    parser.add_argument("--repeat", type=int, default=Config.model_fields["build_repeat"].default,
                        help="timed warm builds after the warm-up, and host encodings")
    parser.add_argument("--cache", type=Path, default=REPO / "scenes" / "cache" / "bench")
    args = parser.parse_args()
    scenes = args.scene
    if not scenes:
        args.cache.mkdir(parents=True, exist_ok=True)
        scenes = [args.cache / f"random_{args.triangles}.ply"]
        if not scenes[0].exists():
            write_random_mesh(scenes[0], args.triangles)

    print(f"{'scene':40} {'triangles':>10} {'loop':>10} {'device ms':>10} {'host ms':>9} {'dev/host':>8} "
          f"{'of build':>8} {'syncs':>5}")
    for scene in scenes:
        for loop in args.loops.split(","):
            doc = run_build(args.wbvh, scene, {"arity": 8},
                            ["--cwbvh", "--compare", "host-cwbvh", "--repeat", str(args.repeat), "--device-loop", loop],
                            timeout=3600)
            build, host = doc["build"], doc["compare"]["host_cwbvh"]
            device_ms = statistics.median(build["samples_ms"]["cwbvh_encode"])
            print(f"{scene.name[:40]:40} {doc['scene']['triangles']:>10} {loop:>10} {device_ms:>10.1f} "
                  f"{host['encode_ms']:>9.1f} {host['device_over_host']:>8.2f} "
                  f"{device_ms / build['times_ms']['total']:>8.1%} {build['host_syncs']['total']:>5}")
    print(f"device: {doc['device']['name']}; {args.repeat} repetitions each")


if __name__ == "__main__":
    main()

"""python -m harness: scenes | sweep | report | regress | compare.

A command is one function that adds its subparser and sets `handler` (args -> exit
code); COMMANDS lists them.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from rich.console import Console

from harness.scenes import DEFAULT_CACHE_DIR

# Piped output (logs, CI) has no width to fit: do not fold tables into 80 columns.
console = Console() if sys.stdout.isatty() else Console(width=200)
error_console = Console(stderr=True, soft_wrap=True, highlight=False)  # errors stay one line each

EXIT_OK, EXIT_FAILURES, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130


def add_scenes_command(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser("scenes", help="generate, import, place views in and preview scenes")
    actions = parser.add_subparsers(dest="action", required=True)

    generate = actions.add_parser("generate", help="write a procedural scene as PLY")
    generate.add_argument("kind", help="scene kind (see scenes/README.md)")
    generate.add_argument("--triangles", type=int, required=True)
    generate.add_argument("--seed", type=int, default=0)
    generate.add_argument("-o", "--output", type=Path, help="PLY to write (default: in the scene cache)")
    generate.set_defaults(handler=_scenes_generate)

    importer = actions.add_parser("import", help="import a mesh file (OBJ, glTF/GLB, PLY, STL, OFF) as PLY")
    importer.add_argument("source", type=Path)
    importer.set_defaults(handler=_scenes_import)

    views = actions.add_parser("views", help="place camera views in a scene PLY")
    views.add_argument("scene", type=Path, help="a PLY written by generate or import")
    views.add_argument("--count", type=int, default=8)
    views.add_argument("--seed", type=int, default=0)
    views.add_argument("--fov-y-deg", type=float, help="vertical field of view (default: 60)")
    views.add_argument("-o", "--output", type=Path, help="views JSON (default: SCENE.views.json beside it)")
    views.set_defaults(handler=_scenes_views)

    preview = actions.add_parser("preview", help="render scenes and their views off-screen to PNG")
    preview.add_argument("targets", nargs="+", type=Path, help="sweep configs (all their scenes) or scene PLYs")
    preview.add_argument("--views", type=Path, help="views JSON for a single PLY target")
    preview.add_argument("--size", default="960x540", help="image size WxH")
    preview.add_argument("-o", "--output", type=Path, default=Path("reports/generated/previews"))
    preview.set_defaults(handler=_scenes_preview)

    for action in (generate, importer, preview):
        action.add_argument("--cache-dir", type=Path, default=DEFAULT_CACHE_DIR)


def _scenes_generate(args: argparse.Namespace) -> int:
    from harness.scenes.kinds import kinds
    from harness.scenes.scene_cache import procedural_file
    from harness.scenes.ply import write_ply

    if args.kind not in kinds():
        error_console.print(f"unknown scene kind {args.kind!r}; known: {', '.join(kinds())}")
        return EXIT_USAGE
    if args.output:
        vertices, faces = kinds()[args.kind].generate(args.triangles, args.seed)
        write_ply(args.output, vertices, faces)
        path = args.output
    else:
        path = procedural_file(args.kind, args.triangles, args.seed, args.cache_dir)
    console.print(str(path))
    return EXIT_OK


def _scenes_import(args: argparse.Namespace) -> int:
    from harness.scenes.importer import ImportCheckError, import_mesh

    try:
        report = import_mesh(args.source, args.cache_dir)
    except ImportCheckError as error:
        error_console.print(f"import check failed: {error}", markup=False)
        return EXIT_FAILURES
    console.print(f"{report.output}\n  {report.triangles} triangles ({report.degenerate} degenerate), "
                  f"area {report.area:.6g}, bounds {list(report.bounds_min)} .. {list(report.bounds_max)}\n"
                  f"  checked against {report.reference}"
                  + ("; the OBJ's tabs, indents, line ends and end-of-line comments were rewritten for trimesh"
                     if report.whitespace_normalized else "")
                  + ("; its face corners were rewritten as absolute vertex indices for trimesh"
                     if report.face_corners_rewritten else ""))
    return EXIT_OK


def _scenes_views(args: argparse.Namespace) -> int:
    from harness.scenes import SceneInputError
    from harness.scenes.ply import read_ply
    from harness.scenes.views import DEFAULT_FOV_Y_DEG, generate_views, write_views

    vertices, faces = read_ply(args.scene)
    output = args.output or args.scene.with_suffix(".views.json")
    fov = DEFAULT_FOV_Y_DEG if args.fov_y_deg is None else args.fov_y_deg
    try:
        views = generate_views(vertices, faces, args.count, args.seed, fov)
    except SceneInputError as error:
        raise SceneInputError(f"{args.scene}: {error}") from None
    write_views(output, views)
    console.print(str(output))
    return EXIT_OK


def _scenes_preview(args: argparse.Namespace) -> int:
    from harness.config import load_config
    from harness.scenes.scene_cache import prepare
    from harness.scenes.preview import render_previews

    width, height = (int(x) for x in args.size.split("x"))
    jobs = []  # (name, scene PLY, views JSON or None)
    for target in args.targets:
        if target.suffix in (".yaml", ".yml"):
            config = load_config(target).config
            for scene in config.scenes:
                prepared = prepare(scene, scene.views if scene.views is not None else config.views, args.cache_dir)
                jobs.append((prepared.name, prepared.ply, prepared.views))
        else:
            jobs.append((target.stem, target, args.views))
    for name, ply, views in jobs:
        with console.status(f"rendering {name}"):
            images = render_previews(ply, views, args.output / name, (width, height))
        console.print(f"{name}: {len(images)} images in {args.output / name}")
    return EXIT_OK


def add_sweep_command(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser("sweep", help="run every run of a config that is not done yet")
    parser.add_argument("config", type=Path)
    parser.add_argument("--dry-run", action="store_true", help="list the runs and their count; run nothing")
    parser.add_argument("--fail-fast", action="store_true", help="stop at the first failed or timed-out run")
    parser.add_argument("--rerun-failed", action="store_true", help="run again the runs that failed before")
    parser.add_argument("--wbvh", type=Path, help="the core binary (default: $WBVH, build/wbvh, PATH)")
    parser.add_argument("--results-dir", type=Path, default=Path("results"))
    parser.add_argument("--cache-dir", type=Path, default=DEFAULT_CACHE_DIR)
    parser.add_argument("--executor", choices=("local", "dask"), default="local",
                        help="local: one run at a time here; dask: each run a task on a Dask worker, one per device")
    parser.add_argument("--scheduler", help="with --executor dask: the scheduler, tcp://HOST:PORT "
                                            "(default: start a LocalCluster of two workers here)")
    parser.set_defaults(handler=_sweep)


def _sweep(args: argparse.Namespace) -> int:
    from harness.config import load_config
    from harness.preflight import CoreUnusable
    from harness.store import StoreLocked
    from harness.runner import ExecutorUnavailable
    from harness.sweep.batch import SweepOptions
    from harness.sweep.run import print_plan, run_sweep

    if args.scheduler and args.executor != "dask":
        error_console.print("--scheduler is for --executor dask")
        return EXIT_USAGE
    loaded = load_config(args.config)
    if args.dry_run:
        print_plan(loaded, console)
        return EXIT_OK
    options = SweepOptions(wbvh=args.wbvh, results_dir=args.results_dir, cache_dir=args.cache_dir,
                           fail_fast=args.fail_fast, rerun_failed=args.rerun_failed, executor=args.executor,
                           scheduler=args.scheduler)
    try:
        summary = run_sweep(loaded, options, console)
    except (StoreLocked, FileNotFoundError, ExecutorUnavailable, NotADirectoryError, CoreUnusable) as error:
        error_console.print(str(error), markup=False)
        return EXIT_FAILURES
    return EXIT_OK if summary.ok else EXIT_FAILURES


def add_report_command(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser("report", help="the paper's tables and figures from results, as a PDF and an "
                                                "interactive HTML page (runs nothing)")
    parser.add_argument("results", nargs="+", type=Path,
                        help="results.parquet files or results/<sweep> folders (several devices: side by side)")
    parser.add_argument("-o", "--output", type=Path, required=True, action="append",
                        help="reports/NAME.pdf (sources in reports/generated/NAME/) or reports/NAME.html (one "
                             "self-contained page); repeat for both, made from the same numbers")
    parser.set_defaults(handler=_report)


def _report(args: argparse.Namespace) -> int:
    from harness.report.document import build_report

    try:
        with console.status("writing the report"):
            outputs = build_report(args.results, args.output)
    except (FileNotFoundError, ValueError) as error:
        error_console.print(str(error), markup=False)
        return EXIT_FAILURES
    for output in outputs:
        console.print(str(output))
    return EXIT_OK


def add_regress_command(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser("regress", help="check results against a baseline: exact statistics and counters, "
                                                 "Embree agreement, relative speed")
    parser.add_argument("results", type=Path, help="a results.parquet or results/<sweep> folder")
    parser.add_argument("--baseline", type=Path, required=True, help="e.g. results/baselines/ci.parquet")
    parser.add_argument("--write-baseline", action="store_true",
                        help="replace the baseline with these results instead (deliberately: make baseline)")
    parser.add_argument("--wbvh", type=Path, help="the core binary that measured the results, to measure a speed "
                                                  "drop again (default: $WBVH, build/wbvh, PATH)")
    parser.add_argument("--compare-anyway", action="store_true",
                        help="compare although the config, scenes, views or environment differ from the baseline's "
                             "(they are listed first; without this the check fails as not comparable)")
    parser.set_defaults(handler=_regress)


def _regress(args: argparse.Namespace) -> int:
    from harness.regress.check import check, print_regression, write_baseline
    from harness.regress.remeasure import CoreRemeasurer

    try:
        if args.write_baseline:
            console.print(f"{args.baseline}: baseline written, {write_baseline(args.results, args.baseline)} rows")
            return EXIT_OK
        regression = check(args.results, args.baseline, CoreRemeasurer(args.wbvh, console), args.compare_anyway)
    except (FileNotFoundError, ValueError) as error:
        error_console.print(str(error), markup=False)
        return EXIT_FAILURES
    print_regression(regression, console)
    return EXIT_OK if regression.passed else EXIT_FAILURES


def add_compare_command(commands: argparse._SubParsersAction) -> None:
    from harness.compare import DEFAULT_TOLERANCE

    parser = commands.add_parser("compare", help="whether two sweeps of one config agree: study choices, Figure 5 "
                                                 "ratios and their intervals (runs nothing)")
    parser.add_argument("results_a", type=Path, help="a results/<sweep> folder")
    parser.add_argument("results_b", type=Path, help="another results folder of the same config")
    parser.add_argument("--tolerance", type=float, default=DEFAULT_TOLERANCE,
                        help="largest relative difference of a Figure 5 ratio that still agrees "
                             f"(default {DEFAULT_TOLERANCE})")
    parser.set_defaults(handler=_compare)


def _compare(args: argparse.Namespace) -> int:
    from harness.compare import compare, print_comparison

    try:
        comparison = compare(args.results_a, args.results_b, args.tolerance)
    except (FileNotFoundError, ValueError) as error:
        error_console.print(str(error), markup=False)
        return EXIT_USAGE
    print_comparison(comparison, console)
    return EXIT_OK if comparison.agree else EXIT_FAILURES


COMMANDS = [add_scenes_command, add_sweep_command, add_report_command, add_regress_command, add_compare_command]


def main(argv: list[str] | None = None) -> int:
    from harness.config import ConfigError
    from harness.scenes import SceneInputError

    parser = argparse.ArgumentParser(prog="python -m harness", description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True)
    for add_command in COMMANDS:
        add_command(commands)
    args = parser.parse_args(argv)
    try:
        return args.handler(args)
    except ConfigError as error:
        error_console.print(str(error), markup=False)
        return EXIT_USAGE
    except SceneInputError as error:
        error_console.print(str(error), markup=False)
        return EXIT_FAILURES
    except KeyboardInterrupt:
        error_console.print("interrupted: finished runs are stored; run the sweep again to go on")
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())

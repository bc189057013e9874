"""Figure 4: per scene one untimed render at the pictures' settings."""

from __future__ import annotations

import json
import subprocess

from rich.markup import escape

from harness.atomic_files import atomic_write
from harness.config.runs import expand
from harness.config.schema import LoadedConfig
from harness.results_query import PICTURES_FILE, read_pictures_file, resolve
from harness.runner import Task, core_command
from harness.scenes.scene_cache import PreparedScene
from harness.study import is_cpu_backend, method_values
from harness.sweep.batch import Batch, prepare_scenes, scene_key


def render_pictures(loaded: LoadedConfig, batch: Batch, reference: dict[str, dict] | None) -> None:
    """Figure 4: per scene one untimed `wbvh run` of the first view at the pictures' spp
    and resolution (the config's bounces), at the method's study reference where there is
    one; PICTURES_FILE lists them. A scene pictured before is not rendered again."""
    config = loaded.config
    settings = config.pictures
    method = settings.method or next((name for name in config.methods
                                      if method_values(config, name)["arity"] == 4
                                      and not is_cpu_backend(method_values(config, name))), None)
    if method is None or method not in config.methods:
        batch.console.print(f"[red]pictures[/]: no method {settings.method or '(4-ary)'} to render with")
        return
    folder = batch.store.directory / "pictures"
    index_path = batch.store.directory / PICTURES_FILE
    try:
        index = read_pictures_file(index_path) if index_path.is_file() else {}
    except ValueError as error:  # rebuilt: every scene rendered again
        batch.console.print(f"[yellow]warning[/]: {escape(str(error))}: rendering every picture again",
                            highlight=False)
        index = {}
    values = {**method_values(config, method), **((reference or {}).get(method) or {})}
    runs = [run for run in expand(loaded) if run.method == method]
    for run in {run.scene.label: run for run in runs}.values():
        scene = run.scene.label
        resolution = settings.resolution or config.resolution
        entry = {"method": method, "spp": settings.spp, "resolution": f"{resolution[0]}x{resolution[1]}",
                 "parameters": values}
        if index.get(scene, {}).get("entry") == entry and resolve(index[scene].get("image")) is not None:
            continue
        prepared, *_ = prepare_scenes([run], batch.options.cache_dir, batch.console)[scene_key(run)]
        first_view = folder / f"{scene}.views.json"
        first_view.parent.mkdir(parents=True, exist_ok=True)
        views = json.loads(prepared.views.read_text())
        first_view.write_text(json.dumps({**views, "views": views["views"][:1]}))
        task = Task(run, PreparedScene(scene, prepared.ply, first_view), folder / scene)
        parameters = {**run.core_parameters(), **values, "spp": settings.spp, "resolution": entry["resolution"],
                      "repeat": 1, "counters": False}
        command = core_command(batch.wbvh, task, "run", parameters, json_output=True) + ["--image-dir",
                                                                                          str(task.image_dir)]
        with batch.console.status(f"rendering {scene} for Figure 4 ({settings.spp} spp, {method})"):
            try:
                done = subprocess.run(command, capture_output=True, text=True, timeout=run.timeout_s)
            except subprocess.TimeoutExpired:
                batch.console.print(f"[red]pictures[/]: {scene}: no image within {run.timeout_s:g} s")
                continue
        if done.returncode != 0:
            batch.console.print(f"[red]pictures[/]: {scene}: exit {done.returncode}: "
                                f"{escape(done.stderr.strip().splitlines()[-1] if done.stderr.strip() else '')}")
            continue
        index[scene] = {"entry": entry, "image": json.loads(done.stdout)["trace"]["images"][0]}
        atomic_write(index_path, (json.dumps(index, indent=1, sort_keys=True) + "\n").encode())

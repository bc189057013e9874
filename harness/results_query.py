"""The results tables as reports and the regression check read them: several sweeps in one
frame (one source per device), each configuration's latest run, the runs a table compares,
and MRays/s over the views of a run."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np
import pandas as pd
import pyarrow as pa

from harness.config.schema import BUILTIN_DEFAULTS, METHOD_PARAMETERS
from harness.core_output import (BUILD_CHILDREN_PER_NODE, BUILD_PRIMS_PER_LEAF, BUILD_TOTAL_MS, DEVICE_NAME,
                                 RAY_KINDS, SCENE_SHA256, SCENE_TRIANGLES, VIEW_MS, VIEW_RAYS,
                                 VIEW_RENDERS)
from harness.record_order import in_recording_order, stamped
from harness.stats import Summary, summarize

RESULTS_FILE = "results.parquet"
STATUS_FILE = "status.parquet"
STUDY_FILE = "study.json"  # harness.study writes it
PICTURES_FILE = "pictures.json"  # Figure 4's renders (harness.sweep.render_pictures): scene -> image
# What makes a table a results table (status.parquet, say, has no device or view columns).
RESULTS_COLUMNS = ("run_key", "binary_sha256", "finished_at", "scene", "method", DEVICE_NAME, SCENE_SHA256, "view",
                   "ray_kind", VIEW_MS, VIEW_RAYS)
RENDER_SETTINGS = ("resolution", "spp", "bounces")
CONFIGURATION = (*METHOD_PARAMETERS, *RENDER_SETTINGS)
# One run of one source: the same configuration measured again is the same run.
RUN_IDENTITY = ("source", "scene", "method", *CONFIGURATION)
PAPER_REFERENCE_METHOD = "Binary"
CPU_BACKEND = "embree"
CORE_BACKEND = "gpu"  # the core's own BVH and kernels; "ray_query": the driver's structures in the same path tracer


def results_file(path: Path) -> Path:
    """A results.parquet, or the results/<sweep> folder that holds one."""
    path = Path(path)
    return path / RESULTS_FILE if path.is_dir() else path


def load_results(paths: Iterable[Path]) -> pd.DataFrame:
    """The rows of every results table, labelled with their device as `source` (tables of
    one device pool into one source), each configuration at its latest run. A scene label
    that names meshes of different content (a config's scene edited under the same name)
    is refused: its rows would mix both meshes."""
    frames = []
    for path in paths:
        file = results_file(path)
        if not file.is_file():
            raise FileNotFoundError(f"{path}: no results table ({RESULTS_FILE}) there")
        try:
            frame = pd.read_parquet(file)
        except (OSError, ValueError, pa.ArrowException) as error:
            raise ValueError(f"{file}: not a readable Parquet table ({type(error).__name__}: {error})") from None
        missing = [column for column in RESULTS_COLUMNS if column not in frame.columns]
        if missing:
            raise ValueError(f"{file}: not a results table (no column {', '.join(missing)}); give a sweep's "
                             f"{RESULTS_FILE} or its results/<sweep> folder")
        if frame.empty:
            raise ValueError(f"{file}: the results table has no rows")
        frames.append(stamped(frame))
    if not frames:
        raise ValueError("no results tables given")
    frame = pd.concat(frames, ignore_index=True)
    _refuse_mixed_scenes(frame)
    # Rows written before a parameter existed (a missing column, or empty cells where a
    # sweep added new rows to an old table) ran with its default.
    for parameter, default in BUILTIN_DEFAULTS.items():
        frame[parameter] = frame[parameter].fillna(default) if parameter in frame.columns else default
    frame["source"] = frame[DEVICE_NAME]
    return latest_runs(frame)


def _refuse_mixed_scenes(frame: pd.DataFrame) -> None:
    contents = frame.groupby("scene")[SCENE_SHA256].unique()
    mixed = {scene: hashes for scene, hashes in contents.items() if len(hashes) > 1}
    if mixed:
        scene, hashes = next(iter(mixed.items()))
        raise ValueError(f"scene {scene!r} names {len(hashes)} different meshes (scene_sha256 "
                         f"{', '.join(sorted(h[:12] for h in hashes))}), its scene was edited under the same name: "
                         "sweep the edited config into a new results folder, or give the edited scene its own name"
                         + (f" (also {', '.join(map(repr, list(mixed)[1:]))})" if len(mixed) > 1 else ""))


def latest_runs(frame: pd.DataFrame) -> pd.DataFrame:
    """A configuration measured more than once (by another core binary, or in another
    sweep on the same device) counts with its latest run only; a table given twice, once."""
    run = ["source", "run_key", "binary_sha256"]
    frame = frame.drop_duplicates([*run, "view", "ray_kind"])
    latest = in_recording_order(frame.drop_duplicates(run)).drop_duplicates(list(RUN_IDENTITY), keep="last")
    return frame.merge(latest[run], on=run)


def sources(frame: pd.DataFrame) -> list[str]:
    """The devices in the order their tables were given."""
    return list(dict.fromkeys(frame["source"]))


def method_order(frame: pd.DataFrame) -> list[str]:
    """Methods by arity, then language, then node layout, then name: the paper's Binary,
    Wide4, Wide4 Slang, Wide6, Wide8 (quantized layouts after the full one); then the
    driver's ray queries (no arity of ours); the CPU (Embree) reference last."""
    methods = frame.drop_duplicates("method")[["method", "arity", "language", "nodes", "backend"]]
    methods = methods.assign(cpu=methods["backend"] == CPU_BACKEND, driver=methods["backend"] != CORE_BACKEND)
    return list(methods.sort_values(["cpu", "driver", "arity", "language", "nodes", "method"])["method"])


def is_cpu(frame: pd.DataFrame) -> pd.Series:
    """Rows of the CPU reference (the Embree backend: no device BVH, kernel or workgroup)."""
    return frame["backend"] == CPU_BACKEND


def scene_order(frame: pd.DataFrame) -> list[str]:
    """Scenes by triangle count, as the paper lists them."""
    scenes = frame.drop_duplicates("scene")[["scene", SCENE_TRIANGLES]]
    return list(scenes.sort_values([SCENE_TRIANGLES, "scene"])["scene"])


def reference_method(frame: pd.DataFrame) -> str | None:
    """The method the others are relative to: the paper's Binary, else the first binary
    (arity 2) GLSL method on full nodes of our own kernels; None when there is no binary
    method."""
    binary = sorted(frame.loc[(frame["arity"] == 2) & (frame["language"] == "glsl") & (frame["nodes"] == "full")
                              & (frame["backend"] == CORE_BACKEND), "method"].unique())
    if PAPER_REFERENCE_METHOD in binary:
        return PAPER_REFERENCE_METHOD
    return binary[0] if binary else None


Settings = dict[tuple[str, str], dict[str, object]]  # (source, method) -> parameter -> value


def reference_configuration(frame: pd.DataFrame, settings: Settings | None = None) -> Settings:
    """(source, method) -> the value of each configuration parameter a table holds fixed:
    the value settings give (a study's choice), else the harness's built-in default where
    that was measured, else the value measured most (the smallest of equals)."""
    reference = {}
    for (source, method), rows in frame.groupby(["source", "method"], sort=False):
        values = {}
        given = (settings or {}).get((source, method), {})
        for parameter in CONFIGURATION:
            if parameter in given:
                values[parameter] = given[parameter]
                continue
            counts = rows[parameter].value_counts()
            default = BUILTIN_DEFAULTS.get(parameter)
            if default is not None and default in counts.index:
                values[parameter] = default
            else:
                values[parameter] = sorted(counts.index[counts == counts.max()], key=_sort_key)[0]
        reference[(source, method)] = values
    return reference


def configuration_slice(frame: pd.DataFrame, vary: Sequence[str] = (), settings: Settings | None = None) -> pd.DataFrame:
    """The rows of each method at its reference configuration (settings first), the
    parameters in vary left free."""
    keep = pd.Series(False, index=frame.index)
    for (source, method), values in reference_configuration(frame, settings).items():
        selected = (frame["source"] == source) & (frame["method"] == method)
        for parameter, value in values.items():
            if parameter not in vary:
                selected &= frame[parameter] == value
        keep |= selected
    return frame[keep]


def varied_parameters(frame: pd.DataFrame) -> list[str]:
    """The configuration parameters that take more than one value within some method."""
    return [p for p in CONFIGURATION if frame.groupby("method")[p].nunique(dropna=False).max() > 1]


def configuration_text(row: pd.Series, parameters: Sequence[str]) -> str:
    """"ct 1.5, workgroup 32x4": a row's values of the given parameters."""
    return ", ".join(f"{p} {row[p]:g}" if isinstance(row[p], float) else f"{p} {row[p]}" for p in parameters)


def workgroup_order(workgroups: Iterable[str]) -> list[str]:
    return sorted(set(workgroups), key=_sort_key)


def _sort_key(value: object) -> tuple:
    """Workgroups "XxY" by invocations, then X; anything else by itself."""
    if isinstance(value, str) and "x" in value and value.replace("x", "").isdigit():
        x, y = (int(part) for part in value.split("x"))
        return (x * y, x)
    return (value,)


def pooled_mrps(rows: pd.DataFrame) -> np.ndarray:
    """MRays/s of each repetition over all given rows (views, ray kinds): their rays over
    their summed traversal time. A repetition the core could not time in some row is left
    out."""
    ms = np.array([[np.nan if x is None else float(x) for x in samples] for samples in rows[VIEW_MS]], dtype=float)
    # Results from before samples repeated a view count one render per sample.
    renders = rows[VIEW_RENDERS].fillna(1) if VIEW_RENDERS in rows else 1
    rates = (rows[VIEW_RAYS] * renders).to_numpy(dtype=float).sum() / (ms.sum(axis=0) * 1e3)
    return rates[np.isfinite(rates)]


def run_stability(rows: pd.DataFrame, unstable_threshold: float) -> Summary:
    """The statistics of a run's run-level samples (pooled_mrps over the given rows: its
    views of one ray kind), the instability flag among them: the paper's speed changing
    between repetitions within one execution (docs/measurement.md)."""
    return summarize(pooled_mrps(rows), unstable_threshold)


def run_throughput(frame: pd.DataFrame, ray_kinds: Sequence[str] = RAY_KINDS) -> pd.DataFrame:
    """One row per run: `mrps`, the median over repetitions of MRays/s over all its views
    and the given ray kinds (the paper's "average taken from all path samples and views":
    total rays over total time)."""
    rows = frame[frame["ray_kind"].isin(ray_kinds)]
    throughput = []
    for key, run in rows.groupby(list(RUN_IDENTITY), sort=False, dropna=False):
        samples = pooled_mrps(run)
        throughput.append({**dict(zip(RUN_IDENTITY, key)), "mrps": float(np.median(samples)) if samples.size
                           else float("nan")})
    return pd.DataFrame(throughput, columns=[*RUN_IDENTITY, "mrps"])


def scene_method_summary(frame: pd.DataFrame, settings: Settings | None = None) -> pd.DataFrame:
    """Per source, scene and method at the reference configuration (settings first):
    triangles, build time, tree shape, primary and secondary MRays/s, each also relative
    to the reference method of the same source and scene (Table 5, Figure 5). The CPU
    reference's build time is Embree's (no device BVH: no tree shape)."""
    chosen = configuration_slice(frame, settings=settings)
    for column in (BUILD_TOTAL_MS, BUILD_CHILDREN_PER_NODE, BUILD_PRIMS_PER_LEAF, EMBREE_BUILD_MS):
        if column not in chosen:
            chosen = chosen.assign(**{column: np.nan})
    chosen = chosen.assign(**{BUILD_TOTAL_MS: chosen[BUILD_TOTAL_MS].where(~is_cpu(chosen), chosen[EMBREE_BUILD_MS])})
    runs = chosen.drop_duplicates(list(RUN_IDENTITY))[[
        "source", "scene", "method", SCENE_TRIANGLES, BUILD_TOTAL_MS, BUILD_CHILDREN_PER_NODE, BUILD_PRIMS_PER_LEAF]]
    summary = runs.rename(columns={SCENE_TRIANGLES: "triangles", BUILD_TOTAL_MS: "build_ms",
                                   BUILD_CHILDREN_PER_NODE: "children", BUILD_PRIMS_PER_LEAF: "prims"})
    for kind in RAY_KINDS:
        throughput = run_throughput(chosen, (kind,))[["source", "scene", "method", "mrps"]]
        summary = summary.merge(throughput.rename(columns={"mrps": kind}), on=["source", "scene", "method"])
    reference = reference_method(frame)
    base = summary[summary["method"] == reference].set_index(["source", "scene"])
    for column in ("build_ms", *RAY_KINDS):
        denominators = [base[column].get((s, c), np.nan) for s, c in zip(summary["source"], summary["scene"])]
        summary[f"{column}_rel"] = summary[column].to_numpy(dtype=float) / np.asarray(denominators, dtype=float)
    return summary.reset_index(drop=True)


EMBREE_BUILD_MS = "trace_embree_build_ms"


@dataclass(frozen=True)
class Study:
    """A results folder's staged study (study.json) as the report reads it."""

    record: dict
    source: str

    def stage_varying(self, parameter: str) -> dict | None:
        return next((stage for stage in self.record["stages"] if stage["parameter"] == parameter), None)

    def settings(self, parameter: str | None = None) -> Settings:
        """(source, method) -> the values the stage varying parameter held (None: each
        method's reference, the study's best values)."""
        if parameter is None:
            return {(self.source, method): values for method, values in self.record["reference"].items()}
        stage = self.stage_varying(parameter)
        return {} if stage is None else {(self.source, method): values for method, values in stage["held"].items()}


def _folder(path: Path) -> Path:
    path = Path(path)
    return path if path.is_dir() else path.parent


def load_studies(paths: Iterable[Path]) -> list[Study]:
    """The studies of the given results folders (those with a study.json), each labelled
    with its device: a study per device's own, else the results' device."""
    studies = []
    for path in paths:
        record = _folder(path) / STUDY_FILE
        if record.is_file():
            for study in study_records(json.loads(record.read_text())):
                device = study["device_name"] if "device_name" in study else \
                    pd.read_parquet(results_file(path), columns=[DEVICE_NAME])[DEVICE_NAME].iloc[0]
                if device is not None:  # None: a device none of whose runs is done yet
                    studies.append(Study(study, device))
    return studies


def study_records(document: dict) -> list[dict]:
    """The studies a study.json holds: one; or, of a config with devices:, one per device,
    each naming it (device: as the config names it; device_name: the core's name of the
    device its runs ran on, None before any is done)."""
    return document["devices"] if "devices" in document else [document]


def study_settings(studies: Sequence[Study], parameter: str | None = None) -> Settings:
    return {key: values for study in studies for key, values in study.settings(parameter).items()}


def load_pictures(paths: Iterable[Path]) -> dict[str, Path]:
    """scene -> its Figure 4 render (pictures.json of the sweep), where the image is there."""
    pictures = {}
    for path in paths:
        index = _folder(path) / PICTURES_FILE
        if index.is_file():
            for scene, entry in json.loads(index.read_text()).items():
                image = resolve(entry.get("image"))
                if image is not None:
                    pictures.setdefault(scene, image)
    return pictures


def load_statuses(paths: Iterable[Path]) -> pd.DataFrame:
    """Every attempted run's status (status.parquet) of the given results folders."""
    frames = [pd.read_parquet(_folder(path) / STATUS_FILE) for path in paths
              if (_folder(path) / STATUS_FILE).is_file()]
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(columns=["status", "reason"])


def is_true(value: object) -> bool:
    """True for a boolean cell that is true; False for false, None and NaN (a column that
    some tables lack)."""
    return isinstance(value, (bool, np.bool_)) and bool(value)


def resolve(path: object) -> Path | None:
    """A file the results name (scene PLY, image), relative to the folder the sweep ran in
    (the repository root) unless absolute; None when it names none or it is gone."""
    if path is None or (isinstance(path, float) and np.isnan(path)) or path == "":
        return None
    resolved = Path(str(path))
    return resolved if resolved.is_file() else None

"""The results tables as reports and the regression check read them: several sweeps in one
frame (one source per device), each configuration's latest run, the runs a table compares,
and MRays/s over the views of a run."""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Iterable, Literal, Sequence

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from harness.config.schema import BUILTIN_DEFAULTS, METHOD_PARAMETERS
from harness.core_output import (BUILD_CHILDREN_PER_NODE, BUILD_CWBVH_ENCODE_MS, BUILD_PRIMS_PER_LEAF, BUILD_TOTAL_MS, DEVICE_NAME,
                                 RAY_KINDS, SCENE_SHA256, SCENE_TRIANGLES, VIEW_MS, VIEW_RAYS,
                                 VIEW_RENDERS)
from harness.machine_state import ENVIRONMENT_COLUMNS
from harness.record_order import RECORDED_NS, in_recording_order, stamped
from harness.stats import Ratio, Summary, paired_ratio, summarize, unpaired_ratio

# What reading a damaged Parquet file raises: Arrow's errors, and Python's where its footer
# decodes to nonsense (bytes that are no UTF-8, counts out of range).
PARQUET_ERRORS = (OSError, ValueError, TypeError, IndexError, OverflowError, pa.ArrowException)


def read_parquet(path: Path) -> pd.DataFrame:
    """A Parquet table, validated whole first: a damaged text page decodes as invalid UTF-8
    only when a value is converted, long after reading, and would surface as a traceback
    there. Raises one of PARQUET_ERRORS."""
    pq.read_table(path).validate(full=True)
    return pd.read_parquet(path)


RESULTS_FILE = "results.parquet"
STATUS_FILE = "status.parquet"
STUDY_FILE = "study.json"  # harness.study writes it
PICTURES_FILE = "pictures.json"  # Figure 4's renders (harness.sweep.pictures.render_pictures): scene -> image
# What makes a table a results table (status.parquet, say, has no device or view columns).
RESULTS_COLUMNS = ("run_key", "binary_sha256", "finished_at", "scene", "method", DEVICE_NAME, SCENE_SHA256, "view",
                   "ray_kind", VIEW_MS, VIEW_RAYS)
RENDER_SETTINGS = ("resolution", "spp", "bounces")
CONFIGURATION = (*METHOD_PARAMETERS, *RENDER_SETTINGS)
VIEWS_SHA256 = "views_sha256"  # the content of the views file a run traced (None: not recorded, older results)
# How a run measured, one value each for all the runs of a config: its repetitions, warm builds and
# sample length, and the environment that sets a CPU driver's threads (None: unset).
MEASUREMENT = ("repetitions", "build_repeat", "min_sample_ms", *ENVIRONMENT_COLUMNS)
# Results from before build_repeat and min_sample_ms were columns ran with 3 warm builds and the
# core's default sample length (0).
MEASUREMENT_DEFAULTS = {"build_repeat": 3, "min_sample_ms": 0}
# One run of one source: the same configuration of the same inputs measured again is the same run.
# (source, scene, method) first: readers take the run's place in a table from key[:3].
RUN_IDENTITY = ("source", "scene", "method", VIEWS_SHA256, *CONFIGURATION, *MEASUREMENT)
PAPER_REFERENCE_METHOD = "Binary"
CPU_BACKEND = "embree"
CORE_BACKEND = "gpu"  # the core's own BVH and kernels; "ray_query": the driver's structures in the same path tracer


def results_file(path: Path) -> Path:
    """A results.parquet, or the results/<sweep> folder that holds one."""
    path = Path(path)
    return path / RESULTS_FILE if path.is_dir() else path


def load_results(paths: Iterable[Path]) -> pd.DataFrame:
    """The rows of every results table, labelled with their device as `source` (tables of
    one device pool into one source), each configuration at its latest run. Refused, as
    their rows would compare different inputs in one table: a scene label that names
    meshes of different content (a config's scene edited under the same name), a scene
    traced from different camera views, and a device measured in different ways
    (MEASUREMENT: repetitions, warm builds, sample length, driver threads)."""
    frames = []
    for path in paths:
        file = results_file(path)
        frames.append(read_results_table(file).assign(**{TABLE: str(file)}))
    if not frames:
        raise ValueError("no results tables given")
    frame = with_identity_columns(pd.concat(frames, ignore_index=True))
    frame["source"] = frame[DEVICE_NAME]
    _refuse_mixed_scenes(frame)
    _refuse_mixed(frame, ["scene"], [VIEWS_SHA256], "camera views",
                  "trace it again with the same views, or report each set of views on its own")
    _refuse_mixed(frame, ["source"], list(MEASUREMENT), "measurement settings",
                  "sweep again with the same settings, or report each on its own")
    return latest_runs(frame.drop(columns=[TABLE]))


TABLE = "results_table"  # which table a row came from, while load_results checks them


def with_identity_columns(frame: pd.DataFrame) -> pd.DataFrame:
    """The rows with every column of RUN_IDENTITY but `source`. Rows written before a
    parameter or a measurement setting was recorded (a missing column, or empty cells
    where a sweep added new rows to an old table) ran with its default; their views and
    environment are not known (None)."""
    frame = frame.copy()
    for column, default in {**BUILTIN_DEFAULTS, **MEASUREMENT_DEFAULTS}.items():
        frame[column] = frame[column].fillna(default) if column in frame.columns else default
    for column in (VIEWS_SHA256, *ENVIRONMENT_COLUMNS):
        frame[column] = frame[column].astype(object).where(frame[column].notna(), None) \
            if column in frame.columns else None
    return frame


def read_results_table(file: Path) -> pd.DataFrame:
    """A results table (its stamps as record_order.stamped gives them), refused in one
    line naming the file where it is not one: not there, unreadable, without a results
    table's columns, or without rows (then saying what the runs beside it in
    status.parquet are, where there are any)."""
    frame = _read_table(file, "results", RESULTS_COLUMNS, f"; give a sweep's {RESULTS_FILE} or its results/<sweep> "
                        "folder")
    if frame.empty:
        raise ValueError(f"{file}: the results table has no rows: {_no_done_runs(file.parent / STATUS_FILE)}")
    try:
        return stamped(frame)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{file}: not a results table ({RECORDED_NS} is no integer: {error_text(error)})") from None


def error_text(error: BaseException) -> str:
    """An exception as one line (Arrow's messages may span several)."""
    return f"{type(error).__name__}: {' '.join(str(error).split())}"


def _no_done_runs(status_file: Path) -> str:
    """What the status table beside an empty results table says: no run is done, and how
    each attempted run ended."""
    try:
        statuses = read_status_table(status_file)
    except (FileNotFoundError, ValueError):
        return "no run of it is done"
    if statuses.empty:
        return "no run of it is done"
    counts = statuses["status"].value_counts()
    ended = ", ".join(f"{count} {status}" for status, count in counts.items())
    return f"none of its {len(statuses)} attempted runs is done ({ended}; {status_file} gives each one's reason)"


def _refuse_mixed(frame: pd.DataFrame, within: list[str], columns: list[str], what: str, remedy: str) -> None:
    """Refuses rows that share the within columns but not the columns' values, naming the
    first two sets of values and the tables they came from."""
    for key, rows in frame.groupby(within, sort=False, dropna=False):
        variants = rows.drop_duplicates(columns)
        if len(variants) > 1:
            shown = [", ".join(f"{column} {_short(row[column])}" for column in columns
                               if len(set(map(str, variants[column]))) > 1) + f" in {row[TABLE]}"
                     for _, row in variants.head(2).iterrows()]
            values = key if isinstance(key, tuple) else (key,)
            label = ", ".join(f"{name} {value!r}" for name, value in zip(within, values))
            raise ValueError(f"{label} has runs of {len(variants)} different {what} ({'; '.join(shown)}): one table "
                             f"would compare them as equal; {remedy}")


def _short(value: object) -> str:
    """A value as a refusal names it: hashes by their first 12 digits, None (unset, or not
    recorded) as none."""
    if value is None or (isinstance(value, float) and np.isnan(value)):
        return "none"
    text = str(value)
    return text[:12] if len(text) == 64 and all(c in "0123456789abcdef" for c in text) else text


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
    rates = sample_mrps(rows)
    return rates[np.isfinite(rates)]


def sample_mrps(rows: pd.DataFrame) -> np.ndarray:
    """pooled_mrps of every repetition in the order taken, nan where some row could not
    time it (so that the i-th is the i-th sample, of round ROUND_INDICES[i])."""
    ms = np.array([[np.nan if x is None else float(x) for x in samples] for samples in rows[VIEW_MS]], dtype=float)
    # Results from before samples repeated a view count one render per sample.
    renders = rows[VIEW_RENDERS].fillna(1) if VIEW_RENDERS in rows else 1
    with np.errstate(divide="ignore", invalid="ignore"):
        return (rows[VIEW_RAYS] * renders).to_numpy(dtype=float).sum() / (ms.sum(axis=0) * 1e3)


# The harness's rounds block (harness.rounds): which round set a run was measured in, and
# the round of each of its samples. Absent or empty: not interleaved (older results, `interleave: false`).
ROUNDS = "rounds"  # the run document's block (harness.rounds), flattened as rounds_* columns
ROUND_SET, ROUND_INDICES = f"{ROUNDS}_round_set", f"{ROUNDS}_rounds"
ROUND_PROCESSES = f"{ROUNDS}_processes"  # the serve process of each sample (absent: results from before, one process)


def rounds_of(rows: pd.DataFrame) -> tuple[str, list[int], list[int]] | None:
    """A run's round set, the round of each sample and the serve process of each; None
    when it was not interleaved."""
    if ROUND_SET not in rows.columns:
        return None
    first = rows.iloc[0]
    round_set, indices = first[ROUND_SET], first[ROUND_INDICES]
    if not isinstance(round_set, str) or indices is None:
        return None
    processes = first[ROUND_PROCESSES] if ROUND_PROCESSES in rows.columns else None
    if not isinstance(processes, (list, np.ndarray)) or len(processes) != len(indices):
        processes = [0] * len(indices)
    return round_set, [int(i) for i in indices], [int(p) for p in processes]


def run_ratio(run: pd.DataFrame, base: pd.DataFrame, interval: bool = True) -> Ratio:
    """The speed of run over base (each the rows of one run, of the ray kinds compared):
    paired (the median of per-round ratios) over the rounds both took part in where they
    were measured in one round set, else unpaired (the ratio of their medians); without
    interval, the value alone (low and high nan: no bootstrap)."""
    mine, theirs = rounds_of(run), rounds_of(base)
    if mine is not None and theirs is not None and mine[0] == theirs[0]:
        top = dict(zip(mine[1], sample_mrps(run)))
        bottom = dict(zip(theirs[1], sample_mrps(base)))
        process_of = dict(zip(mine[1], mine[2]))
        shared = sorted(set(top) & set(bottom))
        top_values, bottom_values = [top[r] for r in shared], [bottom[r] for r in shared]
        if interval:
            return paired_ratio(top_values, bottom_values, [process_of[r] for r in shared])
        ratios = np.asarray(top_values) / np.asarray(bottom_values)
        ratios = ratios[np.isfinite(ratios)]
        value = float(np.median(ratios)) if ratios.size else float("nan")
        return Ratio(value, float("nan"), float("nan"), True, int(ratios.size))
    samples, reference = pooled_mrps(run), pooled_mrps(base)
    if interval:
        return unpaired_ratio(samples, reference)
    value = float(np.median(samples) / np.median(reference)) if samples.size and reference.size else float("nan")
    return Ratio(value, float("nan"), float("nan"), False, int(min(samples.size, reference.size)))


def run_stability(rows: pd.DataFrame, unstable_threshold: float) -> Summary:
    """The statistics of a run's run-level samples (pooled_mrps over the given rows: its
    views of one ray kind), the instability flag among them: the paper's speed changing
    between repetitions within one execution (docs/measurement.md)."""
    return summarize(pooled_mrps(rows), unstable_threshold)


def relative_runs(rows: pd.DataFrame, parameter: str, reference: dict[str, Any],
                  ray_kinds: Sequence[str] = RAY_KINDS) -> pd.DataFrame:
    """Per scene (index) and value of parameter (columns), among the rows of one source and
    method at one configuration otherwise: the run's MRps over the MRps of the run at the
    scene's reference value (reference: scene -> value), by run_ratio (paired where both
    were measured in one round set); nan where the reference's run is missing."""
    selected = rows[rows["ray_kind"].isin(ray_kinds)]
    runs = {key: run for key, run in selected.groupby(["scene", parameter], sort=False)}
    table: dict[Any, dict[str, float]] = {}
    for (scene, value), run in runs.items():
        base = runs.get((scene, reference.get(scene)))
        table.setdefault(value, {})[scene] = (run_ratio(run, base, interval=False).value if base is not None
                                              else float("nan"))
    return pd.DataFrame(table)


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
    to the reference method of the same source and scene (Table 5, Figure 5), and the
    CWBVH's encoding stage (NaN for other methods). The CPU reference's build time is
    Embree's (no device BVH: no tree shape)."""
    chosen = configuration_slice(frame, settings=settings)
    for column in (BUILD_TOTAL_MS, BUILD_CWBVH_ENCODE_MS, BUILD_CHILDREN_PER_NODE, BUILD_PRIMS_PER_LEAF,
                   EMBREE_BUILD_MS):
        if column not in chosen:
            chosen = chosen.assign(**{column: np.nan})
    chosen = chosen.assign(**{BUILD_TOTAL_MS: chosen[BUILD_TOTAL_MS].where(~is_cpu(chosen), chosen[EMBREE_BUILD_MS])})
    runs = chosen.drop_duplicates(list(RUN_IDENTITY))[[
        "source", "scene", "method", SCENE_TRIANGLES, BUILD_TOTAL_MS, BUILD_CWBVH_ENCODE_MS, BUILD_CHILDREN_PER_NODE,
        BUILD_PRIMS_PER_LEAF]]
    summary = runs.rename(columns={SCENE_TRIANGLES: "triangles", BUILD_TOTAL_MS: "build_ms",
                                   BUILD_CWBVH_ENCODE_MS: "encode_ms",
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
            for study in study_records(read_study_file(record)):
                device = study["device_name"] if "device_name" in study else _first_device(results_file(path))
                if device is not None:  # None: a device none of whose runs is done yet
                    studies.append(Study(study, device))
    return studies


def _first_device(results: Path) -> str | None:
    names = pd.read_parquet(results, columns=[DEVICE_NAME])[DEVICE_NAME]
    return None if names.empty else names.iloc[0]


class _StudyModel(BaseModel):
    model_config = ConfigDict(extra="allow", strict=True)


class _StageRun(_StudyModel):
    run_key: str  # an interrupted stage of older sweeps wrote null: its sweep writes it again
    method: str
    scene: str
    status: str


class _Tie(_StudyModel):
    values: Annotated[list[Any], Field(min_length=2, max_length=2)]
    ratio: float
    interval: Annotated[list[float], Field(min_length=2, max_length=2)]
    paired: bool
    resolved: Any


class _StageRecord(_StudyModel):
    name: str
    parameter: Literal[METHOD_PARAMETERS]  # type: ignore[valid-type]
    rule: Literal["average", "minimum"]
    values: list[Any]
    using: list[str]
    varied: list[str]
    held: dict[str, dict[str, Any]]
    chosen: dict[str, Any]
    waiting: dict[str, str]
    runs: list[_StageRun]
    ties: dict[str, _Tie] = {}  # harness.study.resolve_ties; older records have none
    tie_rule: str = ""

    @model_validator(mode="after")
    def _runs_name_their_value(self) -> "_StageRecord":
        for index, run in enumerate(self.runs):
            if self.parameter not in (run.model_extra or {}):
                raise ValueError(f"runs.{index} has no value of the stage's parameter {self.parameter!r}")
        return self


class _StudyRecord(_StudyModel):
    stages: list[_StageRecord]
    reference: dict[str, dict[str, Any]]
    reference_from: dict[str, dict[str, str]] = {}


class _DeviceStudy(_StudyRecord):
    device: str
    device_name: str | None


class _DeviceStudies(_StudyModel):
    devices: list[_DeviceStudy]


def read_study_file(file: Path) -> dict:
    """A study.json as harness.study writes it; anything else (not JSON, not of its shape)
    refused in one line naming the file and the first thing wrong."""
    try:
        document = json.loads(file.read_bytes())
    except OSError as error:
        raise ValueError(f"{file}: cannot be read ({error.strerror})") from None
    except ValueError as error:  # JSON syntax, or bytes that are no text
        raise ValueError(f"{file}: not JSON ({error}); the sweep of its config writes it again") from None
    model = _DeviceStudies if isinstance(document, dict) and "devices" in document else _StudyRecord
    try:
        model.model_validate(document)
    except ValidationError as error:
        first = error.errors()[0]
        where = ".".join(str(part) for part in first["loc"]) or "(top level)"
        message = re.sub(r" or instance of \w+", "", first["msg"])  # the model's name is the harness's own
        raise ValueError(f"{file}: not a study record ({where}: {message}); the sweep of its config writes it "
                         "again") from None
    return document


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
            for scene, entry in read_pictures_file(index).items():
                image = resolve(entry.get("image"))
                if image is not None:
                    pictures.setdefault(scene, image)
    return pictures


def read_pictures_file(file: Path) -> dict[str, dict]:
    """A pictures.json (harness.sweep.pictures.render_pictures: scene -> {entry, image}); anything
    else refused in one line naming the file."""
    try:
        document = json.loads(file.read_bytes())
    except (OSError, ValueError) as error:
        raise ValueError(f"{file}: not JSON ({error}); the sweep of its config writes it again") from None
    if not (isinstance(document, dict) and all(isinstance(entry, dict) and isinstance(entry.get("image"), str)
                                               for entry in document.values())):
        raise ValueError(f"{file}: not a pictures index (scene -> {{entry, image}}); the sweep of its config writes "
                         "it again")
    return document


STATUS_COLUMNS = ("run_key", "binary_sha256", "status", "reason")  # what makes a table a status table


def read_status_table(file: Path) -> pd.DataFrame:
    """A status table (one row per attempted run), refused in one line naming the file
    where it is not one."""
    return _read_table(file, "status", STATUS_COLUMNS, "", empty_may_lack_columns=True)


def _read_table(file: Path, kind: str, columns: Sequence[str], hint: str,
                empty_may_lack_columns: bool = False) -> pd.DataFrame:
    """A Parquet table of the given kind with the given columns, refused in one line naming
    the file where it is not one (a store of no runs wrote its status table without columns)."""
    if not file.is_file():
        raise FileNotFoundError(f"{file}: no such file: no {kind} table there")
    try:
        frame = read_parquet(file)
    except PARQUET_ERRORS as error:
        raise ValueError(f"{file}: not a readable Parquet table ({error_text(error)})") from None
    missing = [column for column in columns if column not in frame.columns]
    if missing and not (empty_may_lack_columns and frame.empty):
        raise ValueError(f"{file}: not a {kind} table (no column {', '.join(missing)}){hint}")
    return frame


def load_statuses(paths: Iterable[Path]) -> pd.DataFrame:
    """Every attempted run's status (status.parquet) of the given results folders."""
    frames = [read_status_table(_folder(path) / STATUS_FILE) for path in paths
              if (_folder(path) / STATUS_FILE).is_file()]
    frames = [frame for frame in frames if not frame.empty]
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(columns=list(STATUS_COLUMNS))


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

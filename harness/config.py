"""The sweep configuration (YAML) and its expansion into runs.

A config names scenes, views, render settings and methods (named traversal variants,
each a set of method parameters over the `defaults:` block), plus `sweep:` axes expanded
as a cartesian product and `zip:` axes varied together; sweep and zip values override
the methods' own. Every mistake is reported as `FILE:LINE: key.path: message`.
"""

from __future__ import annotations

import difflib
import hashlib
import itertools
import json
import re
import types
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal, Union

import yaml
from pydantic import (
    AfterValidator,
    BeforeValidator,
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    Tag,
    ValidationError,
    ValidationInfo,
    create_model,
    field_validator,
)

from harness.files import sha256_file
from harness.scenes.importer import IMPORTER_VERSION
from harness.scenes.kinds import kinds
from harness.scenes.packages import REGISTRY_MESHES
from harness.scenes.views import DEFAULT_FOV_Y_DEG, VIEWS_VERSION


class ConfigError(Exception):
    """A config that cannot be used; str() lists every problem, one `FILE:LINE: key: message` a line."""

    def __init__(self, problems: list[str]):
        super().__init__("\n".join(problems))
        self.problems = problems


_STRICT = ConfigDict(extra="forbid", strict=True, frozen=True)


def _workgroup_text(value: Any) -> Any:
    if not isinstance(value, str):
        raise ValueError('must be text XxY, for example "32x2"; YAML reads an unquoted 0x3 or 32 as a number')
    return value


def _workgroup(value: str) -> str:
    match = re.fullmatch(r"(\d+)x(\d+)", value)
    if match is None:
        raise ValueError(f"must be XxY, for example 32x2, not {value!r}")
    x, y = int(match[1]), int(match[2])
    if x < 1 or y < 1:
        raise ValueError(f"both sizes must be positive, not {value!r}")
    if x * y > 1024:
        raise ValueError(f"{value} is {x * y} invocations; a workgroup has at most 1024")
    return f"{x}x{y}"


# The method parameters: name -> (type, built-in default). `arity` has none: every method
# states it (or the defaults block does). Sweep axes and overrides are made from this table.
PARAMETER_TYPES: dict[str, tuple[Any, Any]] = {
    "arity": (Literal[2, 4, 6, 8], None),
    "language": (Literal["glsl", "slang"], "glsl"),
    "nodes": (Literal["full", "quantized"], "full"),  # the node layout the traversal reads
    "kernel": (Literal["separated", "single"], "separated"),
    "workgroup": (Annotated[str, BeforeValidator(_workgroup_text), AfterValidator(_workgroup)], "32x2"),
    "ct": (Annotated[float, Field(gt=0)], 2.0),
    "ci": (Annotated[float, Field(gt=0)], 2.0),
    "stack_size": (Annotated[int, Field(ge=1, le=1024)], 64),
    "builder": (Literal["ploc", "lbvh"], "ploc"),
    "ploc_radius": (Annotated[int, Field(ge=1, le=256)], 16),
    "max_leaf_size": (Annotated[int, Field(ge=1, le=15)], 15),  # the core's leaf reference has 4 count bits
}
PARAMETERS = tuple(PARAMETER_TYPES)
BUILTIN_DEFAULTS = {name: default for name, (_, default) in PARAMETER_TYPES.items() if default is not None}

# Every parameter of one run, all required.
MethodParameters = create_model("MethodParameters", __config__=_STRICT,
                                **{name: (kind, ...) for name, (kind, _) in PARAMETER_TYPES.items()})
# A method, or the defaults block: any subset of the parameters.
MethodOverrides = create_model("MethodOverrides", __config__=_STRICT,
                               **{name: (typing.Optional[kind], None) for name, (kind, _) in PARAMETER_TYPES.items()})
# sweep: / zip: a list of values for any subset of the parameters.
Axes = create_model("Axes", __config__=_STRICT, **{
    name: (typing.Optional[Annotated[list[kind], Field(min_length=1)]], None)
    for name, (kind, _) in PARAMETER_TYPES.items()
})

Point = Annotated[list[float], Field(min_length=3, max_length=3)]
Name = Annotated[str, Field(pattern=r"^[A-Za-z0-9_.-]+$")]  # names end up in file names
FieldOfView = Annotated[float, Field(gt=0, lt=180)]


class GeneratedViews(BaseModel):
    """Views placed by harness.scenes.views from the scene's geometry."""

    model_config = _STRICT
    count: Annotated[int, Field(ge=1, le=1000)] = 8
    seed: int = 0
    fov_y_deg: FieldOfView = DEFAULT_FOV_Y_DEG


class ExplicitView(BaseModel):
    model_config = _STRICT
    name: Annotated[str, Field(pattern=r"^[A-Za-z0-9_-]+$")] | None = None  # as the core accepts
    position: Point
    look_at: Point
    up: Point = [0.0, 1.0, 0.0]
    fov_y_deg: FieldOfView = DEFAULT_FOV_Y_DEG


# Union tags name the form a value takes; they appear in pydantic's error locations, so
# they contain a space, which no field name does (error paths skip them).
GENERATED, EXPLICIT = "generated views", "explicit views"
PROCEDURAL, IMPORTED, PACKAGED = "procedural scene", "mesh file", "registry mesh"


def _views_form(value: Any) -> str:
    return EXPLICIT if isinstance(value, list) else GENERATED


Views = Annotated[
    Union[Annotated[GeneratedViews, Tag(GENERATED)],
          Annotated[Annotated[list[ExplicitView], Field(min_length=1)], Tag(EXPLICIT)]],
    Discriminator(_views_form),
]


class ProceduralScene(BaseModel):
    model_config = _STRICT
    kind: str
    triangles: Annotated[int, Field(ge=100, le=50_000_000)]
    seed: int = 0
    name: Name | None = None
    views: Views | None = None

    @field_validator("kind")
    @classmethod
    def _known_kind(cls, kind: str) -> str:
        if kind not in kinds():
            raise ValueError(f"unknown scene kind {kind!r}{_did_you_mean(kind, kinds())} (known: {', '.join(kinds())})")
        return kind

    @property
    def label(self) -> str:
        return self.name or self.kind


class ImportedScene(BaseModel):
    """A mesh file, relative to the config file's folder."""

    model_config = _STRICT
    path: str
    name: Name | None = None
    views: Views | None = None

    @field_validator("path")
    @classmethod
    def _existing_file(cls, path: str, info: ValidationInfo) -> str:
        resolved = (Path(info.context["base"]) / path).resolve() if info.context else Path(path).resolve()
        if not resolved.is_file():
            raise ValueError(f"file not found: {resolved}")
        return str(resolved)

    @property
    def label(self) -> str:
        return self.name or Path(self.path).stem


class RegistryScene(BaseModel):
    """A mesh from a package registry (harness.scenes.packages)."""

    model_config = _STRICT
    registry: Literal[tuple(REGISTRY_MESHES)]  # type: ignore[valid-type]
    resolution: int = 1
    name: Name | None = None
    views: Views | None = None

    @field_validator("resolution")
    @classmethod
    def _packaged_resolution(cls, resolution: int, info: ValidationInfo) -> int:
        mesh = REGISTRY_MESHES.get(info.data.get("registry"))
        if mesh is not None and resolution not in mesh.members:
            raise ValueError(f"{mesh.package} has resolutions {sorted(mesh.members)}, not {resolution}")
        return resolution

    @property
    def label(self) -> str:
        return self.name or self.registry


def _scene_form(value: Any) -> str | None:
    if isinstance(value, dict):
        for key, form in (("kind", PROCEDURAL), ("path", IMPORTED), ("registry", PACKAGED)):
            if key in value:
                return form
    return None


Scene = Annotated[
    Union[Annotated[ProceduralScene, Tag(PROCEDURAL)], Annotated[ImportedScene, Tag(IMPORTED)],
          Annotated[RegistryScene, Tag(PACKAGED)]],
    Discriminator(_scene_form, custom_error_type="scene_form",
                  custom_error_message="a scene needs one of kind (procedural), path (a mesh file) "
                                       "or registry (a packaged mesh)"),
]


class Config(BaseModel):
    model_config = _STRICT
    name: Name  # also the results folder's name
    scenes: Annotated[list[Scene], Field(min_length=1)]
    views: Views = GeneratedViews()
    resolution: Annotated[list[Annotated[int, Field(ge=1, le=16384)]], Field(min_length=2, max_length=2)] = [1920, 1080]
    spp: Annotated[int, Field(ge=1)] = 15
    bounces: Annotated[int, Field(ge=0)] = 8
    device: Annotated[int, Field(ge=0)] | str | None = None  # index or name substring; None: the core picks
    repetitions: Annotated[int, Field(ge=1)] = 5
    timeout_s: Annotated[float, Field(gt=0)] = 600.0
    unstable_threshold: Annotated[float, Field(gt=0)] = 0.25
    verify: bool = False  # also check each run's hits against Embree (`wbvh verify`): column verify_passed
    defaults: MethodOverrides = MethodOverrides()  # type: ignore[valid-type]
    methods: Annotated[dict[str, MethodOverrides], Field(min_length=1)]  # type: ignore[valid-type]
    sweep: Axes = Axes()  # type: ignore[valid-type]
    zip: Axes = Axes()  # type: ignore[valid-type]


@dataclass(frozen=True)
class Run:
    """One invocation of `wbvh run`: a method's parameters on one scene with its views."""

    sweep: str
    method: str
    scene: ProceduralScene | ImportedScene | RegistryScene
    views: GeneratedViews | tuple[ExplicitView, ...]
    parameters: Any  # MethodParameters
    resolution: tuple[int, int]
    spp: int
    bounces: int
    repetitions: int
    device: int | str | None
    timeout_s: float
    verify: bool
    run_key: str

    def columns(self) -> dict[str, Any]:
        """The run's identity as flat table columns."""
        return {
            "sweep": self.sweep, "run_key": self.run_key, "method": self.method, "scene": self.scene.label,
            **self.parameters.model_dump(),
            "resolution": f"{self.resolution[0]}x{self.resolution[1]}", "spp": self.spp, "bounces": self.bounces,
            "repetitions": self.repetitions, "device_selector": None if self.device is None else str(self.device),
        }


@dataclass(frozen=True)
class LoadedConfig:
    config: Config
    path: Path
    sha256: str


def load_config(path: Path) -> LoadedConfig:
    """Reads and validates a config file; raises ConfigError naming file, line and key."""
    path = Path(path)
    text = path.read_text()
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.MarkedYAMLError as error:
        mark = error.problem_mark or error.context_mark
        raise ConfigError([f"{path}:{mark.line + 1 if mark else 1}: YAML syntax error: {error.problem}"]) from None
    if not isinstance(node, yaml.MappingNode):
        raise ConfigError([f"{path}:1: the config must be a mapping of keys (name:, scenes:, methods:, ...)"])
    source, problems = _read_source(node)
    data = yaml.safe_load(text)
    try:
        config = Config.model_validate(data, context={"base": str(path.parent)})
    except ValidationError as error:
        problems += _pydantic_problems(error, data, source)
        config = None
    if config is not None:
        problems += _semantic_problems(config)
    if problems:
        located = sorted(((problem.line or source.line(problem.path)), _format_path(problem.path), problem.message)
                         for problem in problems)
        raise ConfigError([f"{path}:{line}: {where}: {message}" for line, where, message in located])
    return LoadedConfig(config, path, sha256_file(path))


def expand(loaded: LoadedConfig) -> list[Run]:
    """Every run of the config: scenes x methods x sweep product x zip rows."""
    config = loaded.config
    sweep = config.sweep.model_dump(exclude_none=True)
    zipped = config.zip.model_dump(exclude_none=True)
    products = [dict(zip(sweep, values)) for values in itertools.product(*sweep.values())]
    rows = [dict(zip(zipped, values)) for values in zip(*zipped.values())] if zipped else [{}]
    defaults = config.defaults.model_dump(exclude_none=True)
    runs = []
    for scene in config.scenes:
        views = scene.views if scene.views is not None else config.views
        views = tuple(views) if isinstance(views, list) else views
        scene_key = scene_identity(scene)
        for method, overrides in config.methods.items():
            for product in products:
                for row in rows:
                    parameters = MethodParameters(**{**BUILTIN_DEFAULTS, **defaults,
                                                     **overrides.model_dump(exclude_none=True), **product, **row})
                    run = dict(sweep=config.name, method=method, scene=scene, views=views, parameters=parameters,
                               resolution=tuple(config.resolution), spp=config.spp, bounces=config.bounces,
                               repetitions=config.repetitions, device=config.device, timeout_s=config.timeout_s,
                               verify=config.verify)
                    runs.append(Run(**run, run_key=_run_key(run, scene_key)))
    return runs


def scene_identity(scene: ProceduralScene | ImportedScene | RegistryScene) -> dict[str, Any]:
    """What determines a scene's geometry (its name included, as it labels the results)."""
    if isinstance(scene, ProceduralScene):
        return {"name": scene.label, "kind": scene.kind, "triangles": scene.triangles, "seed": scene.seed,
                "generator_version": kinds()[scene.kind].VERSION}
    if isinstance(scene, ImportedScene):
        return {"name": scene.label, "source_sha256": sha256_file(Path(scene.path), f"importer {IMPORTER_VERSION}".encode())}
    mesh = REGISTRY_MESHES[scene.registry]
    return {"name": scene.label, "package": mesh.package, "version": mesh.version, "resolution": scene.resolution,
            "importer_version": IMPORTER_VERSION}


def views_identity(views: GeneratedViews | tuple[ExplicitView, ...]) -> Any:
    if isinstance(views, GeneratedViews):
        return {**views.model_dump(), "views_version": VIEWS_VERSION}
    return [view.model_dump() for view in views]


def _run_key(run: dict[str, Any], scene_key: dict[str, Any]) -> str:
    identity = {
        "scene": scene_key, "views": views_identity(run["views"]), "method": run["method"],
        "parameters": run["parameters"].model_dump(),
        **{key: run[key] for key in ("resolution", "spp", "bounces", "repetitions", "device")},
    }
    return hashlib.sha256(json.dumps(identity, sort_keys=True).encode()).hexdigest()[:16]


# --- error reporting -------------------------------------------------------------------

KeyPath = tuple[Any, ...]


@dataclass(frozen=True)
class _Problem:
    path: KeyPath
    message: str
    line: int | None = None  # None: the line of path


@dataclass
class _Source:
    """Where each key and list item of the file is: its line (1-based) and, for scalars,
    the text as written (YAML reads an unquoted 0x3 as the number 3)."""

    lines: dict[KeyPath, int]
    texts: dict[KeyPath, str]

    def line(self, path: KeyPath) -> int:
        """The line of the deepest part of path that the file has (a missing key: its parent)."""
        for end in range(len(path), -1, -1):
            if path[:end] in self.lines:
                return self.lines[path[:end]]
        return 1


def _read_source(root: yaml.Node) -> tuple[_Source, list[_Problem]]:
    """The file's layout; and its duplicate keys, which YAML loaders otherwise resolve
    silently by keeping the last."""
    constructor = yaml.constructor.SafeConstructor()
    source = _Source({(): root.start_mark.line + 1}, {})
    problems: list[_Problem] = []

    def walk(node: yaml.Node, path: KeyPath) -> None:
        if isinstance(node, yaml.ScalarNode):
            source.texts[path] = node.value
        elif isinstance(node, yaml.MappingNode):
            for key_node, value_node in node.value:
                key = constructor.construct_object(key_node, deep=True) if isinstance(key_node, yaml.ScalarNode) else None
                child = path + (key,)
                if child in source.lines:
                    problems.append(_Problem(child, f"duplicate key (first at line {source.lines[child]})",
                                             key_node.start_mark.line + 1))
                    continue
                source.lines[child] = key_node.start_mark.line + 1
                walk(value_node, child)
        elif isinstance(node, yaml.SequenceNode):
            for index, item in enumerate(node.value):
                source.lines[path + (index,)] = item.start_mark.line + 1
                walk(item, path + (index,))

    walk(root, ())
    return source, problems


def _format_path(path: KeyPath) -> str:
    text = ""
    for part in path:
        text += f"[{part}]" if isinstance(part, int) else (f".{part}" if text else str(part))
    return text or "(top level)"


def _pydantic_problems(error: ValidationError, data: Any, source: _Source) -> list[_Problem]:
    """Pydantic's errors at their paths in the YAML data (union tags and type names in
    pydantic's locations dropped); several errors on one value become one line."""
    merged: dict[KeyPath, list[str]] = {}
    quote_value: dict[KeyPath, bool] = {}
    for item in error.errors(include_url=False):
        path = _data_path(item["loc"], data)
        message = _message(item)
        if message not in merged.setdefault(path, []):
            merged[path].append(message)
        # Pydantic's own messages do not say what was given; the harness's do.
        quote_value.setdefault(path, item["type"] not in ("value_error", "extra_forbidden", "missing"))
    problems = []
    for path, messages in merged.items():
        written = source.texts.get(path)
        got = f" (got {written})" if written is not None and quote_value[path] else ""
        problems.append(_Problem(path, " or ".join(messages) + got))
    return problems


def _data_path(location: tuple[Any, ...], data: Any) -> KeyPath:
    path: list[Any] = []
    node = data
    for part in location:
        if isinstance(node, dict) and part in node:
            path.append(part)
            node = node[part]
        elif isinstance(node, list) and isinstance(part, int) and 0 <= part < len(node):
            path.append(part)
            node = node[part]
        elif isinstance(node, dict) and isinstance(part, str) and " " not in part and not _is_type_name(part):
            path.append(part)  # a missing key
            node = None
    return tuple(path)


def _is_type_name(part: str) -> bool:
    """Pydantic names the member of a plain union (int | str) that failed in the location."""
    return part in {"int", "str", "float", "bool", "none"} or "[" in part or "-" in part


def _message(item: dict[str, Any]) -> str:
    kind, location = item["type"], item["loc"]
    if kind == "extra_forbidden":
        return f"unknown key{_did_you_mean(location[-1], _allowed_keys(location))}"
    if kind == "missing":
        return "missing required key"
    message = item["msg"].removeprefix("Value error, ")
    return message[0].lower() + message[1:]


def _did_you_mean(word: Any, choices) -> str:
    close = difflib.get_close_matches(str(word), [str(c) for c in choices], n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _allowed_keys(location: tuple[Any, ...]) -> list[str]:
    """The keys allowed where an unknown key was found: the fields of the model that owns
    it, found by following the location through Config's annotations."""
    annotation: Any = Config
    for part in location[:-1]:
        annotation = _unwrap(annotation)
        if isinstance(annotation, type) and issubclass(annotation, BaseModel):
            if part not in annotation.model_fields:
                return []
            annotation = annotation.model_fields[part].annotation
        elif typing.get_origin(annotation) in (Union, types.UnionType):
            tagged = {_tag(member): member for member in typing.get_args(annotation)}
            if part not in tagged:
                return []
            annotation = tagged[part]
        elif typing.get_origin(annotation) is list:
            annotation = typing.get_args(annotation)[0]
        elif typing.get_origin(annotation) is dict:
            annotation = typing.get_args(annotation)[1]
        else:
            return []
    annotation = _unwrap(annotation)
    return list(annotation.model_fields) if isinstance(annotation, type) and issubclass(annotation, BaseModel) else []


def _unwrap(annotation: Any) -> Any:
    """Strips Annotated[...] and Optional[...] (a union with None)."""
    while True:
        if typing.get_origin(annotation) is Annotated:
            annotation = typing.get_args(annotation)[0]
        elif typing.get_origin(annotation) in (Union, types.UnionType):
            members = [m for m in typing.get_args(annotation) if m is not type(None)]
            if len(members) != 1:
                return annotation
            annotation = members[0]
        else:
            return annotation


def _tag(member: Any) -> str | None:
    if typing.get_origin(member) is Annotated:
        for extra in typing.get_args(member)[1:]:
            if isinstance(extra, Tag):
                return extra.tag
    return None


def _semantic_problems(config: Config) -> list[_Problem]:
    """What the models cannot see: missing arities, mismatched zip axes, duplicates."""
    problems: list[_Problem] = []
    if config.defaults.arity is None:
        for method, overrides in config.methods.items():
            if overrides.arity is None:
                problems.append(_Problem(("methods", method), "missing key 'arity' (2, 4, 6 or 8; here or in defaults)"))
    sweep = config.sweep.model_dump(exclude_none=True)
    zipped = config.zip.model_dump(exclude_none=True)
    for block, axes in (("sweep", sweep), ("zip", zipped)):
        for axis, values in axes.items():
            for index, value in enumerate(values):
                if value in values[:index]:
                    problems.append(_Problem((block, axis, index), f"{value!r} is listed twice"))
    for axis in zipped:
        if axis in sweep:
            problems.append(_Problem(("zip", axis), f"{axis} is also a sweep axis; vary it in one of them"))
    lengths = {axis: len(values) for axis, values in zipped.items()}
    if len(set(lengths.values())) > 1:
        first = next(iter(lengths))
        for axis, length in lengths.items():
            if length != lengths[first]:
                problems.append(_Problem(("zip", axis), f"zip axes must have equal lengths: {axis} has {length} values, "
                                                f"{first} has {lengths[first]}"))
    seen: dict[str, int] = {}
    for index, scene in enumerate(config.scenes):
        if scene.label in seen:
            where = ("scenes", index, "name") if scene.name else ("scenes", index)
            problems.append(_Problem(where, f"duplicate scene name {scene.label!r} (also scenes[{seen[scene.label]}]); "
                                    "give each scene its own name"))
        seen.setdefault(scene.label, index)
    for where, views in [(("views",), config.views)] + [
            (("scenes", index, "views"), scene.views) for index, scene in enumerate(config.scenes)]:
        if isinstance(views, list):
            names = [view.name or f"view{i}" for i, view in enumerate(views)]
            problems += [_Problem(where + (i,), f"duplicate view name {name!r}")
                         for i, name in enumerate(names) if name in names[:i]]
    return problems

"""The sweep configuration's schema (pydantic models).

A config names scenes, views, render settings and methods (named traversal variants,
each a set of method parameters over the `defaults:` block), plus `sweep:` axes expanded
as a cartesian product and `zip:` axes varied together; sweep and zip values override
the methods' own. The method parameters and the render settings' limits are the core's
(harness.core_parameters); what pydantic cannot check is in semantic_problems.
"""

from __future__ import annotations

import ast
import itertools
import math
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal, Sequence, Union

import numpy as np
from pydantic import (
    AfterValidator,
    BeforeValidator,
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    Tag,
    ValidationInfo,
    create_model,
    field_validator,
    model_validator,
)

from harness.config.source import Problem, did_you_mean
from harness.core_parameters import CONSTRAINTS, CORE_PARAMETERS, Parameter, parse_extent, variant_problems
from harness.scenes.kinds import kinds
from harness.scenes.registry_meshes import REGISTRY_MESHES
from harness.scenes.views import DEFAULT_FOV_Y_DEG
from harness.stats import DEFAULT_MAX_STEAL_SHARE, DEFAULT_ROUND_SAMPLE_MS, DEFAULT_UNSTABLE_HALF_WIDTH

_STRICT = ConfigDict(extra="forbid", strict=True, frozen=True)
CORE_MAX_TIMEOUT_S = 1e6  # the largest --timeout-s the core takes

# The core's build and trace parameters that `wbvh run` takes: what a method sets (and
# sweeps vary), in the table's order (that of the results' columns); a parameter the core
# gains appears here by itself. `arity` has no built-in default: every method states it
# (or the defaults block does).
METHOD_PARAMETERS = tuple(name for name, parameter in CORE_PARAMETERS.items()
                          if parameter.stage in ("build", "trace") and "run" in parameter.commands)
REQUIRED_PARAMETERS = ("arity",)
BUILTIN_DEFAULTS = {name: CORE_PARAMETERS[name].default for name in METHOD_PARAMETERS
                    if name not in REQUIRED_PARAMETERS}


def _extent_text(parameter: Parameter):
    def check(value: Any) -> Any:
        if not isinstance(value, str):
            raise ValueError(f'must be text XxY, for example "{parameter.default}"; YAML reads an unquoted 0x3 or 32 '
                             "as a number")
        return value
    return check


def _extent(parameter: Parameter):
    def check(value: str) -> str:
        size = parse_extent(value)
        if size is None:
            raise ValueError(f"must be XxY, for example {parameter.default}, not {value!r}")
        x, y = size
        if x < 1 or y < 1:
            raise ValueError(f"both sizes must be positive, not {value!r}")
        if parameter.max_area is not None and x * y > parameter.max_area:
            raise ValueError(f"{value} is {x * y} in all; the core's {parameter.flag} takes at most "
                             f"{parameter.max_area}")
        return f"{x}x{y}"
    return check


def as_float32(value: float) -> float:
    """A real as the core holds it (float32), written as the shortest decimal that reads
    back as that float32: what the core prints, so that config, key and results agree."""
    return float(str(np.float32(value)))


def value_type(parameter: Parameter) -> Any:
    """The pydantic type of a core parameter's values, with its limits."""
    if parameter.type == "choice":
        return Literal[parameter.choices]  # type: ignore[valid-type]
    if parameter.type == "integer":
        return Annotated[int, Field(ge=parameter.minimum, le=parameter.maximum)]
    if parameter.type == "real":
        return Annotated[float, Field(gt=parameter.exclusive_minimum, ge=parameter.minimum, le=parameter.maximum,
                                      allow_inf_nan=False), AfterValidator(as_float32)]
    if parameter.type == "extent":
        return Annotated[str, BeforeValidator(_extent_text(parameter)), AfterValidator(_extent(parameter))]
    if parameter.type == "flag":
        return bool
    raise ValueError(f"{parameter.name}: no config type for the core's parameter type {parameter.type!r}")


_METHOD_TYPES = {name: value_type(CORE_PARAMETERS[name]) for name in METHOD_PARAMETERS}
# Every parameter of one run, all required.
MethodParameters = create_model("MethodParameters", __config__=_STRICT,
                                **{name: (kind, ...) for name, kind in _METHOD_TYPES.items()})
# A method, or the defaults block: any subset of the parameters.
MethodOverrides = create_model("MethodOverrides", __config__=_STRICT,
                               **{name: (typing.Optional[kind], None) for name, kind in _METHOD_TYPES.items()})
# sweep: / zip: a list of values for any subset of the parameters.
Axes = create_model("Axes", __config__=_STRICT, **{
    name: (typing.Optional[Annotated[list[kind], Field(min_length=1)]], None) for name, kind in _METHOD_TYPES.items()
})

Point = Annotated[list[Annotated[float, Field(allow_inf_nan=False)]], Field(min_length=3, max_length=3)]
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

    @model_validator(mode="after")
    def _a_direction(self) -> "ExplicitView":
        direction = [b - a for a, b in zip(self.position, self.look_at)]
        if not any(direction):
            raise ValueError("look_at equals position: the view has no direction")
        if not any(self.up) or _parallel(direction, self.up):
            raise ValueError("up must not be zero nor parallel to the view direction (look_at - position)")
        return self


def _parallel(a: list[float], b: list[float]) -> bool:
    cross = (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])
    return math.hypot(*cross) <= 1e-9 * math.hypot(*a) * math.hypot(*b)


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
            raise ValueError(f"unknown scene kind {kind!r}{did_you_mean(kind, kinds())} (known: {', '.join(kinds())})")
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
    """A mesh from a package registry (harness.scenes.registry_meshes)."""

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


def _render_setting(name: str) -> Any:
    """A render setting's type, within the core's limits."""
    return value_type(CORE_PARAMETERS[name])


def _pixels_within_limit(resolution: list[int]) -> list[int]:
    limit = CORE_PARAMETERS["resolution"].max_area
    if resolution[0] * resolution[1] > limit:
        raise ValueError(f"{resolution[0]}x{resolution[1]} is {resolution[0] * resolution[1]} pixels; the core "
                         f"renders at most {limit}")
    return resolution


Resolution = Annotated[list[Annotated[int, Field(ge=1)]], Field(min_length=2, max_length=2),
                       AfterValidator(_pixels_within_limit)]


class Stage(BaseModel):
    """One stage of a staged study (harness.study): a sweep of one parameter, the others at
    the methods' values, at this stage's per-method values, or at the best values that
    earlier stages (`using`) chose."""

    model_config = _STRICT
    name: Name
    vary: Axes  # type: ignore[valid-type]  # exactly one axis
    best: Literal["average", "minimum"] = "average"  # Table 2's rule, or Table 3's
    using: list[Name] = []
    methods: dict[str, MethodOverrides] = {}  # type: ignore[valid-type]


class Pictures(BaseModel):
    """Figure 4's renders: one untimed run per scene, first view only, many samples."""

    model_config = _STRICT
    spp: _render_setting("spp") = 64  # type: ignore[valid-type]
    resolution: Resolution | None = None  # default: the config's
    method: str | None = None  # default: the first 4-ary method, as the paper's Figure 4


class Config(BaseModel):
    model_config = _STRICT
    name: Name  # also the results folder's name
    scenes: Annotated[list[Scene], Field(min_length=1)]
    views: Views = GeneratedViews()
    resolution: Resolution = [1920, 1080]
    spp: _render_setting("spp") = 15  # type: ignore[valid-type]
    bounces: _render_setting("bounces") = 8  # type: ignore[valid-type]
    # index, deviceUUID (as `wbvh info` or nvidia-smi print it) or name substring; None: the core picks
    device: Annotated[int, Field(ge=0)] | str | None = None
    # Only a device of this type: a sweep refuses to start without one (naming the devices and the
    # Vulkan drivers that gave none), and every run passes it to the core (--device-type). None: any.
    device_type: Literal["discrete", "integrated", "cpu"] | None = None
    # The devices to run the whole study on, each by a substring of its name (`wbvh info --json`; with
    # --executor dask, each worker's device), or all: once on every device there is. None: on one device.
    devices: Annotated[list[Annotated[str, Field(min_length=1)]], Field(min_length=1)] | Literal["all"] | None = None
    repetitions: _render_setting("repeat") = 5  # type: ignore[valid-type]
    # A timed sample lasts at least this long (0: the core's default per device type; None: 20 ms
    # in interleaved rounds, the core's default for runs measured alone; docs/measurement.md);
    # warm builds timed after the cold one.
    min_sample_ms: _render_setting("min_sample_ms") | None = None  # type: ignore[valid-type]
    build_repeat: _render_setting("build_repeat") = 3  # type: ignore[valid-type]
    timeout_s: Annotated[float, Field(gt=0, le=CORE_MAX_TIMEOUT_S)] = 600.0
    # A run measured alone is unstable when its samples' range exceeds this share of their median;
    # an interleaved run when the 95% interval of its drift-free median is wider than
    # ±unstable_half_width (docs/measurement.md, "The instability flag").
    unstable_threshold: Annotated[float, Field(gt=0)] = 0.25
    unstable_half_width: Annotated[float, Field(gt=0)] = DEFAULT_UNSTABLE_HALF_WIDTH
    # A run that lost more than this share of the machine's CPU time to the hypervisor (steal,
    # over its samples) is unstable (docs/measurement.md, "Interference").
    max_steal_share: Annotated[float, Field(gt=0, le=1)] = DEFAULT_MAX_STEAL_SHARE
    # Interleaved rounds (docs/measurement.md): the runs of one scene in one stage take their
    # samples in rounds, in an order shuffled per round (round_seed); after `repetitions` rounds,
    # rounds go on until every ratio the round set feeds has a 95% interval of half-width at most
    # `precision` (relative to the ratio), or `round_budget_s` seconds of rounds beyond the
    # minimum are spent. interleave: false runs each run alone, its repetitions back to back.
    interleave: bool = True
    precision: Annotated[float, Field(gt=0, lt=1)] = 0.03
    round_budget_s: Annotated[float, Field(ge=0)] = 15.0
    round_seed: Annotated[int, Field(ge=0)] = 0
    # The serve processes a round set's runs are each prepared in, round r sampled in process
    # r mod round_processes: a run's speed carries an offset of its process (compiled code,
    # memory layout) that rounds in one process cannot average out (docs/measurement.md,
    # "Per-process offsets"); the ratios' intervals resample the processes.
    round_processes: Annotated[int, Field(ge=1, le=16)] = 3
    verify: bool = False  # also check each run's hits against Embree (`wbvh verify`): column verify_passed
    defaults: MethodOverrides = MethodOverrides()  # type: ignore[valid-type]
    methods: Annotated[dict[str, MethodOverrides], Field(min_length=1)]  # type: ignore[valid-type]
    sweep: Axes = Axes()  # type: ignore[valid-type]
    zip: Axes = Axes()  # type: ignore[valid-type]
    stages: list[Stage] = []  # a staged study instead of one product (harness.study)
    pictures: Pictures | None = None

    def sample_ms(self) -> int:
        """The min_sample_ms every run gets (the key's None resolved)."""
        if self.min_sample_ms is not None:
            return self.min_sample_ms
        return DEFAULT_ROUND_SAMPLE_MS if self.interleave else 0

    def render_settings(self) -> dict[str, Any]:
        return render_settings(self.resolution, self.spp, self.bounces, self.repetitions, self.sample_ms(),
                               self.build_repeat)


def render_settings(resolution: Sequence[int], spp: int, bounces: int, repetitions: int, min_sample_ms: int,
                    build_repeat: int) -> dict[str, Any]:
    """The render stage's parameters under the core's names."""
    return {"resolution": f"{resolution[0]}x{resolution[1]}", "spp": spp, "bounces": bounces, "repeat": repetitions,
            "min_sample_ms": min_sample_ms, "build_repeat": build_repeat}


def _impossible_methods(config: Config) -> list[Problem]:
    """A method the core's variant registry cannot run (`traversal: cwbvh` at arity 4, with
    Slang): named at the key that sets the value, the method's, the defaults' or a sweep or
    zip axis value's."""
    problems: list[Problem] = []
    defaults = config.defaults.model_dump(exclude_none=True)
    axes = [(block, axis, values) for block, model in (("sweep", config.sweep), ("zip", config.zip))
            for axis, values in model.model_dump(exclude_none=True).items()]
    for method, overrides in config.methods.items():
        own = overrides.model_dump(exclude_none=True)
        values = {**BUILTIN_DEFAULTS, **defaults, **own}
        for key, message in variant_problems(values):
            where = ("methods", method, key) if key in own else ("defaults", key) if key in defaults else (
                "methods", method)
            problems.append(Problem(where, message))
        own_problems = variant_problems(values)
        for block, axis, axis_values in axes:
            for index, value in enumerate(axis_values):
                problems += [Problem((block, axis, index), f"method {method!r}: {message}")
                             for found in variant_problems({**values, axis: value}) if found not in own_problems
                             for message in (found[1],)]
    return problems


def constraint_problems(config: Config) -> list[Problem]:
    """Every method against the core's constraints (rules over several parameters), at
    the values its runs take: each combination of the sweep and zip axes over its own
    values, or in a staged study its own values and each value of a stage that may vary
    it (a later stage's values are an earlier one's choice: each is checked where its
    stage lists it). A rule over the render settings alone is checked once, at spp; one
    over method parameters at the axis value or method that gives the failing value."""
    settings = config.render_settings()
    problems: list[Problem] = []
    for constraint in CONSTRAINTS:
        names = {node.id for node in ast.walk(ast.parse(constraint.rule, mode="eval")) if isinstance(node, ast.Name)}
        requirement = f"the core requires {constraint.rule} ({constraint.message})"
        if names <= set(settings):
            if not constraint.holds(settings):
                problems.append(Problem(("spp",), requirement))
            continue
        for method, own in config.methods.items():
            values = {**BUILTIN_DEFAULTS, **config.defaults.model_dump(exclude_none=True),
                      **own.model_dump(exclude_none=True), **settings}
            for given, origins in _variations(config, method):
                try:
                    holds = constraint.holds({**values, **given})
                except KeyError:  # a rule over a parameter no config sets (the arity of a method without one)
                    continue
                if not holds:
                    where = next((origins[name] for name in origins if name in names), ("methods", method))
                    shown = "".join(f", {name} {value}" for name, value in given.items() if name in names)
                    problem = Problem(where, f"method {method!r}{shown}: {requirement}")
                    if problem not in problems:
                        problems.append(problem)
    return problems


def _variations(config: Config, method: str) -> list[tuple[dict[str, Any], dict[str, tuple]]]:
    """(values over the method's own, the key that gives each of them) of each way the
    config runs a method."""
    if config.stages:
        fixed = config.methods[method].model_dump(exclude_none=True)
        variations: list[tuple[dict[str, Any], dict[str, tuple]]] = [({}, {})]
        for number, stage in enumerate(config.stages):
            own = stage.methods[method].model_dump(exclude_none=True) if method in stage.methods else {}
            origin = {name: ("stages", number, "methods", method, name) for name in own}
            for axis, values in stage.vary.model_dump(exclude_none=True).items():
                if axis not in fixed:
                    variations += [({**own, axis: value}, {**origin, axis: ("stages", number, "vary", axis, index)})
                                   for index, value in enumerate(values)]
        return variations
    sweep = config.sweep.model_dump(exclude_none=True)
    zipped = config.zip.model_dump(exclude_none=True)
    products = itertools.product(*(list(enumerate(values)) for values in sweep.values()))
    rows = list(enumerate(zip(*zipped.values()))) if zipped else [(0, ())]
    variations = []
    for product in products:
        for row_index, row in rows:  # as expand: sweep and zip values override the method's own
            given = {**{axis: value for axis, (_, value) in zip(sweep, product)}, **dict(zip(zipped, row))}
            origins = {**{axis: ("sweep", axis, index) for axis, (index, _) in zip(sweep, product)},
                       **{axis: ("zip", axis, row_index) for axis in zipped}}
            variations.append((given, origins))
    return variations


@dataclass(frozen=True)
class LoadedConfig:
    config: Config
    path: Path
    sha256: str


def semantic_problems(config: Config, data: dict[str, Any] | None = None) -> list[Problem]:
    """What the models cannot see: missing arities, the core's rules over several render
    settings, mismatched zip axes, duplicates (data: the values as the file wrote them)."""
    problems: list[Problem] = []
    *others, last = CORE_PARAMETERS["arity"].choices
    arities = f"{', '.join(map(str, others))} or {last}"
    if config.defaults.arity is None:
        for method, overrides in config.methods.items():
            if overrides.arity is None:
                problems.append(Problem(("methods", method), f"missing key 'arity' ({arities}; here or in defaults)"))
    problems += _impossible_methods(config)
    problems += constraint_problems(config)
    if config.device is not None and config.devices is not None:
        problems.append(Problem(("devices",), "device and devices exclude each other: pin one device or list them"))
    if isinstance(config.devices, list):
        problems += [Problem(("devices", index), f"{name!r} is listed twice")
                     for index, name in enumerate(config.devices) if name in config.devices[:index]]
    sweep = config.sweep.model_dump(exclude_none=True)
    zipped = config.zip.model_dump(exclude_none=True)
    for block, axes in (("sweep", sweep), ("zip", zipped)):
        for axis, values in axes.items():
            written = ((data or {}).get(block) or {}).get(axis) or values
            for index, value in enumerate(values):
                if value in values[:index]:
                    first = values.index(value)
                    # Reals are float32 in the core: 1.00000001 and 1.00000002 are one value.
                    same = (f" (as {written[first]!r} and {written[index]!r} are the same float32 value)"
                            if written[first] != written[index] else "")
                    problems.append(Problem((block, axis, index), f"{value!r} is listed twice{same}"))
    for axis in zipped:
        if axis in sweep:
            problems.append(Problem(("zip", axis), f"{axis} is also a sweep axis; vary it in one of them"))
    lengths = {axis: len(values) for axis, values in zipped.items()}
    if len(set(lengths.values())) > 1:
        first = next(iter(lengths))
        for axis, length in lengths.items():
            if length != lengths[first]:
                problems.append(Problem(("zip", axis), f"zip axes must have equal lengths: {axis} has {length} values, "
                                                f"{first} has {lengths[first]}"))
    seen: dict[str, int] = {}
    for index, scene in enumerate(config.scenes):
        if scene.label in seen:
            where = ("scenes", index, "name") if scene.name else ("scenes", index)
            problems.append(Problem(where, f"duplicate scene name {scene.label!r} (also scenes[{seen[scene.label]}]); "
                                    "give each scene its own name"))
        seen.setdefault(scene.label, index)
    for where, views in [(("views",), config.views)] + [
            (("scenes", index, "views"), scene.views) for index, scene in enumerate(config.scenes)]:
        if isinstance(views, list):
            names = [view.name or f"view{i}" for i, view in enumerate(views)]
            problems += [Problem(where + (i,), f"duplicate view name {name!r}")
                         for i, name in enumerate(names) if name in names[:i]]
    return problems

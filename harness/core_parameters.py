"""The core's parameter table, as `wbvh params --json` prints it: every build, trace and
render parameter once, with its flag, type, allowed values, default and limits.

core_parameters.json is the harness's checked copy (a test compares it with the built
core's). The config schema takes its parameters from it, and wbvh_flags turns values
into the core's flags: no parameter's name, range or flag is written twice.
"""

from __future__ import annotations

import ast
import json
import operator
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

TABLE_FILE = Path(__file__).with_name("core_parameters.json")
STAGES = ("build", "trace", "render")
TYPES = ("choice", "integer", "real", "extent", "flag")


@dataclass(frozen=True)
class Parameter:
    name: str
    flag: str
    stage: str
    type: str
    default: Any
    help: str
    commands: tuple[str, ...]
    json_key: str | None
    specialization_constants: tuple[int, ...]  # trace kernels' constant ids (layout.h)
    verify_axis: bool  # `wbvh verify` takes a list and checks every value
    gpu_only: bool  # meaningless for the Embree backend
    choices: tuple[Any, ...] | None = None
    minimum: float | None = None
    maximum: float | None = None
    exclusive_minimum: float | None = None
    max_area: int | None = None
    ray_query: bool = False  # a gpu_only one that the ray_query backend takes too

    def text(self, value: Any) -> str:
        """A value as the flag takes it; reals exactly (repr), not rounded."""
        if self.type == "real":
            return repr(float(value))
        return str(value)


@dataclass(frozen=True)
class Constraint:
    """A rule over several parameters, an expression of their names: spp * (bounces + 1) <= 1048576."""

    name: str
    rule: str
    message: str

    def holds(self, values: Mapping[str, Any]) -> bool:
        return bool(_evaluate(ast.parse(self.rule, mode="eval").body, values))


@dataclass(frozen=True)
class Variant:
    """A traversal variant or backend of the core's registry (src/params/variants.json): the
    parameter whose value selects it, the languages it has kernels in (none: a host backend,
    or one traced by another parameter's variant, traced_by), and the values it requires."""

    name: str
    parameter: str
    languages: tuple[str, ...]
    requires: Mapping[str, tuple[tuple[Any, ...], str]]  # parameter -> (allowed values, why)
    traced_by: str | None

    def problems(self, values: Mapping[str, Any]) -> list[tuple[str, str]]:
        """(parameter, message) for each value of `values` this variant cannot run with."""
        found = []
        for key, (allowed, why) in self.requires.items():
            if key in values and values[key] not in allowed:
                found.append((key, f"{self.parameter}: {self.name} requires {key} "
                                   f"{' or '.join(map(str, allowed))} ({why}), not {values[key]}"))
        language = values.get("language")
        if self.languages and language is not None and language not in self.languages:
            found.append(("language", f"{self.parameter}: {self.name} has no {language} kernels "
                                      f"({' and '.join(self.languages)} only)"))
        return found


def variant_problems(values: Mapping[str, Any]) -> list[tuple[str, str]]:
    """(parameter, message) for each value a method's backend, or the traversal variant it
    traces with, cannot run with: the core's own rules (check_variant), at config load."""
    backend = VARIANTS[("backend", values["backend"])]
    problems = backend.problems(values)
    if backend.traced_by is not None:
        problems += VARIANTS[(backend.traced_by, values[backend.traced_by])].problems(values)
    return problems


def _load() -> tuple[dict[str, Parameter], tuple[Constraint, ...]]:
    table = json.loads(TABLE_FILE.read_text())
    parameters = {}
    for entry in table["parameters"]:
        entry = dict(entry)
        entry["commands"] = tuple(entry["commands"])
        entry["specialization_constants"] = tuple(entry["specialization_constants"])
        if "choices" in entry:
            entry["choices"] = tuple(entry["choices"])
        parameter = Parameter(**entry)
        if parameter.stage not in STAGES or parameter.type not in TYPES:
            raise ValueError(f"{TABLE_FILE}: {parameter.name}: unknown stage {parameter.stage!r} or type "
                             f"{parameter.type!r}")
        parameters[parameter.name] = parameter
    return parameters, tuple(Constraint(**constraint) for constraint in table["constraints"])


def _load_variants() -> dict[tuple[str, str], Variant]:
    variants = {}
    for entry in json.loads(TABLE_FILE.read_text())["variants"]:
        requires = {key: (tuple(rule["values"]), rule["why"]) for key, rule in entry["requires"].items()}
        variants[(entry["parameter"], entry["name"])] = Variant(entry["name"], entry["parameter"],
                                                                tuple(entry["languages"]), requires,
                                                                entry["traced_by"])
    return variants


CORE_PARAMETERS, CONSTRAINTS = _load()
VARIANTS = _load_variants()  # (parameter, name) -> Variant


def wbvh_flags(values: Mapping[str, Any], command: str) -> list[str]:
    """The flags of `wbvh COMMAND` for the given parameter values, in table order: those
    the command takes; a flag-type parameter appears only when true."""
    unknown = set(values) - set(CORE_PARAMETERS)
    if unknown:
        raise KeyError(f"not parameters of the core: {', '.join(sorted(unknown))}")
    flags: list[str] = []
    for name, parameter in CORE_PARAMETERS.items():
        if name not in values or command not in parameter.commands:
            continue
        if parameter.type == "flag":
            flags += [parameter.flag] if values[name] else []
        else:
            flags += [parameter.flag, parameter.text(values[name])]
    return flags


def parse_extent(text: str) -> tuple[int, int] | None:
    """'32x2' -> (32, 2); None for text of another form."""
    match = re.fullmatch(r"(\d+)x(\d+)", text)
    return None if match is None else (int(match[1]), int(match[2]))


_OPERATORS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul, ast.LtE: operator.le,
              ast.Lt: operator.lt, ast.GtE: operator.ge, ast.Gt: operator.gt, ast.Eq: operator.eq}


def _evaluate(node: ast.AST, values: Mapping[str, Any]) -> Any:
    """Arithmetic and one comparison over parameter names: all a constraint's rule may use."""
    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)):
        return node.value
    if isinstance(node, ast.Name):
        return values[node.id]
    if isinstance(node, ast.BinOp) and type(node.op) in _OPERATORS:
        return _OPERATORS[type(node.op)](_evaluate(node.left, values), _evaluate(node.right, values))
    if isinstance(node, ast.Compare) and len(node.ops) == 1 and type(node.ops[0]) in _OPERATORS:
        return _OPERATORS[type(node.ops[0])](_evaluate(node.left, values), _evaluate(node.comparators[0], values))
    raise ValueError(f"a constraint rule may not contain {ast.dump(node)}")

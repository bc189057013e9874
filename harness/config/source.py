"""Where in the YAML file a problem is: each key's and list item's line, pydantic's errors
at their paths in the data, and every problem as `FILE:LINE: key.path: message`."""

from __future__ import annotations

import difflib
import re
import types
import typing
from dataclasses import dataclass
from typing import Annotated, Any, Union

import yaml
from pydantic import BaseModel, Tag, ValidationError

KeyPath = tuple[Any, ...]


class ConfigError(Exception):
    """A config that cannot be used; str() lists every problem, one `FILE:LINE: key: message` a line."""

    def __init__(self, problems: list[str]):
        super().__init__("\n".join(problems))
        self.problems = problems


@dataclass(frozen=True)
class Problem:
    path: KeyPath
    message: str
    line: int | None = None  # None: the line of path


@dataclass
class Source:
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


def read_source(root: yaml.Node) -> tuple[Source, list[Problem]]:
    """The file's layout; and its duplicate keys, which YAML loaders otherwise resolve
    silently by keeping the last."""
    constructor = yaml.constructor.SafeConstructor()
    source = Source({(): root.start_mark.line + 1}, {})
    problems: list[Problem] = []

    def walk(node: yaml.Node, path: KeyPath) -> None:
        if isinstance(node, yaml.ScalarNode):
            source.texts[path] = node.value
        elif isinstance(node, yaml.MappingNode):
            for key_node, value_node in node.value:
                key = constructor.construct_object(key_node, deep=True) if isinstance(key_node, yaml.ScalarNode) else None
                child = path + (key,)
                if child in source.lines:
                    problems.append(Problem(child, f"duplicate key (first at line {source.lines[child]})",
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


def located(file: Any, problems: list[Problem], source: Source) -> list[str]:
    """The problems as `FILE:LINE: key.path: message` lines, in file order."""
    lines = sorted(((problem.line or source.line(problem.path)), _format_path(problem.path), problem.message)
                   for problem in problems)
    return [f"{file}:{line}: {where}: {message}" for line, where, message in lines]


def _format_path(path: KeyPath) -> str:
    text = ""
    for part in path:
        text += f"[{part}]" if isinstance(part, int) else (f".{part}" if text else str(part))
    return text or "(top level)"


def pydantic_problems(error: ValidationError, data: Any, source: Source, root: type[BaseModel]) -> list[Problem]:
    """Pydantic's errors (validating data as root) at their paths in the YAML data (union
    tags and type names in pydantic's locations dropped); several errors on one value
    become one line."""
    merged: dict[KeyPath, list[str]] = {}
    quote_value: dict[KeyPath, bool] = {}
    for item in error.errors(include_url=False):
        path = _data_path(item["loc"], data)
        message = _message(item, root)
        if message not in merged.setdefault(path, []):
            merged[path].append(message)
        # Pydantic's own messages do not say what was given; the harness's do.
        quote_value.setdefault(path, item["type"] not in ("value_error", "extra_forbidden", "missing"))
    problems = []
    for path, messages in merged.items():
        written = source.texts.get(path)
        got = f" (got {written})" if written is not None and quote_value[path] else ""
        problems.append(Problem(path, " or ".join(messages) + got + _yaml_1_1_hint(written)))
    return problems


# A number in exponent form that YAML 1.1 (PyYAML) reads as text: 1e-9, 2E5, 1.5e3.
_TEXT_FLOAT = re.compile(r"([-+]?)(\d+)(\.\d*)?[eE]([-+]?)(\d+)")


def _yaml_1_1_hint(written: str | None) -> str:
    match = _TEXT_FLOAT.fullmatch(written or "")
    if match is None:
        return ""
    sign, whole, fraction, exponent_sign, exponent = match.groups()
    number = f"{sign}{whole}{fraction or '.0'}e{exponent_sign or '+'}{exponent}"
    return f"; YAML 1.1 reads {written} as text: write {number}" if number != written else ""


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


def _message(item: dict[str, Any], root: type[BaseModel]) -> str:
    kind, location = item["type"], item["loc"]
    if kind == "extra_forbidden":
        return f"unknown key{did_you_mean(location[-1], _allowed_keys(location, root))}"
    if kind == "missing":
        return "missing required key"
    message = item["msg"].removeprefix("Value error, ")
    return message[0].lower() + message[1:]


def did_you_mean(word: Any, choices) -> str:
    close = difflib.get_close_matches(str(word), [str(c) for c in choices], n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _allowed_keys(location: tuple[Any, ...], root: type[BaseModel]) -> list[str]:
    """The keys allowed where an unknown key was found: the fields of the model that owns
    it, found by following the location through the root model's annotations."""
    annotation: Any = root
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

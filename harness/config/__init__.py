"""The sweep configuration: schema (the models), runs (the expansion into runs), source
(where in the YAML file a problem is). load_config reads a file through all three."""

from __future__ import annotations

from pathlib import Path

import yaml
from pydantic import ValidationError

from harness.config.runs import expand
from harness.config.schema import Config, LoadedConfig, semantic_problems
from harness.config.source import ConfigError, located, pydantic_problems, read_source
from harness.config.stages import stage_problems
from harness.hashing import sha256_file

__all__ = ["ConfigError", "LoadedConfig", "expand", "load_config"]


def load_config(path: Path) -> LoadedConfig:
    """Reads and validates a config file; raises ConfigError naming file, line and key."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError([f"{path}:1: (top level): no such config file"]) from None
    except IsADirectoryError:
        raise ConfigError([f"{path}:1: (top level): a folder, not a config file"]) from None
    except UnicodeDecodeError as error:
        line = text_line(path.read_bytes(), error.start)
        raise ConfigError([f"{path}:{line}: (top level): not UTF-8 text (byte {error.object[error.start]:#04x} "
                           f"at offset {error.start})"]) from None
    except OSError as error:
        raise ConfigError([f"{path}:1: (top level): cannot read the file ({error.strerror})"]) from None
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
        if not isinstance(node, yaml.MappingNode):
            raise ConfigError([f"{path}:1: (top level): the config must be a mapping of keys (name:, scenes:, "
                               "methods:, ...)"])
        source, problems = read_source(node)
        data = yaml.safe_load(text)
    except yaml.MarkedYAMLError as error:
        # A constructor error: a tag (!!python/object) or key ([a, b]) no config holds.
        kind = "YAML not allowed in a config" if isinstance(error, yaml.constructor.ConstructorError) \
            else "YAML syntax error"
        mark = error.problem_mark or error.context_mark
        raise ConfigError([f"{path}:{mark.line + 1 if mark else 1}: (top level): {kind}: "
                           f"{error.problem or error.context}"]) from None
    except (yaml.YAMLError, ValueError, TypeError, OverflowError, RecursionError) as error:
        # A value YAML's own constructors reject (a timestamp 2024-13-01, say).
        raise ConfigError([f"{path}:1: (top level): YAML error: {error}"]) from None
    try:
        config = Config.model_validate(data, context={"base": str(path.parent)})
    except ValidationError as error:
        problems += pydantic_problems(error, data, source, Config)
        config = None
    if config is not None:
        problems += semantic_problems(config, data) + stage_problems(config)
    if problems:
        raise ConfigError(located(path, problems, source))
    return LoadedConfig(config, path, sha256_file(path))


def text_line(data: bytes, offset: int) -> int:
    """The 1-based line of a byte offset."""
    return data.count(b"\n", 0, offset) + 1

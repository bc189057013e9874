"""The sweep configuration: schema (the models), runs (the expansion into runs), source
(where in the YAML file a problem is). load_config reads a file through all three."""

from __future__ import annotations

from pathlib import Path

import yaml
from pydantic import ValidationError

from harness.config.runs import expand
from harness.config.schema import Config, LoadedConfig, semantic_problems
from harness.config.source import ConfigError, located, pydantic_problems, read_source
from harness.hashing import sha256_file

__all__ = ["ConfigError", "LoadedConfig", "expand", "load_config"]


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
    source, problems = read_source(node)
    data = yaml.safe_load(text)
    try:
        config = Config.model_validate(data, context={"base": str(path.parent)})
    except ValidationError as error:
        problems += pydantic_problems(error, data, source, Config)
        config = None
    if config is not None:
        from harness.study import stage_problems  # the study reads results: it imports this package

        problems += semantic_problems(config) + stage_problems(config)
    if problems:
        raise ConfigError(located(path, problems, source))
    return LoadedConfig(config, path, sha256_file(path))

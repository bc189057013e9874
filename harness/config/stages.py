"""What a staged study's config needs beyond the schema (harness.study plans and runs the
stages): checked when the config loads, so it lives with the config, below the study."""

from __future__ import annotations

from harness.config.schema import Config, Stage
from harness.config.source import Problem


def stage_problems(config: Config) -> list[Problem]:
    """What a staged study needs beyond the schema: one axis per stage, unique names,
    `using` naming earlier stages, stage methods naming the config's methods."""
    problems: list[Problem] = []
    if config.stages and (config.sweep.model_dump(exclude_none=True) or config.zip.model_dump(exclude_none=True)):
        problems.append(Problem(("stages",), "a config has stages: or sweep:/zip:, not both"))
    seen: list[str] = []
    for index, stage in enumerate(config.stages):
        where = ("stages", index)
        axes = stage.vary.model_dump(exclude_none=True)
        if len(axes) != 1:
            problems.append(Problem(where + ("vary",), f"a stage varies exactly one parameter, not {len(axes)}"))
        if stage.name in seen:
            problems.append(Problem(where + ("name",), f"duplicate stage name {stage.name!r}"))
        for position, used in enumerate(stage.using):
            if used not in seen:
                problems.append(Problem(where + ("using", position), f"{used!r} is not an earlier stage "
                                        f"(earlier: {', '.join(seen) or 'none'})"))
            elif axes and stage_parameter(config.stages[seen.index(used)]) in axes:
                problems.append(Problem(where + ("using", position), f"stage {used!r} chose the parameter this "
                                        "stage varies"))
        for method in stage.methods:
            if method not in config.methods:
                problems.append(Problem(where + ("methods", method), f"no method {method!r} in methods:"))
        for axis, values in axes.items():
            problems += [Problem(where + ("vary", axis, i), f"{value!r} is listed twice")
                         for i, value in enumerate(values) if value in values[:i]]
        seen.append(stage.name)
    return problems


def stage_parameter(stage: Stage) -> str:
    return next(iter(stage.vary.model_dump(exclude_none=True)))

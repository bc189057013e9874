"""Procedural scene kinds, discovered by name: every module in this package that defines
KIND (its name in configs), VERSION (bumped whenever its output changes, so cached scenes
are regenerated), DESCRIPTION and generate(triangles, seed) -> (vertices float32 (N, 3),
faces int32 (M, 3)) is a kind. Adding a kind is adding one file here."""

import functools
import importlib
import pkgutil
from types import ModuleType


@functools.cache
def kinds() -> dict[str, ModuleType]:
    found = {}
    for info in pkgutil.iter_modules(__path__):
        module = importlib.import_module(f"{__name__}.{info.name}")
        if hasattr(module, "KIND"):
            found[module.KIND] = module
    return dict(sorted(found.items()))

"""Shared pytest fixtures. The core binary comes from $WBVH (make sets it)."""
import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="session")
def wbvh() -> Path:
    path = Path(os.environ.get("WBVH", "build/wbvh"))
    if not path.is_absolute():
        path = REPO / path
    if not path.exists():
        pytest.fail(f"the core binary {path} is missing: run `make build` (or set WBVH)")
    return path

"""The core's exit codes are declared once (vulkan_core/src/common/error.h); the harness's
names for them (harness/runner.py), the README and docs/json.md must say the same."""

from __future__ import annotations

import re
from pathlib import Path

from harness import runner

REPO = Path(__file__).resolve().parents[1]


def core_exit_codes() -> dict[int, str]:
    """error.h's ExitCode enumerators, kCheckFailed = 4 -> {4: "check failed"}."""
    text = (REPO / "vulkan_core" / "src" / "common" / "error.h").read_text()
    body = re.search(r"enum class ExitCode : int \{(.*?)\};", text, re.DOTALL)
    assert body, "error.h declares no ExitCode"
    codes = {int(value): re.sub(r"(?<!^)(?=[A-Z])", " ", name).lower()
             for name, value in re.findall(r"\bk(\w+) = (\d+),", body[1])}
    assert len(codes) >= 8
    return codes


def test_the_harness_names_the_cores_exit_codes():
    assert runner.EXIT_CODE_NAMES == core_exit_codes()
    assert runner.EXIT_CODE_NAMES[runner.EXIT_UNSUPPORTED] == "unsupported"


def test_the_docs_list_the_cores_exit_codes():
    for doc in (REPO / "README.md", REPO / "docs" / "json.md"):
        text = " ".join(doc.read_text().split())
        listed = text[text.index("0 ok"):]
        for code, name in core_exit_codes().items():
            assert re.search(rf"\b{code} {name}\b", listed), f"{doc.name} does not list exit code {code} {name}"

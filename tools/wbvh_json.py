"""One `wbvh ... --json` call for the benchmark scripts: the parsed document, or the
script exits with the command and the core's error (a benchmark has nothing to skip)."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path


def wbvh_json(wbvh: Path, subcommand: str, args: list[str], timeout: float) -> dict:
    cmd = [str(wbvh), "--timeout-s", str(timeout), subcommand, *args, "--json"]
    out = subprocess.run(cmd, capture_output=True, text=True)
    if out.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed ({out.returncode}):\n{out.stderr}")
    return json.loads(out.stdout)

"""One run = one `wbvh run` subprocess, with its own wall-clock limit; executors decide
where and how many at a time.

A run that hangs is killed with its whole process group (the core waits on fences with
its own --timeout-s, but a driver can hang outside a fence wait too). Exit codes of the
core (vulkan_core/src/common/error.h) map to statuses: 0 done, 3 unsupported, any other
failed; no exit before the limit is a timeout.
"""

from __future__ import annotations

import ctypes
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from datetime import datetime, timezone
from enum import StrEnum
from pathlib import Path
from typing import Any, Iterable, Iterator, Protocol

from harness import machine_state
from harness.config.runs import Run
from harness.core_parameters import wbvh_flags
from harness.results_query import CPU_BACKEND
from harness.scenes.scene_cache import PreparedScene

EXIT_CODE_NAMES = {0: "ok", 1: "error", 2: "usage", 3: "unsupported", 4: "check failed", 10: "fence timeout",
                   11: "device lost", 12: "out of memory"}
EXIT_UNSUPPORTED = 3


class ExecutorUnavailable(Exception):
    """The executor cannot run anything (no scheduler, or no worker fit to run)."""


STDERR_TAIL_CHARS = 2000
_PR_SET_PDEATHSIG = 1  # linux/prctl.h


class Status(StrEnum):
    DONE = "done"
    FAILED = "failed"
    TIMEOUT = "timeout"
    UNSUPPORTED = "unsupported"


@dataclass(frozen=True)
class Task:
    run: Run
    scene: PreparedScene
    image_dir: Path | None = None  # where the core writes VIEW.pfm (Figure 4 of the report)


@dataclass(frozen=True)
class Outcome:
    run: Run
    status: Status
    exit_code: int | None
    reason: str  # one line for people; empty when done
    stderr_tail: str
    document: dict[str, Any] | None  # the parsed JSON of a done run
    wall_s: float
    finished_at: str  # ISO 8601, UTC, in milliseconds (the store's recorded_ns orders runs)
    # ISO 8601, UTC, in milliseconds (the order of runs within a second, across stages);
    # None: not known (a Dask run that no worker finished).
    started_at: str | None = None

    def failed_instead(self, reason: str) -> "Outcome":
        """This outcome as a failure (its output could not be used)."""
        return Outcome(self.run, Status.FAILED, self.exit_code, reason, self.stderr_tail, None, self.wall_s,
                       self.finished_at, self.started_at)


def find_wbvh(explicit: Path | None) -> Path:
    """--wbvh, else $WBVH, else build/wbvh, else wbvh on PATH. A path given (flag or
    variable) must be an executable: a mistyped one is an error, not a fallback."""
    for given, origin in ((explicit, "--wbvh"), (os.environ.get("WBVH") or None, "$WBVH")):
        if given is not None:
            if not _executable(Path(given)):
                raise FileNotFoundError(f"{origin} {given}: no executable file there")
            return Path(given).resolve()
    for candidate in ("build/wbvh", shutil.which("wbvh")):
        if candidate and _executable(Path(candidate)):
            return Path(candidate).resolve()
    raise FileNotFoundError("no wbvh binary: build the core (make build), or pass --wbvh PATH or set WBVH")


def _executable(path: Path) -> bool:
    return path.is_file() and os.access(path, os.X_OK)


def device_flags(run: Run) -> list[str]:
    """The core's global flags that choose the run's device (`wbvh run` and `wbvh serve` alike)."""
    return ([*(["--device", str(run.device)] if run.device is not None else []),
             *(["--device-type", run.device_type] if run.device_type is not None else [])])


def core_command(wbvh: Path, task: Task, command: str, values: dict[str, Any], json_output: bool) -> list[str]:
    """`wbvh COMMAND` on the task's scene and views with the given parameter values (the
    flags the command takes), on the run's device and within its time limit."""
    run = task.run
    line = [str(wbvh), *device_flags(run)]
    line += ["--timeout-s", repr(float(run.timeout_s)), *(["--json"] if json_output else []), command,
             "--scene", str(task.scene.ply), "--views", str(task.scene.views), *wbvh_flags(values, command)]
    return line


def wbvh_command(wbvh: Path, task: Task) -> list[str]:
    """The run itself: every repetition timed, counters counted, images kept where asked."""
    command = core_command(wbvh, task, "run", task.run.core_parameters(), json_output=True)
    if task.image_dir is not None:
        command += ["--image-dir", str(task.image_dir)]
    return command


def verify_agreement(wbvh: Path, task: Task) -> dict[str, Any]:
    """`wbvh verify` of the run's variant on its scene and views (every ray against Embree,
    one sample per pixel): {"passed", "detail"}; a verify that cannot finish counts as not
    passed."""
    run = task.run
    command = core_command(wbvh, task, "verify", {**run.core_parameters(), "spp": 1}, json_output=False)
    try:
        code, stdout, stderr = _run_in_own_group(command, run.timeout_s)
    except subprocess.TimeoutExpired:
        return {"passed": False, "detail": f"no result within {run.timeout_s:g} s: killed"}
    lines = [line for line in (stdout + stderr).strip().splitlines() if line.strip()]
    return {"passed": code == 0, "detail": lines[-1] if lines else f"exit {code}"}


def execute(wbvh: Path, task: Task) -> Outcome:
    """Runs one task to its end, its time limit, or an interrupt (which kills it and
    re-raises). A run whose Embree check (verify: true) does not pass is a failed run. The
    machine's state before and after the run is its document's `machine` block."""
    started = time.monotonic(), datetime.now(timezone.utc).isoformat(timespec="milliseconds")
    before = machine_state.record()
    try:
        code, stdout, stderr = _run_in_own_group(wbvh_command(wbvh, task), task.run.timeout_s)
    except subprocess.TimeoutExpired as timeout:
        return _outcome(task, Status.TIMEOUT, None, f"no result within {task.run.timeout_s:g} s: killed",
                        timeout.stderr, None, started)
    after = machine_state.record()
    if code == 0:
        try:
            document = json.loads(stdout)
        except json.JSONDecodeError as error:
            return _outcome(task, Status.FAILED, code, f"exit 0 but stdout is not JSON ({error})", stderr, None,
                            started)
        document[machine_state.MACHINE] = {"before": before, "after": after}
        if task.run.verify and task.run.parameters.backend != CPU_BACKEND:  # Embree is what verify compares with
            document["verify"] = verify_agreement(wbvh, task)
            if not document["verify"]["passed"]:
                return _outcome(task, Status.FAILED, code, f"verify: {document['verify']['detail']}", stderr, None,
                                started)
        return _outcome(task, Status.DONE, code, "", stderr, document, started)
    status = Status.UNSUPPORTED if code == EXIT_UNSUPPORTED else Status.FAILED
    name = EXIT_CODE_NAMES.get(code, "signal" if code < 0 else "unknown")
    # The last line that says what went wrong (CLI11 ends a usage error with a hint to --help).
    last_line = next((line for line in reversed(stderr.strip().splitlines())
                      if line.strip() and not line.startswith("Run with --help")), "")
    reason = f"exit {code} ({name})" + (f": {last_line}" if last_line else "")
    return _outcome(task, status, code, reason, stderr, None, started)


def _run_in_own_group(command: list[str], timeout_s: float) -> tuple[int, str, str]:
    """(exit code, stdout, stderr) of a command in its own process group, the group killed
    at the time limit (TimeoutExpired, its stderr so far attached) or on an interrupt
    (re-raised): nothing it started outlives it."""
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               start_new_session=True, preexec_fn=_die_with_parent)
    try:
        stdout, stderr = process.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired as timeout:
        _kill_group(process)
        _, timeout.stderr = process.communicate()
        raise
    except BaseException:
        _kill_group(process)
        process.communicate()
        raise
    return process.returncode, stdout, stderr


def _die_with_parent() -> None:
    """Runs in the child before exec: the kernel kills it when the harness dies, even by
    kill -9, so that no orphaned run disturbs the timings of the next sweep."""
    if sys.platform == "linux":
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)


def _kill_group(process: subprocess.Popen) -> None:
    try:
        os.killpg(process.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass


def _outcome(task: Task, status: Status, code: int | None, reason: str, stderr: str, document: Any,
             started: tuple[float, str]) -> Outcome:
    """started: the run's start, monotonic and as started_at."""
    return Outcome(task.run, status, code, reason, (stderr or "")[-STDERR_TAIL_CHARS:], document,
                   round(time.monotonic() - started[0], 3), datetime.now(timezone.utc).isoformat(timespec="milliseconds"),
                   started[1])


class Executor(Protocol):
    """Runs tasks and yields their outcomes as they finish (in any order). Stopping the
    iteration early (fail-fast, Ctrl-C) must stop the runs it started."""

    def run(self, tasks: Iterable[Task]) -> Iterator[Outcome]: ...


@dataclass(frozen=True)
class LocalExecutor:
    """One run at a time on this machine: runs on one GPU must not overlap, or they would
    disturb each other's timings."""

    wbvh: Path

    def run(self, tasks: Iterable[Task]) -> Iterator[Outcome]:
        for task in tasks:
            yield execute(self.wbvh, task)

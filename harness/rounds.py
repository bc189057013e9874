"""Interleaved rounds (docs/measurement.md, "Interleaved rounds"): the runs of one scene in
one stage, prepared side by side in each of `round_processes` `wbvh serve` processes, take
their timed samples in rounds, round r in process r mod round_processes (so that the offset
a run carries in one process, "Per-process offsets", is averaged over several and its
interval covers it), each round in an order shuffled with a fixed seed, so that a burst of interference
falls on all of them alike and the ratios between them can be taken round by round
(stats.paired_ratio). After the config's `repetitions` rounds, rounds go on until every
ratio the round set feeds has a 95% interval within `precision`, or the round set has spent
`round_budget_s` on rounds beyond the minimum.

A round set ends as one outcome per run, each with the document `wbvh run --json` prints
(its samples those of the rounds) and the harness's `rounds` block: the round set's id and
members, each sample's round, the order of every round, the ratio reference, the reached
half-width and whether it converged, and per ray kind the half-width of the run's own
drift-free median (own_half_widths, what its instability is judged by). A run that fails
leaves the round set (its outcome says why); where a serve process died with it, the
round set's processes start anew and the others are prepared again and measured from
their first round. A run's document is its processes' documents merged
(harness.merged_document). A round set is stored when it finished: a sweep interrupted
inside one runs it again.
"""

from __future__ import annotations

import hashlib
import json
import select
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Hashable, Iterable, Iterator, Sequence

import numpy as np

from harness import machine_state
from harness.core_output import RAY_KINDS
from harness.core_parameters import wbvh_flags
from harness.merged_document import ProcessesDisagree, merged_document
from harness.results_query import CORE_BACKEND, CPU_BACKEND, PAPER_REFERENCE_METHOD, ROUNDS
from harness.runner import (EXIT_CODE_NAMES, EXIT_UNSUPPORTED, STDERR_TAIL_CHARS, Outcome, Status, Task,
                            _die_with_parent, _kill_group, device_flags, verify_agreement)
from harness.stats import median_interval, paired_ratio



@dataclass(frozen=True)
class RoundPolicy:
    """When a round set stops: at least min_rounds rounds (None: the runs' repetitions, and
    at least one per process), then until every ratio's 95% interval has a half-width of
    at most precision, or budget_s seconds of rounds beyond the minimum are spent; the
    runs are prepared in `processes` serve processes, round r sampled in process r mod
    processes."""

    precision: float
    budget_s: float
    seed: int
    min_rounds: int | None = None
    processes: int = 1

    @classmethod
    def of(cls, config: Any) -> "RoundPolicy":
        return cls(config.precision, config.round_budget_s, config.round_seed, processes=config.round_processes)


def round_order(count: int, round_index: int, seed: int) -> list[int]:
    """The order in which round round_index samples count runs: a permutation that only
    the seed and the round's index decide."""
    rng = np.random.Generator(np.random.PCG64([seed, round_index]))
    return [int(i) for i in rng.permutation(count)]


def is_reference(task: Task) -> bool:
    return task.run.method == PAPER_REFERENCE_METHOD and task.run.parameters.backend == CORE_BACKEND


def compared_pairs(tasks: Sequence[Task]) -> list[tuple[int, int]]:
    """(numerator, denominator) indices of the ratios a round set feeds: every run over
    the reference method's first run (Figure 5, Table 5), and every run of a method over
    that method's first run (the stage's choice among its values)."""
    reference = next((i for i, task in enumerate(tasks) if is_reference(task)), 0)
    pairs = [(i, reference) for i in range(len(tasks)) if i != reference]
    first_of: dict[str, int] = {}
    for i, task in enumerate(tasks):
        first = first_of.setdefault(task.run.method, i)
        if first != i and (i, first) not in pairs:
            pairs.append((i, first))
    return pairs


def reached_half_widths(mrps: dict[int, dict[str, list[float]]], pairs: Sequence[tuple[int, int]],
                        processes: Sequence[int] | None = None) -> dict[int, float]:
    """Per run, the widest relative half-width of the 95% intervals of the ratios it is
    the numerator of (0 where it is none's), over both ray kinds; nan while a ratio has
    no interval. processes: the serve process of each round (the runs' samples are of
    the same rounds), resampled as clusters (stats.paired_ratio)."""
    widths = {index: 0.0 for index in mrps}
    for numerator, denominator in pairs:
        for kind in RAY_KINDS:
            top, bottom = mrps[numerator][kind], mrps[denominator][kind]
            if not any(np.isfinite(top)) or not any(np.isfinite(bottom)):
                continue  # a ray kind the runs do not trace (no bounces)
            width = paired_ratio(top, bottom, processes).half_width
            widths[numerator] = max(widths[numerator], width) if np.isfinite(width) else float("nan")
            widths[numerator] = float(widths[numerator])
    return widths


def drift_free_samples(samples: Sequence[Sequence[float]], rounds: Sequence[Sequence[int]]) -> list[np.ndarray]:
    """Each run's samples over the level of their round: the median, over the round set's
    other runs sampled in that round, of their sample over their own median (the drift all
    of them share, left out of a run's own scatter). Leave-one-out, so that a run does not
    level itself; a round no other run finished, or a run alone, keeps its sample as is."""
    medians = [np.nanmedian(values) if np.isfinite(values).any() else np.nan
               for values in (np.asarray(v, dtype=np.float64) for v in samples)]
    relative = [{r: x / medians[i] for r, x in zip(rounds[i], samples[i]) if np.isfinite(x) and medians[i] > 0}
                for i in range(len(samples))]
    leveled = []
    for i, values in enumerate(samples):
        out = []
        for r, x in zip(rounds[i], values):
            others = [relative[j][r] for j in range(len(samples)) if j != i and r in relative[j]]
            out.append(x / float(np.median(others)) if others else x)
        leveled.append(np.asarray(out, dtype=np.float64))
    return leveled


def own_half_widths(members: Sequence["_Member"]) -> list[dict[str, float | None]]:
    """Per run and ray kind, the relative half-width of the 95% interval of the median of
    its drift-free samples (drift_free_samples; the serve processes resampled as clusters,
    stats.median_interval): how well the round set knows the run's own speed, the figure
    its instability is judged by (docs/measurement.md); None for a ray kind it did not time."""
    widths: list[dict[str, float | None]] = [{} for _ in members]
    rounds = [m.rounds for m in members]
    for kind in RAY_KINDS:
        for i, values in enumerate(drift_free_samples([m.mrps[kind] for m in members], rounds)):
            finite = np.isfinite(values)
            if not finite.any():
                widths[i][kind] = None
                continue
            processes = np.asarray(members[i].processes)[finite]
            median = float(np.median(values[finite]))
            low, high = median_interval(values[finite], processes)
            widths[i][kind] = float((high - low) / 2 / median) if median > 0 else None
    return widths


def should_stop(rounds_done: int, min_rounds: int, widths: dict[int, float], precision: float,
                beyond_minimum_s: float, budget_s: float) -> bool:
    """The stopping rule: never before min_rounds; then when every reached half-width is
    within precision, or the budget for rounds beyond the minimum is spent."""
    if rounds_done < min_rounds:
        return False
    converged = all(np.isfinite(w) and w <= precision for w in widths.values())
    return converged or beyond_minimum_s >= budget_s


class ServeFailed(Exception):
    """A request failed: exit_code is the core's (None: no reply within the time limit),
    died whether the serve process is gone with it."""

    def __init__(self, reason: str, exit_code: int | None, died: bool, stderr: str = ""):
        super().__init__(reason)
        self.reason, self.exit_code, self.died, self.stderr = reason, exit_code, died, stderr


class ServeProcess:
    """One `wbvh serve` child in its own process group (killed with the harness), asked
    one request at a time, each answered within a time limit."""

    def __init__(self, wbvh: Path, flags: Sequence[str], timeout_s: float):
        """flags: the core's global flags that choose the device (runner.device_flags)."""
        command = [str(wbvh), *flags, "--timeout-s", repr(float(timeout_s)), "serve"]
        # stderr to a file: a pipe nobody reads while samples run could fill and stall the core.
        self._stderr = tempfile.TemporaryFile(mode="w+")
        self.process = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                        stderr=self._stderr, text=True, bufsize=1, start_new_session=True,
                                        preexec_fn=_die_with_parent)

    def request(self, message: dict[str, Any], timeout_s: float) -> dict[str, Any]:
        """The reply's fields past ok; raises ServeFailed for a failed request."""
        try:
            self.process.stdin.write(json.dumps(message) + "\n")
            self.process.stdin.flush()
        except (BrokenPipeError, OSError):
            raise self._died() from None
        ready, _, _ = select.select([self.process.stdout], [], [], timeout_s)
        if not ready:
            self.close()
            raise ServeFailed(f"no result within {timeout_s:g} s: killed", None, True, self.stderr_tail())
        line = self.process.stdout.readline()
        if not line:
            raise self._died()
        try:
            reply = json.loads(line)
        except json.JSONDecodeError as error:
            self.close()
            raise ServeFailed(f"exit 0 but stdout is not JSON ({error})", 0, True, self.stderr_tail()) from None
        if not reply.get("ok"):
            code = reply.get("exit_code")
            died = self.process.poll() is not None or code in (10, 11)
            if died:
                self.close()
            raise ServeFailed(f"exit {code} ({EXIT_CODE_NAMES.get(code, 'unknown')}): {reply.get('error')}", code,
                              died, self.stderr_tail())
        return reply

    def _died(self) -> ServeFailed:
        self.close()
        code = self.process.returncode
        tail = self.stderr_tail()
        last = next((line for line in reversed(tail.strip().splitlines()) if line.strip()), "")
        return ServeFailed(f"wbvh serve ended (exit {code})" + (f": {last}" if last else ""), code, True, tail)

    def stderr_tail(self) -> str:
        self._stderr.seek(0)
        return self._stderr.read()[-STDERR_TAIL_CHARS:]

    @property
    def alive(self) -> bool:
        return self.process.poll() is None

    def close(self) -> None:
        if self.alive:
            _kill_group(self.process)
        self.process.wait()


def prepare_arguments(task: Task) -> list[str]:
    """The flags of `wbvh run` for the task (runner.wbvh_command's, without the global ones)."""
    arguments = ["--scene", str(task.scene.ply), "--views", str(task.scene.views),
                 *wbvh_flags(task.run.core_parameters(), "run")]
    if task.image_dir is not None:
        arguments += ["--image-dir", str(task.image_dir)]
    return arguments


def round_set_id(tasks: Sequence[Task]) -> str:
    return hashlib.sha256("|".join(task.run.run_key for task in tasks).encode()).hexdigest()[:16]


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="milliseconds")


@dataclass
class _Member:
    index: int  # in the round set's tasks
    task: Task
    run_id: str  # its run's id in the serve processes
    mrps: dict[str, list[float]] = field(default_factory=lambda: {kind: [] for kind in RAY_KINDS})
    rounds: list[int] = field(default_factory=list)
    positions: list[int] = field(default_factory=list)
    processes: list[int] = field(default_factory=list)  # the serve process of each sample


class ServePool:
    """The serve processes of a sweep: per device selector and time limit, as many as a
    round set asks for (numbered from 0), each started on first use and started again
    after it died; their caches (scenes, BVHs, pipelines) serve every round set of the
    sweep."""

    def __init__(self, wbvh: Path):
        self.wbvh = wbvh
        self.processes: dict[tuple[str, str, float, int], ServeProcess] = {}

    @staticmethod
    def _key(task: Task, process: int) -> tuple[str, str, float, int]:
        return str(task.run.device), str(task.run.device_type), float(task.run.timeout_s), process

    def get(self, task: Task, process: int = 0) -> ServeProcess:
        key = self._key(task, process)
        serve = self.processes.get(key)
        if serve is None or not serve.alive:
            serve = self.processes[key] = ServeProcess(self.wbvh, device_flags(task.run), task.run.timeout_s)
        return serve

    def end(self, task: Task, count: int) -> None:
        """Ends the task's device's processes 0..count-1 (after one of them died: the
        round set's runs in the others are measured again from scratch)."""
        for process in range(count):
            serve = self.processes.pop(self._key(task, process), None)
            if serve is not None:
                serve.close()

    def close(self) -> None:
        for process in self.processes.values():
            try:
                process.request({"request": "quit"}, 1) if process.alive else None
            except ServeFailed:
                pass
            process.close()
        self.processes.clear()


def run_round_set(pool: ServePool, tasks: Sequence[Task], policy: RoundPolicy) -> Iterator[Outcome]:
    """Outcomes of the tasks (runs of one scene on one device) measured in rounds: the
    failed ones as they fail, the done ones when the round set finished. Each run is
    prepared in every one of the policy's processes (the first judges its renders per
    sample, the others take them); round r samples every run in process r mod processes,
    and a run's document is its processes' documents merged (harness.merged_document)."""
    tasks = list(tasks)
    if not tasks:
        return
    count = policy.processes
    started = time.monotonic(), _now()
    before = machine_state.record()
    set_id = round_set_id(tasks)  # in the runs' ids: a round set measured again after a death prepares anew
    members: list[_Member] = []

    def drop(member: _Member, processes: Iterable[int]) -> None:
        for process in processes:
            try:
                pool.get(member.task, process).request({"request": "drop", "run": member.run_id},
                                                       member.task.run.timeout_s)
            except ServeFailed:
                pass  # a process that cannot drop it has ended (with its runs)

    def again(remaining: list[Task]) -> Iterator[Outcome]:
        """After a serve process died: every process of the round set ended, the
        remaining runs measured again."""
        pool.end(tasks[0], count)
        yield from run_round_set(pool, remaining, policy)

    for index, task in enumerate(tasks):
        member = _Member(index, task, f"{set_id}:{index}")
        renders = None
        for process in range(count):
            request = {"request": "prepare", "run": member.run_id, "arguments": prepare_arguments(task)}
            if renders is not None:
                request["renders_per_sample"] = renders
            try:
                renders = pool.get(task, process).request(request, task.run.timeout_s)["renders_per_sample"]
            except ServeFailed as failure:
                yield _failed(task, failure, started)
                if failure.died:  # the others prepared so far are measured again
                    yield from again([m.task for m in members] + tasks[index + 1:])
                    return
                drop(member, range(process))
                break
        else:
            members.append(member)
    min_rounds = max(policy.min_rounds or max((m.task.run.repetitions for m in members), default=1), count)
    pairs = compared_pairs([m.task for m in members])
    orders: list[list[int]] = []
    widths: dict[int, float] = {}
    minimum_reached_at: float | None = None
    round_index = 0
    while members:
        process = round_index % count
        order = round_order(len(members), round_index, policy.seed)
        orders.append([members[i].index for i in order])
        dropped = []
        for position, i in enumerate(order):
            member = members[i]
            try:
                reply = pool.get(member.task, process).request({"request": "sample", "run": member.run_id},
                                                               member.task.run.timeout_s)
            except ServeFailed as failure:
                yield _failed(member.task, failure, started)
                if failure.died:  # the others' samples are gone with the process: measured again
                    yield from again([m.task for m in members if m is not member])
                    return
                drop(member, (p for p in range(count) if p != process))
                dropped.append(member)
                continue
            sample = reply["sample"]
            for kind in RAY_KINDS:
                rays, ms = sample[kind]["rays"], sample[kind]["ms"]
                member.mrps[kind].append(rays / (ms * 1e3) if ms else float("nan"))
            member.rounds.append(round_index)
            member.positions.append(position)
            member.processes.append(process)
        if dropped:  # its ratios go with it; the others' rounds stay paired
            members = [m for m in members if m not in dropped]
            pairs = compared_pairs([m.task for m in members])
        round_index += 1
        if round_index == min_rounds:
            minimum_reached_at = time.monotonic()
        widths = reached_half_widths({i: m.mrps for i, m in enumerate(members)}, pairs,
                                     [r % count for r in range(round_index)])
        beyond = 0.0 if minimum_reached_at is None else time.monotonic() - minimum_reached_at
        if should_stop(round_index, min_rounds, widths, policy.precision, beyond, policy.budget_s):
            break
    after = machine_state.record()
    reference = dict((numerator, denominator) for numerator, denominator in reversed(pairs))
    own_widths = own_half_widths(members)
    for i, member in enumerate(members):
        task = member.task
        documents, rounds_of_documents = [], []
        try:
            for process in range(count):
                reply = pool.get(task, process).request({"request": "finish", "run": member.run_id}, task.run.timeout_s)
                documents.append(reply["document"])
                rounds_of_documents.append([r for r, p in zip(member.rounds, member.processes) if p == process])
        except ServeFailed as failure:
            yield _failed(task, failure, started)
            drop(member, range(process + 1, count))
            continue
        try:
            document = merged_document(documents, rounds_of_documents)
        except ProcessesDisagree as disagreement:
            yield _outcome(task, Status.FAILED, 0, f"serve processes: {disagreement}", "", None, started)
            continue
        document[machine_state.MACHINE] = {"before": before, "after": after}
        width = widths.get(i, float("nan"))
        document[ROUNDS] = {
            "round_set": set_id, "members": [t.run.run_key for t in tasks], "seed": policy.seed,
            "rounds": member.rounds, "positions": member.positions, "processes": member.processes,
            "process_count": count, "orders": orders,
            "reference": members[reference[i]].task.run.run_key if i in reference else None,
            "precision": policy.precision, "budget_s": policy.budget_s, "min_rounds": min_rounds,
            "half_width": width if np.isfinite(width) else None,
            "converged": bool(np.isfinite(width) and width <= policy.precision),
            "own_half_width": own_widths[i]}
        if task.run.verify and task.run.parameters.backend != CPU_BACKEND:
            document["verify"] = verify_agreement(pool.wbvh, task)
            if not document["verify"]["passed"]:
                yield _outcome(task, Status.FAILED, 0, f"verify: {document['verify']['detail']}", "", None, started)
                continue
        yield _outcome(task, Status.DONE, 0, "", "", document, started)


def _failed(task: Task, failure: ServeFailed, started: tuple[float, str]) -> Outcome:
    if failure.exit_code is None:
        return _outcome(task, Status.TIMEOUT, None, failure.reason, failure.stderr, None, started)
    status = Status.UNSUPPORTED if failure.exit_code == EXIT_UNSUPPORTED else Status.FAILED
    return _outcome(task, status, failure.exit_code, failure.reason, failure.stderr, None, started)


def _outcome(task: Task, status: Status, code: int | None, reason: str, stderr: str, document: Any,
             started: tuple[float, str]) -> Outcome:
    return Outcome(task.run, status, code, reason, (stderr or "")[-STDERR_TAIL_CHARS:], document,
                   round(time.monotonic() - started[0], 3), _now(), started[1])


def round_set_key(task: Task) -> Hashable:
    """Which round set a task belongs to: the runs of one scene (with its views) on one
    device, of one batch (a stage, or a config without stages)."""
    return task.run.scene.label, repr(task.run.views), str(task.run.device)


class InterleavingExecutor:
    """The local executor of interleaved sweeps: each batch's tasks in round sets (one
    per scene and device, in the order their first task came), one after another, by
    serve processes kept for the whole sweep (so that a BVH built for one stage serves
    the next). A context manager: leaving it ends the serve processes."""

    def __init__(self, wbvh: Path, policy: RoundPolicy):
        self.wbvh, self.policy = wbvh, policy
        self.pool = ServePool(wbvh)

    def run(self, tasks: Iterable[Task]) -> Iterator[Outcome]:
        groups: dict[Hashable, list[Task]] = {}
        for task in tasks:
            groups.setdefault(round_set_key(task), []).append(task)
        try:
            for group in groups.values():
                yield from run_round_set(self.pool, group, self.policy)
        except BaseException:
            self.pool.close()  # an interrupted round set: its runs are not stored, their processes end
            raise

    def __enter__(self) -> "InterleavingExecutor":
        return self

    def __exit__(self, *exc: object) -> None:
        self.pool.close()

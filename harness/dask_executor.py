"""Runs on Dask workers, one per device, on as many machines as there are: each run is a
task that asks for the worker's one GPU resource, so no two runs share a device while
timed. Outcomes come back to the driver as they finish; the driver alone writes the store.

A worker runs its own `wbvh` ($WBVH, build/wbvh or PATH where it started) on its own
device ($WBVH_DEVICE: on a machine of several GPUs each worker's deviceUUID, as `wbvh info`
or nvidia-smi print it; else the core's choice), and keeps the
scene files the driver ships it by sha256 in $WBVH_WORKER_CACHE. Before the first run the
driver checks every worker: one whose wbvh differs from the driver's, reads another
JSON schema, or runs with other values of the variables that change what a run measures
(machine_state.RESULT_ENVIRONMENT, which the driver's run keys cover), is refused and runs
nothing. So is a worker bound to the same GPU (by deviceUUID) as an earlier one: two
workers would time their runs on one GPU at once (CPU devices are exempt: the local
cluster's workers share lavapipe).
"""

from __future__ import annotations

import functools
import importlib.util
import json
import logging
import os
import shutil
import signal
import socket
import subprocess
import tempfile
from dataclasses import dataclass, replace
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Iterable, Iterator

import dask
from distributed import Client, Future, KilledWorker, LocalCluster, get_worker, wait
from rich.console import Console
from rich.markup import escape

from harness.core_output import IMAGES, SCENE, TRACE
from harness.hashing import sha256_file
from harness.machine_state import environment_text, normalized_uuid, result_environment
from harness.preflight import Device
from harness.runner import ExecutorUnavailable, Outcome, Status, Task, execute, find_wbvh
from harness.scenes import DEFAULT_CACHE_DIR

GPU = "GPU"  # the resource each worker has one of, and each run asks for
DEVICE_ENV, CACHE_ENV = "WBVH_DEVICE", "WBVH_WORKER_CACHE"
DEFAULT_WORKER_CACHE = DEFAULT_CACHE_DIR / "by-sha256"
# A run whose worker dies is run once more elsewhere; a second death marks it failed.
ALLOWED_FAILURES = 1
LOCAL_WORKERS = 2  # the LocalCluster started when no scheduler is given
WATCH_S = 5.0  # how often the driver looks whether the workers a run waits for are still there


@dataclass(frozen=True)
class WorkerInfo:
    """What the driver checks of a worker and places runs by."""

    address: str
    name: str
    wbvh: str
    binary_sha256: str
    schema_version: int
    device_index: int
    device_name: str
    device_uuid: str | None
    device_type: str | None
    environment: dict[str, str | None]  # the variables that change what a run measures (RESULT_ENVIRONMENT)


def _core_json(wbvh: Path, *arguments: str) -> dict[str, Any]:
    result = subprocess.run([str(wbvh), *arguments], capture_output=True, text=True, timeout=120)
    if result.returncode != 0:
        raise RuntimeError(f"{wbvh} {' '.join(arguments)}: exit {result.returncode}: {result.stderr.strip()}")
    return json.loads(result.stdout)


def core_identity(wbvh: Path) -> tuple[str, int]:
    """The sha256 of a wbvh binary and the schema version of its JSON."""
    return sha256_file(wbvh), _core_json(wbvh, "--json", "params")["schema_version"]


def describe_worker() -> dict[str, Any]:
    """Runs on a worker (client.run): its wbvh, that binary's identity, and its device."""
    wbvh = find_wbvh(None)
    binary_sha256, schema_version = core_identity(wbvh)
    selector = os.environ.get(DEVICE_ENV)
    info = _core_json(wbvh, *(["--device", selector] if selector else []), "--json", "info")
    device = info["devices"][info["selected_device"]]
    return {"wbvh": str(wbvh), "binary_sha256": binary_sha256, "schema_version": schema_version,
            "device_index": device["index"], "device_name": device["name"], "device_uuid": device.get("uuid"),
            "device_type": device.get("type"), "environment": result_environment()}


@dataclass(frozen=True)
class WorkerRun:
    """Where a run ran, as its worker says: the worker's name and its machine's host name
    (the results' host column)."""

    worker: str
    host: str


@functools.cache
def _device_selector() -> int | str:
    """This worker's device, found once per worker process: its deviceUUID (the same device
    whatever order the loader lists devices in), its index from a core that gives none."""
    worker = describe_worker()
    return worker["device_uuid"] or worker["device_index"]


def dashboard_runs(dask_scheduler: Any) -> bool:
    """Runs on the scheduler: whether it serves its dashboard (which needs bokeh there)."""
    return "dashboard" in dask_scheduler.services and importlib.util.find_spec("bokeh") is not None


def _worker_cache() -> Path:
    return Path(os.environ.get(CACHE_ENV, str(DEFAULT_WORKER_CACHE)))


def missing_files(digests: list[str]) -> list[str]:
    """Runs on a worker: the scene files (by sha256) it does not have yet."""
    return [digest for digest in digests if not (_worker_cache() / digest).is_file()]


def store_file(digest: str, data: bytes) -> None:
    """Runs on a worker: keeps a shipped file under its sha256 (written whole, then renamed)."""
    cache = _worker_cache()
    cache.mkdir(parents=True, exist_ok=True)
    partial = cache / f".{digest}.{os.getpid()}.partial"
    partial.write_bytes(data)
    partial.replace(cache / digest)


def stop_runs() -> int:
    """Runs on a worker: kills the wbvh runs it has started (Dask cannot stop a running
    task), so that nothing keeps timing after the driver stopped. Returns how many."""
    wbvh = str(find_wbvh(None))
    stopped = 0
    for entry in Path("/proc").iterdir():
        try:
            parent = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
            program = (entry / "cmdline").read_bytes().split(b"\0")[0].decode()
        except (OSError, ValueError, IndexError):
            continue
        if parent == os.getpid() and program == wbvh:
            try:
                os.killpg(int(entry.name), signal.SIGKILL)  # each run leads its own process group
                stopped += 1
            except ProcessLookupError:
                pass
    return stopped


def run_on_worker(task: Task, ply_sha256: str, views_sha256: str) -> tuple[WorkerRun, Outcome]:
    """Runs one task on this worker's device with its own wbvh and its copies of the scene
    files; images come back as bytes. Returns where it ran and the outcome, which reads as
    if the run had run on the driver (its run, scene and image paths)."""
    wbvh = find_wbvh(None)
    device = _device_selector()
    cache = _worker_cache()
    scene = replace(task.scene, ply=cache / ply_sha256, views=cache / views_sha256)
    with tempfile.TemporaryDirectory(prefix="wbvh-images-") as images:
        outcome = execute(wbvh, Task(replace(task.run, device=device), scene,
                                     None if task.image_dir is None else Path(images)))
        document = outcome.document
        if document is not None:
            document[SCENE]["path"] = str(task.scene.ply)
            if document[TRACE].get(IMAGES):
                document[TRACE][IMAGES] = [{"name": Path(path).name, "data": Path(path).read_bytes()}
                                           for path in document[TRACE][IMAGES]]
    return WorkerRun(str(get_worker().name), socket.gethostname()), replace(outcome, run=task.run)


def _failure(task: Task, reason: str) -> Outcome:
    return Outcome(task.run, Status.FAILED, None, reason, "", None, 0.0,
                   datetime.now(timezone.utc).isoformat(timespec="milliseconds"))


class DaskExecutor:
    """Runs tasks on the workers of a Dask scheduler (tcp://HOST:PORT), or of a LocalCluster
    it starts itself when given none (LOCAL_WORKERS processes here, each with one GPU
    resource; worker_cache is their scene cache)."""

    def __init__(self, wbvh: Path, scheduler: str | None, console: Console, worker_cache: Path | None = None):
        self.wbvh = wbvh
        self.scheduler = scheduler
        self.console = console
        self.worker_cache = worker_cache
        self.workers: list[WorkerInfo] = []  # the checked ones
        self.ran_on: dict[str, WorkerRun] = {}  # run_key -> where it ran
        self._cluster: LocalCluster | None = None
        self._client: Client | None = None

    def __enter__(self) -> "DaskExecutor":
        with dask.config.set({"distributed.scheduler.allowed-failures": ALLOWED_FAILURES}):
            if self.scheduler is None:
                environment = {"WBVH": str(self.wbvh),
                               **({CACHE_ENV: str(self.worker_cache)} if self.worker_cache else {})}
                self._cluster = LocalCluster(n_workers=LOCAL_WORKERS, threads_per_worker=1, processes=True,
                                             resources={GPU: 1}, env=environment, dashboard_address=":0",
                                             silence_logs=logging.ERROR)
                self._client = Client(self._cluster)
            else:
                try:
                    self._client = Client(self.scheduler, timeout=30)
                except OSError as error:
                    raise ExecutorUnavailable(f"cannot reach the Dask scheduler {self.scheduler}: {error}") from None
        try:
            self._check_workers()
        except BaseException:
            self.__exit__()
            raise
        if self._client.run_on_scheduler(dashboard_runs):
            self.console.print(f"Dask dashboard: {escape(self._client.dashboard_link)}")
        return self

    def __exit__(self, *exc_info) -> None:
        if self._client is not None:
            self._client.close()
        if self._cluster is not None:
            self._cluster.close()
        self._client = self._cluster = None

    def _check_workers(self) -> None:
        """Keeps the workers whose wbvh is the driver's (same sha256, same JSON schema);
        says why each other is refused."""
        binary_sha256, schema_version = core_identity(self.wbvh)
        answers = self._client.run(describe_worker, on_error="return")
        if not answers:
            address = self._client.scheduler.address
            raise ExecutorUnavailable(f"the Dask scheduler {address} has no workers; start them with: dask worker "
                                      f'{address} --resources "{GPU}=1" --nworkers 1')
        names = {address: str(worker["name"]) for address, worker in self._client.scheduler_info()["workers"].items()}
        bound: dict[str, str] = {}  # a GPU's deviceUUID -> the worker that has it
        for address, answer in sorted(answers.items()):
            name = names.get(address, address)
            if isinstance(answer, BaseException):
                self.console.print(f"[red]refused[/] worker {escape(name)} ({address}): its wbvh cannot be "
                                   f"described: {escape(str(answer))}", highlight=False)
                continue
            worker = WorkerInfo(address, name, **answer)
            if worker.binary_sha256 != binary_sha256:
                self.console.print(f"[red]refused[/] worker {escape(name)} ({address}): its wbvh {worker.wbvh} has "
                                   f"sha256 {worker.binary_sha256}, the driver's {self.wbvh} has {binary_sha256}",
                                   highlight=False)
            elif worker.schema_version != schema_version:
                self.console.print(f"[red]refused[/] worker {escape(name)} ({address}): its wbvh writes JSON schema "
                                   f"version {worker.schema_version}, the driver's {schema_version}", highlight=False)
            elif worker.environment != result_environment():
                # The run keys are the driver's, and cover these variables: a worker must run in the same.
                self.console.print(f"[red]refused[/] worker {escape(name)} ({address}): it runs with "
                                   f"{environment_text(worker.environment)}, the driver with "
                                   f"{environment_text(result_environment())}", highlight=False)
            elif worker.device_type != "cpu" and worker.device_uuid in bound:
                self.console.print(f"[red]refused[/] worker {escape(name)} ({address}): bound to the same GPU as "
                                   f"worker {escape(bound[worker.device_uuid])} ({escape(worker.device_name)}, uuid "
                                   f"{worker.device_uuid}): start one worker per GPU, each with {DEVICE_ENV} set "
                                   "to its GPU's UUID (docs/several_machines.md)", highlight=False)
            else:
                if worker.device_uuid is not None:
                    bound[worker.device_uuid] = name
                self.workers.append(worker)
        if not self.workers:
            raise ExecutorUnavailable("no worker passed the check: every worker's wbvh must be the driver's build")
        self.console.print(f"{len(self.workers)} Dask workers: " + ", ".join(
            f"{w.name} ({w.device_name})" for w in self.workers), highlight=False)

    def devices(self) -> list[Device]:
        """The devices of the checked workers, each once."""
        return list(dict.fromkeys(Device(worker.device_index, worker.device_name, worker.device_type,
                                         worker.device_uuid) for worker in self.workers))

    def _workers_for(self, device: int | str | None) -> list[str]:
        """The addresses of the checked workers that may run a run pinned to device: those
        with that device index or deviceUUID, or whose device name contains it (the core's rule)."""
        uuid = normalized_uuid(device) if isinstance(device, str) else None
        return [w.address for w in self.workers
                if device is None or (w.device_index == device if isinstance(device, int) else
                                      normalized_uuid(w.device_uuid) == uuid if uuid else device in w.device_name)]

    def _ship_scenes(self, files: dict[str, Path]) -> None:
        """Copies to each checked worker the scene files (sha256 -> driver path) it lacks."""
        addresses = [worker.address for worker in self.workers]
        lacking = self._client.run(missing_files, list(files), workers=addresses)
        for address, digests in lacking.items():
            for digest in digests:
                self._client.run(store_file, digest, files[digest].read_bytes(), workers=[address])

    def run(self, tasks: Iterable[Task]) -> Iterator[Outcome]:
        tasks = list(tasks)
        paths = dict.fromkeys(path for task in tasks for path in (task.scene.ply, task.scene.views))
        digests = {path: sha256_file(path) for path in paths}
        self._ship_scenes({digest: path for path, digest in digests.items()})
        futures: dict[Future, Task] = {}
        allowed: dict[Future, list[str]] = {}  # the checked workers that may run it
        unplaceable = []
        for task in tasks:
            workers = self._workers_for(task.run.device)
            if not workers:
                unplaceable.append(task)
                continue
            future = self._client.submit(run_on_worker, task, digests[task.scene.ply], digests[task.scene.views],
                                         key=f"wbvh-run-{task.run.run_key}", resources={GPU: 1}, workers=workers,
                                         allow_other_workers=False, retries=1, pure=False)
            futures[future], allowed[future] = task, workers
        try:
            for task in unplaceable:
                yield _failure(task, f"no checked Dask worker has the device {task.run.device!r}")
            while futures:
                try:
                    finished, _ = wait(list(futures), timeout=WATCH_S, return_when="FIRST_COMPLETED")
                except TimeoutError:
                    finished = set()
                alive = set(self._client.scheduler_info()["workers"])
                for future in [f for f in futures if f not in finished and not alive.intersection(allowed[f])]:
                    future.cancel()  # would wait forever: a worker that joins later is not checked
                    yield _failure(futures.pop(future), "every checked Dask worker that could run it has gone")
                for future in finished:
                    yield self._outcome(future, futures.pop(future))
        finally:
            if futures:  # stopped early (fail-fast, Ctrl-C): nothing may keep running
                self._client.cancel(list(futures), force=True)
                self._client.run(stop_runs, on_error="return")

    def _outcome(self, future: Future, task: Task) -> Outcome:
        if future.status == "finished":
            ran_on, outcome = future.result()
            self.ran_on[task.run.run_key] = ran_on
            return _with_images(outcome, task.image_dir)
        error = future.exception()
        if isinstance(error, KilledWorker):
            return _failure(task, f"its Dask worker died while running it, {ALLOWED_FAILURES + 1} times")
        return _failure(task, f"on its Dask worker: {type(error).__name__}: {error}")


def _with_images(outcome: Outcome, image_dir: Path | None) -> Outcome:
    """Writes the images a worker sent back into the run's image folder here, and names
    them there, as a run on the driver would."""
    document = outcome.document
    if document is None or image_dir is None or not document[TRACE].get(IMAGES):
        return outcome
    if image_dir.exists():
        shutil.rmtree(image_dir)  # an attempt of the run that did not finish
    image_dir.mkdir(parents=True)
    paths = []
    for image in document[TRACE][IMAGES]:
        path = image_dir / image["name"]
        path.write_bytes(image["data"])
        paths.append(str(path))
    document[TRACE][IMAGES] = paths
    return outcome

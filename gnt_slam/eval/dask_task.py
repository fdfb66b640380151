"""One benchmark run as a self-contained Dask task: the worker side of ``--scheduler``.

A :class:`RunTask` carries everything a worker needs: the world's files as bytes (a generated
world travels as its ``generated:K`` name, which the seeded generator rebuilds), the run's
resolved config as YAML text, its strategy, mapping and seed. The worker writes the world into
its local directory, runs :func:`gnt_slam.eval.benchmark.execute_run` and returns a
:class:`TaskResult`: the metrics, or the one-line error and traceback of a run that raised, and
the run folder as a gzipped tar. Workers therefore need no file system shared with the client,
only the same gnt_slam installed.

Repeatability (gnt_slam/determinism.py): this module imports nothing heavy, so unpickling a task
does not load GTSAM or open3d. The task pins the worker to one core before importing them; the
core is claimed with a lock file per machine, so two workers on one machine take different
cores (a lock is freed when its process dies, even by SIGKILL). Runs in one worker process are
serialised by a lock, since matplotlib and GTSAM's thread pools are per process: start workers
with ``--nthreads 1`` and as many processes (``--nworkers``) as cores.
"""

from __future__ import annotations

import fcntl
import io
import os
import shutil
import tarfile
import tempfile
import threading
from dataclasses import dataclass
from pathlib import Path

from gnt_slam.determinism import pin_to_one_core

GENERATED_PREFIX = "generated:"  # as gnt_slam.world.loader (not imported here: it loads numpy)
CORE_LOCK_DIR = Path(tempfile.gettempdir()) / f"gnt_slam-cores-{os.getuid()}"

_RUN_LOCK = threading.Lock()  # one run at a time in a worker process
_core_claim: tuple[int, int] | None = None  # (lock file descriptor, core index) of this process


@dataclass(frozen=True)
class WorldFiles:
    """A world as the worker rebuilds it: ``generated:K``, or the YAML (first) and its image."""

    name: str
    origin: str = ""  # the client's path of the YAML, so that errors name the user's file
    files: tuple[tuple[str, bytes], ...] = ()


@dataclass(frozen=True)
class RunTask:
    world: WorldFiles
    strategy: str
    mapping: str
    seed: int
    config_yaml: str


@dataclass(frozen=True)
class TaskResult:
    metrics: dict | None
    error: str | None
    traceback: str | None
    folder_tar: bytes | None


def claim_core() -> int:
    """This process's core index: the first core whose lock file no live process holds
    (held until the process exits), else one derived from the pid."""
    global _core_claim
    if _core_claim is None:
        n_cores = len(os.sched_getaffinity(os.getpid())) if hasattr(os, "sched_getaffinity") else 1
        CORE_LOCK_DIR.mkdir(parents=True, exist_ok=True)
        _core_claim = (-1, os.getpid() % n_cores)
        for core in range(n_cores):
            fd = os.open(CORE_LOCK_DIR / f"core{core}.lock", os.O_CREAT | os.O_RDWR, 0o600)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                os.close(fd)
                continue
            _core_claim = (fd, core)
            break
    return _core_claim[1]


def pin_worker_process(index: int) -> int | None:
    """Pin every thread of this process to one core, as the local pool's initializer does for
    its main thread: a task runs in a worker thread, while TBB sizes its pool from the affinity
    of the main thread (pid), so pinning the task's thread alone is not enough."""
    core = pin_to_one_core(index)  # this thread (honours GNT_SLAM_ALL_CORES=1)
    if core is not None:
        for tid in os.listdir("/proc/self/task") if os.path.isdir("/proc/self/task") else ():
            try:
                os.sched_setaffinity(int(tid), {core})
            except OSError:  # a thread that ended meanwhile
                continue
    return core


def run_task(task: RunTask) -> TaskResult:
    """Worker entry point: pin, rebuild the world, run, pack the run folder."""
    with _RUN_LOCK:
        pin_worker_process(claim_core())  # before GTSAM and open3d load in this process
        work_dir = Path(tempfile.mkdtemp(prefix="gnt_slam-run-", dir=_local_directory()))
        try:
            return _run_in(task, work_dir)
        finally:
            shutil.rmtree(work_dir, ignore_errors=True)


def _run_in(task: RunTask, work_dir: Path) -> TaskResult:
    import yaml

    from gnt_slam.config import config_from_dict
    from gnt_slam.eval.benchmark import RunSpec, execute_run

    world = write_world(task.world, work_dir / "world")
    config = config_from_dict(yaml.safe_load(task.config_yaml))
    spec = RunSpec(world, "", task.strategy, task.mapping, task.seed)
    metrics, error, trace = execute_run(spec, config, work_dir / "run")
    if error is not None:
        here = str(work_dir / "world" / task.world.files[0][0]) if task.world.files else None
        if here and task.world.origin:
            error, trace = (error.replace(here, task.world.origin),
                            trace.replace(here, task.world.origin))
        return TaskResult(None, error, trace, None)
    return TaskResult(metrics, None, None, pack_folder(work_dir / "run"))


def write_world(world: WorldFiles, folder: Path) -> str:
    """The load_world argument of ``world`` on this machine (its files written to ``folder``)."""
    if not world.files:
        return world.name
    folder.mkdir(parents=True)
    for name, content in world.files:
        (folder / name).write_bytes(content)
    return str(folder / world.files[0][0])


def pack_folder(folder: Path) -> bytes:
    buffer = io.BytesIO()
    with tarfile.open(fileobj=buffer, mode="w:gz") as tar:
        tar.add(folder, arcname=".")
    return buffer.getvalue()


def unpack_folder(data: bytes, folder: Path) -> None:
    """Extract a :func:`pack_folder` archive into the (empty) ``folder``."""
    with tarfile.open(fileobj=io.BytesIO(data), mode="r:gz") as tar:
        tar.extractall(folder, filter="data")


def _local_directory() -> str | None:
    """The Dask worker's scratch directory (cleaned by Dask when a worker dies), else /tmp."""
    try:
        from distributed import get_worker

        return get_worker().local_directory
    except (ImportError, ValueError):
        return None

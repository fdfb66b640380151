"""The benchmark on a dask.distributed cluster: the client side of ``--scheduler``.

Every pending run becomes one task (:mod:`gnt_slam.eval.dask_task`) submitted to a scheduler the
user started (``dask scheduler`` + ``dask worker``, dask-jobqueue, dask-kubernetes ...). Results
are taken as tasks complete; each run folder comes back as bytes and is unpacked atomically at
its place under the benchmark folder, so a folder with ``metrics.json`` is always finished.

Failures: a worker that dies mid-run has its tasks rescheduled on other workers by the scheduler
(up to ``distributed.scheduler.allowed-failures`` deaths per task, default 3, after which the
run is recorded as failed with the KilledWorker error). A run that raises is returned by the
task as an error and recorded as failed. Each run is one future with a unique key, so it is
recorded exactly once.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import logging
import tarfile
import uuid
from collections.abc import Iterator
from pathlib import Path

import yaml

from gnt_slam.config import GntSlamConfig, dump_config
from gnt_slam.errors import GntSlamError
from gnt_slam.eval.dask_task import RunTask, TaskResult, WorldFiles, run_task, unpack_folder
from gnt_slam.io.run_folder import atomic_folder
from gnt_slam.world.loader import GENERATED_PREFIX, resolve_world_path

log = logging.getLogger(__name__)

CONNECT_TIMEOUT_S = 10.0  # to reach the scheduler, and for a first worker to be there


class SchedulerError(GntSlamError):
    """The Dask scheduler cannot be reached, or has no workers."""


def world_files(world: str) -> WorldFiles:
    """The world of a RunSpec as files in the task (a raster world's image goes along)."""
    if world.startswith(GENERATED_PREFIX):
        return WorldFiles(world)
    path = resolve_world_path(world)
    files = [(path.name, path.read_bytes())]
    data = yaml.safe_load(files[0][1])
    image = data.get("image") if isinstance(data, dict) else None
    if isinstance(image, str) and (path.parent / image).is_file():
        image_path = path.parent / image
        if Path(image).name != image:  # a nested or absolute image path: ship it flat
            data["image"] = image_path.name
            files[0] = (path.name, yaml.safe_dump(data, sort_keys=False).encode())
        files.append((image_path.name, image_path.read_bytes()))
    return WorldFiles(world, str(path), tuple(files))


def make_task(spec, config: GntSlamConfig) -> RunTask:
    return RunTask(world_files(spec.world), spec.strategy, spec.mapping, spec.seed,
                   dump_config(config))


def connect(address: str, timeout_s: float | None = None):
    """A Client of the scheduler at ``address`` with at least one worker, or SchedulerError."""
    from distributed import Client

    timeout_s = CONNECT_TIMEOUT_S if timeout_s is None else timeout_s
    try:
        client = Client(address, timeout=timeout_s, set_as_default=False)
    except (OSError, TimeoutError, ValueError, TypeError) as err:
        raise SchedulerError(f"cannot reach the Dask scheduler at {address!r} "
                             f"({type(err).__name__}: {err})".replace("\n", " ")) from None
    try:
        client.wait_for_workers(1, timeout=timeout_s)
    except (OSError, TimeoutError):
        client.close()
        raise SchedulerError(f"the Dask scheduler at {address!r} has no worker after "
                             f"{timeout_s:g} s (start some: dask worker {address})") from None
    return client


def run_on_cluster(pending: list, out_dir: Path, client) -> Iterator[tuple]:
    """Yield (spec, metrics, error, traceback) as the cluster of ``client`` finishes each
    pending run; the run folders of successful runs are unpacked in place first."""
    from distributed import as_completed

    tasks = [(spec, make_task(spec, config)) for spec, config in pending]
    log.info("%d runs on %s (%d workers)", len(tasks), client.scheduler.address,
             len(client.scheduler_info(n_workers=-1)["workers"]))
    batch = uuid.uuid4().hex[:8]
    futures = {client.submit(run_task, task, pure=False, key=f"gnt-slam-run-{batch}-{k}"): spec
               for k, (spec, task) in enumerate(tasks)}
    for future in as_completed(futures, loop=client.loop):
        spec = futures.pop(future)
        yield (spec, *_collect(future, spec.folder(out_dir)))
        future.release()


def _collect(future, folder: Path) -> tuple[dict | None, str | None, str | None]:
    try:
        result: TaskResult = future.result()
    except (asyncio.CancelledError, concurrent.futures.CancelledError):
        raise SchedulerError("lost the Dask scheduler mid-benchmark; the finished runs are kept: "
                             "run the same command again to resume") from None
    except Exception as err:  # KilledWorker, or the task could not even start on the worker
        return None, f"worker failed: {type(err).__name__}: {err}", None
    if result.metrics is None:
        return None, result.error, result.traceback
    try:
        with atomic_folder(folder) as tmp:
            unpack_folder(result.folder_tar, tmp)
    except (OSError, tarfile.TarError, GntSlamError) as err:
        return None, f"cannot write the run folder {folder}: {type(err).__name__}: {err}", None
    return result.metrics, None, None

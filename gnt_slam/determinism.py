"""Bit-for-bit repeatable runs: one core per process, chosen before the numeric libraries load.

GTSAM (TBB) and open3d (OpenMP) size their thread pools from the process's CPU affinity when
they are first loaded, and their parallel floating-point reductions make the last bits of a
SLAM estimate vary from run to run. In the closed exploration loop such bits can flip a
decision, so two runs with the same seed would drive differently. Pinning each process to one
core before those libraries load makes runs with the same seed identical (measured: the same
keyframe poses to the last bit, where unpinned runs differed by ~1e-11 m and then diverged).
This module imports nothing heavy, so that it can run first.

Set ``GNT_SLAM_ALL_CORES=1`` to keep every core (faster ICP, not repeatable).
"""

from __future__ import annotations

import os

ENV_ALL_CORES = "GNT_SLAM_ALL_CORES"


def pin_to_one_core(index: int = 0) -> int | None:
    """Restrict this process to one of its allowed cores (``index`` modulo their number).
    Returns the core, or None when skipped (opted out, or no affinity support)."""
    if os.environ.get(ENV_ALL_CORES) == "1" or not hasattr(os, "sched_setaffinity"):
        return None
    cores = sorted(os.sched_getaffinity(0))
    core = cores[index % len(cores)]
    os.sched_setaffinity(0, {core})
    return core


def init_worker(counter) -> None:
    """Process-pool initializer: worker k of the pool is pinned to core k (modulo cores)."""
    with counter.get_lock():
        index = counter.value
        counter.value += 1
    pin_to_one_core(index)

"""Fuzz targets: write one drawn input to a fresh folder, call the loader, classify the outcome.

The contract (issue 14): bad input ends in a :class:`GntSlamError` subclass whose message is
one line naming the file, or, on the command line, a one-line message on stderr and a non-zero
exit; within a time and memory bound. Any other exception propagates (a crash: a bug).
:func:`run_target` returns the outcome's label, ``"ok"`` or the error class name.
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import resource
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from gnt_slam.errors import GntSlamError

TIME_BOUND_S = 10.0  # per input
MEMORY_BOUND_MIB = 512.0  # growth of the peak resident set per input


def _world_yaml(text: str, folder: Path) -> None:
    from gnt_slam.world import load_world

    path = folder / "world.yaml"
    path.write_text(text)
    load_world(path)


def _raster_world(doc_and_image: tuple[str, bytes], folder: Path) -> None:
    from gnt_slam.world import load_world

    doc, image = doc_and_image
    (folder / "map.img").write_bytes(image)
    path = folder / "world.yaml"
    path.write_text(doc)
    load_world(path)


def _config_yaml(text: str, folder: Path) -> None:
    from gnt_slam.config import load_config

    path = folder / "config.yaml"
    path.write_text(text)
    load_config(path)


def _carmen_log(data: bytes, folder: Path) -> None:
    from gnt_slam.io.carmen import read_carmen

    path = folder / "log.clf"
    path.write_bytes(data)
    log = read_carmen(path)
    for item in log.scans:  # accepted: no silent garbage (NaN/inf are no-return readings)
        scan = item.scan
        assert math.isfinite(scan.max_range_m) and scan.max_range_m > 0, scan.max_range_m
        assert np.all((scan.ranges_m >= 0) & (scan.ranges_m <= scan.max_range_m)), scan
        assert np.isfinite(scan.angles_rad).all() and np.isfinite(item.T_odom_robot).all()


def _tum_file(text: str, folder: Path) -> None:
    from gnt_slam.io.tum import read_tum

    path = folder / "trajectory.tum"
    path.write_text(text)
    read_tum(path)


def _g2o_file(data: bytes, folder: Path) -> None:
    from gnt_slam.io.g2o import read_g2o

    path = folder / "graph.g2o"
    path.write_bytes(data)
    read_g2o(path)


def _map_server_file(doc_and_image: tuple[str, bytes], folder: Path) -> None:
    from gnt_slam.io.map_server import read_map_server

    doc, image = doc_and_image
    (folder / "map.img").write_bytes(image)
    path = folder / "map.yaml"
    path.write_text(doc)
    read_map_server(path)


TARGETS: dict[str, Callable[[object, Path], None]] = {
    "world_yaml": _world_yaml, "raster_world": _raster_world, "config_yaml": _config_yaml,
    "carmen_log": _carmen_log, "tum": _tum_file, "g2o": _g2o_file,
    "map_server": _map_server_file,
}
FILE_NAMES = {"world_yaml": "world.yaml", "raster_world": "world.yaml",
              "config_yaml": "config.yaml", "carmen_log": "log.clf", "tum": "trajectory.tum",
              "g2o": "graph.g2o", "map_server": "map.yaml"}


def _peak_rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


@contextlib.contextmanager
def _bounded(what: str):
    t0, rss0 = time.perf_counter(), _peak_rss_mib()
    yield
    elapsed_s = time.perf_counter() - t0
    assert elapsed_s < TIME_BOUND_S, f"{what} took {elapsed_s:.1f} s"
    grown = _peak_rss_mib() - rss0
    assert grown < MEMORY_BOUND_MIB, f"{what} grew the resident set by {grown:.0f} MiB"


def run_target(name: str, value) -> str:
    """Load one input with the named target; the outcome label ("ok" or the error class)."""
    with tempfile.TemporaryDirectory() as tmp, _bounded(name):
        try:
            TARGETS[name](value, Path(tmp))
        except GntSlamError as err:
            message = str(err)
            assert "\n" not in message, f"{type(err).__name__} of two lines: {message!r}"
            assert FILE_NAMES[name] in message, f"the file is not named: {message!r}"
            return type(err).__name__
    return "ok"


def run_cli(argv: list[str]) -> str:
    """gnt-slam main(argv) in a fresh folder: must exit non-zero with one stderr line and no
    traceback; the label is the kind of message (usage or library error)."""
    from gnt_slam.cli import main

    err, out = io.StringIO(), io.StringIO()
    with tempfile.TemporaryDirectory() as tmp, _bounded("gnt-slam " + " ".join(argv)):
        cwd = os.getcwd()
        os.chdir(tmp)
        try:
            with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
                code = main(list(argv))
        finally:
            os.chdir(cwd)
        assert list(Path(tmp).iterdir()) == [], "a bad command line wrote files"
    lines = [line for line in err.getvalue().splitlines() if line.strip()]
    assert code != 0, f"exit 0 for {argv!r}"
    assert len(lines) == 1 and "Traceback" not in lines[0], f"{argv!r}: {err.getvalue()!r}"
    return "GntSlamError" if lines[0].startswith("gnt-slam: error:") else "usage"

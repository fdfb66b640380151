"""CARMEN laser logs (.clf): FLASER, ROBOTLASER1 and ODOM messages.

Layouts (CARMEN logger):
  FLASER n r_1..r_n x y theta odom_x odom_y odom_theta ipc_timestamp host logger_timestamp
  ROBOTLASER1 type start_angle fov resolution max_range accuracy remission_mode
              n r_1..r_n m rem_1..rem_m laser_x laser_y laser_theta robot_x robot_y robot_theta
              tv rv forward_safety side_safety turn_axis ipc_timestamp host logger_timestamp
  ODOM x y theta tv rv accel ipc_timestamp host logger_timestamp
Lines starting with ``#`` and other message types (PARAM, SYNC, RAWLASER...) are skipped.

Each scan carries the odometry pose of the laser at its time: FLASER's ``odom_*`` fields (the
laser sits at the robot origin in FLASER logs), ROBOTLASER1's ``laser_*`` pose (odometry frame).
FLASER has no angular layout of its own: beam i points at ``start_angle + i * step``, by
default start -pi/2 over pi, with step = fov / (n - 1) for an odd beam count (181, 361: both
ends measured) and fov / n for an even one (180, 360: the last beam dropped), the convention of
CARMEN's and GMapping's log readers.

Real readings: NaN, +-inf, 0 and readings at or beyond the max range are "no return" and become
``max_range_m`` (they still clear free
space in the occupancy grid, and never become map points); a negative range is malformed.
``PARAM robot_frontlaser_offset`` (the laser's x in the robot frame) and
``PARAM robot_front_laser_max`` (its no-return range) apply to the FLASER lines after them.
"""

from __future__ import annotations

import bz2
import gzip
import logging
import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from gnt_slam.errors import LogFormatError
from gnt_slam.io.laser_log import LaserLog, LogScan
from gnt_slam.scan import LaserScan

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class LaserLayout:
    """Angular layout of FLASER beams and the value meaning "no return"."""

    fov_rad: float = math.pi
    start_angle_rad: float = -math.pi / 2
    max_range_m: float = 81.9  # readings at or beyond this are "no return" (81.91 in SICK logs)
    laser_offset_x_m: float = 0.0  # laser position ahead of the robot origin

    def angles(self, n: int) -> np.ndarray:
        step = self.fov_rad / max(n - 1, 1) if n % 2 else self.fov_rad / n
        return self.start_angle_rad + np.arange(n) * step


def _ranges(tok: list[str], a: int, b: int, max_range_m: float) -> np.ndarray:
    """Beam ranges; NaN, inf, 0 and readings at or beyond ``max_range_m`` become the no-return
    value ``max_range_m``."""
    r = _floats(tok, a, b)
    if np.any(r < 0.0):
        raise ValueError("negative range reading")
    return np.where(np.isfinite(r) & (r > 0.0) & (r < max_range_m), r, max_range_m)


def _floats(tok: list[str], a: int, b: int, finite: bool = False) -> np.ndarray:
    if b > len(tok):
        raise ValueError(f"expected at least {b} fields, found {len(tok)}")
    values = np.array(tok[a:b], dtype=float)
    if finite and not np.isfinite(values).all():
        raise ValueError("pose and time stamp fields must be finite")
    return values


def _count(token: str, what: str) -> int:
    n = int(token)
    if n < 1:
        raise ValueError(f"{what} must be at least 1, got {n}")
    return n


def _parse_flaser(tok: list[str], layout: LaserLayout, line: int) -> LogScan:
    n = _count(tok[1], "beam count")
    ranges_m = _ranges(tok, 2, 2 + n, layout.max_range_m)
    rest = _floats(tok, 2 + n, 2 + n + 7, finite=True)  # x y theta odom_x y theta ipc_timestamp
    scan = LaserScan(ranges_m, layout.angles(n), layout.max_range_m, float(rest[6]),
                     layout.laser_offset_x_m)
    return LogScan(scan, rest[3:6].copy(), line)


def _parse_robotlaser1(tok: list[str], layout: LaserLayout, line: int) -> LogScan:
    start, fov, _res, max_range = _floats(tok, 2, 6, finite=True)
    n = _count(tok[8], "beam count")
    max_range_m = min(max_range, layout.max_range_m) if max_range > 0 else layout.max_range_m
    ranges_m = _ranges(tok, 9, 9 + n, max_range_m)
    m = int(tok[9 + n])
    if m < 0:
        raise ValueError(f"remission count must not be negative, got {m}")
    k = 10 + n + m
    # laser pose, robot pose, tv rv fwd side turn, ipc_timestamp
    rest = _floats(tok, k, k + 12, finite=True)
    angles = start + np.arange(n) * (fov / max(n - 1, 1))
    scan = LaserScan(ranges_m, angles, max_range_m, float(rest[11]))
    return LogScan(scan, rest[0:3].copy(), line)


def _parse_odom(tok: list[str]) -> tuple[float, np.ndarray]:
    v = _floats(tok, 1, 8, finite=True)
    return float(v[6]), v[0:3].copy()


# PARAM lines that change the FLASER layout of the lines after them
_LAYOUT_PARAMS = {"robot_frontlaser_offset": "laser_offset_x_m",
                  "robot_front_laser_max": "max_range_m"}


def _layout_value(tok: list[str]) -> float:
    """The value of a layout PARAM line: finite, and a max range above zero."""
    value = float(tok[2])
    if not math.isfinite(value) or (tok[1] == "robot_front_laser_max" and value <= 0.0):
        raise ValueError(f"{tok[1]} must be a finite{' positive' * (value <= 0.0)} number, "
                         f"got {tok[2]!r:.30}")
    return value


def _read_text(path: Path) -> str:
    """The log's text; ``.gz`` and ``.bz2`` are decompressed on the fly."""
    opener = {".gz": gzip.open, ".bz2": bz2.open}.get(path.suffix, open)
    with opener(path, "rt") as f:
        return f.read()


def read_carmen(path: str | Path, layout: LaserLayout | None = None,
                max_scans: int | None = None) -> LaserLog:
    """Parse a CARMEN log; a malformed FLASER/ROBOTLASER1/ODOM line raises LogFormatError with
    the file and line number."""
    path = Path(path)
    layout = layout or LaserLayout()
    try:
        text = _read_text(path)
    except OSError as err:
        raise LogFormatError(f"cannot read log ({err.strerror})", path) from None
    except UnicodeDecodeError:
        raise LogFormatError("not a text file", path) from None
    out = LaserLog(path)
    parsers = {"FLASER": _parse_flaser, "ROBOTLASER1": _parse_robotlaser1}
    for lineno, raw in enumerate(text.splitlines(), start=1):
        tok = raw.split()
        if not tok or tok[0].startswith("#"):
            continue
        kind = tok[0]
        try:
            if kind in parsers:
                out.scans.append(parsers[kind](tok, layout, lineno))
            elif kind == "ODOM":
                out.odometry.append(_parse_odom(tok))
            elif kind == "PARAM" and len(tok) >= 3 and tok[1] in _LAYOUT_PARAMS:
                layout = replace(layout, **{_LAYOUT_PARAMS[tok[1]]: _layout_value(tok)})
                out.skipped[kind] = out.skipped.get(kind, 0) + 1
            else:
                out.skipped[kind] = out.skipped.get(kind, 0) + 1
        except (ValueError, IndexError) as err:
            raise LogFormatError(f"malformed {kind} line ({err})", path, lineno) from None
        if max_scans is not None and len(out.scans) >= max_scans:
            break
    if not out.scans:
        raise LogFormatError("no FLASER or ROBOTLASER1 scans in log", path)
    log.info("%s: %d scans, %d ODOM, skipped %s", path.name, len(out.scans), len(out.odometry),
             out.skipped)
    return out

"""The relation metric of Kümmerle et al., "On measuring the accuracy of SLAM algorithms"
(Autonomous Robots 27(4), 2009), for planar trajectories.

A relation ``t1 t2 x y z roll pitch yaw`` is the true pose of the robot at log time t2 in the
frame of the robot at t1. For an estimated trajectory p(t) the error of relation k is

    e_k = rel_k^-1 (p(t1)^-1 p(t2))

and the metric is the mean and standard deviation of |e_k.translation| [m] and |e_k.rotation|
[deg] over all matched relations. Relations are matched to the trajectory by the nearest stamp
within ``stamp_tolerance_s``; the count of unmatched ones is reported. The same statistics are
also given per relation time span (|t2 - t1|), because drift hides in the long-span relations.

The logs and relation files of the Freiburg benchmark are CC-BY (Kümmerle et al. 2009).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gnt_slam.errors import FileFormatError
from gnt_slam.geometry import wrap_angle

# span bins [s]: local (< 2 s), medium, and loop-spanning relations (> 20 s)
SPAN_EDGES_S = (0.0, 2.0, 20.0, np.inf)
LONG_SPAN_S = 20.0  # "long-span" relations, compared with the short ones (<= this)


@dataclass(frozen=True)
class Relations:
    """Relations read from a file: stamps (N, 2) [s] and relative poses (N, 3) (x, y, yaw)."""

    stamps_s: np.ndarray
    T_t1_t2: np.ndarray


def read_relations(path: str | Path) -> Relations:
    """Parse a ``.relations`` file; a malformed line raises FileFormatError naming the line."""
    path = Path(path)
    try:
        lines = path.read_text().splitlines()
    except OSError as err:
        raise FileFormatError(f"cannot read relations ({err.strerror})", path) from None
    rows = []
    for lineno, raw in enumerate(lines, start=1):
        tok = raw.split()
        if not tok or tok[0].startswith("#"):
            continue
        try:
            values = [float(v) for v in tok[:8]]
        except ValueError:
            raise FileFormatError("relation fields must be numbers", path, lineno) from None
        if len(values) < 8 or not np.all(np.isfinite(values)):
            raise FileFormatError("expected 8 finite fields: t1 t2 x y z roll pitch yaw",
                                  path, lineno)
        rows.append(values)
    if not rows:
        raise FileFormatError("no relations in file", path)
    a = np.array(rows)
    return Relations(a[:, :2], a[:, [2, 3, 7]])


def _between_many(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Row-wise A^-1 B of (N, 3) poses (vectorised)."""
    c, s = np.cos(A[:, 2]), np.sin(A[:, 2])
    dx, dy = B[:, 0] - A[:, 0], B[:, 1] - A[:, 1]
    return np.column_stack([c * dx + s * dy, -s * dx + c * dy, wrap_angle(B[:, 2] - A[:, 2])])


def _stats(trans_m: np.ndarray, rot_deg: np.ndarray) -> dict:
    if len(trans_m) == 0:
        return {"count": 0}
    return {"count": int(len(trans_m)),
            "trans_mean_m": float(np.mean(trans_m)), "trans_std_m": float(np.std(trans_m)),
            "rot_mean_deg": float(np.mean(rot_deg)), "rot_std_deg": float(np.std(rot_deg)),
            "trans_max_m": float(np.max(trans_m))}


@dataclass(frozen=True)
class RelationErrors:
    """Per-relation errors of one trajectory (matched relations only)."""

    stamps_s: np.ndarray  # (M, 2) relation stamps
    trans_m: np.ndarray  # (M,) |e.translation|
    rot_deg: np.ndarray  # (M,) |e.rotation|
    unmatched: int

    @property
    def span_s(self) -> np.ndarray:
        return np.abs(self.stamps_s[:, 1] - self.stamps_s[:, 0])

    def summary(self) -> dict:
        """relations.json content: overall, short/long (split at LONG_SPAN_S) and span bins."""
        span = self.span_s
        out = {"matched": int(len(self.trans_m)), "unmatched": int(self.unmatched),
               **_stats(self.trans_m, self.rot_deg)}
        short, long_ = span <= LONG_SPAN_S, span > LONG_SPAN_S
        out["short_span"] = _stats(self.trans_m[short], self.rot_deg[short])
        out["long_span"] = _stats(self.trans_m[long_], self.rot_deg[long_])
        out["long_span_s"] = LONG_SPAN_S
        out["by_span"] = []
        for lo, hi in zip(SPAN_EDGES_S[:-1], SPAN_EDGES_S[1:], strict=True):
            sel = (span >= lo) & (span < hi)
            out["by_span"].append({"span_s": [lo, None if np.isinf(hi) else hi],
                                   **_stats(self.trans_m[sel], self.rot_deg[sel])})
        return out


def relation_errors(stamps_s: np.ndarray, poses: np.ndarray, relations: Relations,
                    stamp_tolerance_s: float = 0.01) -> RelationErrors:
    """Errors e = rel^-1 (p(t1)^-1 p(t2)) of a trajectory (stamps (N,), poses (N, 3)) against
    ``relations``; each relation stamp is matched to the nearest trajectory stamp."""
    stamps_s = np.asarray(stamps_s, float)
    poses = np.asarray(poses, float).reshape(-1, 3)
    order = np.argsort(stamps_s)
    t_sorted = stamps_s[order]
    idx = np.clip(np.searchsorted(t_sorted, relations.stamps_s), 1, len(t_sorted) - 1)
    left_closer = (relations.stamps_s - t_sorted[idx - 1]) < (t_sorted[idx] - relations.stamps_s)
    nearest = np.where(left_closer, idx - 1, idx)
    ok = np.all(np.abs(t_sorted[nearest] - relations.stamps_s) <= stamp_tolerance_s, axis=1)
    k1, k2 = order[nearest[ok, 0]], order[nearest[ok, 1]]
    est = _between_many(poses[k1], poses[k2])  # p(t1)^-1 p(t2)
    rel = relations.T_t1_t2[ok]
    e = _between_many(rel, est)  # rel^-1 est  (rel^-1 = between(rel, identity))
    return RelationErrors(relations.stamps_s[ok], np.hypot(e[:, 0], e[:, 1]),
                          np.degrees(np.abs(wrap_angle(e[:, 2]))), int(np.sum(~ok)))

"""Place recognition that does not read the pose estimate: a Scan Context descriptor.

Kim & Kim, "Scan Context: egocentric spatial descriptor for place recognition within 3D point
cloud map", IROS 2018, adapted to a planar laser: the local map around a keyframe (its own scan
and the few before it, in its frame, so a 180-degree laser still covers most directions) is
binned on a polar grid of ``rings`` x ``sectors`` up to ``radius_m``; a cell is 1 if any point
falls in it. The **ring key** (fraction of occupied sectors per ring) is invariant to the
robot's heading and goes into a scipy cKDTree; the nearest ring keys are then compared with the
full descriptor under every column shift (the shift gives the relative yaw),

    d(D_q, D_c) = min_s 1 - (1/S) sum_k cos(D_q[:, k], D_c[:, k + s]),   yaw_c_q = s 2 pi / S.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree


@dataclass(frozen=True)
class PlaceMatch:
    """A database entry resembling the query: its id, descriptor distance and relative yaw
    of the query in the entry's frame [rad]."""

    key: int
    distance: float
    yaw_rad: float


def scan_context(points_xy: np.ndarray, rings: int, sectors: int, radius_m: float) -> np.ndarray:
    """(rings, sectors) binary polar occupancy of points in the descriptor's own frame."""
    pts = np.asarray(points_xy, float).reshape(-1, 2)
    r = np.hypot(pts[:, 0], pts[:, 1])
    keep = r < radius_m
    ring = (r[keep] / radius_m * rings).astype(int)
    sector = ((np.arctan2(pts[keep, 1], pts[keep, 0]) + np.pi) / (2 * np.pi) * sectors)
    sector = np.minimum(sector.astype(int), sectors - 1)
    desc = np.zeros((rings, sectors))
    desc[ring, sector] = 1.0
    return desc


def ring_key(desc: np.ndarray) -> np.ndarray:
    """Rotation-invariant key: fraction of occupied sectors in each ring."""
    return desc.mean(axis=1)


def shifted_distances(query: np.ndarray, candidates: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Scan Context distance of ``query`` (R, S) to each of ``candidates`` (K, R, S) under the
    best column shift; returns (distances (K,), shifts (K,)) (vectorised over K and shifts)."""
    S = query.shape[1]
    shifts = np.arange(S)
    cols = (np.arange(S)[None, :] + shifts[:, None]) % S  # (shift, k): column k + s
    q_norm = np.sqrt((query * query).sum(axis=0))  # (S,)
    c_norm = np.sqrt((candidates * candidates).sum(axis=1))[:, cols]  # (K, shift, S)
    # dot[n, s, k] = sum_r query[r, k] candidates[n, r, k + s]: one matrix product per pair of
    # columns, then gathered by shift
    all_dots = np.einsum("rk,nrl->nkl", query, candidates)  # (K, S_q, S_c)
    dot = all_dots[:, np.arange(S)[None, :], cols]  # (K, shift, S)
    both = (q_norm[None, None, :] > 0) & (c_norm > 0)
    cos = np.where(both, dot / np.maximum(q_norm[None, None, :] * c_norm, 1e-12), 0.0)
    n_cols = np.maximum(both.sum(axis=2), 1)  # columns occupied in both (Kim & Kim, eq. 2)
    dist = 1.0 - cos.sum(axis=2) / n_cols  # (K, shift)
    best = np.argmin(dist, axis=1)
    return dist[np.arange(len(dist)), best], best


class PlaceIndex:
    """Descriptors of earlier keyframes, searchable by ring key (the kd-tree is rebuilt lazily
    when entries were added since the last query)."""

    def __init__(self, rings: int, sectors: int, radius_m: float):
        self.rings, self.sectors, self.radius_m = rings, sectors, radius_m
        self.keys: list[int] = []
        self._descs: list[np.ndarray] = []
        self._ring_keys = np.zeros((0, rings))
        self._tree: cKDTree | None = None
        self._tree_size = 0

    def __len__(self) -> int:
        return len(self.keys)

    def describe(self, points_xy: np.ndarray) -> np.ndarray:
        return scan_context(points_xy, self.rings, self.sectors, self.radius_m)

    def add(self, key: int, desc: np.ndarray) -> None:
        self.keys.append(int(key))
        self._descs.append(desc)
        if len(self._ring_keys) < len(self.keys):  # amortised growth of the (n, rings) array
            grown = np.zeros((max(64, 2 * len(self._ring_keys)), self.rings))
            grown[:len(self._ring_keys)] = self._ring_keys
            self._ring_keys = grown
        self._ring_keys[len(self.keys) - 1] = ring_key(desc)

    def descriptor(self, key: int) -> np.ndarray | None:
        try:
            return self._descs[self.keys.index(int(key))]
        except ValueError:
            return None

    def query(self, desc: np.ndarray, neighbours: int, max_key: int) -> list[PlaceMatch]:
        """Entries with key <= ``max_key`` nearest in ring key, ranked by full distance."""
        n_old = int(np.searchsorted(np.asarray(self.keys), max_key, side="right"))
        if n_old == 0:
            return []
        if self._tree is None or self._tree_size != len(self.keys):
            self._tree = cKDTree(self._ring_keys[:len(self.keys)])
            self._tree_size = len(self.keys)
        # over-fetch, then keep only old-enough entries (keys are added in increasing order)
        k = min(len(self.keys), neighbours + len(self.keys) - n_old)
        _, idx = self._tree.query(ring_key(desc), k=k)
        idx = np.atleast_1d(idx)
        idx = idx[idx < n_old][:neighbours]
        if len(idx) == 0:
            return []
        dist, shift = shifted_distances(desc, np.stack([self._descs[i] for i in idx]))
        yaw = shift * (2 * np.pi / self.sectors)
        order = np.argsort(dist)
        return [PlaceMatch(self.keys[idx[o]], float(dist[o]), float(yaw[o])) for o in order]

    def distance_to(self, desc: np.ndarray, keys: np.ndarray,
                    neighbours: int | None = None) -> list[PlaceMatch]:
        """Full distances of the query to the given database keys (position-window candidates);
        with ``neighbours``, only to that many of them nearest in ring key (vectorised)."""
        pos = {k: n for n, k in enumerate(self.keys)}
        keys = [int(k) for k in keys if int(k) in pos]
        if not keys:
            return []
        if neighbours is not None and len(keys) > neighbours:
            rk = self._ring_keys[[pos[k] for k in keys]]
            d2 = ((rk - ring_key(desc)) ** 2).sum(axis=1)
            keys = [keys[n] for n in np.argpartition(d2, neighbours)[:neighbours]]
        dist, shift = shifted_distances(desc, np.stack([self._descs[pos[k]] for k in keys]))
        yaw = shift * (2 * np.pi / self.sectors)
        return [PlaceMatch(k, float(d), float(y)) for k, d, y in zip(keys, dist, yaw, strict=True)]

"""Probabilistic gap tracker: one Kalman filter per gap, persistence, split and merge (IV-B, C).

Each gap's state is its tangent point g = [x, y] (map frame) with covariance P, in a filterpy
``KalmanFilter`` with F = I and H = I:

    predict, eq. (4):  g_k|k-1 = g_k-1,  P_k|k-1 = P_k-1 + Gamma(g_k-1, m_k)
    update:            S = P + R,  K = P S^-1,  g += K (z - g),  P = (I - K) P

Life of a gap (persistence, N = confirm_after, M = disappear_after):

* an unexplained detection starts a *putative* gap; it is confirmed after N sightings and then
  gets its public id: ``appear(id, neighbours)``, neighbours = (the confirmed gap just clockwise
  of it, the one just anticlockwise) in the robot's bearing order;
* if, when it was born, it lay inside the loose gate of a confirmed gap that was itself detected
  (a row of A with two detections), its confirmation is instead ``split(parent -> a, b)``: the
  parent id ends, the parent's filter continues as a and the new one as b (new ids);
* a confirmed gap missed for M steps is ``disappear(id)``, unless in that step its loose gate
  held a detection assigned to another confirmed gap (a column of A with two gaps): then
  ``merge(u, t -> c)``, the survivor's filter continuing under the new id c.

A putative gap missed for M steps is dropped silently. Ids are never reused.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np
from filterpy.kalman import KalmanFilter

from gnt_slam.config import GapConfig
from gnt_slam.gaps.association import (
    Gates,
    mahalanobis_sq,
    nearest_neighbour_pairs,
    side_compatible,
)
from gnt_slam.gaps.gamma import gammas, round_like
from gnt_slam.gaps.types import EventKind, GapDetection, GapEvent, Side, TrackedGap
from gnt_slam.slam.point_map import PointMap

log = logging.getLogger(__name__)


@dataclass(eq=False)  # identity comparison: tracks are compared as objects
class _Track:
    kf: KalmanFilter
    side: Side
    detection: GapDetection  # the last associated detection (passable, depth)
    id: int | None = None  # public id, given on confirmation
    hits: int = 1
    misses: int = 0
    split_parent: _Track | None = None
    bearing_rad: float = 0.0
    gamma_m2: np.ndarray = field(default_factory=lambda: np.zeros((2, 2)))

    @property
    def confirmed(self) -> bool:
        return self.id is not None


@dataclass
class TrackerResult:
    step: int
    gaps: list[TrackedGap]  # confirmed gaps in cyclic bearing order from the robot heading
    events: list[GapEvent]
    detections: list[GapDetection]


class GapTracker:
    """``GapTracker(config.gaps, round_covariance=False).update(step, T, point_map, dets)``."""

    def __init__(self, config: GapConfig, round_covariance: bool = False):
        self.config = config
        self.round_covariance = round_covariance
        self.gates = Gates.from_probabilities(
            config.gate_probability, config.loose_gate_probability
        )
        self.R = np.eye(2) * config.measurement_sigma_m**2
        self.tracks: list[_Track] = []
        self._next_id = 1
        self.last_d2 = np.zeros((0, 0))  # inspectable: this step's d^2 and matrix A
        self.last_A = np.zeros((0, 0), dtype=bool)
        self._heading_rad = 0.0

    def update(
        self,
        step: int,
        T_map_robot: np.ndarray,
        point_map: PointMap,
        detections: list[GapDetection],
    ) -> TrackerResult:
        T_map_robot = np.asarray(T_map_robot, dtype=float)
        # 1. predict every gap with the map-shaped motion model, eq. (4)
        self._predict(point_map)
        # 2. chi-square distances, nearest-neighbour pairs and the association matrix A
        d2 = self._distances(detections)
        self.last_d2, self.last_A = d2, d2 < self.gates.loose
        pairs = self._assign(d2)
        # 3. Kalman update of the associated gaps
        for t, d in pairs.items():
            self._correct(self.tracks[t], detections[d])
        self._update_bearings(T_map_robot)
        # 4. unexplained detections start putative gaps (split candidates remembered)
        born = self._spawn(detections, pairs)
        # 5. missed gaps: merge, disappear, or drop putatives
        events = self._handle_misses(step, pairs)
        self.tracks += born
        # 6. confirmation: appear or split; then report in bearing order
        self._update_bearings(T_map_robot)
        events += self._confirm(step)
        return TrackerResult(step, self.confirmed_gaps(), events, list(detections))

    # --- filter steps ------------------------------------------------------------------------

    def _predict(self, point_map: PointMap) -> None:
        cfg = self.config
        if not self.tracks:
            return
        G_all = gammas(point_map, np.array([t.kf.x for t in self.tracks]), cfg.knn_n,
                       cfg.knn_radius_m, cfg.gamma_major_scale, cfg.gamma_floor_m2)
        for track, G in zip(self.tracks, G_all, strict=True):
            track.gamma_m2 = round_like(G) if self.round_covariance else G
            track.kf.predict(Q=track.gamma_m2)  # P = P + Gamma (F = I)

    def _correct(self, track: _Track, detection: GapDetection) -> None:
        track.kf.update(np.asarray(detection.tangent_xy, dtype=float))
        track.detection = detection
        track.hits += 1
        track.misses = 0

    def _new_filter(self, xy: np.ndarray) -> KalmanFilter:
        kf = KalmanFilter(dim_x=2, dim_z=2)
        kf.x = np.asarray(xy, dtype=float).copy()
        kf.F = np.eye(2)
        kf.H = np.eye(2)
        kf.R = self.R.copy()
        kf.P = self.R.copy()  # a first sighting is as certain as the measurement
        return kf

    # --- association -------------------------------------------------------------------------

    def _distances(self, detections: list[GapDetection]) -> np.ndarray:
        if not self.tracks or not detections:
            return np.full((len(self.tracks), len(detections)), np.inf)
        means_xy = np.array([t.kf.x for t in self.tracks])
        S = np.array([t.kf.P for t in self.tracks]) + self.R  # S = H P H' + R
        det_xy = np.array([d.tangent_xy for d in detections], dtype=float)
        d2 = mahalanobis_sq(means_xy, S, det_xy)
        same_side = side_compatible([t.side for t in self.tracks], [d.side for d in detections])
        return np.where(same_side, d2, np.inf)

    def _assign(self, d2: np.ndarray) -> dict[int, int]:
        """Confirmed gaps take their nearest neighbours first, putatives share what is left."""
        pairs: dict[int, int] = {}
        confirmed = np.array([t.confirmed for t in self.tracks], dtype=bool)
        for group in (np.flatnonzero(confirmed), np.flatnonzero(~confirmed)):
            free = np.setdiff1d(np.arange(d2.shape[1]), list(pairs.values()))
            if len(group) == 0 or len(free) == 0:
                continue
            for r, c in nearest_neighbour_pairs(d2[np.ix_(group, free)], self.gates.nn):
                pairs[int(group[r])] = int(free[c])
        return pairs

    # --- life cycle --------------------------------------------------------------------------

    def _handle_misses(self, step: int, pairs: dict[int, int]) -> list[GapEvent]:
        owner = {d: t for t, d in pairs.items() if self.tracks[t].confirmed}
        events: list[GapEvent] = []
        removed: set[int] = set()
        for u, track in enumerate(self.tracks):
            if u in pairs:
                continue
            track.misses += 1
            if track.misses < self.config.disappear_after:
                continue
            removed.add(u)
            if not track.confirmed:
                continue
            partner = self._merge_partner(u, owner, removed)
            if partner is None:
                events.append(GapEvent(EventKind.DISAPPEAR, step, before=(track.id,)))
                continue
            before = self._bearing_sorted([track, partner])
            partner.id = self._take_id()
            events.append(GapEvent(EventKind.MERGE, step, before=before, after=(partner.id,)))
        self.tracks = [t for i, t in enumerate(self.tracks) if i not in removed]
        return events

    def _merge_partner(self, u: int, owner: dict[int, int], removed: set[int]) -> _Track | None:
        """The confirmed gap owning a detection inside u's loose gate (best d^2), if any."""
        cols = [d for d in np.flatnonzero(self.last_A[u]) if d in owner and owner[d] not in removed]
        if not cols:
            return None
        best = min(cols, key=lambda d: self.last_d2[u, d])
        return self.tracks[owner[best]]

    def _spawn(self, detections: list[GapDetection], pairs: dict[int, int]) -> list[_Track]:
        born: list[_Track] = []
        used = set(pairs.values())
        assigned_confirmed = [t for t in pairs if self.tracks[t].confirmed]
        for d, det in enumerate(detections):
            if d in used:
                continue
            track = _Track(self._new_filter(det.tangent_xy), Side(det.side), det)
            rows = [t for t in assigned_confirmed if self.last_A[t, d]]
            if rows:
                track.split_parent = self.tracks[min(rows, key=lambda t: self.last_d2[t, d])]
            born.append(track)
        return born

    def _confirm(self, step: int) -> list[GapEvent]:
        events: list[GapEvent] = []
        ready = [t for t in self.tracks if not t.confirmed and t.hits >= self.config.confirm_after]
        for track in sorted(ready, key=self._bearing_key):
            parent = track.split_parent
            if parent is not None and parent.confirmed and parent.misses == 0 and (
                parent in self.tracks
            ):
                old_id = parent.id
                parent.id, track.id = self._take_id(), self._take_id()
                after = self._bearing_sorted([parent, track])
                events.append(GapEvent(EventKind.SPLIT, step, before=(old_id,), after=after))
                continue
            track.id = self._take_id()
            events.append(
                GapEvent(EventKind.APPEAR, step, after=(track.id,),
                         neighbours=self._neighbours(track))
            )
        for e in events:
            log.debug("step %d: %s %s -> %s", step, e.kind.value, e.before, e.after)
        return events

    def _neighbours(self, track: _Track) -> tuple[int | None, int | None]:
        """(clockwise, anticlockwise) confirmed neighbours of a gap in cyclic bearing order."""
        ring = [t for t in sorted(self.tracks, key=self._bearing_key) if t.confirmed]
        if len(ring) < 2:
            return (None, None)
        i = ring.index(track)
        return (ring[i - 1].id, ring[(i + 1) % len(ring)].id)

    # --- bookkeeping -------------------------------------------------------------------------

    def _take_id(self) -> int:
        self._next_id += 1
        return self._next_id - 1

    def _update_bearings(self, T_map_robot: np.ndarray) -> None:
        self._heading_rad = float(T_map_robot[2])
        for t in self.tracks:
            rel = t.kf.x - T_map_robot[:2]
            t.bearing_rad = float(np.arctan2(rel[1], rel[0]))

    def _bearing_key(self, track: _Track) -> float:
        """Bearing relative to the heading in [0, 2 pi): the sensor's anticlockwise order."""
        return (track.bearing_rad - self._heading_rad) % (2.0 * np.pi)

    def _bearing_sorted(self, tracks: list[_Track]) -> tuple[int, ...]:
        return tuple(t.id for t in sorted(tracks, key=self._bearing_key))

    def confirmed_gaps(self) -> list[TrackedGap]:
        """The confirmed gaps as :class:`TrackedGap` in cyclic bearing order (copies)."""
        ring = sorted((t for t in self.tracks if t.confirmed), key=self._bearing_key)
        return [
            TrackedGap(
                id=t.id, mean_xy=t.kf.x.copy(), cov=t.kf.P.copy(), side=t.side,
                bearing_rad=t.bearing_rad, passable=t.detection.passable,
                depth_m=t.detection.depth_m,
            )
            for t in ring
        ]

    @property
    def putative_count(self) -> int:
        return sum(not t.confirmed for t in self.tracks)

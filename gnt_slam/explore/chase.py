"""Which open leaf of the Gap Navigation Tree to chase next: the chase policy.

The paper chases "a" non-primitive leaf until it disappears. Which one matters for the path a
robot drives; the policy here is five named rules, each one switchable (an ablation):

1. **utility** -- a leaf's value is the unseen area its gap hides over the path cost to its
   viewpoint, ``U = A / (L + L0)`` (next-best-view gain over cost, Gonzalez-Banos & Latombe,
   IJRR 2002), ``L0`` the viewpoint offset so a leaf at the robot's feet is not infinitely
   good. Off: the cheapest leaf by path (nearest-first).
2. **depth-first** -- the tree is a depth-first structure: the leaves that descend from the
   chase in progress (its gap split, or gaps merged into it) are finished before the robot
   crosses the building for another branch.
3. **tour** -- the order of the open leaves is planned as a short open tour from the robot
   (greedy nearest neighbour, then 2-opt; the robot-to-leaf legs are planner path costs, the
   leaf-to-leaf legs straight lines stretched by the legs' median detour), and the first leaf
   of the tour is chased (Kulich et al., "On distance utility in the exploration task",
   ICRA 2011: a TSP order beats greedy goal choice). The tour runs over the ``tour_candidates``
   best leaves; with ``tour_nearest`` also over as many nearest by path (a small target
   beside the robot never ranks among the best by utility, yet skipping it costs a return trip
   at the end). Measured on the 37 worlds x 3 seeds: whole path -1.4 %, finish overhead
   1.20 -> 1.17, but path to 95 % +3.0 % (GNT/frontier median 0.972 -> 1.008): off.
   The tour's measure (``tour_objective``) is its length, or its gain-weighted mean arrival
   (the weighted minimum latency problem: Blum et al., "The minimum latency problem", STOC
   1994 -- each stop's gain counts from when it is reached, so the high-value stops come
   first instead of at whichever end makes the path shortest), or the sum of both. Neither
   alternative beat the length on the 37 worlds (README, "The tour's measure"): off.
4. **room first** -- the targets whose goals lie in the robot's room (``explore.rooms``) are
   finished before any elsewhere (Holz et al., ISR/ROBOTIK 2010: a robot that explores the
   room it stands in before leaving drives less).
5. **hysteresis** -- a chase in progress is kept unless another leaf scores more than
   ``1 + hysteresis`` times as well, so two similar leaves do not trade places every step; a
   frontier goal in progress too, also when it is weighed again at explore_lite's planning
   rate (``explore.gnt_strategy``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from gnt_slam.config import ChaseConfig


@dataclass(frozen=True)
class Candidate:
    gap_id: int
    goal_xy: np.ndarray  # the viewpoint past the tangent point (map frame)
    cost_m: float  # planner path length to the viewpoint
    unseen_m2: float  # unknown area the gap hides
    in_branch: bool = False  # descends from the chase in progress
    in_room: bool = False  # its goal lies in the robot's room (explore.rooms)


class ChasePolicy:
    def __init__(self, config: ChaseConfig, offset_m: float):
        self.config = config
        self.offset_m = offset_m  # L0 of the utility

    def score(self, c: Candidate) -> float:
        gain = c.unseen_m2 if self.config.utility else 1.0
        return gain / (c.cost_m + self.offset_m)

    def choose(
        self, candidates: list[Candidate], current_id: int | None, robot_xy: np.ndarray
    ) -> Candidate | None:
        """The leaf to chase now (None when no candidate is reachable)."""
        pool = [c for c in candidates if np.isfinite(c.cost_m)]
        if not pool:
            return None
        if self.config.depth_first and any(c.in_branch for c in pool):
            pool = [c for c in pool if c.in_branch]
        if self.config.room_first and any(c.in_room for c in pool):
            pool = [c for c in pool if c.in_room]
        ranked = sorted(pool, key=self.score, reverse=True)
        best = ranked[0]
        if self.config.tour and len(ranked) >= 3:
            k = self.config.tour_candidates
            nearest = sorted(ranked[k:], key=lambda c: c.cost_m)[:k] if (
                self.config.tour_nearest) else []
            stops = ranked[:k] + nearest
            gains_m2 = np.array([c.unseen_m2 for c in stops])
            best = stops[tour_order(stops, robot_xy, gains_m2, self.config.tour_objective)[0]]
        current = next((c for c in pool if c.gap_id == current_id), None)
        keep = current is not None and best.gap_id != current_id and (
            self.score(best) <= (1.0 + self.config.hysteresis) * self.score(current))
        if keep:
            return current
        return best


def tour_order(candidates: list[Candidate], robot_xy: np.ndarray,
               gains_m2: np.ndarray | None = None, objective: str = "length") -> list[int]:
    """Indices of ``candidates`` in the order of a short open tour from the robot, by
    ``objective``: ``length``, the shortest; ``latency``, the least gain-weighted mean arrival
    (:func:`_latency`; ``gains_m2`` per stop, equal if None); ``both``, the least sum of the
    two (metres each: how soon the gains come in, and how soon the tour ends)."""
    goals = np.array([c.goal_xy for c in candidates], dtype=float)
    legs_m = np.array([c.cost_m for c in candidates], dtype=float)
    straight_m = np.maximum(np.hypot(*(goals - np.asarray(robot_xy)[:2]).T), 1e-6)
    detour = max(1.0, float(np.median(legs_m / straight_m)))
    between_m = detour * np.hypot(*(goals[:, None, :] - goals[None, :, :]).transpose(2, 0, 1))
    n = len(candidates)
    # node 0 is the robot; D[0, i + 1] = planner leg, D[i + 1, j + 1] = stretched straight line
    D = np.zeros((n + 1, n + 1))
    D[0, 1:] = D[1:, 0] = legs_m
    D[1:, 1:] = between_m
    if objective == "length":
        return [k - 1 for k in _two_opt(_greedy(D), lambda o: _path_m(D, o))]
    gains_m2 = np.ones(n) if gains_m2 is None else np.asarray(gains_m2, dtype=float)
    # each stop's share of the gain (node 0, the robot, has none)
    w = np.concatenate([[0.0], gains_m2]) / max(float(gains_m2.sum()), 1e-12)

    def cost(order: list[int]) -> float:
        latency_m = _latency(D, w, order)
        return latency_m + _path_m(D, order) if objective == "both" else latency_m

    orders = [_two_opt(start, cost) for start in (_greedy(D, w), _greedy(D))]
    return [k - 1 for k in min(orders, key=cost)]


def _greedy(D: np.ndarray, w: np.ndarray | None = None) -> list[int]:
    """Nearest next stop; with weights ``w``, the best weight per leg length (Smith's ratio
    rule for the weighted sum of completion times, 1956)."""
    todo, order, at = set(range(1, len(D))), [], 0
    while todo:
        if w is None:
            at = min(todo, key=lambda k: D[at, k])
        else:
            at = max(todo, key=lambda k, a=at: w[k] / (D[a, k] + 1e-6))
        order.append(at)
        todo.remove(at)
    return order


def _latency(D: np.ndarray, w: np.ndarray, order: list[int]) -> float:
    """Sum over the stops of weight x path length until the stop is reached (the weighted
    minimum latency of the open tour: each stop's gain counts from when it is reached)."""
    route = np.array([0, *order])
    arrival_m = np.cumsum(D[route[:-1], route[1:]])
    return float(w[route[1:]] @ arrival_m)


def _path_m(D: np.ndarray, order: list[int]) -> float:
    route = [0, *order]
    return float(sum(D[a, b] for a, b in zip(route[:-1], route[1:], strict=True)))


def _two_opt(order: list[int], cost: Callable[[list[int]], float]) -> list[int]:
    """Reverse segments of the open path while that lowers ``cost`` (Croes 1958)."""
    best, best_m = list(order), cost(order)
    improved = True
    while improved:
        improved = False
        for i in range(len(best) - 1):
            for j in range(i + 1, len(best)):
                trial = best[:i] + best[i : j + 1][::-1] + best[j + 1 :]
                trial_m = cost(trial)
                if trial_m < best_m - 1e-9:
                    best, best_m, improved = trial, trial_m, True
    return best


@dataclass
class Chase:
    """The chase in progress: which leaf, since when, and where its viewpoint sits."""

    target: int | None = None
    start_step: int = 0
    pushes: int = 0  # times the viewpoint was moved further round a gap that stayed
    goal_offset: np.ndarray | None = None  # viewpoint relative to the tangent point

"""Injected false loop closures (issue 14): a front end that is confidently wrong.

Perceptual aliasing (two corridors that look alike) gives a scan matcher a tight, wrong match;
here it is made on purpose. At ``false_closures`` keyframes drawn (seeded) from
[first, first + span), a closure from an older keyframe i (at least ``min_separation`` back)
to the new keyframe j is injected through :meth:`SlamMapper.inject_closure`, exactly as if the
loop closer had verified it: the robot's own estimate of T_i_j composed with an error of
``false_closure_error_m`` in a seeded direction and +-``false_closure_error_rad``, claiming the
covariance diag(sigma_m^2, sigma_m^2, sigma_rad^2). Mappers without a back end (odometry,
ground truth) get none. The back end's response is read back with :meth:`response`.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from gnt_slam.config import EventFaultsConfig
from gnt_slam.geometry import between, compose

log = logging.getLogger(__name__)

DOWN_WEIGHTED_BELOW = 0.5  # robust weight under which a kept closure counts as down-weighted


@dataclass(frozen=True)
class InjectedClosure:
    i: int
    j: int
    T_i_j: np.ndarray


class FalseClosureInjector:
    """FalseClosureInjector(config.sim.faults.events, rng).after_update(mapper, keyframe_added)."""

    def __init__(self, config: EventFaultsConfig, rng: np.random.Generator):
        self.config = config
        self.rng = rng
        n = min(config.false_closures, config.false_closure_span_keyframes)
        drawn = rng.choice(config.false_closure_span_keyframes, size=n, replace=False) if n else []
        self.planned_keyframes = {int(k) + config.false_closure_first_keyframe for k in drawn}
        self.injected: list[InjectedClosure] = []

    def after_update(self, mapper, keyframe_added: bool) -> None:
        """Inject the planned closure if the mapper just added a planned keyframe."""
        inject = getattr(mapper, "inject_closure", None)
        if not keyframe_added or inject is None:
            return
        c, j = self.config, len(mapper.keyframes) - 1
        if j not in self.planned_keyframes or j < c.false_closure_min_separation:
            return
        i = int(self.rng.integers(0, j - c.false_closure_min_separation + 1))
        T_i_j_est = between(mapper.keyframes[i].T_map_robot, mapper.keyframes[j].T_map_robot)
        bearing = self.rng.uniform(-np.pi, np.pi)
        error = np.array([c.false_closure_error_m * np.cos(bearing),
                          c.false_closure_error_m * np.sin(bearing),
                          c.false_closure_error_rad * self.rng.choice([-1.0, 1.0])])
        T_i_j = compose(T_i_j_est, error)
        covariance = np.diag([c.false_closure_sigma_m**2, c.false_closure_sigma_m**2,
                              c.false_closure_sigma_rad**2])
        log.info("injecting a false closure %d -> %d, %s off", i, j, error)
        inject(i, j, T_i_j, covariance)
        self.injected.append(InjectedClosure(i, j, T_i_j))

    def response(self, mapper) -> dict:
        """How the back end treated the injected closures at its final estimate: rejected
        (dropped by the batch GNC's chi-square gate), down-weighted (kept with a robust weight
        below DOWN_WEIGHTED_BELOW) or effective (pulling the graph)."""
        weights = [mapper.loop_weight(c.i, c.j) for c in self.injected]
        rejected = sum(w is None for w in weights)
        down = sum(w is not None and w < DOWN_WEIGHTED_BELOW for w in weights)
        return {
            "injected": len(self.injected),
            "rejected": rejected,
            "down_weighted": down,
            "effective": len(self.injected) - rejected - down,
            "weights": [None if w is None else round(w, 4) for w in weights],
        }

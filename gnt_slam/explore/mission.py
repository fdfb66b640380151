"""The mission loop: sim -> mapper -> gap tracker -> strategy (GNT or frontier) -> planner -> sim.

This module is the wiring between the ground-truth side (simulator, coverage) and the robot
side. Only the simulator observation's scan and odometry reach the robot; the true pose goes
to the coverage evaluation (and, for the ``ground-truth`` ablation, in place of odometry).
"""

from __future__ import annotations

import logging
import math
import time
from collections import defaultdict
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np

from gnt_slam.config import GntSlamConfig
from gnt_slam.eval.coverage import CoverageTracker
from gnt_slam.explore.base import Decision, DecisionContext, Strategy
from gnt_slam.explore.frontier_strategy import FrontierStrategy
from gnt_slam.explore.gnt_strategy import GntStrategy
from gnt_slam.explore.recorder import MissionRecorder, Snapshot, StepRecord
from gnt_slam.gaps.tracker import GapTracker
from gnt_slam.gaps.visibility import GapDetector
from gnt_slam.planning.navigator import Navigator, NavStatus
from gnt_slam.planning.occupancy import GridBuilder
from gnt_slam.sim import Simulator
from gnt_slam.slam import make_mapper
from gnt_slam.world import World

log = logging.getLogger(__name__)

STAGES = ("sim", "slam", "gaps", "gnt", "planning")


def make_strategy(name: str, config: GntSlamConfig) -> Strategy:
    if name == "gnt":
        fallback = config.frontier if config.gnt.frontier_fallback else None
        return GntStrategy(
            config.gnt, config.gaps, config.planning, config.sim.robot.radius_m, fallback
        )
    if name == "frontier":
        return FrontierStrategy(config.frontier, config.planning)
    raise ValueError(f"unknown strategy {name!r}")


@dataclass
class MissionState:
    step: int = 0
    terminated: str | None = None
    gap_events: dict[str, int] = field(default_factory=lambda: defaultdict(int))
    timing_ms: dict[str, list[float]] = field(default_factory=lambda: defaultdict(list))


class Mission:
    """One exploration run of a strategy with a mapper in a world."""

    def __init__(
        self, world: World, config: GntSlamConfig, recorder: MissionRecorder | None = None
    ):
        self.world = world
        self.config = config
        ex = config.explore
        self.sim = Simulator(world, config.sim, seed=config.seed)
        self.coverage = CoverageTracker(world, config.sim.laser, ex.coverage_resolution_m)
        self.mapper = make_mapper(ex.mapping, config.slam, config.sim.laser.max_range_m)
        robot_radius_m = config.sim.robot.radius_m
        self.grid_builder = GridBuilder(
            config.planning, config.sim.laser.max_range_m, robot_radius_m
        )
        self.detector = GapDetector(config.gaps, robot_radius_m)
        self.tracker = GapTracker(config.gaps, round_covariance=ex.round_covariance)
        self.nav = Navigator(config.planning, config.sim.robot)
        self.strategy = make_strategy(ex.strategy, config)
        self.recorder = recorder or MissionRecorder()
        self.state = MissionState()
        self.grid = None
        self.gap_result = None
        self._nav_status = NavStatus.IDLE
        self._obs = self.sim.reset()
        robot = config.sim.robot
        self._spin_steps = (
            math.ceil(2 * math.pi / (robot.max_omega_radps * config.sim.dt_s))
            if ex.look_around
            else 0
        )

    @contextmanager
    def _timed(self, stage: str):
        t0 = time.perf_counter()
        yield
        self.state.timing_ms[stage].append(1e3 * (time.perf_counter() - t0))

    def step(self) -> Decision:
        """One control step; returns the strategy's decision."""
        obs, k = self._obs, self.state.step
        # 1. evaluation only: what the true laser saw from the true pose
        self.coverage.update(obs.T_world_robot)
        # 2. map: scan + odometry (a perfect odometer for the ground-truth ablation)
        with self._timed("slam"):
            odom = (
                obs.T_world_robot
                if self.config.explore.mapping == "ground-truth"
                else obs.T_odom_robot
            )
            self.mapper.update(obs.scan, odom)
            T_map_robot = self.mapper.T_map_robot
        with self._timed("planning"):
            self.grid = self.grid_builder.update(self.mapper)
        # 3. gaps from the estimated pose and the point map
        gaps, events = [], []
        if self.strategy.uses_gaps:
            with self._timed("gaps"):
                detections = self.detector.detect(T_map_robot, self.mapper.point_map)
                self.gap_result = self.tracker.update(
                    k, T_map_robot, self.mapper.point_map, detections
                )
                gaps, events = self.gap_result.gaps, self.gap_result.events
                for e in events:
                    self.state.gap_events[e.kind.value] += 1
        # 4. the strategy chooses a goal (after a first look around: the laser sees 180 degrees)
        if k < self._spin_steps:
            self._record(k, obs, T_map_robot, Decision(None, target="look around"))
            with self._timed("sim"):
                self._obs = self.sim.step(0.0, self.config.sim.robot.max_omega_radps)
            self.state.step += 1
            return Decision(None, target="look around")
        with self._timed("gnt"):
            ctx = DecisionContext(
                step=k,
                T_map_robot=T_map_robot,
                grid=self.grid,
                nav_status=self._nav_status,
                path_cost=lambda xy: self.nav.path_cost_from(T_map_robot, self.grid)(xy),
                is_blacklisted=self.nav.is_blacklisted,
                dist_field=lambda: self.nav.distance_field(T_map_robot, self.grid),
                gaps=gaps,
                events=events,
            )
            decision = self.strategy.decide(ctx)
        # 5. plan and follow a path to the goal
        with self._timed("planning"):
            v_mps, omega_radps = 0.0, 0.0
            if decision.goal_xy is not None:
                self.nav.set_goal(decision.goal_xy)
                cmd = self.nav.step(T_map_robot, self.grid, self.config.sim.dt_s)
                v_mps, omega_radps, self._nav_status = cmd.v_mps, cmd.omega_radps, cmd.status
        self._record(k, obs, T_map_robot, decision)
        # 6. act
        with self._timed("sim"):
            self._obs = self.sim.step(v_mps, omega_radps)
        self.state.step += 1
        return decision

    def _record(self, k: int, obs, T_map_robot: np.ndarray, decision: Decision) -> None:
        rec = self.recorder
        rec.steps.append(
            StepRecord(
                step=k,
                t_s=obs.t_s,
                T_world_robot=obs.T_world_robot.copy(),
                T_odom_robot=obs.T_odom_robot.copy(),
                T_map_robot=T_map_robot.copy(),
                coverage=self.coverage.coverage,
                path_length_m=self.sim.path_length_m,
                target=decision.target,
                goal_xy=decision.goal_xy,
            )
        )
        if rec.wants_snapshot(k) or decision.done:
            rec.snapshots.append(self.snapshot(k, T_map_robot, decision))

    def snapshot(self, k: int, T_map_robot: np.ndarray, decision: Decision) -> Snapshot:
        tree = getattr(self.strategy, "tree", None)
        chased = getattr(self.strategy, "target", None)
        return Snapshot(
            step=k,
            T_map_robot=T_map_robot.copy(),
            points_map_xy=self.mapper.point_map.points_xy.copy(),
            trajectory_map_xy=np.array([r.T_map_robot[:2] for r in self.recorder.steps]),
            gaps=list(self.gap_result.gaps) if self.gap_result else [],
            detections=list(self.gap_result.detections) if self.gap_result else [],
            tree=tree.to_node_link() if tree is not None else None,
            target=decision.target,
            chased_id=chased,
        )

    def run(self, max_steps: int, on_step=None) -> str:
        """Run until the strategy is done, the step cap, a stuck robot, or Ctrl-C."""
        try:
            while self.state.step < max_steps:
                decision = self.step()
                if on_step is not None:
                    on_step(self)
                if decision.done:
                    self.state.terminated = "complete" if decision.complete else "stuck"
                    break
            else:
                self.state.terminated = "max_steps"
        except KeyboardInterrupt:
            log.warning("interrupted at step %d", self.state.step)
            self.state.terminated = "interrupted"
        return self.state.terminated

    def median_timing_ms(self) -> dict[str, float]:
        return {
            s: float(np.median(self.state.timing_ms[s])) if self.state.timing_ms[s] else 0.0
            for s in STAGES
        }

    @property
    def sim_time_s(self) -> float:
        return self.state.step * self.config.sim.dt_s

    def path_length_to(self, fraction: float) -> float | None:
        for r in self.recorder.steps:
            if r.coverage >= fraction - 1e-12:
                return r.path_length_m
        return None

    def coverage_curve(self, max_points: int = 200) -> list[list[float]]:
        steps = self.recorder.steps
        idx = np.unique(np.linspace(0, len(steps) - 1, min(max_points, len(steps))).astype(int))
        return [[round(steps[i].path_length_m, 3), round(steps[i].coverage, 5)] for i in idx]


def ate_rmse(estimated_xy: np.ndarray, true_xy: np.ndarray) -> float:
    if len(true_xy) == 0:
        return math.nan
    return float(np.sqrt(np.mean(np.sum((estimated_xy - true_xy) ** 2, axis=1))))

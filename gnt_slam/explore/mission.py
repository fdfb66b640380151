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
from gnt_slam.explore.fault_injection import FalseClosureInjector
from gnt_slam.explore.frontier_strategy import FrontierStrategy
from gnt_slam.explore.gnt_strategy import GntStrategy
from gnt_slam.explore.recorder import MissionRecorder, Snapshot, StepRecord
from gnt_slam.gaps.tracker import GapTracker
from gnt_slam.gaps.visibility import GapDetector
from gnt_slam.geometry import between, transform_points
from gnt_slam.planning.grid_builder import GridBuilder
from gnt_slam.planning.navigator import Navigator, NavStatus
from gnt_slam.sim import Simulator
from gnt_slam.slam import make_mapper
from gnt_slam.world import World

log = logging.getLogger(__name__)

STAGES = ("sim", "eval", "slam", "gaps", "gnt", "planning", "record")  # timed per step


def make_strategy(name: str, config: GntSlamConfig) -> Strategy:
    if name == "gnt":
        fallback = config.frontier if config.gnt.frontier_fallback else None
        return GntStrategy(
            config.gnt, config.gaps, config.planning, config.sim.robot.radius_m, fallback,
            chase_timeout_steps=math.ceil(config.gnt.chase_timeout_s / config.sim.dt_s),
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
        # a raster world is covered at its own resolution (DESIGN.md), polygons at the config's
        coverage_res_m = None if world.raster is not None else ex.coverage_resolution_m
        self.coverage = CoverageTracker(world, config.sim.laser, coverage_res_m,
                                        raycaster=self.sim.raycaster,
                                        memory_budget_mib=ex.memory_budget_mib)
        self.mapper = make_mapper(ex.mapping, config.slam, config.sim.laser.max_range_m)
        robot_radius_m = config.sim.robot.radius_m
        self.grid_builder = GridBuilder(
            config.planning, config.sim.laser.max_range_m, robot_radius_m,
            range_sigma_m=config.sim.laser.range_noise_std_m,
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
        # the coverage's fan of true rays is cast with each scan (one call, the same ranges)
        self.sim.eval_fan_rad = self.coverage.ray_angles_rad
        self._obs = self.sim.reset()
        self.false_closures = FalseClosureInjector(config.sim.faults.events,
                                                   self.sim.fault_rng["closures"])
        self.loop_closure_steps: list[int] = []  # steps at which the mapper accepted a closure
        self._last_scan = (self._obs.scan, self._obs.T_odom_robot)  # the latest with readings
        self._last_command = (0.0, 0.0)
        self.odometry_path_m = 0.0  # distance the robot's own odometry says it drove
        self.exploration_path_m: float | None = None  # true path when exploration ended
        self.return_home_path_m = 0.0
        self.returned_home = False
        self._step_ms: dict[str, float] = defaultdict(float)
        self._pricing: tuple[object, np.ndarray] | None = None  # (grid, pose targets priced from)
        robot = config.sim.robot
        self._spin_steps = (
            math.ceil(2 * math.pi / (robot.max_omega_radps * config.sim.dt_s))
            if ex.look_around
            else 0
        )

    @contextmanager
    def _timed(self, stage: str):
        """Add the block's time to this step's total for ``stage`` (one entry per step)."""
        t0 = time.perf_counter()
        yield
        self._step_ms[stage] += 1e3 * (time.perf_counter() - t0)

    def _flush_timing(self) -> None:
        """One entry per stage per step (0 for a stage the step skipped), and the step total."""
        for stage in STAGES:
            self.state.timing_ms[stage].append(self._step_ms.get(stage, 0.0))
        self.state.timing_ms["step"].append(sum(self._step_ms.values()))
        self._step_ms = defaultdict(float)

    def step(self) -> Decision:
        """One control step: sense and map, track gaps, decide, act; returns the decision."""
        return self._step_with(None)

    def _step_with(self, fixed: Decision | None) -> Decision:
        """One control step; ``fixed`` replaces the strategy's decision (driving home)."""
        obs, k = self._obs, self.state.step
        T_map_robot = self._map(obs)
        gaps, events = self._track_gaps(k, T_map_robot)
        if fixed is not None:
            decision = fixed
            command = self._navigate(T_map_robot, decision)
        elif k < self._spin_steps:  # a first look around: the laser sees 180 degrees
            decision, command = Decision(None, target="look around"), self._look_around
        else:
            decision = self._decide(k, T_map_robot, gaps, events)
            command = self._navigate(T_map_robot, decision)
        with self._timed("record"):
            self._record(k, obs, T_map_robot, decision)
        with self._timed("sim"):
            self._obs = self.sim.step(*command)
        self._last_command = command
        odom_step_xy = self._obs.T_odom_robot[:2] - obs.T_odom_robot[:2]
        self.odometry_path_m += float(np.hypot(*odom_step_xy))
        self._flush_timing()
        self.state.step += 1
        return decision

    @property
    def _look_around(self) -> tuple[float, float]:
        return 0.0, self.config.sim.robot.max_omega_radps

    def _map(self, obs) -> np.ndarray:
        """Evaluation sees the true pose; the mapper gets the scan and odometry (a perfect
        odometer for the ground-truth ablation). Returns the pose estimate."""
        with self._timed("eval"):
            self.coverage.update(obs.T_world_robot, obs.eval_ranges_m)
        with self._timed("slam"):
            ground_truth = self.config.explore.mapping == "ground-truth"
            closures_before = self.mapper.stats.loop_closures_accepted
            added = self.mapper.update(obs.scan,
                                       obs.T_world_robot if ground_truth else obs.T_odom_robot)
            self.false_closures.after_update(self.mapper, added)
            if self.mapper.stats.loop_closures_accepted > closures_before:
                self.loop_closure_steps.append(self.state.step)
            T_map_robot = self.mapper.T_map_robot
        with self._timed("planning"):
            if obs.collided:  # the bumper: a reading of the robot's own, not the true world
                self.grid_builder.add_contact(T_map_robot, forward=self._last_command[0] >= 0.0)
                if self._last_command[0] >= 0.0:  # blocked going forward: back away
                    self.nav.bumped()
            self.grid = self.grid_builder.update(self.mapper)
        return T_map_robot

    def _track_gaps(self, k: int, T_map_robot: np.ndarray) -> tuple[list, list]:
        """Gaps of the point map seen from the estimated pose (for strategies that use them)."""
        if not self.strategy.uses_gaps:
            return [], []
        with self._timed("gaps"):
            point_map = self.mapper.point_map
            detections = self.detector.detect(T_map_robot, point_map)
            self.gap_result = self.tracker.update(k, T_map_robot, point_map, detections)
        for e in self.gap_result.events:
            self.state.gap_events[e.kind.value] += 1
        return self.gap_result.gaps, self.gap_result.events

    def _pricing_pose(self, T_map_robot: np.ndarray) -> np.ndarray:
        """Where a strategy's targets are priced from: the robot's pose at the first decision
        on the grid it plans on. Targets are priced once per map, as explore_lite prices its
        frontiers once per planning cycle on that cycle's costmap, and the lengths carried to
        the robot's position of now to first order (Navigator.path_cost_from): between two
        grids (a keyframe's travel) the robot's own motion changes every target's path length
        by at most the length of that motion, while a new Dijkstra from each cell the robot
        enters was the largest cost of a decision (on uol_bl two of three steps ran one over
        most of the building). Priced from the old pose alone, the 37 worlds x seeds 0-5 drove
        1.0 % more to 95 % coverage (mean log ratio, t = 1.8) and 1.2 % more in all; carried,
        as much as without (-0.1 %, t -0.35), but on nine real plans x seeds 0-1 3.9 % more
        (t 2.2) for a GNT stage 13 % cheaper, so it is an option
        (``explore.price_once_per_map``, off: every decision prices from the robot's pose)."""
        if not self.config.explore.price_once_per_map:
            return T_map_robot
        if self._pricing is None or self._pricing[0] is not self.grid:
            self._pricing = (self.grid, np.asarray(T_map_robot, dtype=float).copy())
        return self._pricing[1]

    def _decide(self, k: int, T_map_robot: np.ndarray, gaps: list, events: list) -> Decision:
        with self._timed("gnt"):
            T_pricing = self._pricing_pose(T_map_robot)
            ctx = DecisionContext(
                step=k,
                T_map_robot=T_map_robot,
                grid=self.grid,
                nav_status=self._nav_status,
                path_cost=lambda xy: self.nav.path_cost_from(T_pricing, self.grid,
                                                             now_xy=T_map_robot[:2])(xy),
                is_blacklisted=self.nav.is_blacklisted,
                forgive_blacklist=self.nav.forgive_once,
                dist_field=lambda: self.nav.distance_field(T_map_robot, self.grid),
                gaps=gaps,
                events=events,
            )
            return self.strategy.decide(ctx)

    def _navigate(self, T_map_robot: np.ndarray, decision: Decision) -> tuple[float, float]:
        """Plan and follow a path to the goal; no goal: stand still and forget the old one."""
        with self._timed("planning"):
            if decision.goal_xy is None:
                self.nav.cancel()
                self._nav_status = NavStatus.IDLE
                return 0.0, 0.0
            self.nav.set_goal(decision.goal_xy)
            cmd = self.nav.step(T_map_robot, self.grid, self.config.sim.dt_s,
                                self._live_scan_points_robot_xy())
            if cmd.blocked:  # the laser's bumper: the way ahead is narrower than the grid
                self.grid_builder.add_contact(T_map_robot, forward=True)
            self._nav_status = cmd.status
            return cmd.v_mps, cmd.omega_radps

    def _live_scan_points_robot_xy(self) -> np.ndarray:
        """The live scan's points for the safety check; after a lost scan, the last scan with
        readings moved into the current robot frame by odometry (a stale but placed view)."""
        obs = self._obs
        if obs.scan.has_readings():
            self._last_scan = (obs.scan, obs.T_odom_robot)
            return obs.scan.points_robot_xy()
        scan, T_odom_then = self._last_scan
        T_now_then = between(obs.T_odom_robot, T_odom_then)
        return transform_points(T_now_then, scan.points_robot_xy())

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
        """Run until the strategy is done, the step cap, the path budget (judged from the
        robot's own odometry), a stuck robot, or Ctrl-C; then drive home if asked."""
        budget_m = self.config.explore.max_path_m
        try:
            while self.state.step < max_steps:
                decision = self.step()
                if on_step is not None:
                    on_step(self)
                if decision.done:
                    self.state.terminated = "complete" if decision.complete else "stuck"
                    break
                if budget_m is not None and self.odometry_path_m >= budget_m:
                    self.state.terminated = "budget"
                    break
            else:
                self.state.terminated = "max_steps"
            if self.config.explore.return_home and self.state.terminated in ("complete", "budget"):
                self._return_home(max_steps, on_step)
        except KeyboardInterrupt:
            log.warning("interrupted at step %d", self.state.step)
            self.state.terminated = "interrupted"
        return self.state.terminated

    def _return_home(self, max_steps: int, on_step=None) -> None:
        """Drive back to where the map began (explore_lite users' return_to_init). The path
        driven home is counted apart (``return_home_path_m``), not in the exploration's."""
        self.exploration_path_m = self.sim.path_length_m
        home = Decision(self.recorder.steps[0].T_map_robot[:2].copy(), target="return home")
        self.nav.cancel()
        self._nav_status = NavStatus.IDLE
        while self.state.step < max_steps:
            self._step_with(home)
            if on_step is not None:
                on_step(self)
            if self._nav_status == NavStatus.REACHED:
                self.returned_home = True
                break
            if self._nav_status in (NavStatus.UNREACHABLE, NavStatus.STUCK):
                break
        self.return_home_path_m = self.sim.path_length_m - self.exploration_path_m

    def timing_summary_ms(self) -> dict[str, dict[str, float]]:
        """Per stage (and the whole step): mean, median and p95 [ms per step]. A median alone
        hides the slow steps (keyframes, replans) a user waits for."""
        out = {}
        for stage in (*STAGES, "step"):
            ms = np.asarray(self.state.timing_ms.get(stage, []), dtype=float)
            if ms.size == 0:
                ms = np.zeros(1)
            out[stage] = {
                "mean": round(float(ms.mean()), 3),
                "median": round(float(np.median(ms)), 3),
                "p95": round(float(np.percentile(ms, 95)), 3),
            }
        return out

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

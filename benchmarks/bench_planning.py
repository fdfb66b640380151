"""Planning speed on a ~30 x 30 m office at 0.1 m cells: median ms per operation.

.venv/bin/python benchmarks/bench_planning.py [--repeats N]
"""

from __future__ import annotations

import argparse
import time
from types import SimpleNamespace

import numpy as np

from gnt_slam.config import FrontierConfig, PlanningConfig, RobotConfig
from gnt_slam.planning.frontiers import find_frontiers
from gnt_slam.planning.grid_builder import GridBuilder
from gnt_slam.planning.navigator import Navigator
from gnt_slam.planning.occupancy import OccupancyGrid
from gnt_slam.planning.paths import DistanceField, GridGraph, simplify_path
from gnt_slam.scan import LaserScan
from gnt_slam.sim.raycast import raycast
from gnt_slam.slam.base import Keyframe

MAX_RANGE_M = 8.0


def office_segments() -> np.ndarray:
    """30 x 30 m outline with two long internal walls (doorways at their ends) and rooms."""
    walls = [
        [0, 0, 30, 0],
        [30, 0, 30, 30],
        [30, 30, 0, 30],
        [0, 30, 0, 0],
        [10, 0, 10, 26],
        [20, 4, 20, 30],
        [0, 15, 7, 15],
        [13, 15, 17, 15],
        [23, 15, 30, 15],
    ]
    return np.array(walls, dtype=float) + 0.05


def snake_keyframes(n: int, rng: np.random.Generator) -> list[Keyframe]:
    """n keyframes on a lawnmower route through the three bays (181 beams, 180 deg FOV)."""
    waypoints = np.array([[5, 2], [5, 28], [15, 28], [15, 2], [25, 2], [25, 28]], dtype=float)
    seg = np.diff(waypoints, axis=0)
    cum = np.concatenate([[0], np.cumsum(np.hypot(*seg.T))])
    s = np.linspace(0, cum[-1], n)
    xy = np.column_stack([np.interp(s, cum, waypoints[:, 0]), np.interp(s, cum, waypoints[:, 1])])
    heading = np.arctan2(*np.gradient(xy, axis=0)[:, ::-1].T)
    angles = np.linspace(-np.pi / 2, np.pi / 2, 181)
    segs = office_segments()
    kfs = []
    for i, (p, th) in enumerate(zip(xy, heading, strict=True)):
        T = np.array([p[0], p[1], th])
        ranges = raycast(T[:2], angles + T[2], segs, MAX_RANGE_M) + rng.normal(0, 0.02, len(angles))
        scan = LaserScan(np.minimum(ranges, MAX_RANGE_M), angles, MAX_RANGE_M, float(i))
        kfs.append(Keyframe(i, float(i), T, T.copy(), scan.points_robot_xy(), scan))
    return kfs


def median_ms(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t0) * 1e3)
    return float(np.median(times))


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    cfg, robot = PlanningConfig(), RobotConfig()
    kfs = snake_keyframes(200, np.random.default_rng(0))
    rows = []

    builder = GridBuilder(cfg, MAX_RANGE_M, robot.radius_m)
    builder.update(SimpleNamespace(keyframes=kfs[:150], stats=SimpleNamespace(map_rebuilds=0)))
    step_times = []
    for k in range(151, 200):
        t0 = time.perf_counter()
        builder.update(SimpleNamespace(keyframes=kfs[:k], stats=SimpleNamespace(map_rebuilds=0)))
        step_times.append((time.perf_counter() - t0) * 1e3)
    rows.append(("grid update, one new keyframe", float(np.median(step_times))))
    rows.append(
        (
            "full rebuild, 200 keyframes",
            median_ms(
                lambda: OccupancyGrid.from_keyframes(kfs, cfg, MAX_RANGE_M, robot.radius_m),
                args.repeats,
            ),
        )
    )
    grid = OccupancyGrid.from_keyframes(kfs, cfg, MAX_RANGE_M, robot.radius_m)
    start_xy, goal_xy = np.array([5.0, 2.0]), np.array([25.0, 28.0])
    rows.append(("grid graph (CSR) build", median_ms(lambda: GridGraph(grid, cfg), args.repeats)))
    graph = GridGraph(grid, cfg)
    rows.append(
        (
            "Dijkstra field (graph cached)",
            median_ms(lambda: DistanceField(grid, cfg, start_xy, graph), args.repeats),
        )
    )
    rows.append(
        (
            "Dijkstra field + all path lengths",
            median_ms(lambda: DistanceField(grid, cfg, start_xy, graph).length_m, args.repeats),
        )
    )
    field = DistanceField(grid, cfg, start_xy, graph)
    goal_rc = field.snap_goal(goal_xy, cfg.goal_snap_radius_m)
    rows.append(("path extraction", median_ms(lambda: field.path_to_cell(goal_rc), args.repeats)))
    raw = field.path_to_cell(goal_rc)
    rows.append(
        ("path simplification", median_ms(lambda: simplify_path(raw, grid, cfg), args.repeats))
    )
    field.length_m  # noqa: B018  (frontier search below uses the cached lengths)
    rows.append(
        (
            "frontier search (lengths cached)",
            median_ms(lambda: find_frontiers(grid, field, FrontierConfig()), args.repeats),
        )
    )
    nav_cost = Navigator(cfg, robot)
    rows.append(
        (
            "path_cost_from + 5 target queries",
            median_ms(
                lambda: nav_cost.path_cost_from(np.array([5.0, 2.0, 0.0]), grid)(
                    [[25, 28], [15, 15], [5, 28], [28, 2], [12, 5]]),
                args.repeats,
            ),
        )
    )
    nav = Navigator(cfg, robot)
    nav.set_goal(goal_xy)
    T = np.array([5.0, 2.0, np.pi / 2])
    nav.step(T, grid, 0.2)  # plans once
    rows.append(
        ("navigator step (no replan)", median_ms(lambda: nav.step(T, grid, 0.2), args.repeats * 10))
    )

    print(
        f"grid {grid.shape[0]} x {grid.shape[1]} cells at {grid.resolution_m} m, "
        f"{int(grid.traversable.sum())} traversable, raw path {len(raw)} cells, "
        f"length {field.at(goal_xy[None])[0]:.1f} m"
    )
    print(f"| {'operation':<34} | {'median ms':>9} |")
    print(f"|{'-' * 36}|{'-' * 11}|")
    for name, ms in rows:
        print(f"| {name:<34} | {ms:9.2f} |")


if __name__ == "__main__":
    main()

"""The full chain on the paper's corridor: simulator -> SLAM map -> gap sensor -> tracker.

The robot follows a scripted path (into the side room and out, east, north, west to the far
wall and back), steered on its true pose by the test; the mapper gets only scans and odometry.
Approaching the doorway makes the jamb's gap merge with the corridor's gap beyond it."""

import os
from pathlib import Path

import matplotlib
import numpy as np
import pytest

from gnt_slam.config import GntSlamConfig
from gnt_slam.gaps.recorder import GapRecorder
from gnt_slam.gaps.tracker import GapTracker
from gnt_slam.gaps.visibility import GapDetector
from gnt_slam.geometry import wrap_angle
from gnt_slam.sim import Simulator
from gnt_slam.slam import make_mapper
from gnt_slam.viz.gaps import GapSnapshot, gap_figure
from gnt_slam.world import load_world

matplotlib.use("Agg")

WAYPOINTS_XY = [
    (5.0, 0.8), (5.0, -1.5), (5.0, 0.8),  # into the side room and out
    (11.2, 0.8), (11.2, 8.2), (6.0, 8.2), (11.2, 8.2), (11.2, 0.8), (1.0, 0.8),
]


def steer(T, goal_xy, max_speed_mps):
    """A plain waypoint controller on the true pose (test scaffolding only)."""
    err = float(wrap_angle(np.arctan2(goal_xy[1] - T[1], goal_xy[0] - T[0]) - T[2]))
    v = max_speed_mps if abs(err) < 0.3 else 0.05
    return v, 2.0 * err


def run_corridor(mapping="slam", seed=0, max_steps=1400, panel_steps=4):
    config = GntSlamConfig()
    world = load_world("paper_corridor")
    sim = Simulator(world, config.sim, seed=seed)
    mapper = make_mapper(mapping, config.slam, config.sim.laser.max_range_m)
    detector = GapDetector(config.gaps, config.sim.robot.radius_m)
    tracker, recorder = GapTracker(config.gaps), GapRecorder()
    obs, goal, snapshots = sim.reset(), 0, {}
    for step in range(max_steps):
        mapper.update(obs.scan, obs.T_odom_robot)
        T_map_robot, point_map = mapper.T_map_robot, mapper.point_map
        detections = detector.detect(T_map_robot, point_map)
        result = tracker.update(step, T_map_robot, point_map, detections)
        recorder.record(result, T_map_robot)
        snapshots[step] = point_map.points_xy
        if np.hypot(*(obs.T_world_robot[:2] - WAYPOINTS_XY[goal])) < 0.25:
            goal += 1
            if goal == len(WAYPOINTS_XY):
                break
        v, omega = steer(obs.T_world_robot, WAYPOINTS_XY[goal], config.sim.robot.max_speed_mps)
        obs = sim.step(v, omega)
    panels = np.linspace(0, len(recorder) - 1, panel_steps + 1)[1:].astype(int)
    figure_snaps = [
        GapSnapshot(snapshots[recorder.steps[i]], recorder.trajectory_xy[: i + 1],
                    recorder.poses[i], recorder.gaps[i], recorder.detections[i],
                    f"step {recorder.steps[i]}")
        for i in panels
    ]
    return recorder, figure_snaps, goal == len(WAYPOINTS_XY)


def range_limit_x_m(robot_x_m: float, wall_offset_m: float, max_range_m: float = 8.0) -> float:
    """Where a wall parallel to the robot's heading, wall_offset_m to the side, leaves the
    laser's range: at the first beam (1 degree apart) whose hit lies within max range."""
    first_beam_rad = np.deg2rad(np.ceil(np.rad2deg(np.arcsin(wall_offset_m / max_range_m))))
    return robot_x_m + wall_offset_m / np.tan(first_beam_rad)


def first_gap_set(robot_xy) -> list[tuple[str, tuple[float, float]]]:
    """The gaps of the first confirmed map, known from the geometry, in anticlockwise order
    (map frame = world frame at the start): the south wall's end at the field of view's edge
    (L), the side room's west door jamb (R), the south wall leaving the range (R), the north
    wall leaving the range (L), the north wall's end at the field of view's edge (R)."""
    x, y = robot_xy
    return [("L", (x, 0.0)), ("R", (4.4, 0.0)), ("R", (range_limit_x_m(x, y), 0.0)),
            ("L", (range_limit_x_m(x, 1.6 - y), 1.6)), ("R", (x, 1.6))]


@pytest.mark.slow
def test_paper_corridor_event_log_and_figure(tmp_path):
    recorder, snaps, finished = run_corridor()
    assert finished
    # the first confirmed gap set is exactly the one the geometry gives
    k = next(i for i, gs in enumerate(recorder.gaps) if gs)
    first = sorted(recorder.gaps[k], key=lambda g: g.bearing_rad)
    expected = first_gap_set(recorder.poses[k][:2])
    assert [g.side.value for g in first] == [side for side, _ in expected]
    for gap, (_, xy) in zip(first, expected, strict=True):
        assert np.hypot(*(gap.mean_xy - xy)) < 0.35, (gap, xy)
    # approaching the doorway, the west jamb's gap merges with the corridor's gap beyond it:
    # the first merge, while the robot is still west of the door, into an R gap at the jamb
    merges = [(i, e) for i, es in enumerate(recorder.events) for e in es if e.kind == "merge"]
    i, merge = merges[0]
    merged = next(g for g in recorder.gaps[i] if g.id == merge.after[0])
    assert recorder.poses[i][0] < 4.4 and merged.side.value == "R"
    assert np.hypot(*(merged.mean_xy - (4.4, 0.0))) < 0.3
    counts = recorder.event_counts()
    for kind in ("appear", "disappear", "split", "merge"):
        assert counts[kind] >= 1, counts
    assert counts["appear"] - counts["disappear"] == len(recorder.gaps[-1]) + counts[
        "merge"] - counts["split"]  # every gap id is accounted for
    assert all(len(gs) <= 12 for gs in recorder.gaps)  # no flood of spurious gaps
    fig = gap_figure(snaps)
    out = Path(os.environ.get("GNT_FIG_DIR", tmp_path)) / "gaps_paper_corridor.png"
    fig.savefig(out, dpi=110)
    assert out.stat().st_size > 10_000

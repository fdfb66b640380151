"""The full chain on the paper's corridor: simulator -> SLAM map -> gap sensor -> tracker.

The robot follows a scripted path (into the side room and out, east, north, west to the far
wall and back), steered on its true pose by the test; the mapper gets only scans and odometry.
Passing the doorway makes the jamb gaps merge with the corridor's gaps and split again."""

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


@pytest.mark.slow
def test_paper_corridor_event_log_and_figure(tmp_path):
    recorder, snaps, finished = run_corridor()
    assert finished
    counts = recorder.event_counts()
    for kind in ("appear", "disappear", "split", "merge"):
        assert counts[kind] >= 1, counts
    assert all(len(gs) <= 12 for gs in recorder.gaps)  # no flood of spurious gaps
    ids = [g.id for gs in recorder.gaps for g in gs]
    assert len(ids) > 0
    fig = gap_figure(snaps)
    out = Path(os.environ.get("GNT_FIG_DIR", tmp_path)) / "gaps_paper_corridor.png"
    fig.savefig(out, dpi=110)
    assert out.stat().st_size > 10_000

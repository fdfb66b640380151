"""Detector + tracker on a map grown from ground-truth keyframes while the robot drives."""

import numpy as np

from gnt_slam.config import GapConfig
from gnt_slam.gaps.tracker import GapTracker
from gnt_slam.gaps.types import EventKind, Side
from gnt_slam.gaps.visibility import GapDetector
from gnt_slam.slam.point_map import PointMap


def drive(scenes, segs, poses, keyframe_m=0.4):
    cfg = GapConfig()
    detector, tracker = GapDetector(cfg, 0.2), GapTracker(cfg)
    points, last_kf, history = np.zeros((0, 2)), None, []
    for step, T in enumerate(poses):
        if last_kf is None or np.linalg.norm(T[:2] - last_kf[:2]) >= keyframe_m or abs(
            T[2] - last_kf[2]
        ) > 0.3:
            points, last_kf = np.vstack([points, scenes.raycast(segs, T)]), T
        point_map = PointMap(points)
        history.append(tracker.update(step, T, point_map, detector.detect(T, point_map)))
    return history


def test_gap_keeps_its_id_while_the_robot_drives_past_and_back(scenes):
    xs = np.r_[np.arange(0.0, 8.0, 0.1), np.arange(8.0, 5.95, -0.1)]
    poses = [np.array([x, 0.0, 0.0 if i < 80 else np.pi]) for i, x in enumerate(xs)]
    history = drive(scenes, scenes.t_junction(), poses)
    corner = np.array([5.5, 1.0])  # the far corner of the side opening, seen once passed
    ids_per_step = [
        {g.id for g in r.gaps if g.side == Side.R and np.linalg.norm(g.mean_xy - corner) < 0.2}
        for r in history
    ]
    first = next(i for i, ids in enumerate(ids_per_step) if ids)
    assert xs[first] > 5.5  # it can only be a gap once the robot is past the opening
    seen_ids = set().union(*ids_per_step[first:])
    assert len(seen_ids) == 1
    assert all(ids == seen_ids for ids in ids_per_step[first:])  # tracked every step since
    (gap_id,) = seen_ids
    ended = [e for r in history for e in r.events if gap_id in e.before]
    assert ended == []
    assert history[-1].step == len(poses) - 1


def test_corner_gap_tracked_on_the_approach(scenes):
    poses = [np.array([x, 0.0, 0.0]) for x in np.arange(0.0, 3.0, 0.1)]
    history = drive(scenes, scenes.l_corridor(), poses)
    appears = [e for r in history for e in r.events if e.kind == EventKind.APPEAR]
    final = {g.id: g for g in history[-1].gaps}
    corner = [g for g in final.values() if np.linalg.norm(g.mean_xy - [4.0, 1.0]) < 0.3]
    assert len(corner) == 1 and corner[0].side == Side.L
    assert corner[0].id in {e.after[0] for e in appears if e.step == 2}  # appeared at once
    assert np.linalg.eigvalsh(corner[0].cov).max() < 0.05  # a small ellipse at a corner

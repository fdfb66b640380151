"""Scripted association scenarios: persistence, split, merge, ids."""

import numpy as np
import pytest

from gnt_slam.config import GapConfig
from gnt_slam.gaps.association import Gates, mahalanobis_sq, nearest_neighbour_pairs
from gnt_slam.gaps.tracker import GapTracker
from gnt_slam.gaps.types import EventKind, GapDetection, Side
from gnt_slam.slam.point_map import PointMap

T_ROBOT = np.array([3.0, -1.0, np.pi / 2])


@pytest.fixture
def wall_map():
    xs = np.arange(0.0, 10.0, 0.01)  # a densely seen wall y = 1 under the scripted gaps
    return PointMap(np.column_stack([xs, np.ones_like(xs)]))


def det(x, y=1.0, side=Side.L):
    return GapDetection(np.array([x, y]), float(np.arctan2(y - T_ROBOT[1], x - T_ROBOT[0])),
                        side, 1.0, np.array([x, y + 1.0]))


def run(tracker, point_map, script):
    """script: list of detection lists, one per step; returns the events and the last result."""
    events, result = [], None
    for step, dets in enumerate(script):
        result = tracker.update(step, T_ROBOT, point_map, dets)
        events += result.events
    return events, result


def kinds(events):
    return [e.kind for e in events]


def test_gates_come_from_chi_square_quantiles():
    gates = Gates.from_probabilities(0.95, 0.999)
    assert gates.nn == pytest.approx(5.991, abs=1e-3)
    assert gates.loose == pytest.approx(13.816, abs=1e-3)


def test_mahalanobis_and_assignment_agree_with_direct_formula():
    means = np.array([[0.0, 0.0], [1.0, 0.0]])
    S = np.array([np.diag([0.04, 0.01]), np.eye(2) * 0.01])
    z = np.array([[0.1, 0.05], [0.95, 0.0], [5.0, 5.0]])
    d2 = mahalanobis_sq(means, S, z)
    y = z[0] - means[0]
    assert d2[0, 0] == pytest.approx(y @ np.linalg.inv(S[0]) @ y)
    assert nearest_neighbour_pairs(d2, 5.991) == [(0, 0), (1, 1)]


def test_persistent_detection_appears_once_after_confirm_after(wall_map):
    tracker = GapTracker(GapConfig(confirm_after=3))
    events, result = run(tracker, wall_map, [[det(5.0)]] * 6)
    assert kinds(events) == [EventKind.APPEAR]
    assert events[0].step == 2
    assert [g.id for g in result.gaps] == [events[0].after[0]]
    assert np.linalg.norm(result.gaps[0].mean_xy - [5.0, 1.0]) < 0.01


def test_one_frame_detection_never_becomes_a_gap(wall_map):
    script = [[det(5.0)] for _ in range(8)]
    script[4] = [det(5.0), det(8.0, side=Side.R)]
    tracker = GapTracker(GapConfig())
    events, result = run(tracker, wall_map, script)
    assert kinds(events) == [EventKind.APPEAR]
    assert len(result.gaps) == 1
    assert tracker.putative_count == 0


def test_missed_gap_disappears_after_m_steps(wall_map):
    script = [[det(5.0)]] * 4 + [[]] * 4
    events, result = run(GapTracker(GapConfig(disappear_after=3)), wall_map, script)
    assert kinds(events) == [EventKind.APPEAR, EventKind.DISAPPEAR]
    assert events[1].step == 6 and events[1].before == events[0].after
    assert result.gaps == []


def test_scripted_split_yields_exactly_one_split(wall_map):
    script = [[det(5.0)]] * 5 + [[det(5.0 - 0.05 * k), det(5.1 + 0.1 * k)] for k in range(8)]
    events, result = run(GapTracker(GapConfig()), wall_map, script)
    assert kinds(events) == [EventKind.APPEAR, EventKind.SPLIT]
    appear, split = events
    assert split.before == appear.after
    assert len(split.after) == 2 and appear.after[0] not in split.after
    assert [g.id for g in result.gaps] == list(split.after)  # both in bearing order


def test_scripted_merge_yields_exactly_one_merge(wall_map):
    script = [[det(3.0), det(3.6)]] * 4
    script += [[det(3.0 + 0.1 * k), det(3.6 - 0.1 * k)] for k in (1, 2)]
    script += [[det(3.3)]] * 5
    events, result = run(GapTracker(GapConfig()), wall_map, script)
    assert kinds(events) == [EventKind.APPEAR, EventKind.APPEAR, EventKind.MERGE]
    merge = events[-1]
    assert set(merge.before) == {events[0].after[0], events[1].after[0]}
    assert [g.id for g in result.gaps] == list(merge.after)


def test_sides_never_associate(wall_map):
    script = [[det(5.0, side=Side.L)]] * 4 + [[det(5.0, side=Side.R)]] * 4
    events, _ = run(GapTracker(GapConfig()), wall_map, script)
    assert kinds(events) == [EventKind.APPEAR, EventKind.DISAPPEAR, EventKind.APPEAR]


def test_appear_reports_sensor_order_neighbours(wall_map):
    script = [[det(2.0), det(6.0)]] * 4 + [[det(2.0), det(4.0), det(6.0)]] * 4
    events, result = run(GapTracker(GapConfig()), wall_map, script)
    last = events[-1]
    assert last.kind == EventKind.APPEAR
    by_x = {round(float(g.mean_xy[0])): g.id for g in result.gaps}
    assert last.after == (by_x[4],)
    # robot south of the wall facing north: x = 6 is clockwise of x = 4, x = 2 anticlockwise
    assert last.neighbours == (by_x[6], by_x[2])
    rel = [(g.bearing_rad - T_ROBOT[2]) % (2 * np.pi) for g in result.gaps]
    assert rel == sorted(rel)  # cyclic bearing order from the heading


def test_round_covariance_ablation_keeps_trace(wall_map):
    shaped, rounded = GapTracker(GapConfig()), GapTracker(GapConfig(), round_covariance=True)
    for tracker in (shaped, rounded):
        run(tracker, wall_map, [[det(5.0)]] * 4)
    G_s, G_r = shaped.tracks[0].gamma_m2, rounded.tracks[0].gamma_m2
    assert np.trace(G_r) == pytest.approx(np.trace(G_s), rel=1e-6)
    assert G_r[0, 0] == pytest.approx(G_r[1, 1]) and G_s[0, 0] > 10 * G_s[1, 1]

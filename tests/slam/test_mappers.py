"""Mappers behind one interface: keyframing, cheap non-keyframe steps, map building."""

import numpy as np
import pytest

from gnt_slam.config import GntSlamConfig
from gnt_slam.errors import ConfigError
from gnt_slam.geometry import compose
from gnt_slam.scan import LaserScan
from gnt_slam.slam import GroundTruthMapper, OdometryMapper, SlamMapper, make_mapper
from gnt_slam.slam.base import EdgeKind
from gnt_slam.slam.map_builder import KeyframeMap


def _scan(stamp=0.0):
    angles = np.linspace(-np.pi / 2, np.pi / 2, 181)
    ranges = np.full(181, 3.0)
    ranges[::7] = 8.0  # max-range beams
    return LaserScan(ranges, angles, 8.0, stamp)


def test_factory_and_protocol():
    cfg = GntSlamConfig().slam
    assert isinstance(make_mapper("slam", cfg, 8.0), SlamMapper)
    assert isinstance(make_mapper("odometry", cfg, 8.0), OdometryMapper)
    assert isinstance(make_mapper("ground-truth", cfg, 8.0), GroundTruthMapper)
    with pytest.raises(ConfigError):
        make_mapper("magic", cfg, 8.0)


def test_odometry_mapper_keyframes_by_distance_and_rotation():
    cfg = GntSlamConfig().slam
    m = OdometryMapper(cfg, 8.0)
    T = np.array([1.0, 2.0, 0.3])
    added = []
    for _ in range(20):  # 0.1 m per step: a keyframe every 0.4 m
        added.append(m.update(_scan(), T))
        T = compose(T, np.array([0.1, 0.0, 0.0]))
    assert added[0] and sum(added) == 5
    assert np.allclose(m.T_map_robot, compose(m.keyframes[-1].T_map_robot,
                                              np.array([0.3, 0.0, 0.0])))
    assert all(e.kind == EdgeKind.ODOMETRY for e in m.edges) and len(m.edges) == 4
    assert m.keyframes[0].scan is not None and len(m.keyframes[0].scan.ranges_m) == 181
    assert m.map_version == 5 and len(m.point_map) > 0
    assert m.update(_scan(), compose(T, np.array([0.0, 0.0, 0.35])))  # rotation keyframe


def test_keyframe_map_incremental_equals_rebuild():
    rng = np.random.default_rng(0)
    km = KeyframeMap(0.05, revoxelise_every=3)
    poses = np.column_stack([rng.uniform(-3, 3, (7, 2)), rng.uniform(-3, 3, 7)])
    for T in poses:
        km.add(T, rng.uniform(-2, 2, (50, 2)))
    incremental = km.point_map.points_xy
    km.rebuild(poses)
    rebuilt = km.point_map.points_xy
    assert km.rebuilds == 1 and km.version == 8
    assert abs(len(incremental) - len(rebuilt)) <= 0.05 * len(rebuilt)
    d = np.linalg.norm(incremental[:, None] - rebuilt[None], axis=2).min(axis=1)
    assert np.all(d < 0.1)


def test_slam_mapper_on_straight_corridor_of_synthetic_scans():
    """A box room seen from a robot driving forward: ICP edges, no fallbacks."""
    cfg = GntSlamConfig().slam
    m = SlamMapper(cfg, 8.0)
    angles = np.linspace(-np.pi, np.pi, 360, endpoint=False)
    T = np.array([1.0, 2.0, 0.0])
    for _ in range(15):
        ranges = _box_ranges(T, angles)
        m.update(LaserScan(ranges, angles, 8.0), T)
        T = compose(T, np.array([0.1, 0.0, 0.0]))
    assert len(m.keyframes) >= 3
    assert m.stats.icp_fallbacks == 0
    # odometry and ICP both enter the graph for every consecutive pair (iSAM2 fuses them)
    icp = [(e.i, e.j) for e in m.edges if e.kind == EdgeKind.ICP]
    odo = [(e.i, e.j) for e in m.edges if e.kind == EdgeKind.ODOMETRY]
    assert icp == odo == [(k, k + 1) for k in range(len(m.keyframes) - 1)]
    assert np.linalg.norm(m.keyframes[-1].T_map_robot[:2] - m.keyframes[-1].T_odom_robot[:2]) < 0.02
    assert set(m.stats.timing_ms) >= {"icp", "isam2", "map_update"}


def _box_ranges(T, angles, xmax=6.0, ymax=4.0):
    """Ranges to the walls of [0, xmax] x [0, ymax] from pose T (vectorised ray-box)."""
    a = angles + T[2]
    c, s = np.cos(a), np.sin(a)
    with np.errstate(divide="ignore", invalid="ignore"):
        tx = np.where(c > 0, (xmax - T[0]) / c, -T[0] / c)
        ty = np.where(s > 0, (ymax - T[1]) / s, -T[1] / s)
    return np.minimum(np.where(np.isfinite(tx), tx, np.inf), np.where(np.isfinite(ty), ty, np.inf))


def test_keyframe_map_added_after_a_pending_rebuild_is_placed_by_its_pose():
    """The rebuild is lazy: a keyframe added before the map is read is placed with the rest."""
    rng = np.random.default_rng(1)
    poses = np.column_stack([rng.uniform(-3, 3, (6, 2)), rng.uniform(-3, 3, 6)])
    scans = [rng.uniform(-2, 2, (40, 2)) for _ in poses]
    lazy, eager = KeyframeMap(0.05, revoxelise_every=2), KeyframeMap(0.05, revoxelise_every=2)
    for T, pts in zip(poses[:5], scans[:5], strict=True):
        lazy.add(T, pts)
        eager.add(T, pts)
    moved = poses + np.array([0.3, -0.2, 0.1])
    lazy.rebuild(moved[:5])
    lazy.add(moved[5], scans[5])
    eager.add(moved[5], scans[5])
    eager.rebuild(moved)
    a, b = lazy.point_map.points_xy, eager.point_map.points_xy
    assert lazy.rebuilds == 1 and len(a) == len(b)
    np.testing.assert_allclose(np.sort(a, axis=0), np.sort(b, axis=0))


@pytest.mark.parametrize("retry_window_sigmas", [3.0, 0.0])
def test_wheel_slip_follows_the_scans_with_the_correlative_retry(retry_window_sigmas):
    """Odometry reports 1.2 m forward while the robot stands still (wheels slipping). The
    chi-square gate against the odometry rejects the scan matches; the correlative retry over
    the window from standing still to the prediction finds the unambiguous true increment, so
    the estimate stays with the scans. Without the retry odometry carries the estimate."""
    cfg = GntSlamConfig().slam
    cfg.front_end.retry_window_sigmas = retry_window_sigmas
    m = SlamMapper(cfg, 8.0)
    angles = np.linspace(-np.pi, np.pi, 360, endpoint=False)
    T_true = np.array([1.0, 2.0, 0.0])
    for _ in range(12):  # a good start: odometry and scans agree
        m.update(LaserScan(_box_ranges(T_true, angles), angles, 8.0), T_true)
        T_true = compose(T_true, np.array([0.1, 0.0, 0.0]))
    T_odom = T_true.copy()
    for _ in range(13):  # the wheels turn, the robot stays
        T_odom = compose(T_odom, np.array([0.1, 0.0, 0.0]))
        m.update(LaserScan(_box_ranges(T_true, angles), angles, 8.0), T_odom)
    error_m = float(np.hypot(*(m.keyframes[-1].T_map_robot[:2] - T_true[:2])))
    if retry_window_sigmas > 0.0:
        assert m.stats.icp_retries >= 3 and m.stats.icp_fallbacks == 0
        assert error_m < 0.1  # of 1.2 m slipped (the odometry factor still pulls a little)
    else:
        assert m.stats.icp_retries == 0 and m.stats.icp_fallbacks >= 3
        assert error_m > 0.8

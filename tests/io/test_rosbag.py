"""ROS bag reader (gnt_slam/io/rosbag.py) on small synthetic bags, no real data needed: every
storage, Odometry or tf-only odometry, REP 117 ranges, beam layouts, SE(2) interpolation at
the scans' stamps, errors naming the bag and its topics, and `gnt-slam slam --bag` end to end."""

from __future__ import annotations

import math

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from gnt_slam.cli import main
from gnt_slam.config import GntSlamConfig
from gnt_slam.errors import BagError, BagTopicError
from gnt_slam.io.rosbag import BagTopics, laser_scan_from_message, read_bag
from gnt_slam.io.rosbag_writer import BagFormat, write_bag
from gnt_slam.io.tum import read_tum
from gnt_slam.scan import LaserScan
from gnt_slam.sim import Simulator
from gnt_slam.world import load_world

BAG_NAMES = {BagFormat.ROS1: "run.bag", BagFormat.SQLITE3: "run", BagFormat.MCAP: "run"}
T0_S = 1_700_000_000.0  # a wall-clock epoch, as real bags have


def _arc(t_s: np.ndarray, v_mps: float = 0.4, omega_radps: float = 0.5) -> np.ndarray:
    th = omega_radps * t_s
    r = v_mps / omega_radps
    return np.column_stack([r * np.sin(th), r * (1.0 - np.cos(th)), th])


def _wall_scan(stamp_s: float, angles_rad: np.ndarray, wall_x_m: float = 2.0) -> LaserScan:
    """A wall at x = wall_x_m in front of the laser: r = x / cos(angle)."""
    return LaserScan(wall_x_m / np.cos(angles_rad), angles_rad, 30.0, stamp_s)


def _synthetic(n_scans: int = 6):
    """Scans every 0.2 s, odometry at 10 Hz along an arc starting before the first scan."""
    angles = np.linspace(-1.0, 1.0, 41)
    scan_t = T0_S + 0.05 + 0.2 * np.arange(n_scans)
    odom_t = T0_S + 0.1 * np.arange(2 * n_scans + 2)
    odometry = list(zip(odom_t, _arc(odom_t - T0_S), strict=True))
    return [_wall_scan(t, angles) for t in scan_t], odometry, scan_t


@pytest.mark.parametrize("fmt", list(BagFormat))
def test_every_storage_pairs_scans_with_interpolated_odometry(tmp_path, fmt):
    scans, odometry, scan_t = _synthetic()
    path = write_bag(tmp_path / BAG_NAMES[fmt], scans, odometry, fmt)
    log = read_bag(path)
    assert np.allclose(log.stamps_s, scan_t, atol=1e-6, rtol=0)  # the header stamps
    # odometry samples lie on an arc: SE(2) interpolation between them is exact
    assert np.allclose(log.odometry_poses, _arc(scan_t - T0_S), atol=1e-6)
    points = log.scans[2].scan.points_robot_xy()
    assert len(points) == 41 and np.allclose(points[:, 0], 2.0, atol=1e-5)


def test_tf_only_odometry_and_frames(tmp_path):
    scans, odometry, scan_t = _synthetic()
    path = write_bag(tmp_path / "tf", scans, odometry, as_tf=True, base_frame="base_footprint")
    log = read_bag(path, BagTopics(base_frame="base_footprint"))  # /tf: the bag has no /odom
    assert np.allclose(log.odometry_poses, _arc(scan_t - T0_S), atol=1e-6)
    with pytest.raises(BagError, match=r"no odom -> base_link transforms on '/tf'"):
        read_bag(path)  # the default child frame is not in this bag


def test_missing_topic_names_the_bag_and_lists_its_topics(tmp_path):
    scans, odometry, _ = _synthetic()
    path = write_bag(tmp_path / "bag", scans, odometry)
    with pytest.raises(BagTopicError) as err:
        read_bag(path, BagTopics(scan_topic="/base_scan"))
    message = str(err.value)
    assert str(path) in message and "'/base_scan'" in message
    assert "/odom (nav_msgs/msg/Odometry)" in message
    assert "/scan (sensor_msgs/msg/LaserScan)" in message
    with pytest.raises(BagTopicError, match=r"topic '/odom' is nav_msgs/msg/Odometry"):
        read_bag(path, BagTopics(scan_topic="/odom"))


def test_malformed_and_missing_bags(tmp_path):
    junk = tmp_path / "junk.bag"
    junk.write_bytes(b"not a bag at all")
    with pytest.raises(BagError, match="junk.bag: cannot read bag"):
        read_bag(junk)
    with pytest.raises(BagError, match="no such bag"):
        read_bag(tmp_path / "missing.bag")


def test_rep117_ranges_no_return_and_dropped_beams():
    ranges = [1.0, math.inf, math.nan, 12.0, 0.05, -math.inf, 10.0]
    store = get_typestore(Stores.ROS2_HUMBLE)
    T = store.types
    msg = T["sensor_msgs/msg/LaserScan"](
        header=T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=3,
                                                                             nanosec=250),
                                        frame_id="laser"),
        angle_min=-0.3, angle_max=0.3, angle_increment=0.1, time_increment=0.0, scan_time=0.0,
        range_min=0.1, range_max=10.0, ranges=np.asarray(ranges, np.float32),
        intensities=np.zeros(0, np.float32))
    # the message survives a CDR round trip, then converts
    msg = store.deserialize_cdr(store.serialize_cdr(msg, "sensor_msgs/msg/LaserScan"),
                                "sensor_msgs/msg/LaserScan")
    scan = laser_scan_from_message(msg)
    assert scan.stamp_s == pytest.approx(3.00000025)
    r = scan.ranges_m
    assert r[0] == pytest.approx(1.0)
    assert r[1] == 10.0 and r[3] == 10.0 and r[6] == 10.0  # +inf and > range_max: no return
    assert np.isnan(r[[2, 4, 5]]).all()  # NaN, < range_min, -inf: dropped beams
    assert scan.valid_mask().tolist() == [True] + [False] * 6  # only one map point


@pytest.mark.parametrize(("angle_min", "increment"), [(-2.0, 0.05), (1.2, -0.05)],
                         ids=["angle_min=-2", "reversed"])
def test_beam_angles_come_from_the_message(tmp_path, angle_min, increment):
    n = 49
    angles = angle_min + increment * np.arange(n)
    angles = angles[np.abs(angles) < 1.4]  # beams that see the wall x = 2
    scans = [_wall_scan(T0_S + 0.5, angles)]
    path = write_bag(tmp_path / "bag", scans, [(T0_S, np.zeros(3)), (T0_S + 1, np.zeros(3))])
    scan = read_bag(path).scans[0].scan
    assert np.allclose(scan.angles_rad, angles, atol=1e-6)
    xy = scan.points_robot_xy()
    assert np.allclose(xy[:, 0], 2.0, atol=1e-4)
    assert np.allclose(xy[:, 1], 2.0 * np.tan(angles), atol=1e-4)  # order kept as recorded
    assert np.sign(np.diff(xy[:, 1])).tolist() == [np.sign(increment)] * (len(angles) - 1)


def test_scans_outside_the_odometry_span_are_skipped(tmp_path):
    scans, odometry, scan_t = _synthetic(6)
    path = write_bag(tmp_path / "bag", scans, odometry[1:6])  # odometry over 0.1 .. 0.5 s
    log = read_bag(path)  # scans at 0.05, 0.25, 0.45, 0.65, ... s
    assert log.skipped == {"scan outside odometry": 4}
    assert np.allclose(log.stamps_s, scan_t[[1, 2]], atol=1e-6, rtol=0)
    assert [s.line for s in read_bag(path, max_scans=1).scans] == [log.scans[0].line]


def _simulated_bag(tmp_path, fmt=BagFormat.SQLITE3, steps=40):
    """A short drive in a built-in world: the simulator's scans and odometry as a bag."""
    config = GntSlamConfig()
    sim = Simulator(load_world("paper_corridor"), config.sim, seed=0)
    obs = sim.reset()
    scans, odometry = [], []
    for _ in range(steps):
        scan = obs.scan
        scans.append(LaserScan(scan.ranges_m, scan.angles_rad, scan.max_range_m, T0_S + obs.t_s))
        odometry.append((T0_S + obs.t_s, obs.T_odom_robot.copy()))
        obs = sim.step(0.4, 0.1)
    return write_bag(tmp_path / BAG_NAMES[fmt], scans, odometry, fmt), scans


def test_cli_slam_on_a_bag_writes_the_log_outputs(tmp_path, capsys):
    bag, scans = _simulated_bag(tmp_path)
    out = tmp_path / "out"
    assert main(["slam", "--bag", str(bag), "--out", str(out), "--rrd",
                 str(tmp_path / "slam.rrd")]) == 0
    for name in ("trajectory_est.tum", "trajectory_odom.tum", "pose_graph.g2o", "map.ply",
                 "map.pgm", "metrics.json", "figures/map.png"):
        assert (out / name).exists(), name
    t_s, _ = read_tum(out / "trajectory_est.tum")
    assert np.allclose(t_s, [s.stamp_s for s in scans], atol=1e-6, rtol=0)
    from gnt_slam.viz.rrd_read import read_rrd

    rec = read_rrd(tmp_path / "slam.rrd", timeline="scan")
    assert rec.rows("/map/scan") == len(scans) and rec.rows("/map/robot/estimated") == len(scans)
    assert {"/map/points", "/map/trajectory/estimated", "/map/trajectory/odometry",
            "/map/grid/image"} <= set(rec.entity_paths)


def test_cli_bag_errors_are_one_line(tmp_path, capsys):
    bag, _ = _simulated_bag(tmp_path, steps=3)
    assert main(["slam", "--bag", str(bag), "--scan-topic", "/front_scan",
                 "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "no topic '/front_scan'" in err and "/odom" in err
    assert main(["slam", "--bag", str(tmp_path / "missing.bag"), "--out",
                 str(tmp_path / "o")]) == 2
    assert "missing.bag: no such bag" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


"""CARMEN reader: FLASER, ROBOTLASER1, ODOM, comments; errors with line numbers; real log."""

from pathlib import Path

import numpy as np
import pytest

from gnt_slam.errors import LogFormatError
from gnt_slam.io.carmen import LaserLayout, read_carmen

REAL_LOG = Path(__file__).resolve().parents[2].parent / "shared/data/mit-csail.clf"


def _flaser(n=5, t=12.5):
    ranges = " ".join(["1.0"] * (n - 1) + ["81.91"])
    return f"FLASER {n} {ranges} 1 2 0.1 3 4 0.2 {t} host 0.0"


def test_flaser_odom_robotlaser_and_comments(tmp_path):
    rl = ("ROBOTLASER1 0 -1.5708 3.14159 0.0174 40.0 0.01 0 3 1.0 2.0 3.0 0 "
          "5 6 0.3 5.1 6.1 0.31 0 0 0 0 0 99.0 host 0.0")
    path = tmp_path / "a.clf"
    path.write_text("# header\nPARAM robot_x 1\n" + _flaser() + "\nODOM 1 2 0.1 0 0 0 7.0 h 0\n"
                    + rl + "\n")
    log = read_carmen(path)
    assert len(log.scans) == 2 and len(log.odometry) == 1 and log.skipped == {"PARAM": 1}
    s0 = log.scans[0]
    assert s0.scan.stamp_s == 12.5 and np.allclose(s0.T_odom_robot, [3, 4, 0.2])
    assert np.isclose(s0.scan.angles_rad[0], -np.pi / 2) and np.isclose(s0.scan.angles_rad[-1],
                                                                        np.pi / 2)
    assert len(s0.scan.points_robot_xy()) == 4  # the 81.91 beam is "no return"
    s1 = log.scans[1]
    assert s1.scan.stamp_s == 99.0 and np.allclose(s1.T_odom_robot, [5, 6, 0.3])
    assert s1.scan.max_range_m == 40.0 and len(s1.scan.ranges_m) == 3


def test_layout_option(tmp_path):
    path = tmp_path / "b.clf"
    path.write_text(_flaser(n=3) + "\n")
    log = read_carmen(path, LaserLayout(fov_rad=np.pi / 2, start_angle_rad=0.0))
    assert np.allclose(log.scans[0].scan.angles_rad, [0, np.pi / 4, np.pi / 2])


@pytest.mark.parametrize("bad", ["FLASER 5 1 1 1", "FLASER x 1 2", "ODOM 1 2"])
def test_malformed_line_reports_line_number(tmp_path, bad):
    path = tmp_path / "c.clf"
    path.write_text("# c\n" + _flaser() + "\n" + bad + "\n")
    with pytest.raises(LogFormatError, match=r"c\.clf:3"):
        read_carmen(path)


def test_empty_log_is_an_error(tmp_path):
    path = tmp_path / "d.clf"
    path.write_text("# nothing\n")
    with pytest.raises(LogFormatError):
        read_carmen(path)


@pytest.mark.skipif(not REAL_LOG.exists(), reason=f"real log not found at {REAL_LOG}")
def test_real_log_layout():
    log = read_carmen(REAL_LOG)
    assert len(log.scans) == 1988
    assert all(len(s.scan.ranges_m) == 361 for s in log.scans[:50])
    assert np.all(np.diff(log.stamps_s) > 0)


def test_nan_inf_and_zero_ranges_are_no_return(tmp_path):
    path = tmp_path / "n.clf"
    path.write_text("FLASER 5 1.0 nan inf 0.0 2.0 1 2 0.1 3 4 0.2 1.5 host 0.0\n")
    scan = read_carmen(path).scans[0].scan
    assert np.all(scan.ranges_m[1:4] == scan.max_range_m)  # no return: clears, never a point
    assert len(scan.points_robot_xy()) == 2


def test_negative_range_is_malformed(tmp_path):
    path = tmp_path / "m.clf"
    path.write_text("FLASER 3 1.0 -2.0 1.0 1 2 0.1 3 4 0.2 1.5 host 0.0\n")
    with pytest.raises(LogFormatError, match=r"m\.clf:1.*negative"):
        read_carmen(path)


def test_even_beam_count_layout_and_param_offset(tmp_path):
    path = tmp_path / "p.clf"
    path.write_text("PARAM robot_frontlaser_offset -0.04 0 h 0\nPARAM robot_front_laser_max 80.99"
                    " 0 h 0\n" + _flaser(n=360).replace("81.91", "80.99") + "\n")
    scan = read_carmen(path).scans[0].scan
    assert np.isclose(scan.angles_rad[1] - scan.angles_rad[0], np.pi / 360)  # 0.5 deg steps
    assert scan.max_range_m == 80.99 and len(scan.points_robot_xy()) == 359
    assert np.isclose(scan.points_robot_xy()[0, 0], -0.04, atol=1e-9)  # beam at -90 deg, 1 m


@pytest.mark.parametrize("suffix", [".clf.gz", ".clf.bz2"])
def test_compressed_logs(tmp_path, suffix):
    import bz2
    import gzip

    path = tmp_path / f"c{suffix}"
    opener = gzip.open if suffix.endswith("gz") else bz2.open
    with opener(path, "wt") as f:
        f.write(_flaser() + "\n")
    assert len(read_carmen(path).scans) == 1


@pytest.mark.parametrize("param", ["robot_front_laser_max nan", "robot_front_laser_max -1",
                                   "robot_front_laser_max 0", "robot_frontlaser_offset inf"])
def test_a_layout_param_that_is_not_finite_or_positive_is_an_error_with_its_line(tmp_path, param):
    path = tmp_path / "p.clf"
    path.write_text(f"PARAM {param}\n" + _flaser() + "\n")
    with pytest.raises(LogFormatError, match=r"p\.clf:1: malformed PARAM line"):
        read_carmen(path)


def test_readings_beyond_the_max_range_are_no_return_and_robotlaser_angles_finite(tmp_path):
    path = tmp_path / "m.clf"
    rl_nan = ("ROBOTLASER1 0 nan 3.14159 0.0174 40.0 0.01 0 3 1.0 2.0 3.0 0 "
              "5 6 0.3 5.1 6.1 0.31 0 0 0 0 0 99.0 host 0.0")
    path.write_text("PARAM robot_front_laser_max 1.5\n" + _flaser() + "\n")
    (scan,) = [s.scan for s in read_carmen(path).scans]
    assert scan.max_range_m == 1.5 and np.all(scan.ranges_m <= 1.5)
    assert np.count_nonzero(scan.ranges_m < 1.5) == 4  # 1.0 readings kept, 81.91 is no return
    path.write_text(rl_nan + "\n")
    with pytest.raises(LogFormatError, match=r"m\.clf:1: malformed ROBOTLASER1"):
        read_carmen(path)

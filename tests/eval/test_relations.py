"""The Kümmerle et al. 2009 relation metric against hand-computed answers."""

import numpy as np
import pytest

from gnt_slam.errors import FileFormatError
from gnt_slam.eval.relations import read_relations, relation_errors


def _write(tmp_path, rows):
    path = tmp_path / "r.relations"
    path.write_text("\n".join(" ".join(f"{v:.6f}" for v in r) for r in rows) + "\n")
    return path


def test_exact_trajectory_has_zero_error_and_a_known_offset_is_measured(tmp_path):
    stamps = np.array([0.0, 1.0, 30.0])
    poses = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, np.pi / 2], [1.0, 2.0, np.pi / 2]])
    # true relations: 0->1 is (1, 0, 90 deg); 0->30 claims (1, 2.3, 90 deg) (0.3 m off in y)
    rel = read_relations(_write(tmp_path, [[0, 1, 1, 0, 0, 0, 0, np.pi / 2],
                                           [0, 30, 1, 2.3, 0, 0, 0, np.pi / 2],
                                           [5, 6, 0, 0, 0, 0, 0, 0]]))
    err = relation_errors(stamps, poses, rel)
    assert err.unmatched == 1  # t = 5, 6 has no pose within the tolerance
    # e = rel^-1 est: est = (1, 2, 90deg), rel = (1, 2.3, 90deg) -> e.t = R(-90deg)(0, -0.3)
    assert np.allclose(err.trans_m, [0.0, 0.3], atol=1e-6)
    assert np.allclose(err.rot_deg, [0.0, 0.0], atol=1e-4)
    s = err.summary()
    assert s["matched"] == 2 and s["short_span"]["count"] == 1 and s["long_span"]["count"] == 1
    assert s["long_span"]["trans_mean_m"] == pytest.approx(0.3, abs=1e-6)
    assert s["trans_mean_m"] == pytest.approx(0.15, abs=1e-6)


def test_rotation_error_in_degrees(tmp_path):
    rel = read_relations(_write(tmp_path, [[0, 1, 0, 0, 0, 0, 0, 0.1]]))
    err = relation_errors(np.array([0.0, 1.0]), np.zeros((2, 3)), rel)
    assert err.rot_deg[0] == pytest.approx(np.degrees(0.1))


def test_malformed_relations_name_the_line(tmp_path):
    path = tmp_path / "bad.relations"
    path.write_text("0 1 0 0 0 0 0 0\n0 1 x 0 0 0 0 0\n")
    with pytest.raises(FileFormatError, match=r"bad\.relations:2"):
        read_relations(path)

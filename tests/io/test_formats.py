"""TUM, g2o (read back by gtsam.readG2o), PLY and map_server round trips."""

import gtsam
import numpy as np
import pytest

from gnt_slam.errors import GntSlamError
from gnt_slam.io.g2o import read_g2o, write_g2o
from gnt_slam.io.map_server import read_map_server, write_map_server
from gnt_slam.io.ply import read_ply, write_ply
from gnt_slam.io.tum import read_tum, write_tum
from gnt_slam.slam.base import EdgeKind, GraphEdge, Keyframe


def test_tum_round_trip_and_quaternion():
    t = np.array([1.5, 2.5, 3.5])
    poses = np.array([[0.0, 0.0, 0.0], [1.0, -2.0, 1.2], [3.0, 4.0, -3.0]])
    path_file = None
    import tempfile
    from pathlib import Path
    with tempfile.TemporaryDirectory() as d:
        path_file = Path(d) / "t.tum"
        write_tum(path_file, t, poses)
        rows = np.loadtxt(path_file)
        assert rows.shape == (3, 8) and np.allclose(rows[:, 3:6], 0.0)
        assert np.allclose(np.linalg.norm(rows[:, 4:8], axis=1), 1.0)
        t2, p2 = read_tum(path_file)
    assert np.allclose(t2, t) and np.allclose(p2, poses, atol=1e-6)


def _graph():
    rng = np.random.default_rng(0)
    kfs = [Keyframe(i, float(i), np.array([i * 0.5, 0.1 * i, 0.05 * i]), np.zeros(3),
                    np.zeros((0, 2))) for i in range(5)]
    edges = []
    for i, j, kind in [(0, 1, EdgeKind.ICP), (1, 2, EdgeKind.ODOMETRY), (2, 3, EdgeKind.ICP),
                       (3, 4, EdgeKind.ICP), (0, 4, EdgeKind.LOOP)]:
        A = rng.normal(size=(3, 3))
        info = A @ A.T + 3 * np.eye(3)
        edges.append(GraphEdge(i, j, rng.normal(size=3) * 0.3, info, kind))
    return kfs, edges


def test_g2o_read_back_by_gtsam_gives_same_graph(tmp_path):
    kfs, edges = _graph()
    path = tmp_path / "g.g2o"
    write_g2o(path, kfs, edges)
    graph, initial = gtsam.readG2o(str(path), is3D=False)
    assert graph.size() == len(edges) and initial.size() == len(kfs)
    for kf in kfs:
        p = initial.atPose2(kf.index)
        assert np.allclose([p.x(), p.y(), p.theta()], kf.T_map_robot, atol=1e-8)
    for k, e in enumerate(edges):
        f = graph.at(k)
        assert list(f.keys()) == [e.i, e.j]
        m = f.measured()
        assert np.allclose([m.x(), m.y(), m.theta()], e.measurement, atol=1e-8)
        R = f.noiseModel().R()
        assert np.allclose(R.T @ R, e.information, rtol=1e-6)
    vertices, edges2 = read_g2o(path)
    assert len(vertices) == 5 and np.allclose(edges2[4][3], edges[4].information)


def test_g2o_malformed_line_names_line(tmp_path):
    path = tmp_path / "bad.g2o"
    path.write_text("VERTEX_SE2 0 0 0 0\nEDGE_SE2 0 1 oops\n")
    with pytest.raises(GntSlamError, match=":2"):
        read_g2o(path)


def test_ply_round_trip(tmp_path):
    pts = np.random.default_rng(1).uniform(-5, 5, (100, 2))
    write_ply(tmp_path / "m.ply", pts)
    assert np.allclose(read_ply(tmp_path / "m.ply"), pts, atol=1e-5)


def test_map_server_round_trip_and_orientation(tmp_path):
    grid = np.full((4, 6), -1, dtype=np.int8)
    grid[0, :] = 100  # lowest row in y
    grid[1:3, 1:5] = 0
    pgm, yaml_path = write_map_server(tmp_path / "map", grid, 0.1, (-1.0, 2.0))
    assert pgm.exists() and yaml_path.exists()
    from PIL import Image
    img = np.asarray(Image.open(pgm))
    assert np.all(img[-1] == 0)  # lowest y is the bottom image row, drawn black
    g2, res, origin = read_map_server(yaml_path)
    assert np.array_equal(g2, grid) and res == 0.1 and np.allclose(origin, [-1.0, 2.0])
    with pytest.raises(GntSlamError):
        write_map_server(tmp_path / "bad", np.full((2, 2), 7), 0.1, (0, 0))


def test_tum_with_a_nan_is_an_error_naming_the_row(tmp_path):
    path = tmp_path / "t.tum"
    path.write_text("0 0 0 0 0 0 0 1\n1 nan 0 0 0 0 0 1\n")
    with pytest.raises(GntSlamError, match=r"t\.tum: non-finite value in data row 2"):
        read_tum(path)

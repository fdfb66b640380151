"""An empty point map is a normal state: a robot in a hall whose walls are all beyond the
laser's range sees nothing, and its run folder is still written whole (issue 14: the run
failed with "open3d could not write the PLY file")."""

import json

import numpy as np

from gnt_slam.explore.run import run_explore
from gnt_slam.io.ply import read_ply, write_ply

HALL = "boundary: [[0, 0], [40, 0], [40, 40], [0, 40], [0, 0]]\nstart: [20.0, 20.0, 0.0]\n"
FILES = ["config.yaml", "metrics.json", "trajectory_gt.tum", "trajectory_est.tum",
         "trajectory_odom.tum", "pose_graph.g2o", "map.ply", "map.pgm", "map.yaml",
         "gnt_events.jsonl", "gnt_final.json", "figures/final.png", "figures/coverage.png"]


def test_an_empty_point_map_round_trips_as_a_ply_of_no_vertex(tmp_path):
    write_ply(tmp_path / "empty.ply", np.zeros((0, 2)))
    assert read_ply(tmp_path / "empty.ply").shape == (0, 2)
    write_ply(tmp_path / "one.ply", np.array([[1.0, 2.0]]))
    np.testing.assert_allclose(read_ply(tmp_path / "one.ply"), [[1.0, 2.0]])


def test_a_start_that_sees_no_wall_writes_a_whole_run_folder(tmp_path):
    world = tmp_path / "hall.yaml"
    world.write_text(HALL)  # 20 m from the start to every wall, the laser reaches 8 m
    out = tmp_path / "run"
    metrics = run_explore(str(world), out_dir=out, max_steps=12)
    assert metrics["terminated"] == "max_steps" and metrics["steps"] == 12
    assert [f for f in FILES if not (out / f).is_file()] == []
    assert read_ply(out / "map.ply").shape == (0, 2)  # nothing seen: an empty map
    saved = json.loads((out / "metrics.json").read_text())
    assert saved["keyframes"] >= 1 and 0.0 < saved["coverage"] < 0.2  # free space was seen

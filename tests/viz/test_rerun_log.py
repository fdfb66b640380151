"""rerun recordings (gnt_slam/viz/rerun_log.py): a short exploration recorded with --rrd and
read back with the rerun SDK; no rerun import without --rrd; the ellipses' scale."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import chi2

from gnt_slam.cli import main
from gnt_slam.config import RerunConfig
from gnt_slam.viz.rrd_read import positions_xy, read_rrd, scalar, strips_xy

REPO = Path(__file__).resolve().parents[2]
STEPS = 30


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("rrd")
    rrd = tmp / "run.rrd"
    assert main(["explore", "--world", "paper_corridor", "--max-steps", str(STEPS), "--seed",
                 "0", "--out", str(tmp / "run"), "--rrd", str(rrd)]) == 0
    return read_rrd(rrd), tmp / "run"


def test_every_step_is_on_the_step_timeline(recorded):
    rec, _ = recorded
    assert rec.timeline_values().tolist() == list(range(STEPS))
    for entity in ("/map/robot/true", "/map/robot/estimated", "/map/robot/odometry",
                   "/map/gaps", "/map/gaps/ellipses", "/metrics/coverage"):
        assert rec.rows(entity) == STEPS, entity


def test_heavy_entities_at_their_rates(recorded):
    rec, _ = recorded
    cfg = RerunConfig()
    every = {"/map/points": cfg.map_every_steps, "/map/trajectory/true": cfg.map_every_steps,
             "/map/trajectory/estimated": cfg.map_every_steps,
             "/map/trajectory/odometry": cfg.map_every_steps,
             "/map/grid/image": cfg.grid_every_steps}
    for entity, n in every.items():
        assert rec.rows(entity) == len(range(0, STEPS, n)), entity
    assert 1 <= rec.rows("/tree") <= len(range(0, STEPS, cfg.tree_every_steps))


def test_recorded_values_match_the_run_folder(recorded):
    rec, run = recorded
    true_tum = np.loadtxt(run / "trajectory_gt.tum")
    robot = rec.column("/map/robot/true", "Points2D:positions")
    assert np.allclose([positions_xy(v)[0] for v in robot.values], true_tum[:, 1:3], atol=1e-5)
    strip = strips_xy(rec.column("/map/trajectory/true", "LineStrips2D:strips").last())[0]
    last_logged = rec.column("/map/trajectory/true", "LineStrips2D:strips").index[-1]
    assert np.allclose(strip, true_tum[: last_logged + 1, 1:3], atol=1e-5)
    coverage = json.loads((run / "metrics.json").read_text())["coverage"]  # 5 decimals
    assert scalar(rec.column("/metrics/coverage", "Scalars:scalars").last()) == pytest.approx(
        coverage, abs=1e-5)
    nodes = rec.column("/tree", "GraphNodes:node_ids").last().as_py()
    edges = rec.column("/tree", "GraphEdges:edges").last().as_py()
    assert nodes[0] == "root" and all(e["first"] in nodes and e["second"] in nodes
                                      for e in edges)
    assert len(edges) == len(nodes) - 1  # a tree


def test_no_rerun_import_without_a_recording(tmp_path):
    """A run without --rrd / --viewer never imports rerun (the NullView)."""
    code = ("import sys; from gnt_slam.cli import main; "
            f"rc = main(['explore', '--world', 'paper_corridor', '--max-steps', '3', "
            f"'--out', {str(tmp_path / 'r')!r}]); "
            "assert rc == 0; print('rerun' in sys.modules)")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        p for p in (str(REPO), os.environ.get("PYTHONPATH")) if p))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         timeout=120, check=True)
    assert out.stdout.strip().splitlines()[-1] == "False"


def test_ellipse_polyline_is_the_95_percent_contour():
    from gnt_slam.viz.rerun_log import ellipse_polyline

    cov = np.array([[0.09, 0.03], [0.03, 0.02]])
    mean = np.array([1.0, -2.0])
    xy = ellipse_polyline(mean, cov)
    d = xy - mean
    mahalanobis2 = np.einsum("ij,jk,ik->i", d, np.linalg.inv(cov), d)
    assert np.allclose(mahalanobis2, chi2.ppf(0.95, 2))  # 5.991 everywhere on the contour
    assert np.allclose(xy[0], xy[-1])  # closed

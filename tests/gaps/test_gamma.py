"""Gamma (eqs. 4-6): the map density shapes the process noise of a gap."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gnt_slam.config import GapConfig
from gnt_slam.gaps.gamma import (
    MIN_NEIGHBOURS,
    gamma,
    gammas,
    major_axis,
    neighbourhood_covariance,
    round_like,
    shape_covariance,
)
from gnt_slam.gaps.types import Side
from gnt_slam.gaps.visibility import GapDetector
from gnt_slam.slam.point_map import PointMap

N, RADIUS_M = 15, 1.5  # the same n and R for both scenes


def _wall_end_gamma(scenes):
    wall = scenes.polyline((-1.0, 1.5), (30.0, 1.5))  # a long straight wall seen once
    point_map = scenes.scan_map(wall, [(0.0, 0.0, 0.0)], noise_m=0.01, seed=5)
    T = np.zeros(3)
    dets = [d for d in GapDetector(GapConfig(), 0.2).detect(T, point_map) if d.bearing_rad < 1]
    assert dets and all(d.side == Side.L for d in dets)
    end = max(dets, key=lambda d: d.tangent_xy[0])  # the visible end of the wall
    assert end.tangent_xy[0] > 6.5
    return gamma(point_map, end.tangent_xy, N, RADIUS_M, 2.0, 1e-4)


def test_sparse_wall_end_gamma_is_long_along_the_wall(scenes):
    G = _wall_end_gamma(scenes)
    major, minor, axis = major_axis(G)
    angle_to_wall_deg = np.degrees(np.arccos(abs(axis[0])))
    assert angle_to_wall_deg < 10.0
    assert major >= 5.0 * minor


def test_dense_corner_gamma_is_much_smaller_than_wall_end(scenes):
    poses = [(x, 0.0, 0.0) for x in np.arange(0.0, 3.01, 0.5)] + [(5.0, -0.5, np.pi / 2)]
    point_map = scenes.scan_map(scenes.l_corridor(), poses, noise_m=0.01, seed=6)
    G_corner = gamma(point_map, np.array([4.0, 1.0]), N, RADIUS_M, 2.0, 1e-4)
    assert major_axis(G_corner)[0] * 4.0 <= major_axis(_wall_end_gamma(scenes))[0]


def test_shape_covariance_is_v_d_lambda_vt():
    rng = np.random.default_rng(7)
    A = rng.normal(size=(2, 2))
    cov = A @ A.T + 0.01 * np.eye(2)
    G = shape_covariance(cov, 3.0, 1e-6)
    lam, V = np.linalg.eigh(cov)
    lam_g, V_g = np.linalg.eigh(G)
    assert lam_g[1] == pytest.approx(3.0 * lam[1])
    assert lam_g[0] == pytest.approx(lam[0])
    assert abs(V_g[:, 1] @ V[:, 1]) == pytest.approx(1.0)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 10_000), st.floats(1e-6, 1e-2))
def test_gamma_is_symmetric_positive_definite_above_floor(seed, floor):
    pts = np.random.default_rng(seed).normal(size=(50, 2)) * [1.0, 1e-9]  # near-degenerate
    G = gamma(PointMap(pts), pts[0], 20, 5.0, 2.0, floor)
    assert np.allclose(G, G.T)
    assert np.linalg.eigvalsh(G).min() >= floor * (1 - 1e-9)


def test_too_few_neighbours_gives_uniform_disc_covariance():
    G = gamma(PointMap(np.array([[0.0, 0.0], [0.1, 0.0]])), np.zeros(2), 10, 1.0, 2.0, 1e-4)
    assert np.allclose(G, np.eye(2) * 0.25)


def test_round_like_keeps_trace_and_drops_shape():
    G = np.array([[1.0, 0.3], [0.3, 0.1]])
    Gr = round_like(G)
    assert np.trace(Gr) == pytest.approx(np.trace(G))
    assert Gr[0, 1] == 0.0 and Gr[0, 0] == Gr[1, 1]


def test_gammas_of_many_gaps_are_each_gaps_own_to_the_bit():
    """The tracker's batch: the same numbers as eqs. (5)-(6) one gap at a time, a gap in
    sparse map included (the uniform disc)."""
    rng = np.random.default_rng(3)
    point_map = PointMap(np.vstack([rng.uniform(0.0, 4.0, (300, 2)), [[9.0, 9.0]]]))
    gaps_xy = np.vstack([rng.uniform(0.0, 4.0, (12, 2)), [[9.0, 9.0]]])
    one_by_one = []
    for xy in gaps_xy:
        nb = point_map.neighbours(xy, N, 0.5)
        one_by_one.append(shape_covariance(neighbourhood_covariance(nb), 2.0, 1e-4)
                          if len(nb) >= MIN_NEIGHBOURS else np.eye(2) * 0.5**2 / 4.0)
    batch = gammas(point_map, gaps_xy, N, 0.5, 2.0, 1e-4)
    assert np.array_equal(batch, np.array(one_by_one))
    assert np.array_equal(batch[-1], np.eye(2) * 0.0625)

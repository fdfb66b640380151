"""Loop-closure parts with known answers: the correlative matcher and its second-peak test,
Scan Context distances against a brute-force loop, the drift window, pairwise consistency."""

import dataclasses

import numpy as np
import pytest

from gnt_slam.config import LoopClosureConfig
from gnt_slam.geometry import compose, inverse
from gnt_slam.slam.consistency import Closure, ConsistencyFilter
from gnt_slam.slam.correlative import LikelihoodGrid, match, score_at
from gnt_slam.slam.loop_closure import LoopCloser
from gnt_slam.slam.scan_context import shifted_distances

CFG = LoopClosureConfig()


def _wall(a, b, step=0.05):
    a, b = np.asarray(a, float), np.asarray(b, float)
    n = int(np.hypot(*(b - a)) / step) + 1
    return a + np.linspace(0, 1, n)[:, None] * (b - a)


def _transform(T, pts):
    c, s = np.cos(T[2]), np.sin(T[2])
    return pts @ np.array([[c, s], [-s, c]]) + T[:2]


def _match(target, query, T_guess):
    grid = LikelihoodGrid.from_points(target, 0.05, 0.1, 8, 1.5)
    return match(grid, query, T_guess, 1.5, 0.2, 0.0087, min_score=0.3, max_blocks=4096,
                 exclusion_m=0.5, second_margin=3.0 / len(query))


def test_correlative_recovers_a_known_pose_in_a_room_unambiguously():
    room = np.vstack([_wall((0, 0), (6, 0)), _wall((6, 0), (6, 4)), _wall((6, 4), (0, 4)),
                      _wall((0, 4), (0, 0)), _wall((2, 1.5), (3, 1.5))])
    T_true = np.array([0.6, -0.4, 0.1])  # pose of the query frame in the target frame
    query = _transform(inverse(T_true), room)[::3]
    m = _match(room, query, np.zeros(3))
    np.testing.assert_allclose(m.T_target_source, T_true, atol=0.06)
    assert m.score > 0.9
    assert (m.score - m.second_score) * len(query) >= 3.0  # nothing else explains the scan


def test_correlative_flags_a_symmetric_corridor_as_ambiguous():
    corridor = np.vstack([_wall((-20, -1), (20, -1)), _wall((-20, 1), (20, 1))])
    query = corridor[np.abs(corridor[:, 0]) < 4][::2]
    m = _match(corridor, query, np.zeros(3))
    assert m.score > 0.9
    # a shift along the corridor explains the scan as well: fewer than 3 points tell them apart
    assert (m.score - m.second_score) * len(query) < 3.0


def test_score_at_is_the_matchers_score_and_tells_a_room_from_a_corridor():
    """score_at gives the pose the score the search gave it; a pose 0.4 m off scores far
    lower in a room, and as well along a corridor (where only the odometry can decide)."""
    room = np.vstack([_wall((0, 0), (6, 0)), _wall((6, 0), (6, 4)), _wall((6, 4), (0, 4)),
                      _wall((0, 4), (0, 0)), _wall((2, 1.5), (3, 1.5))])
    query = room[::3]
    grid = LikelihoodGrid.from_points(room, 0.05, 0.1, 8, 1.5)
    m = _match(room, query, np.array([0.1, 0.0, 0.0]))
    assert score_at(grid, query, m.T_target_source) == pytest.approx(m.score, abs=1e-6)
    assert score_at(grid, query, m.T_target_source + [0.4, 0.0, 0.0]) < 0.6 * m.score
    corridor = np.vstack([_wall((-20, -1), (20, -1)), _wall((-20, 1), (20, 1))])
    query = corridor[np.abs(corridor[:, 0]) < 4][::2]
    grid = LikelihoodGrid.from_points(corridor, 0.05, 0.1, 8, 1.5)
    assert score_at(grid, query, np.array([0.4, 0.0, 0.0])) == pytest.approx(
        score_at(grid, query, np.zeros(3)), abs=0.02)


def test_scan_context_distance_matches_a_brute_force_loop_and_recovers_the_shift():
    rng = np.random.default_rng(0)
    q = (rng.random((20, 60)) > 0.7).astype(float)
    cands = (rng.random((4, 20, 60)) > 0.7).astype(float)
    cands[1] = np.roll(q, 7, axis=1)  # D_c[:, k + s] = D_q[:, k] at s = 7
    dist, shift = shifted_distances(q, cands)
    for n, cand in enumerate(cands):
        brute = []
        for s in range(60):
            r = np.roll(cand, -s, axis=1)
            qn, rn = np.linalg.norm(q, axis=0), np.linalg.norm(r, axis=0)
            both = (qn > 0) & (rn > 0)
            cos = np.where(both, (q * r).sum(0) / np.maximum(qn * rn, 1e-12), 0.0)
            brute.append(1 - cos.sum() / max(both.sum(), 1))
        assert dist[n] == pytest.approx(min(brute))
    assert dist[1] == pytest.approx(0.0, abs=1e-12) and shift[1] == 7


def test_drift_window_uses_the_shorter_chain_through_an_accepted_closure():
    closer = LoopCloser(CFG, None)
    travel = np.arange(200, dtype=float)  # 1 m per keyframe
    rate = 0.1
    r = closer.drift_radius_m(150, np.array([10, 140]), travel, rate)
    np.testing.assert_allclose(r, CFG.window_base_m + rate * np.array([140.0, 10.0]))
    closer.consistency.accepted.append(Closure(12, 148, np.zeros(3), np.eye(3), 1.0))
    r = closer.drift_radius_m(150, np.array([10, 140]), travel, rate)
    # 10 -> 12 (2 m), across the closure, 148 -> 150 (2 m): 4 m instead of 140 m; for 140 the
    # direct chain (10 m) stays shorter than any way through the closure (130 m)
    np.testing.assert_allclose(r, CFG.window_base_m + rate * np.array([4.0, 10.0]))


def _closures(error_b):
    """Two closures between a straight old stretch and a parallel new one, 1 m apart."""
    poses = np.array([[x, 0.0, 0.0] for x in range(20)] + [[x - 20.0, 0.1, 0.0]
                                                          for x in range(20, 40)], float)
    travel = np.arange(40, dtype=float)
    cov = np.diag([0.02**2, 0.02**2, 0.01**2])
    T_a = np.array([0.0, 1.0, 0.0])  # the truth: the new stretch is 1 m to the left
    T_b = compose(T_a, np.asarray(error_b, float))
    return poses, travel, Closure(2, 22, T_a, cov, 0.9), Closure(8, 28, T_b, cov, 0.9)


@pytest.mark.parametrize("error_b, consistent", [((0.0, 0.0, 0.0), True),
                                                   ((1.0, 0.0, 0.0), False)])
def test_pairwise_consistency_accepts_agreeing_closures_only(error_b, consistent):
    poses, travel, a, b = _closures(error_b)
    filt = ConsistencyFilter(CFG)
    assert filt.offer(a, poses, travel) == []  # waits for a partner
    accepted = filt.offer(b, poses, travel)
    assert (len(accepted) == 2) is consistent


def test_pairwise_consistency_wants_partners_from_other_data():
    poses, travel, a, _ = _closures((0.0, 0.0, 0.0))
    near = Closure(a.i + 1, a.j + 1, a.T_i_j, a.covariance, 0.9)  # overlapping query maps
    filt = ConsistencyFilter(CFG.model_copy(update={"consistency_min_separation": 5}))
    filt.offer(a, poses, travel)
    assert filt.offer(near, poses, travel) == []


def test_a_large_correction_needs_a_partner_from_independent_data():
    """A closure that moves the estimate beyond the base window is not confirmed by a partner
    matched on the same points; with an ordinary correction the same pair is accepted."""
    correction = {"correction_m": 4.0}
    poses, travel, a, b = _closures((0.0, 0.0, 0.0))
    query_a = np.random.default_rng(0).uniform(-3, 3, (200, 2))
    query_b = query_a - (poses[b.j, :2] - poses[a.j, :2])  # the same scene, seen from j_b
    for ordinary, accepted in ((False, 0), (True, 2)):
        extra = {"correction_m": 0.5} if ordinary else correction
        filt = ConsistencyFilter(CFG)
        filt.offer(dataclasses.replace(a, query_xy=query_a, **extra), poses, travel)
        assert len(filt.offer(dataclasses.replace(b, query_xy=query_b, **extra),
                              poses, travel)) == accepted


@pytest.mark.parametrize("explained_m, accepted", [(0.8, 0), (2.5, 2)])
def test_a_correction_beyond_the_chains_drift_needs_an_independent_partner(explained_m,
                                                                            accepted):
    """Under the base window but beyond the drift the chain explains (a 2 m alias in a maze
    after a short chain), two closures matched on the same points are one witness; when the
    chain explains the correction, the same pair is accepted."""
    poses, travel, a, b = _closures((0.0, 0.0, 0.0))
    query_a = np.random.default_rng(0).uniform(-3, 3, (200, 2))
    query_b = query_a - (poses[b.j, :2] - poses[a.j, :2])  # the same scene, seen from j_b
    extra = {"correction_m": 2.0, "explained_m": explained_m}
    assert extra["correction_m"] < CFG.window_base_m
    filt = ConsistencyFilter(CFG)
    filt.offer(dataclasses.replace(a, query_xy=query_a, **extra), poses, travel)
    assert len(filt.offer(dataclasses.replace(b, query_xy=query_b, **extra),
                          poses, travel)) == accepted

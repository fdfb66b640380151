"""GTSAM wrapper: a square loop with a closure, robust loop factors, marginals."""

import numpy as np

from gnt_slam.geometry import between, compose
from gnt_slam.slam.pose_graph import PoseGraph

INFO = np.diag([1 / 0.05**2, 1 / 0.05**2, 1 / 0.02**2])


def _square(noise_rng=None):
    steps = [np.array([1.0, 0.0, 0.0])] * 3 + [np.array([1.0, 0.0, np.pi / 2])]
    truth = [np.zeros(3)]
    for _ in range(3):
        for s in steps:
            truth.append(compose(truth[-1], s))
    return np.array(truth)


def test_loop_closure_reduces_error_and_marginals_shrink():
    rng = np.random.default_rng(0)
    truth = _square()
    g = PoseGraph()
    g.add_pose(0, truth[0])
    g.add_prior(0, truth[0], np.array([0.01, 0.01, 0.01]))
    est = truth[0]
    for k in range(1, len(truth)):
        z = between(truth[k - 1], truth[k]) + rng.normal(0, [0.05, 0.05, 0.02])
        est = compose(est, z)
        g.add_pose(k, est)
        g.add_between(k - 1, k, z, INFO)
        g.update()
    before = np.linalg.norm(g.estimates()[-1, :2] - truth[-1, :2])
    cov_before = g.marginal_covariance(len(truth) - 1)
    g.add_between(0, len(truth) - 1, between(truth[0], truth[-1]), INFO, robust=("cauchy", 1.0))
    g.update(extra_iterations=2)
    after = np.linalg.norm(g.estimates()[-1, :2] - truth[-1, :2])
    assert after < before
    assert np.trace(g.marginal_covariance(len(truth) - 1)) < np.trace(cov_before)
    assert g.estimates().shape == (len(truth), 3)


def test_robust_kernel_limits_a_false_loop():
    truth = _square()
    results = {}
    for kind in (None, ("cauchy", 1.0)):
        g = PoseGraph()
        g.add_pose(0, truth[0])
        g.add_prior(0, truth[0], np.array([0.01, 0.01, 0.01]))
        for k in range(1, len(truth)):
            g.add_pose(k, truth[k])
            g.add_between(k - 1, k, between(truth[k - 1], truth[k]), INFO)
        g.update()
        g.add_between(2, 9, np.array([3.0, 2.0, 1.0]), INFO, robust=kind)
        g.update(extra_iterations=3)
        results[kind] = np.sqrt(np.mean(np.sum((g.estimates()[:, :2] - truth[:, :2]) ** 2, 1)))
    assert results[("cauchy", 1.0)] < 0.2 * results[None]

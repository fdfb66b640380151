"""SE(2) log / exp and pose interpolation (gnt_slam/geometry.py): group identities and a
constant-twist motion whose poses are known in closed form."""

import numpy as np

from gnt_slam.geometry import compose, interpolate_poses, se2_exp, se2_log, wrap_angle


def _arc(t_s: np.ndarray, v_mps: float = 0.5, omega_radps: float = 0.8) -> np.ndarray:
    """Poses of a unicycle driving a circle from the origin: x = v/w sin(wt), y = v/w (1 -
    cos(wt)), theta = wt."""
    th = omega_radps * t_s
    r = v_mps / omega_radps
    return np.column_stack([r * np.sin(th), r * (1.0 - np.cos(th)), wrap_angle(th)])


def test_exp_of_log_is_identity():
    rng = np.random.default_rng(0)
    T = np.column_stack([rng.normal(0, 3, (200, 2)), rng.uniform(-np.pi, np.pi, 200)])
    T[:5, 2] = [0.0, 1e-9, -1e-8, np.pi - 1e-9, 1e-7]  # near the series branch
    assert np.allclose(se2_exp(se2_log(T)), T, atol=1e-12)


def test_exp_of_a_twist_is_the_arc_it_drives():
    # driving v = 0.5 m/s, omega = 0.8 rad/s for 2 s is the twist (1.0, 0, 1.6)
    assert np.allclose(se2_exp(np.array([1.0, 0.0, 1.6]))[0], _arc(np.array([2.0]))[0])


def test_interpolation_reproduces_a_constant_twist_motion():
    t_s = np.linspace(0.0, 6.0, 13)
    t_query = np.linspace(0.0, 6.0, 61)
    assert np.allclose(interpolate_poses(t_query, t_s, _arc(t_s)), _arc(t_query), atol=1e-12)


def test_interpolation_is_frame_invariant_and_clamped():
    t_s = np.array([0.0, 1.0, 3.0])
    T = np.array([[0.0, 0.0, 0.0], [1.0, 0.5, 0.4], [2.0, -1.0, -2.9]])
    G = np.array([5.0, -2.0, 1.0])  # a change of the odometry frame moves all poses alike
    moved = np.array([compose(G, p) for p in T])
    tq = np.array([-1.0, 0.25, 2.2, 9.0])
    direct = np.array([compose(G, p) for p in interpolate_poses(tq, t_s, T)])
    assert np.allclose(interpolate_poses(tq, t_s, moved), direct, atol=1e-12)
    assert np.allclose(interpolate_poses(tq[[0, 3]], t_s, T), T[[0, 2]])

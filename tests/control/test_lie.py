import numpy as np

from pakt_env.control.lie import body_delta, compose_body_delta, exp3, log3, pose_error


def _random_rotvec(rng, max_angle):
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    return axis * rng.uniform(0, max_angle)


def test_exp_log_round_trip_including_near_pi(rng):
    for max_angle in (1e-8, 1e-3, 1.0, np.pi - 1e-6):
        for _ in range(50):
            w = _random_rotvec(rng, max_angle)
            R = exp3(w)
            np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
            np.testing.assert_allclose(log3(R), w, atol=1e-7)


def test_exp_matches_matrix_exponential(rng):
    from scipy.linalg import expm

    for _ in range(20):
        w = _random_rotvec(rng, 3.0)
        W = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
        np.testing.assert_allclose(exp3(w), expm(W), atol=1e-12)


def test_body_delta_inverts_compose(rng):
    for _ in range(20):
        p, R = rng.normal(size=3), exp3(_random_rotvec(rng, 3.0))
        delta = np.concatenate([rng.normal(size=3) * 0.01, _random_rotvec(rng, 0.5)])
        p_t, R_t = compose_body_delta(p, R, delta)
        np.testing.assert_allclose(body_delta(p, R, p_t, R_t), delta, atol=1e-12)


def test_pose_error_is_taken_at_the_tcp_point(rng):
    """A pure rotation about the TCP gives zero translational error, far from the origin."""
    p = np.array([10.0, -5.0, 3.0])
    R = exp3(_random_rotvec(rng, 1.0))
    w = np.array([0.0, 0.0, 0.1])
    e = pose_error(p, exp3(w) @ R, p, R)
    np.testing.assert_allclose(e, np.r_[0, 0, 0, w], atol=1e-12)

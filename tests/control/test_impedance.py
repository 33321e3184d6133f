"""The C1 / C2 torque laws in open loop, at random robot states, against the paper's formulas
assembled here from the model's matrices (Lamdot by finite differences of Lam along the motion,
the nullspace projector written out), and the nullspace torque's defining property."""

import numpy as np
import pytest

from pakt_env.control.damping import damping_matrix
from pakt_env.control.impedance import c1_torque, c2_torque, dynamically_consistent_nullspace_torque
from pakt_env.control.lie import exp3, log3
from tests.conftest import random_configuration

H = 1e-6
K = np.array([2000.0, 2000.0, 2000.0, 150.0, 150.0, 150.0])
ZETA = np.array([1.0, 1.0, 1.0, 0.7, 0.7, 0.7])
K_NULL, D_NULL = 10.0, 3.0


def _state(model, rng):
    q, dq = random_configuration(model, rng), rng.normal(0.0, 0.8, 7)
    dyn = model.update(q, dq)
    copy = {name: np.array(getattr(dyn, name)) for name in ("p", "R", "J", "Jdot", "M", "C", "Lam", "JM_inv", "twist")}
    lam_dot = (model.update(q + H * dq, dq).Lam - model.update(q - H * dq, dq).Lam) / (2 * H)
    return q, dq, copy, lam_dot


def _reference(s, rng):
    """A reference pose a few mm and degrees from the TCP, with a twist and an acceleration."""
    return (s["p"] + rng.normal(0, 0.005, 3), exp3(rng.normal(0, 0.05, 3)) @ s["R"], rng.normal(0, 0.1, 6),
            rng.normal(0, 1.0, 6))


def _nullspace(q, dq, s, q_null):
    N = np.eye(7) - np.linalg.solve(s["M"], s["J"].T @ s["Lam"] @ s["J"])  # I - M^-1 J^T Lam J
    return N.T @ (K_NULL * (q_null - q) - D_NULL * dq)


def test_c1_is_the_papers_fully_compensated_impedance_law(model, rng):
    for _ in range(5):
        q, dq, s, lam_dot = _state(model, rng)
        p_ref, R_ref, v_ref, a_ref = _reference(s, rng)
        q_null = random_configuration(model, rng)
        e = np.r_[p_ref - s["p"], log3(R_ref @ s["R"].T)]
        e_dot = v_ref - s["twist"]
        D = damping_matrix(s["Lam"], K, ZETA, np.eye(6))
        f = s["Lam"] @ a_ref + D @ e_dot + K * e - s["Lam"] @ s["Jdot"] @ dq + 0.5 * lam_dot @ e_dot
        expected = s["J"].T @ f + _nullspace(q, dq, s, q_null) + s["C"] @ dq
        tau = c1_torque(q, dq, s["p"], s["R"], s["J"], s["Jdot"], s["C"], s["Lam"], s["JM_inv"], s["twist"],
                        p_ref, R_ref, v_ref, a_ref, K, ZETA, np.eye(6), q_null, K_NULL, D_NULL)
        np.testing.assert_allclose(tau, expected, rtol=1e-5, atol=1e-5 * np.abs(expected).max())
        assert np.abs(expected).max() > 1.0  # a state far enough from rest that every term counts


def test_c2_is_spring_and_designed_damping_on_the_raw_target(model, rng):
    for _ in range(5):
        q, dq, s, _ = _state(model, rng)
        p_t, R_t, _, _ = _reference(s, rng)
        q_null = random_configuration(model, rng)
        e = np.r_[p_t - s["p"], log3(R_t @ s["R"].T)]
        f = K * e - damping_matrix(s["Lam"], K, ZETA, np.eye(6)) @ s["twist"]
        expected = s["J"].T @ f + _nullspace(q, dq, s, q_null) + s["C"] @ dq
        tau = c2_torque(q, dq, s["p"], s["R"], s["J"], s["C"], s["Lam"], s["JM_inv"], s["twist"], p_t, R_t, K, ZETA,
                        np.eye(6), q_null, K_NULL, D_NULL)
        np.testing.assert_allclose(tau, expected, rtol=1e-6, atol=1e-6 * np.abs(expected).max())


@pytest.mark.parametrize("seed", range(3))
def test_the_nullspace_torque_accelerates_the_tcp_not_at_all(model, seed):
    """Dynamically consistent: the TCP acceleration it causes, J M^-1 tau_null, is zero (while the
    joints do move)."""
    rng = np.random.default_rng(seed)
    q, dq, s, _ = _state(model, rng)
    q_null = random_configuration(model, rng)
    tau = dynamically_consistent_nullspace_torque(q, dq, s["J"], s["Lam"], s["JM_inv"], q_null, K_NULL, D_NULL)
    np.testing.assert_allclose(s["JM_inv"] @ tau, 0.0, atol=1e-9 * np.abs(tau).max())
    assert np.abs(np.linalg.solve(s["M"], tau)).max() > 1e-2

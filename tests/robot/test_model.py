"""Pinocchio model: time derivatives against finite differences, consistency with the plant."""

import mujoco
import numpy as np
import pytest

from pakt_env.backends.mujoco_plant import MujocoPanda
from pakt_env.control.impedance import lambda_dot, lambda_dot_times
from pakt_env.robot import PandaModel, RobotParams
from tests.conftest import random_configuration

H = 1e-6


def _state(model, rng):
    return random_configuration(model, rng), rng.normal(0.0, 0.8, 7)


def test_jdot_qdot_matches_finite_difference(model, rng):
    for _ in range(5):
        q, dq = _state(model, rng)
        dyn = model.update(q, dq)
        Jdot_dq = dyn.Jdot @ dq
        J_plus = model.update(q + H * dq, dq).J.copy()
        J_minus = model.update(q - H * dq, dq).J.copy()
        fd = (J_plus - J_minus) @ dq / (2 * H)
        np.testing.assert_allclose(Jdot_dq, fd, atol=1e-6 * max(1.0, np.abs(fd).max()))
        assert np.abs(fd).max() > 1e-2  # the check is not trivially zero


def test_mdot_equals_c_plus_ct(model, rng):
    for _ in range(5):
        q, dq = _state(model, rng)
        dyn = model.update(q, dq)
        C = dyn.C.copy()
        M_plus = model.update(q + H * dq, dq).M.copy()
        M_minus = model.update(q - H * dq, dq).M.copy()
        np.testing.assert_allclose(C + C.T, (M_plus - M_minus) / (2 * H), atol=1e-6)


def test_lambda_dot_matches_finite_difference(model, rng):
    for _ in range(5):
        q, dq = _state(model, rng)
        dyn = model.update(q, dq)
        analytic = lambda_dot(dyn.Lam, dyn.J, dyn.Jdot, dyn.M_inv, dyn.JM_inv, dyn.C)
        L_plus = model.update(q + H * dq, dq).Lam.copy()
        L_minus = model.update(q - H * dq, dq).Lam.copy()
        fd = (L_plus - L_minus) / (2 * H)
        np.testing.assert_allclose(analytic, fd, atol=1e-5 * max(1.0, np.abs(fd).max()))
        x = rng.normal(size=6)
        fast = lambda_dot_times(dyn.Lam, dyn.Jdot, dyn.JM_inv, dyn.C, x)
        np.testing.assert_allclose(fast, analytic @ x, rtol=1e-9, atol=1e-9)


def test_twist_is_derivative_of_tcp_pose(model, rng):
    """Twist J dq is [v; w] at the TCP in base axes (LOCAL_WORLD_ALIGNED)."""
    q, dq = _state(model, rng)
    twist = model.update(q, dq).twist.copy()
    p0, R0 = model.tcp_pose(q - H * dq)
    p1, R1 = model.tcp_pose(q + H * dq)
    np.testing.assert_allclose(twist[:3], (p1 - p0) / (2 * H), atol=1e-6)
    W = (R1 - R0) / (2 * H) @ model.tcp_pose(q)[1].T  # [w]_x in base axes
    np.testing.assert_allclose(twist[3:], [W[2, 1], W[0, 2], W[1, 0]], atol=1e-6)


def test_model_matches_mujoco_plant(model, rng):
    """Controller model and plant come from one URDF: same M, bias torques and TCP pose."""
    plant = MujocoPanda()
    for _ in range(3):
        q, dq = _state(model, rng)
        plant.reset(q, dq)
        M = np.zeros((7, 7))
        mujoco.mj_fullM(plant.model, plant.data, M)
        dyn = model.update(q, dq)
        np.testing.assert_allclose(dyn.M, M, atol=1e-10)
        np.testing.assert_allclose(dyn.C @ dq + dyn.g, plant.data.qfrc_bias, atol=1e-9)
        p, R = plant.tcp_pose()
        np.testing.assert_allclose(dyn.p, p, atol=1e-12)
        np.testing.assert_allclose(dyn.R, R, atol=1e-12)


def test_tcp_offset_moves_tcp_along_tool_z(robot_params):
    offset = np.array([0.0, 0.0, 0.05])
    shifted = PandaModel(RobotParams.load(tcp_offset=offset))
    base = PandaModel(robot_params)
    q = robot_params.home_q
    p0, R0 = base.tcp_pose(q)
    p1, R1 = shifted.tcp_pose(q)
    np.testing.assert_allclose(p1, p0 + R0 @ offset, atol=1e-12)
    np.testing.assert_allclose(R1, R0, atol=1e-12)


def test_unknown_tcp_frame_lists_frames():
    with pytest.raises(ValueError, match="unknown TCP frame 'nope'.*panda_hand_tcp"):
        PandaModel(RobotParams.load(tcp_frame="nope"))

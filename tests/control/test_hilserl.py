"""C3-C5 exactly as serl_franka_controllers: error sign, asymmetric clip, integral reset."""

import numpy as np
import pytest

from pakt_env.control.controllers import HilSerlImpedance
from pakt_env.control.lie import exp3
from pakt_env.control.params import ControllerParams

C5 = ControllerParams.load("c5")
K = np.array([3000.0] * 3 + [300.0] * 3)
CLIP_POS = np.array([0.0075, 0.0016, 0.0055, 0.010, 0.025, 0.005])  # serl clip_x ... (paper table)
CLIP_NEG = np.array([0.0020, 0.0016, 0.0050, 0.010, 0.025, 0.005])  # serl clip_neg_x ...


def spring_wrench(controller, dyn, offset):
    """The spring wrench with the (filtered) target at ``offset`` (6,) from the measured pose."""
    controller.reset(dyn)
    controller.p_filtered[:] = dyn.p + offset[:3]
    controller.R_filtered[:, :] = exp3(offset[3:]) @ dyn.R
    controller.torque(dyn, controller.p_filtered.copy(), controller.R_filtered.copy(), np.zeros(6), np.zeros(6))
    return controller.spring_wrench.copy()


@pytest.fixture
def c5(model, robot_params):
    dyn = model.update(robot_params.home_q, np.zeros(7))
    return HilSerlImpedance(C5, robot_params), dyn


@pytest.mark.parametrize("axis", range(6))
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_c5_spring_wrench_matches_serl_by_hand(c5, axis, sign):
    """A target far along +axis: serl's error = measured - desired < 0 is clipped at -clip_neg,
    the wrench -K error = +K clip_neg pulls toward it; along -axis the bound is clip_pos.
    E.g. a target 10 mm in +x gives +3000 N/m * 2 mm = +6.0 N (not 22.5 N)."""
    controller, dyn = c5
    offset = np.zeros(6)
    offset[axis] = sign * (0.01 if axis < 3 else 0.1)
    w = spring_wrench(controller, dyn, offset)
    expected = np.zeros(6)
    expected[axis] = sign * K[axis] * (CLIP_NEG if sign > 0 else CLIP_POS)[axis]
    np.testing.assert_allclose(w, expected, atol=1e-9)
    if axis == 0:
        assert w[0] == pytest.approx(6.0 if sign > 0 else -22.5)


def test_c5_inside_the_clip_uses_the_quaternion_vector_error(c5):
    """Small rotation about base z: the error is sin(theta / 2), about half the angle."""
    controller, dyn = c5
    w = spring_wrench(controller, dyn, np.array([0.001, 0, 0, 0, 0, 0.004]))
    assert w[0] == pytest.approx(3000.0 * 0.001)
    assert w[5] == pytest.approx(300.0 * np.sin(0.002), rel=1e-9)


def test_integral_is_zeroed_by_every_new_target(model, robot_params):
    c4 = HilSerlImpedance(ControllerParams.load("c4"), robot_params)
    dyn = model.update(robot_params.home_q, np.zeros(7))
    c4.reset(dyn)
    c4.p_filtered[:] = dyn.p + [0.001, 0, 0]
    for _ in range(5):
        c4.torque(dyn, c4.p_filtered.copy(), dyn.R, np.zeros(6), np.zeros(6))
    np.testing.assert_allclose(c4.error_integral[0], -5 * 0.001, rtol=0.05)  # measured - desired, no dt
    c4.new_target()
    assert not c4.error_integral.any()


def test_stack_zeroes_the_integral_when_a_target_arrives(robot_params):
    from pakt_env.backends.mujoco_plant import MujocoPanda
    from pakt_env.control.stack import ControlStack, run_ticks

    plant = MujocoPanda(robot_params, gravity_by_robot=True)
    stack = ControlStack("c4", "peg", robot=robot_params, gravity_by_robot=True)
    stack.reset(plant.read_state())
    stack.command_action(np.array([0.005, 0, 0, 0, 0, 0]))
    run_ticks(stack, plant, 50)
    assert np.abs(stack.controller.error_integral).max() > 0
    stack.command_action(np.zeros(6))
    assert not stack.controller.error_integral.any()

"""Closed-loop behaviour of the control stack on the MuJoCo plant."""

import numpy as np
import pytest

from pakt_env.backends.mujoco_plant import MujocoPanda
from pakt_env.control.lie import exp3, log3
from pakt_env.control.stack import ControlStack, run_ticks
from pakt_env.robot import RobotParams

TICKS = 100


def make(controller="pakt", task="peg", gravity_by_robot=False, **robot_overrides):
    robot = RobotParams.load(**robot_overrides)
    backend = MujocoPanda(robot, gravity_by_robot=gravity_by_robot)
    stack = ControlStack(controller, task, robot=robot, gravity_by_robot=gravity_by_robot)
    stack.reset(backend.read_state())
    return backend, stack


def step(stack, backend, action=None, n=1):
    for _ in range(n):
        stack.command_action(np.zeros(6) if action is None else action)
        run_ticks(stack, backend, TICKS)


@pytest.mark.parametrize(
    "delta",
    [
        [0.002, 0, 0, 0, 0, 0],
        [0, -0.002, 0, 0, 0, 0],
        [0, 0, 0.002, 0, 0, 0],
        [0, 0, 0, 0, 0, 0.004],
        [0, 0, 0, 0.004, 0, 0],
        [0.002, -0.001, 0.001, 0.002, -0.002, 0.003],
    ],
)
def test_one_action_moves_by_its_delta(delta):
    """One action, then zero actions: the TCP moves by the body-frame delta (not 2x, not 1/2x)."""
    delta = np.asarray(delta, dtype=float)
    backend, stack = make()
    p0, R0 = backend.tcp_pose()
    step(stack, backend, delta)
    step(stack, backend, n=15)
    p, R = backend.tcp_pose()
    moved = np.r_[R0.T @ (p - p0), log3(R0.T @ R)]
    err_t = np.linalg.norm(moved[:3] - delta[:3])
    err_r = np.linalg.norm(moved[3:] - delta[3:])
    assert err_t < 0.1 * max(np.linalg.norm(delta[:3]), 1e-3), (moved, delta)
    assert err_r < 0.1 * max(np.linalg.norm(delta[3:]), 2e-3), (moved, delta)


@pytest.mark.parametrize("axis, wrench, stiffness", [
    (0, 10.0, 3000.0), (1, -10.0, 3000.0), (2, 10.0, 3000.0), (3, 1.0, 300.0), (4, -1.0, 300.0), (5, 1.0, 300.0)])
def test_static_stiffness_about_the_target_is_k(axis, wrench, stiffness):
    """Hold a fixed target and push the TCP with a constant wrench: the steady deflection is
    wrench / K in every axis (the paper's K = 3000 N/m, 300 Nm/rad), within 5 %."""
    backend, stack = make()
    p0, R0 = backend.tcp_pose()
    stack.command_pose(p0, R0)
    w = np.zeros(6)
    w[axis] = wrench
    backend.set_tcp_wrench(w)
    run_ticks(stack, backend, 3000)  # no new actions: each would re-target the deflected pose
    p, R = backend.tcp_pose()
    deflection = np.r_[p - p0, log3(R @ R0.T)][axis]  # base axes, as the wrench
    assert deflection * stiffness / wrench == pytest.approx(1.0, rel=0.05)


@pytest.mark.parametrize("controller", ["pakt", "c2", "c3", "c5"])
@pytest.mark.parametrize("gravity_by_robot", [False, True])
def test_zero_actions_hold_pose_under_gravity(controller, gravity_by_robot):
    backend, stack = make(controller, gravity_by_robot=gravity_by_robot)
    p0, R0 = backend.tcp_pose()
    step(stack, backend, n=20)
    p, R = backend.tcp_pose()
    assert np.linalg.norm(p - p0) < 1e-5  # 0.01 mm
    assert np.linalg.norm(log3(R0.T @ R)) < 1e-4


def test_gravity_is_not_added_twice():
    """A stack that adds gravity on a robot that also adds it lifts the arm: the switch matters."""
    robot = RobotParams.load()
    backend = MujocoPanda(robot, gravity_by_robot=True)
    stack = ControlStack("pakt", "peg", robot=robot, gravity_by_robot=False)
    stack.reset(backend.read_state())
    p0, _ = backend.tcp_pose()
    step(stack, backend, n=10)
    assert np.linalg.norm(backend.tcp_pose()[0] - p0) > 5e-3


def test_torque_rate_and_magnitude_limits_bind_and_hold_under_a_large_command(robot_params):
    """C2 tracks a 47 cm step of its raw target (no reference generator in front): the law asks
    for more than the joints can give, so both limits bind, and neither is ever exceeded."""
    backend, stack = make("c2")
    sent = []
    stack.command_pose(backend.tcp_pose()[0] + np.array([0.3, -0.3, -0.2]), backend.tcp_pose()[1])
    for _ in range(500):
        tau = stack.tick(backend.read_state())
        backend.write_torque(tau)
        backend.tick()
        sent.append(tau)
    sent = np.array(sent)
    limit, step_limit = robot_params.joint_torque_limit, robot_params.torque_rate_limit * robot_params.control_dt
    assert np.all(np.abs(sent) <= limit + 1e-12)
    assert np.abs(np.diff(sent, axis=0)).max() <= step_limit + 1e-12
    np.testing.assert_allclose(np.abs(sent).max(axis=0), limit)  # every joint reached its limit
    assert np.abs(np.diff(sent, axis=0)).max() == pytest.approx(step_limit)


@pytest.mark.parametrize("bad", [np.full(6, np.nan), np.r_[0, 0, np.inf, 0, 0, 0], np.zeros(5), np.zeros((6, 1))])
def test_bad_action_raises_and_keeps_the_target(bad):
    backend, stack = make()
    target = stack.p_target.copy()
    with pytest.raises(ValueError, match="action delta"):
        stack.command_action(bad)
    np.testing.assert_array_equal(stack.p_target, target)


def test_nan_torque_never_reaches_the_backend(monkeypatch, robot_params):
    backend, stack = make()
    received = []
    write = backend.write_torque
    monkeypatch.setattr(backend, "write_torque", lambda tau: (received.append(np.array(tau)), write(tau)))
    step(stack, backend, n=2)
    stack.controller.params[0] = np.nan  # a corrupted gain: the control law's torque is NaN
    p0, _ = backend.tcp_pose()
    step(stack, backend, n=5)
    received = np.array(received)
    assert np.all(np.isfinite(received))
    assert np.all(np.abs(received) <= robot_params.joint_torque_limit)
    assert stack.safety.faults == 5 * TICKS and "non-finite" in stack.safety.last_fault
    assert np.linalg.norm(backend.tcp_pose()[0] - p0) < 1e-3  # held by gravity + damping


def test_c5_spring_wrench_never_exceeds_k_times_clip():
    backend, stack = make("c5")
    prm = stack.params
    springs = []
    p0, R0 = backend.tcp_pose()
    for axis in range(6):
        for sign in (1.0, -1.0):
            offset = np.zeros(6)
            offset[axis] = sign * (0.05 if axis < 3 else 0.4)
            stack.command_pose(p0 + offset[:3], exp3(offset[3:]) @ R0)
            for _ in range(600):
                backend.write_torque(stack.tick(backend.read_state()))
                backend.tick()
                springs.append(stack.controller.spring_wrench.copy())
            stack.command_pose(p0, R0)
            run_ticks(stack, backend, 1500)
    springs = np.array(springs)
    # serl: error = measured - desired in [-clip_neg, +clip_pos], spring wrench = -K error
    upper, lower = prm.stiffness * prm.clip_negative, -prm.stiffness * prm.clip_positive
    assert np.all(springs <= upper + 1e-9) and np.all(springs >= lower - 1e-9)
    np.testing.assert_allclose(springs.max(axis=0), upper, rtol=1e-6)  # the clip binds
    np.testing.assert_allclose(springs.min(axis=0), lower, rtol=1e-6)


def test_momentum_observer_recovers_an_applied_wrench():
    backend, stack = make()
    applied = np.array([6.0, -4.0, 8.0, 0.4, -0.3, 0.2])
    step(stack, backend, n=2)
    backend.set_tcp_wrench(applied)
    step(stack, backend, n=5)
    # After 0.5 s (50 observer time constants) only the model and discretization error is left:
    # every component within 1 % of its own value (measured: <= 0.005 N and <= 0.001 Nm). A
    # wrench at the wrong point (torques about the base origin) or in the wrong axes is far off.
    np.testing.assert_allclose(stack.wrench_estimate, applied, rtol=0.01, atol=0.0)


@pytest.mark.parametrize("force, expected", [(5.0, 0.05), (20.0, 0.10)])
def test_guide_mode_constant_push_gives_admittance_velocity(force, expected):
    """f = 5 N -> v = f / D_a = 0.05 m/s; f = 20 N -> the 0.1 m/s velocity limit."""
    backend, stack = make()
    stack.engage_guide()
    backend.set_tcp_wrench(np.array([force, 0, 0, 0, 0, 0]))
    velocities = []
    for _ in range(15):
        p_before = backend.tcp_pose()[0]
        run_ticks(stack, backend, TICKS)
        velocities.append((backend.tcp_pose()[0] - p_before) / 0.1)
    v = np.mean(velocities[-5:], axis=0)
    assert v[0] == pytest.approx(expected, rel=0.05)
    assert np.abs(v[1:]).max() < 0.05 * expected


def _switch_jump(stack, backend, switch):
    before = [stack.tick(backend.read_state()) for _ in range(1)]
    backend.write_torque(before[-1])
    backend.tick()
    prev = stack.tick(backend.read_state())
    backend.write_torque(prev)
    backend.tick()
    switch()
    after = stack.tick(backend.read_state())
    return np.abs(after - prev).max()


@pytest.mark.parametrize("gravity_by_robot", [False, True])
def test_guide_entry_and_exit_are_bumpless(gravity_by_robot):
    # A huge rate limit so that the safety layer cannot hide a jump.
    backend, stack = make(gravity_by_robot=gravity_by_robot, torque_rate_limit=1e9)
    step(stack, backend, np.array([0.003, 0, -0.002, 0, 0, 0.005]))
    step(stack, backend, n=10)
    assert _switch_jump(stack, backend, stack.engage_guide) < 0.05
    backend.set_tcp_wrench(np.array([3.0, 0, 0, 0, 0, 0]))
    run_ticks(stack, backend, 500)
    backend.set_tcp_wrench(np.zeros(6))
    run_ticks(stack, backend, 300)
    assert _switch_jump(stack, backend, stack.release_guide) < 0.05


def test_bad_target_pose_raises():
    backend, stack = make()
    p, R = backend.tcp_pose()
    with pytest.raises(ValueError, match="target position"):
        stack.command_pose(np.r_[p[:2], np.nan], R)
    with pytest.raises(ValueError, match="not a rotation"):
        stack.command_pose(p, 2 * R)
    with pytest.raises(ValueError, match="unknown controller 'c9'.*c5.*pakt"):
        ControlStack("c9")


def _blockwise_tick(stack, state):
    """The tick composed from the blocks' own methods (the order of the stack's docstring): the
    oracle for the compiled ``_stack_tick``."""
    from pakt_env.control.lie import pose_error
    from pakt_env.control.stack import GUIDE

    dyn = stack.model.update(state.q, state.dq, stack.dyn)
    wrench = stack.observer.update(dyn, state.tau_motor)
    ref = stack.reference
    if stack.mode == GUIDE:
        adm = stack.admittance
        adm.step(wrench, dyn.p, dyn.R)
        if stack.workspace is not None and stack.workspace.clip(adm.p, adm.R):
            adm.v[stack.workspace.last_clipped] = 0.0
            adm.a[stack.workspace.last_clipped] = 0.0
        desired = (adm.p, adm.R, adm.v, adm.a)
    else:
        if ref is not None:
            stack.v_target[:] = pose_error(stack.p_target, stack.R_target, ref.p, ref.R) / stack.robot.policy_dt
        desired = (stack.p_target, stack.R_target, stack.v_target, np.zeros(6))
    if ref is not None:
        ref.step(*desired)
        desired = (ref.p, ref.R, ref.v, ref.a)
    tau = stack.controller.torque(dyn, *desired)
    return stack.safety.apply(tau, dyn.dq, np.zeros(7) if stack.gravity_by_robot else dyn.g)


@pytest.mark.parametrize("controller", ["pakt", "c2", "c5"])
@pytest.mark.parametrize("guide", [False, True])
def test_the_compiled_tick_equals_the_blocks_composed(controller, guide):
    """Two identical stacks on two identical plants: one ticks compiled, the other through the
    blocks' methods; torques agree every tick (policy or guide mode, a workspace box that binds)."""
    from pakt_env.tasks import get_task

    task = get_task("peg")
    robot = RobotParams.load()
    pairs = []
    for _ in range(2):
        backend = MujocoPanda(robot)
        stack = ControlStack(controller, "peg", robot=robot, workspace=task.workspace_box())
        stack.reset(backend.read_state())
        if guide:
            stack.engage_guide()
            backend.set_tcp_wrench(np.array([15.0, -10.0, 12.0, 0.5, -0.4, 0.3]))
        pairs.append((backend, stack))
    (plant_a, compiled), (plant_b, composed) = pairs
    rng = np.random.default_rng(3)
    worst = 0.0
    for k in range(600):
        if not guide and k % TICKS == 0:
            action = rng.uniform(-0.02, 0.02, 6)
            compiled.command_action(action)
            composed.command_action(action)
        tau_a = compiled.tick(plant_a.read_state())
        tau_b = _blockwise_tick(composed, plant_b.read_state())
        worst = max(worst, np.abs(tau_a - tau_b).max())
        plant_a.write_torque(tau_a)
        plant_a.tick()
        plant_b.write_torque(tau_b)
        plant_b.tick()
    assert worst < 1e-9
    assert np.abs(plant_a.tcp_pose()[0] - plant_b.tcp_pose()[0]).max() < 1e-9
    if guide:  # the push moved the virtual pose into the box's walls
        assert compiled.take_workspace_clips() > 0

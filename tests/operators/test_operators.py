"""Simulated operators: they solve the tasks, deterministically, through the real interfaces."""

import numpy as np
import pytest

from pakt_env.bench.operators import kinesthetic_demo, spacemouse_demo
from pakt_env.envs import PaktEnv
from pakt_env.operators import KinestheticOperator
from pakt_env.wrappers import GuideMode


@pytest.mark.parametrize("task", ["peg", "busbar"])
def test_kinesthetic_operator_inserts(task):
    env, poses, actions, clipped, info = kinesthetic_demo(task, seed=3)
    assert info["success"] and len(actions) < env.unwrapped.task.episode_length


@pytest.mark.parametrize("task", ["peg", "busbar"])
def test_each_stored_guide_action_is_the_realized_motion(task):
    """Each stored action of a guided demonstration, scaled by the env's action scale, is the
    distance the controller's TCP moved over its step (between the poses of the periods' last
    ticks; a norm, so the body frame of the action does not matter); on the steps the env
    reports clipped it is at the bound and short of the motion."""
    env = GuideMode(PaktEnv(task, obs_mode="state"))
    operator = KinestheticOperator(env, seed=3)
    env.reset(seed=3)
    operator.engage(env)
    poses, actions, clipped = [env.unwrapped.state.ctrl_p.copy()], [], []
    for _ in range(env.unwrapped.task.episode_length):
        _, _, terminated, truncated, info = env.step(np.zeros(6))
        poses.append(env.unwrapped.state.ctrl_p.copy())
        actions.append(info["intervene_action"])
        clipped.append(info["guide_clipped"] > 0)
        if terminated or truncated:
            break
    actions, clipped = np.array(actions), np.array(clipped)
    assert info["success"] and clipped.any() and not clipped.all()
    moved = np.linalg.norm(np.diff(poses, axis=0), axis=1)
    stored = np.linalg.norm(actions[:, :3] * env.unwrapped.action_scale[:3], axis=1)
    np.testing.assert_allclose(stored[~clipped], moved[~clipped], atol=1e-6)
    assert (np.abs(actions[clipped]).max(axis=1) == 1.0).all() and (stored[clipped] < moved[clipped]).all()


@pytest.mark.parametrize("task", ["ram", "limit_fixture"])
def test_spacemouse_operator_inserts(task):
    env, info = spacemouse_demo(task, seed=3)
    assert info["success"]


def test_operators_are_deterministic_under_a_seed():
    _, poses_a, actions_a, _, _ = kinesthetic_demo("peg", seed=5)
    _, poses_b, actions_b, _, _ = kinesthetic_demo("peg", seed=5)
    np.testing.assert_array_equal(poses_a, poses_b)
    np.testing.assert_array_equal(actions_a, actions_b)




def test_the_spacemouse_operator_pushes_harder_while_a_visible_error_persists():
    """Against a robot that does not follow (stalled), the deflection grows by ``integral_gain``
    times the normalized error per step until ``integral_limit``; an error below acuity is not
    integrated; a new goal (approach -> insert) starts the push over."""
    from types import SimpleNamespace

    from pakt_env.operators.devices import apply_deadzone
    from pakt_env.operators.simulated import SpaceMouseModel, SpaceMouseOperator
    from pakt_env.tasks import get_task

    task = get_task("peg")
    p_goal, R_goal = task.goal_tcp_pose()
    stuck = p_goal + [0.0, 0.0, 0.003]  # aligned, stalled 3 mm short of the goal (body +z is down)
    env = SimpleNamespace(task=task, action_scale=task.action_scale_for("c5"),
                          state=SimpleNamespace(tcp_p=stuck, tcp_R=R_goal))
    env.unwrapped = env
    model = SpaceMouseModel.load({"noise": 0.0, "reaction_delay_steps": 0})
    op = SpaceMouseOperator(env, model)
    op.reset()
    error = 0.003 / env.action_scale[0]
    pushes = np.array([op.read()[2] for _ in range(80)])
    deflection = np.minimum(model.gain * error + np.minimum((np.arange(80) + 1) * model.integral_gain * error,
                                                             model.integral_limit), 1.0)
    assert deflection[0] > model.deadzone + model.nudge  # past the nudge: the deflection is the law itself
    np.testing.assert_allclose(pushes, apply_deadzone(deflection, model.deadzone), atol=1e-12)
    assert pushes[0] < 0.2 and pushes[-1] == 1.0  # from a light push to full deflection
    # Invisible lateral error (below acuity): no push, and nothing built up on that axis.
    assert abs(op.read()[0]) < 1e-12 and op._integral[0] == 0.0

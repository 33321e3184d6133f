"""Simulated operators: they solve the tasks, deterministically, through the real interfaces."""

import numpy as np
import pytest

from pakt_env.envs import PaktEnv
from pakt_env.operators.simulated import KinestheticOperator, SpaceMouseOperator
from pakt_env.wrappers import GuideMode, SpaceMouseIntervention


def kinesthetic_demo(task, seed):
    env = GuideMode(PaktEnv(task, obs_mode="state"))
    op = KinestheticOperator(env, seed=seed)
    env.reset(seed=seed)
    op.engage(env)
    poses, actions = [env.unwrapped.plant.tcp_pose()[0]], []
    for _ in range(env.unwrapped.task.episode_length):
        obs, _, terminated, truncated, info = env.step(np.zeros(6))
        poses.append(env.unwrapped.plant.tcp_pose()[0])
        actions.append(info["intervene_action"])
        assert info["intervention"]
        if terminated or truncated:
            break
    return env, np.array(poses), np.array(actions), info


def spacemouse_demo(task, seed):
    base = PaktEnv(task, obs_mode="state")
    op = SpaceMouseOperator(base, seed=seed)
    env = SpaceMouseIntervention(base, op)
    env.reset(seed=seed)
    op.reset()
    for _ in range(base.task.episode_length):
        obs, _, terminated, truncated, info = env.step(np.zeros(6))
        if terminated or truncated:
            break
    return base, info


@pytest.mark.parametrize("task", ["peg", "busbar"])
def test_kinesthetic_operator_inserts(task):
    env, poses, actions, info = kinesthetic_demo(task, seed=3)
    assert info["success"]
    assert np.abs(actions).max() <= 1.0


@pytest.mark.parametrize("task", ["ram", "limit_fixture"])
def test_spacemouse_operator_inserts(task):
    env, info = spacemouse_demo(task, seed=3)
    assert info["success"]


def test_operators_are_deterministic_under_a_seed():
    _, poses_a, actions_a, _ = kinesthetic_demo("peg", seed=5)
    _, poses_b, actions_b, _ = kinesthetic_demo("peg", seed=5)
    np.testing.assert_array_equal(poses_a, poses_b)
    np.testing.assert_array_equal(actions_a, actions_b)


def test_intervention_rule_takes_over_and_hands_back():
    from pakt_env.operators import InterventionMonitor, InterventionRule
    from pakt_env.tasks import get_task

    task = get_task("peg")
    monitor = InterventionMonitor(task, InterventionRule(corridor=0.01, stall_steps=5, max_force=20.0))
    p0, R = task.reset_tcp_pose(0.02, 0.0, 0.0)
    monitor.reset(p0)
    no_force = np.zeros(6)
    # Moving along the path toward the goal: no intervention.
    for s in np.linspace(0.0, 0.5, 5):
        assert not monitor.update(p0 + s * (monitor.path.hover_p - p0), R, no_force)
    # Leaving the corridor sideways: take over.
    assert monitor.update(p0 + [0.0, 0.03, 0.0], R, no_force) and monitor.reason == "corridor"
    # Back on the path and aligned above the hole: hand back.
    assert not monitor.update(monitor.path.hover_p, task.goal_tcp_pose()[1], no_force)
    # Pushing too hard: take over.
    assert monitor.update(monitor.path.hover_p, R, np.array([0, 0, 25.0, 0, 0, 0]))
    assert monitor.reason == "force"
    # A policy that stalls in place: take over after stall_steps.
    monitor.reset(p0)
    results = [monitor.update(p0, R, no_force) for _ in range(7)]
    assert not results[0] and results[-1] and monitor.reason == "stall"

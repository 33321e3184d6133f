"""Simulated operators: they solve the tasks, deterministically, through the real interfaces."""

import numpy as np
import pytest

from pakt_env.bench.operators import kinesthetic_demo, spacemouse_demo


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
    rule = InterventionRule.load(overrides=dict(corridor=0.01, stall_steps=5, max_force=20.0, min_takeover_steps=2))
    monitor = InterventionMonitor(task, rule)
    p0, R = task.reset_tcp_pose(0.02, 0.0, 0.0)
    monitor.reset(p0)
    no_force = np.zeros(6)
    # Moving along the path toward the goal: no intervention.
    for s in np.linspace(0.0, 0.5, 5):
        assert not monitor.update(p0 + s * (monitor.path.hover_p - p0), R, no_force)
    # Leaving the corridor sideways: take over.
    assert monitor.update(p0 + [0.0, 0.03, 0.0], R, no_force) and monitor.reason == "corridor"
    # Aligned above the hole is not enough: the operator keeps control until the part entered.
    goal_p, goal_R = task.goal_tcp_pose()
    assert monitor.update(monitor.path.hover_p, goal_R, no_force)
    assert monitor.update(monitor.path.hover_p, goal_R, no_force)
    # Started into the hole on the path, after the minimum time: hand back.
    inside = goal_p + [0, 0, 0.5 * task.slab_thickness]
    assert not monitor.update(inside, goal_R, no_force)
    # Pushing too hard: take over.
    assert monitor.update(inside, goal_R, np.array([0, 0, 25.0, 0, 0, 0]))
    assert monitor.reason == "force"
    # A policy that stalls in place: take over after stall_steps.
    monitor.reset(p0)
    results = [monitor.update(p0, R, no_force) for _ in range(7)]
    assert not results[0] and results[-1] and monitor.reason == "stall"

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



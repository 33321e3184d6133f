"""The rollout report says where rollouts end and how often the workspace box clipped them."""

import numpy as np
import pytest

from pakt_env.envs import PaktEnv
from pakt_rl.rollout_report import rollout_endings


def test_a_policy_that_pushes_into_a_wall_ends_there_clipped():
    env = PaktEnv(task="peg", obs_mode="state")
    box = env.task.params.workspace
    push_x = lambda obs, deterministic: np.array([1.0, 0, 0, 0, 0, 0])  # noqa: E731 (body x, tool down)
    hold = lambda obs, deterministic: np.zeros(6)  # noqa: E731
    wall, still = rollout_endings(push_x, env, 1, seed=0)[0], rollout_endings(hold, env, 1, seed=0)[0]
    assert not wall["success"] and wall["steps"] == env.task.episode_length
    assert wall["xy_from_goal_mm"] >= 1e3 * min(box["high"][0], -box["low"][0]) - 1.0  # at (or past) an x wall
    assert wall["clipped_steps"] > 0.8 * wall["steps"]
    assert still["clipped_steps"] == 0 and still["xy_from_goal_mm"] < 1e3 * box["high"][0]
    start_height = env.task.reset_tcp_pose()[0][2] - env.task.goal_tcp_pose()[0][2]
    assert still["above_goal_mm"] == pytest.approx(1e3 * start_height, abs=2.0)  # held at the start

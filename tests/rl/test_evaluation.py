"""evaluate() on policies whose outcome is known: a scripted insertion that succeeds from some
resets and a policy that holds still from the others. Its success rate is the share of
successful rollouts and its cycle time the mean length of the successful ones only (the
paper's definition: failures and timeouts excluded), counted here independently of it."""

import numpy as np
import pytest

from pakt_env.control.lie import body_delta
from pakt_env.envs import PaktEnv
from pakt_rl.training.evaluation import evaluate


class ScriptedInsertion:
    """Above the hole first, then straight down to the seated pose (from the env's state, not
    the observation: a test's oracle), on the rollouts it is told to solve; still on the rest.
    Counts the steps of each rollout (one call per env step)."""

    def __init__(self, env: PaktEnv, solve: list[bool]):
        self.env, self.solve, self.steps = env, solve, []
        reset = env.reset

        def counted_reset(**kwargs):
            self.steps.append(0)
            return reset(**kwargs)

        env.reset = counted_reset

    def __call__(self, obs, deterministic=True):
        assert deterministic
        self.steps[-1] += 1
        if not self.solve[len(self.steps) - 1]:
            return np.zeros(6, dtype=np.float32)
        env, state = self.env, self.env.state
        goal_p, goal_R = env.task.goal_tcp_pose()
        above = goal_p + [0.0, 0.0, 0.01]
        lateral = np.linalg.norm(state.tcp_p[:2] - goal_p[:2])
        target = above if lateral > 5e-4 and state.tcp_p[2] > above[2] - 2e-3 else goal_p
        delta = body_delta(state.tcp_p, state.tcp_R, target, goal_R)
        return np.clip(delta / env.action_scale, -1.0, 1.0).astype(np.float32)


def test_success_rate_and_cycle_time_of_a_policy_that_succeeds_from_some_resets():
    env = PaktEnv("peg", obs_mode="state")
    solve = [True, False, True, True, False]
    policy = ScriptedInsertion(env, solve)
    result = evaluate(policy, env, len(solve), seed=7)
    lengths = np.array(policy.steps)
    assert len(lengths) == len(solve)
    assert (lengths[~np.array(solve)] == env.task.episode_length).all()  # held still: the time limit
    assert (lengths[np.array(solve)] < env.task.episode_length).all()  # inserted: the episode ends early
    assert result["success_rate"] == pytest.approx(np.mean(solve))
    assert result["cycle_time_s"] == pytest.approx(lengths[np.array(solve)].mean() * env.robot.policy_dt)


def test_no_success_has_no_cycle_time():
    env = PaktEnv("peg", obs_mode="state")
    result = evaluate(ScriptedInsertion(env, [False, False]), env, 2, seed=7)
    assert result == {"success_rate": 0.0, "cycle_time_s": None}

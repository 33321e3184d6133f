"""The paper's claim: stored guide actions are ones the policy can reproduce."""

import numpy as np

from pakt_env.bench.operators import kinesthetic_demo, replay


def test_logged_guide_actions_replay_the_guided_trajectory():
    env, guided, actions, _, info = kinesthetic_demo("peg", seed=3)
    assert info["success"]
    replayed, _ = replay(env, 3, actions)
    error = np.linalg.norm(replayed - guided, axis=1)
    # Figures over 20 demonstrations per task: docs/benchmarks.md, "Simulated operators".
    assert error.mean() < 1.5e-3 and error.max() < 4e-3
    travelled = np.linalg.norm(guided[-1] - guided[0])
    assert travelled > 0.02  # the demonstration really moved


def test_guide_actions_clip_when_one_action_commands_less_than_the_velocity_limit():
    """The paper's scales equal the reference generator's velocity limit times the policy period
    (peg: 0.1 m/s x 0.1 s = 10 mm), so no guided step moves farther than one action commands. At
    3.5 mm per unit action the hand outruns the action space: stored actions clip at |a_i| = 1
    (``info["guide_clipped"]``) and the replay falls behind the guided trajectory."""
    figures = {}
    for scale in ("paper", [0.0035, 0.02]):
        env, guided, actions, clipped, info = kinesthetic_demo("peg", seed=3, task_params={"action_scale": scale})
        assert info["success"]
        replayed, _ = replay(env, 3, actions)
        figures[str(scale)] = np.mean(clipped > 0), np.linalg.norm(replayed - guided, axis=1).mean()
    base = env.unwrapped
    assert np.isclose(base.task.params.paper_action_scale[0], base.task.motion_limits.vel_max[0] * base.robot.policy_dt)
    (paper_clipped, paper_error), (small_clipped, small_error) = figures.values()
    assert paper_clipped == 0.0 and small_clipped > 0.05
    assert small_error > 2 * paper_error

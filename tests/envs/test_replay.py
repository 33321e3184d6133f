"""The paper's claim: stored guide actions are ones the policy can reproduce."""

import numpy as np

from pakt_env.bench.operators import kinesthetic_demo, replay


def test_logged_guide_actions_replay_the_guided_trajectory():
    env, guided, actions, info = kinesthetic_demo("peg", seed=3)
    assert info["success"]
    replayed, _ = replay(env, 3, actions)
    error = np.linalg.norm(replayed - guided, axis=1)
    # Figures over 20 demonstrations per task: README, "Simulated operators".
    assert error.mean() < 1.5e-3 and error.max() < 4e-3
    travelled = np.linalg.norm(guided[-1] - guided[0])
    assert travelled > 0.02  # the demonstration really moved

"""The paper's claim: stored guide actions are ones the policy can reproduce."""

import numpy as np

from tests.operators.test_operators import kinesthetic_demo


def test_logged_guide_actions_replay_the_guided_trajectory():
    env, guided, actions, info = kinesthetic_demo("peg", seed=3)
    assert info["success"]
    env.release()
    env.reset(seed=3)
    replayed = [env.unwrapped.plant.tcp_pose()[0]]
    for a in actions:
        obs, _, terminated, _, info = env.step(a)
        replayed.append(env.unwrapped.plant.tcp_pose()[0])
    error = np.linalg.norm(np.array(replayed) - guided[: len(replayed)], axis=1)
    # Measured on this demonstration: see README ("Replay of guide actions").
    assert error.mean() < 1.5e-3 and error.max() < 4e-3
    travelled = np.linalg.norm(guided[-1] - guided[0])
    assert travelled > 0.02  # the demonstration really moved

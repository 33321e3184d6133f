"""DeadManGuidance: a person's dead-man switch decides who moves the robot, step by step."""

import numpy as np
import pytest

from pakt_env.envs import PaktEnv
from pakt_env.operators import ScriptedSwitch
from pakt_env.wrappers import DeadManGuidance, GuideMode


def test_the_switch_hands_the_robot_to_the_pushing_person_and_back():
    env = PaktEnv(task="peg", obs_mode="state")
    held = {"now": False}
    teach = DeadManGuidance(env, ScriptedSwitch(lambda: held["now"]))
    teach.reset(seed=0)
    push = GuideMode(env)
    policy_action = np.array([0.3, 0.0, 0.0, 0.0, 0.0, 0.0])
    log = []
    for k in range(12):
        held["now"] = 3 <= k < 8  # pressed for steps 3..7
        push.set_wrench([0.0, 12.0, 0.0, 0.0, 0.0, 0.0] if held["now"] else np.zeros(6))
        start, axis = env.state.tcp_p.copy(), env.state.tcp_R[:, 0].copy()  # the policy's x, base axes
        _, _, _, _, info = teach.step(policy_action)
        moved = env.state.tcp_p - start
        log.append((info["intervention"], info["takeover"], moved, info["intervene_action"], moved @ axis))
    assert [i for i, *_ in log] == [3 <= k < 8 for k in range(12)]  # guided exactly while held
    assert [t for _, t, *_ in log] == [k == 3 for k in range(12)]  # one press, one takeover event
    guided = np.sum([d for i, _, d, _, _ in log if i], axis=0)
    assert guided[1] > 3e-3 and abs(guided[0]) < 0.5 * guided[1]  # the push along y moved it, not the policy's x
    assert all(np.abs(a).max() > 0 for i, _, _, a, _ in log[4:8])  # the guided steps as storable actions
    along_x = [x for i, _, _, _, x in log if not i]
    assert min(along_x[1:3] + along_x[-3:]) > 1e-3  # released, the policy's 3 mm steps along its x resume
    assert not env.guiding


def test_dead_man_guidance_needs_a_pakt_env():
    import gymnasium as gym

    with pytest.raises(TypeError, match="needs a PaktEnv"):
        DeadManGuidance(gym.make("CartPole-v1"), ScriptedSwitch(lambda: False))

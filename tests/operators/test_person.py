"""A person at a real cell, played here by scripted switches and an injected push: the dead-man
switch in training sessions and demonstrations, the success key labelling classifier frames."""

import numpy as np
import pytest

from pakt_env.envs import PaktEnv
from pakt_env.operators import InterventionRule, PersonSwitches, ScriptedSwitch
from pakt_env.operators.session import OperatorSession
from pakt_env.wrappers import GuideMode


def test_a_persons_session_intervenes_exactly_while_the_dead_man_switch_is_held():
    env = PaktEnv(task="peg", obs_mode="state")
    held = {"now": False}
    session = OperatorSession(env, "person", seed=0, dead_man=ScriptedSwitch(lambda: held["now"]))
    session.reset(seed=0)
    session.take_over()  # the person decides, not the caller
    assert not env.guiding
    push = GuideMode(env)
    pattern = [False, True, True, False, True, False]
    log = []
    for pressed in pattern:
        held["now"] = pressed
        push.set_wrench([10.0, 0.0, 0.0, 0.0, 0.0, 0.0] if pressed else np.zeros(6))
        _, _, _, _, info = session.step(np.zeros(6))
        log.append((info["intervention"], info["takeover"], info["executed_action"]))
    assert [i for i, _, _ in log] == pattern
    assert [t for _, t, _ in log] == [False, True, False, False, True, False]  # two presses, two events
    assert all(np.abs(a).max() > 0 for i, _, a in log if i) and all(not a.any() for i, _, a in log if not i)
    with pytest.raises(ValueError, match="a person decides when to intervene"):
        OperatorSession(env, "person", seed=0, rule=InterventionRule.load(), dead_man=ScriptedSwitch(lambda: False))
    env.close()


def test_a_person_records_demonstrations_accepted_by_the_envs_reward():
    """Success is the env's reward (here a stand-in classifier: the fifth step of an episode);
    guided steps are stored as the realized guided action, the others as holding (zero)."""
    from pakt_rl.data.demos import record_demos

    steps = {"n": 0}

    def classifier(obs):
        steps["n"] += 1
        return steps["n"] % 5 == 0

    env = PaktEnv(task="peg", obs_mode="state", reward_fn=classifier)
    held = ScriptedSwitch(lambda: steps["n"] % 5 in (1, 2))  # the 2nd and 3rd step of each episode
    push = GuideMode(env)
    push.set_wrench([0.0, 10.0, 0.0, 0.0, 0.0, 0.0])
    demos = record_demos(env, "person", 2, seed=0, dead_man=held)
    env.close()
    assert [e["length"] for e in demos["episodes"]] == [5, 5] and demos["meta"]["operator"] == "person"
    actions = demos["transitions"]["action"].numpy().reshape(2, 5, 6)
    moved = np.abs(actions).max(axis=-1) > 0
    assert (moved == [False, True, True, False, False]).all()


def test_the_success_key_labels_frames_and_episodes_restart_at_their_length():
    from pakt_rl.agent.classifier import collect_labelled_frames, never_success

    env = PaktEnv(task="peg", obs_mode="pixels", image_size=16, task_params={"episode_length": 4},
                  reward_fn=never_success)
    resets = []
    reset = env.reset
    env.reset = lambda **kw: (resets.append(kw.get("seed")), reset(**kw))[1]
    ticks = {"n": 0}

    def key():
        ticks["n"] += 1
        return ticks["n"] % 3 == 0

    data = collect_labelled_frames(env, ScriptedSwitch(lambda: False), ScriptedSwitch(key), n_pos=3, n_neg=4, seed=7)
    env.close()
    assert data["images"].shape == (7, 2, 16, 16, 3) and data["images"].any()
    assert data["label"].tolist() == [False, False, True, False, False, True, True]  # negatives stop at 4
    assert data["kind"].tolist() == [0 if x else -1 for x in data["label"]]
    assert resets == [7, 8, 9]  # 9 steps in episodes of 4
    with pytest.raises(TimeoutError, match="0 of 1 positives and 2 of 2 negatives labelled in 5 steps"):
        collect_labelled_frames(PaktEnv(task="peg", obs_mode="pixels", image_size=16), ScriptedSwitch(lambda: False),
                                ScriptedSwitch(lambda: False), n_pos=1, n_neg=2, max_steps=5)


def test_unset_switch_devices_are_named():
    with pytest.raises(ValueError, match="operator.switches.dead_man.device is not set"):
        PersonSwitches.load().open("dead_man")
    with pytest.raises(ValueError, match="unknown key operator.switches.pedal"):
        PersonSwitches.load({"pedal": {"device": "/dev/x", "key": "KEY_A"}})

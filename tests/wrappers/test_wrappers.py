"""GuideMode force injection and SpaceMouseIntervention, on the real env."""

import gymnasium as gym
import numpy as np
import pytest

from pakt_env.envs import PaktEnv
from pakt_env.operators.devices import KeyboardDevice, ScriptedDevice, apply_deadzone
from pakt_env.wrappers import GuideMode, SpaceMouseIntervention


def _guide(task="peg"):
    env = GuideMode(PaktEnv(task, obs_mode="state"))
    env.reset(seed=0)
    return env


def test_guide_mode_ignores_the_policy_and_moves_with_the_injected_force():
    """5 N along world +y through the observer and admittance: 0.05 m/s (= f / D_a)."""
    env = _guide()
    env.engage()
    env.set_wrench(np.array([0.0, 5.0, 0.0, 0.0, 0.0, 0.0]))
    ys = []
    for _ in range(7):  # 0.05 m/s x 0.7 s: stays inside the workspace box (4 cm from the goal)
        obs, _, _, _, info = env.step(np.array([1.0, 1.0, 1.0, 0, 0, 0]))  # ignored
        ys.append(obs["tcp_pose"][1])
        assert info["intervention"] and info["workspace_clipped"] == 0
    v = np.diff(ys[-5:]).mean() / 0.1
    assert v == pytest.approx(0.05, rel=0.05)
    # The stored action is the step's body-frame delta: tool y is world -y at the nominal pose.
    a = info["intervene_action"]
    scale = env.unwrapped.action_scale[0]
    assert a[1] == pytest.approx(-0.005 / scale, rel=0.1) and abs(a[0]) < 0.05 and abs(a[2]) < 0.05


def test_release_returns_to_policy_mode_and_stops():
    env = _guide()
    env.engage()
    env.set_wrench(np.array([3.0, 0, 0, 0, 0, 0]))
    for _ in range(5):
        env.step(np.zeros(6))
    env.set_wrench(np.zeros(6))
    env.release()
    assert not env.engaged
    obs, _, _, _, info = env.step(np.zeros(6))
    assert not info["intervention"] and np.all(info["intervene_action"] == 0)
    before = obs["tcp_pose"][:3]
    for _ in range(5):
        obs, *_ = env.step(np.zeros(6))
    assert np.linalg.norm(obs["tcp_pose"][:3] - before) < 5e-4


def test_per_tick_wrench_callback_is_evaluated_every_tick():
    env = _guide()
    calls = []

    def hand(plant):
        calls.append(plant.data.time)
        return np.zeros(6)

    env.engage()
    env.set_wrench_callback(hand)
    env.step(np.zeros(6))
    assert len(calls) == 100
    with pytest.raises(ValueError, match="6 finite"):
        env.set_wrench(np.array([np.nan, 0, 0, 0, 0, 0]))


def test_guide_mode_needs_a_pakt_env():
    with pytest.raises(TypeError, match="PaktEnv"):
        GuideMode(gym.make("CartPole-v1"))


def test_spacemouse_reading_replaces_the_action_only_while_deflected():
    readings = iter([np.zeros(6), np.array([0.5, 0, 0, 0, 0, 0]), np.zeros(6)])
    base = PaktEnv("peg", obs_mode="state")
    env = SpaceMouseIntervention(base, ScriptedDevice(lambda: next(readings)))
    ref = PaktEnv("peg", obs_mode="state")
    env.reset(seed=1)
    ref.reset(seed=1)
    policy = np.array([0.0, 0.3, 0.0, 0.0, 0.0, 0.0])
    device_action = np.array([0.5, 0, 0, 0, 0, 0])
    for expected_action, intervened in ((policy, False), (device_action, True), (policy, False)):
        obs, _, terminated, truncated, info = env.step(policy)
        obs_ref, *_ = ref.step(expected_action)
        np.testing.assert_array_equal(obs["tcp_pose"], obs_ref["tcp_pose"])
        assert info["intervention"] == intervened and not terminated and not truncated
        # The deflected step reports the device action, the others report none.
        np.testing.assert_array_equal(info["intervene_action"], device_action if intervened else np.zeros(6))


def test_devices():
    np.testing.assert_allclose(apply_deadzone(np.array([0.04, -0.04, 0.5, -1.0, 1.0, 0.0]), 0.05),
                               [0, 0, (0.5 - 0.05) / 0.95, -1.0, 1.0, 0.0])
    kb = KeyboardDevice(gain=0.5)
    kb.press("w")
    kb.press("j")
    np.testing.assert_allclose(kb.read(), [0.5, 0, 0, 0, 0.5, 0])
    kb.release("w")
    np.testing.assert_allclose(kb.read(), [0, 0, 0, 0, 0.5, 0])


def test_viewer_style_perturbation_force_drives_guide_mode():
    """The interactive viewer's drag lands in ``xfrc_applied`` on a link; the controller only
    sees it through the momentum observer, and guide mode follows it."""
    env = _guide()
    env.engage()
    plant = env.unwrapped.plant
    hand = plant.model.body("panda_hand").id
    p0 = plant.tcp_pose()[0]
    for _ in range(10):
        plant.data.xfrc_applied[hand, :3] = [0.0, 0.0, 6.0]  # as mjv_applyPerturbForce would
        env.step(np.zeros(6))
    dp = plant.tcp_pose()[0] - p0
    assert dp[2] > 0.02 and np.abs(dp[:2]).max() < 0.2 * dp[2]

"""DeadManGuidance: kinesthetic teaching by a person, the way the paper's operator teaches.

Before every step the switch (a dead-man button or foot switch) is read: held -> guide mode (the
policy pauses; the person pushes the robot, the momentum observer measures the push from the
joint torques, the admittance moves the reference), released -> policy mode, holding where the
person left the robot. While held, ``info["intervention"]`` is True and ``info["intervene_action"]``
is the guided step as a normalized action (see ``PaktEnv._guide_action``), ready to be stored;
``info["takeover"]`` marks the step at which a press began. On a real robot nothing else is
needed (no injected force); in simulation a test pushes through :class:`GuideMode`.
"""

from __future__ import annotations

import gymnasium as gym

from pakt_env.operators.devices import Switch


class DeadManGuidance(gym.Wrapper):
    """Guide mode on :class:`~pakt_env.envs.PaktEnv` while ``switch`` is held."""

    def __init__(self, env: gym.Env, switch: Switch):
        super().__init__(env)
        if not hasattr(env.unwrapped, "set_guiding"):
            raise TypeError(f"DeadManGuidance needs a PaktEnv, got {type(env.unwrapped).__name__}")
        self.switch = switch

    def reset(self, **kwargs):
        self.env.unwrapped.set_guiding(False)
        return self.env.reset(**kwargs)

    def step(self, action):
        robot = self.env.unwrapped
        held = self.switch.pressed()
        began = held and not robot.guiding
        if held != robot.guiding:
            robot.set_guiding(held)
        obs, reward, terminated, truncated, info = self.env.step(action)
        info["takeover"] = began
        return obs, reward, terminated, truncated, info

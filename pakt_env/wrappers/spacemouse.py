"""SpaceMouseIntervention: a 6-D input device overrides the policy while it is deflected.

Each ``step(action)`` reads the device once; a non-zero reading (after the device's own
deadzone) replaces the policy action and is reported as ``info["intervention"] = True`` and
``info["intervene_action"]`` (normalized, body frame, clipped to [-1, 1]), the convention HIL-SERL
uses for SpaceMouse interventions. ``terminated`` and ``truncated`` pass through untouched.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from pakt_env.errors import ConfigError
from pakt_env.operators.devices import InputDevice


class SpaceMouseIntervention(gym.Wrapper):
    """Replace the action with the device reading whenever the device is deflected."""

    def __init__(self, env: gym.Env, device: InputDevice):
        super().__init__(env)
        if not hasattr(device, "read"):
            raise TypeError("device must provide read() -> (6,) array in [-1, 1]")
        self.device = device

    def step(self, action):
        reading = np.asarray(self.device.read(), dtype=np.float64)
        if reading.shape != (6,) or not np.all(np.isfinite(reading)):
            raise ConfigError(f"device reading must be 6 finite values, got {reading}")
        intervened = bool(np.any(reading != 0.0))
        if intervened:
            action = np.clip(reading, -1.0, 1.0)
        obs, reward, terminated, truncated, info = self.env.step(action)
        if intervened:
            info["intervention"] = True
            info["intervene_action"] = action.astype(np.float32)
        return obs, reward, terminated, truncated, info

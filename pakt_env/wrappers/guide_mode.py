"""GuideMode: the kinesthetic interface of a PaktEnv.

``engage()`` / ``release()`` are the dead-man button. While engaged the policy action passed to
``step`` is ignored: the wrench estimated from joint signals drives the admittance, whose output
passes the same reference generator and impedance controller as policy actions. Each engaged
step reports ``info["intervention"] = True`` and ``info["intervene_action"]``: the step as a
normalized body-frame action — the TCP's realized delta over the step, which has passed the
execution limits (see ``PaktEnv._guide_action``) — ready to be stored.

The operator's hand is a physical wrench at the TCP (world axes, ``[f; m]`` in N, Nm): constant
with :meth:`set_wrench`, or a per-tick callback with :meth:`set_wrench_callback`, evaluated at
1 kHz on the simulated plant (a hand acts like a spring-damper). The controller never reads it
directly: like the real robot it sees hand and contact forces mixed in its estimate.
"""

from __future__ import annotations

from collections.abc import Callable

import gymnasium as gym
import numpy as np

from pakt_env.errors import ConfigError


class GuideMode(gym.Wrapper):
    """Kinesthetic guidance with force injection for :class:`~pakt_env.envs.PaktEnv`."""

    def __init__(self, env: gym.Env):
        super().__init__(env)
        if not hasattr(env.unwrapped, "set_guiding"):
            raise TypeError(f"GuideMode needs a PaktEnv, got {type(env.unwrapped).__name__}")

    @property
    def engaged(self) -> bool:
        return self.env.unwrapped.guiding

    def engage(self) -> None:
        """Press the dead-man: guide mode, reference and admittance restart at the measured pose."""
        self.env.unwrapped.set_guiding(True)

    def release(self) -> None:
        """Release the dead-man: back to policy mode, holding the measured pose."""
        self.env.unwrapped.set_guiding(False)

    def set_wrench(self, wrench) -> None:
        """Apply a constant wrench (6,) [N, Nm] at the TCP, world axes (zeros to let go)."""
        wrench = np.asarray(wrench, dtype=float)
        if wrench.shape != (6,) or not np.all(np.isfinite(wrench)):
            raise ConfigError(f"wrench must be 6 finite values, got {wrench}")
        self.env.unwrapped.set_hand_wrench(wrench)

    def set_wrench_callback(self, fn: Callable[..., np.ndarray]) -> None:
        """Apply ``fn(plant) -> (6,)`` every 1 ms tick (e.g. a spring-damper hand model)."""
        if not callable(fn):
            raise TypeError("wrench callback must be callable")
        self.env.unwrapped.set_hand_wrench(fn)

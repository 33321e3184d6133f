"""Gymnasium registration of the PAKT tasks."""

import gymnasium as gym

from pakt_env.envs.pakt_env import PaktEnv

ENV_IDS = {
    "PAKT-Peg-v0": "peg",
    "PAKT-RAM-v0": "ram",
    "PAKT-LimitFixture-v0": "limit_fixture",
    "PAKT-Busbar-v0": "busbar",
}


def register_envs() -> None:
    """Register the four ids (idempotent). Run by ``import pakt_env``; Gymnasium's module
    syntax ``gym.make("pakt_env:PAKT-Peg-v0")`` imports it for you."""
    for env_id, task in ENV_IDS.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point="pakt_env.envs.pakt_env:PaktEnv", kwargs={"task": task})


__all__ = ["ENV_IDS", "PaktEnv", "register_envs"]

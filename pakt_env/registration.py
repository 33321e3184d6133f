"""Gymnasium registration of the four PAKT tasks, by entry-point string: registering imports
neither MuJoCo nor the env module (``gym.make`` imports them when an env is made).

``max_episode_steps`` is each task's ``episode_length`` from ``conf/task/<task>.yaml`` (the
paper's table); the env also truncates itself there.
"""

from __future__ import annotations

from pakt_env.config import load_config

ENV_IDS = {
    "PAKT-Peg-v0": "peg",
    "PAKT-RAM-v0": "ram",
    "PAKT-LimitFixture-v0": "limit_fixture",
    "PAKT-Busbar-v0": "busbar",
}
ENTRY_POINT = "pakt_env.envs.pakt_env:PaktEnv"


def register_envs() -> None:
    """Register the four ids (idempotent). Run by ``import pakt_env``; Gymnasium's module
    syntax ``gym.make("pakt_env:PAKT-Peg-v0")`` imports it for you."""
    import gymnasium as gym

    for env_id, task in ENV_IDS.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=ENTRY_POINT, kwargs={"task": task},
                         max_episode_steps=int(load_config(f"task/{task}")["episode_length"]))

"""PaktEnv, the Gymnasium environment of the four tasks (registration: :mod:`pakt_env.registration`)."""

from pakt_env.envs.pakt_env import PaktEnv
from pakt_env.registration import ENV_IDS, register_envs

__all__ = ["ENV_IDS", "PaktEnv", "register_envs"]

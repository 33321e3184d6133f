"""What a training run is built from, given its :class:`~pakt_rl.config.TrainConfig`: the agent,
the env it acts in (with the reward source the configuration names) and the simulated
operator's session on that env. The learner (:mod:`pakt_rl.training.trainer`) and the acting
processes (:mod:`pakt_rl.training.acting`) both build theirs here, so neither imports the other.
"""

from __future__ import annotations

import logging

import numpy as np
import torch

from pakt_env.envs import PaktEnv
from pakt_env.envs.pakt_env import ACTION_DIM, CAMERAS
from pakt_env.errors import ConfigError
from pakt_env.operators.session import OperatorSession
from pakt_rl.agent.rlpd import RLPDAgent
from pakt_rl.agent.transitions import StateEncoder
from pakt_rl.config import TrainConfig

log = logging.getLogger(__name__)


def make_agent(cfg: TrainConfig, generator: torch.Generator | None = None) -> RLPDAgent:
    """The run's agent: state size from :class:`StateEncoder`, action size from the env's
    action space, cameras when ``obs=pixels``."""
    agent = RLPDAgent(StateEncoder.size, ACTION_DIM, cfg.agent, cameras=len(CAMERAS) if cfg.pixels else 0,
                      image_size=cfg.image_size, generator=generator)
    return agent.to(cfg.torch_device)


def make_training_env(cfg: TrainConfig) -> PaktEnv:
    """The env a training run acts in (and, in simulation, evaluates in: a fresh one). With a
    ``classifier`` file the reward, and with it the end of an episode, is the learned classifier
    on the wrist images (``sigmoid(f) > threshold``), as on a real cell; the env renders them
    even when the policy observes the state only (``obs=state``); the policy's fields stay as
    ``obs`` says. ``info["success"]`` stays the ground-truth test, for the record only. With
    ``pose_reward`` the reward is :class:`PoseReward` (a robot without the task's fixture)."""
    if cfg.pose_reward is not None:
        from pakt_env.tasks import get_task

        return PaktEnv(**cfg.env_kwargs(), reward_fn=PoseReward(get_task(cfg.task_name, cfg.task), cfg.pose_reward))
    if not cfg.classifier:
        return PaktEnv(**cfg.env_kwargs())
    from pakt_rl.agent.classifier import classifier_reward

    reward_fn, image_size = classifier_reward(cfg.classifier, cfg.torch_device)
    if cfg.pixels and image_size != cfg.image_size:
        raise ConfigError(f"classifier was trained on {image_size} px images, policy uses {cfg.image_size}")
    if not cfg.pixels:
        log.info("classifier reward: the env renders the wrist images for the classifier; "
                 "the policy observes the state")
    return PaktEnv(**{**cfg.env_kwargs("pixels"), "image_size": image_size}, reward_fn=reward_fn)


class PoseReward:
    """``reward_fn`` of a free-space rehearsal on a robot without the task's fixture (franka-sim,
    a bare FR3): success when the TCP position is within ``tolerance`` [m] of ``task``'s goal
    TCP position (base frame), read from the observation's ``tcp_pose``."""

    def __init__(self, task, tolerance: float):
        self.goal_p = task.goal_tcp_pose()[0]
        self.tolerance = tolerance

    def __call__(self, obs: dict) -> bool:
        return bool(np.linalg.norm(obs["tcp_pose"][:3] - self.goal_p) < self.tolerance)


def make_session(cfg: TrainConfig, env: PaktEnv, seed: int) -> OperatorSession:
    """The simulated operator on ``env``, intervening by the supervisor's rule when
    ``interventions`` is on."""
    return OperatorSession(env, cfg.operator_name, seed=seed, model=cfg.operator_model,
                           rule=cfg.intervention_rule if cfg.interventions else None)

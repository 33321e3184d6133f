"""The acting side in processes of its own: the environment, the simulated or human operator
and the policy. ``mode=async``: one acting process through TorchRL's
:class:`~torchrl.collectors.AsyncCollector`, weights pushed with
:class:`~torchrl.weight_update.MultiProcessWeightSyncScheme`; ``mode=distributed``: ``actors``
acting processes on Ray through :class:`~torchrl.collectors.distributed.RayCollector` (local, or
on the machines of a Ray cluster), weights pushed through Ray's object store. Both push every
``publish_interval`` env steps. Results are not reproducible step for step (the learner and the
actors race), which is why the default ``mode=sync`` runs both in one process. Every step says
which acting process (``actor``) made it, so that episodes of several actors stay apart.

The acting env emits the stored observation fields directly (``observation``, ``pixels``), so a
collected step becomes a replay transition by renaming (:func:`collected_transitions`).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.data import Composite, Unbounded
from torchrl.envs import GymWrapper
from torchrl.envs.libs.gym import default_info_dict_reader

from pakt_env.operators.intervention import TAKEOVER_REASONS
from pakt_env.tasks import NEAR_MISS_LABELS
from pakt_rl.agent.encoders import FrozenEncoder
from pakt_rl.agent.networks import pixel_observation
from pakt_rl.agent.transitions import ObservationFields
from pakt_rl.config import TrainConfig
from pakt_rl.training.setup import make_session, make_training_env

INFO_KEYS = ("success", "intervention", "takeover", "executed_action", "actor", "takeover_reason", "status")


class FieldsObservation(gym.Wrapper):
    """Emits the stored observation fields instead of the env's observation dict, and the
    :data:`INFO_KEYS` as numpy values (their defaults at reset) for TorchRL's info reader."""

    def __init__(self, env: gym.Env, fields: ObservationFields, image_size: int, actor: int = 0):
        super().__init__(env)
        self.fields, self.actor = fields, actor
        self.observation_space = fields.space(image_size)

    def _info(self, info: dict) -> dict:
        return {"success": np.asarray(bool(info.get("success", False))),
                "intervention": np.asarray(bool(info.get("intervention", False))),
                "takeover": np.asarray(bool(info.get("takeover", False))),
                "executed_action": np.asarray(info.get("executed_action", np.zeros(6)), np.float32),
                "actor": np.asarray(self.actor, np.int64),
                "takeover_reason": np.asarray(reason_code(info.get("takeover_reason", "")), np.int64),
                "status": np.asarray(status_code(info.get("status")), np.int64)}

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        return self.fields.arrays(obs), self._info(info)

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        return self.fields.arrays(obs), reward, terminated, truncated, self._info(info)


def make_acting_env(config: dict, seed: int, demo_mean_steps: float | None = None, actor: int = 0) -> GymWrapper:
    """The acting side's TorchRL env for a run's config (:meth:`TrainConfig.as_dict`, plain
    data for the process boundary): the training env -> operator session (its supervisor's time
    budget from ``demo_mean_steps``) -> stored fields, tagged with the acting process ``actor``."""
    cfg = TrainConfig.from_mapping(config)
    torch.set_num_threads(cfg.threads)
    env = make_training_env(cfg)
    session = make_session(cfg, env, seed)
    session.set_demo_time(demo_mean_steps)
    fields = ObservationFields(env.task, pixels=cfg.pixels)
    wrapped = GymWrapper(FieldsObservation(session, fields, cfg.image_size, actor))
    spec = Composite(success=Unbounded(shape=(), dtype=torch.bool), intervention=Unbounded(shape=(), dtype=torch.bool),
                     takeover=Unbounded(shape=(), dtype=torch.bool),
                     executed_action=Unbounded(shape=(6,), dtype=torch.float32),
                     actor=Unbounded(shape=(), dtype=torch.int64),
                     takeover_reason=Unbounded(shape=(), dtype=torch.int64),
                     status=Unbounded(shape=(), dtype=torch.int64))
    wrapped.set_info_dict_reader(default_info_dict_reader(list(INFO_KEYS), spec=spec))
    wrapped.set_seed(seed)
    return wrapped


class ActingModule(nn.Module):
    """Stochastic action (B, 6) from ``observation`` (B, 12) and, with an encoder, ``pixels``
    (B, n_cam, S, S, 3) uint8 through the frozen encoder's maps; unbatched inputs (the
    collector's single env) give an unbatched action."""

    def __init__(self, actor: nn.Module, encoder: FrozenEncoder | None = None):
        super().__init__()
        self.actor, self.encoder = actor, encoder

    def forward(self, observation: torch.Tensor, pixels: torch.Tensor | None = None) -> torch.Tensor:
        unbatched = observation.dim() == 1
        if unbatched:
            observation, pixels = observation[None], None if pixels is None else pixels[None]
        obs = observation
        if self.encoder is not None:
            obs = pixel_observation(observation, self.encoder.maps(pixels))
        action = self.actor.act(obs)
        return action[0] if unbatched else action


def acting_policy(actor: nn.Module, encoder: FrozenEncoder | None) -> TensorDictModule:
    in_keys = ["observation"] + (["pixels"] if encoder is not None else [])
    return TensorDictModule(ActingModule(actor, encoder), in_keys=in_keys, out_keys=["action"])


def collected_transitions(data: TensorDict) -> TensorDict:
    """Collector steps (B,) -> replay transitions: the executed action (the operator's when it
    intervened), reward, terminated/truncated and the observation fields before and after."""
    nxt = data["next"]
    fields = [k for k in ("observation", "pixels") if k in data.keys()]
    return TensorDict({
        **{k: data[k] for k in fields},
        "action": nxt["executed_action"].float(),
        "reward": nxt["reward"].reshape(-1).float(),
        "terminated": nxt["terminated"].reshape(-1),
        "truncated": nxt["truncated"].reshape(-1),
        "intervention": nxt["intervention"].reshape(-1).bool(),
        "next": TensorDict({k: nxt[k] for k in fields}, batch_size=data.batch_size),
    }, batch_size=data.batch_size)


def reason_code(reason: str) -> int:
    """A take-over reason as an integer for the collector (-1: none)."""
    return TAKEOVER_REASONS.index(reason) if reason else -1


def status_code(status: str | None) -> int:
    """A ground-truth label as an integer for the collector (-1: none, a robot without a test)."""
    return NEAR_MISS_LABELS.index(status) if status else -1


def episode_flags(data: TensorDict) -> tuple[np.ndarray, ...]:
    """Per collected step: episode done, success, whether an intervention event began, the
    acting process that made it, the take-over reason's code (:func:`reason_code`) and the
    ground-truth label's index into :data:`~pakt_env.tasks.base.NEAR_MISS_LABELS`."""
    nxt = data["next"]
    keys = ("done", "success", "takeover", "actor", "takeover_reason", "status")
    return tuple(nxt[k].reshape(-1).numpy() for k in keys)

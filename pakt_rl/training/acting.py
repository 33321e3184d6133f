"""``mode=distributed``: ``actors`` acting processes on Ray through TorchRL's
:class:`~torchrl.collectors.distributed.RayCollector` (local, or on the machines of a Ray
cluster), weights pushed through Ray's object store every ``publish_interval`` env steps
(:class:`RayActing`, the learner's view of them, with the interface of
:mod:`pakt_rl.training.actor`'s acting sides; ``mode=sync`` and ``mode=async`` act through
:class:`~pakt_rl.training.actor.Actor`). Results are not reproducible step for step (the learner
and the actors race). Every step says which acting process (``actor``) made it, so that episodes
of several actors stay apart; the evaluations run in the learner's process on an env of its own.

The acting env emits the stored observation fields directly (``observation``, and ``pixels``, or
with cached image features their ``maps`` encoded on the acting side by the learner's frozen
encoder), so a collected step becomes a replay transition by renaming
(:func:`collected_transitions`) and the learner encodes nothing.
"""

from __future__ import annotations

import warnings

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
from pakt_rl.agent.encoders import FrozenEncoder, batch_last, stored_maps
from pakt_rl.agent.networks import pixel_observation
from pakt_rl.agent.transitions import ObservationFields
from pakt_rl.config import TrainConfig
from pakt_rl.training.evaluation import evaluate
from pakt_rl.training.setup import make_session, make_training_env

INFO_KEYS = ("success", "intervention", "takeover", "executed_action", "actor", "takeover_reason", "status",
             "guide_clipped")


class MapEncoding:
    """Frames -> their stored maps (:func:`~pakt_rl.agent.encoders.stored_maps`) on the acting
    side, with the learner's frozen encoder (its weights passed by value: a randomly initialized
    one too) and the run's cached crops, their offsets from a generator seeded by ``seed``."""

    def __init__(self, encoder_state: dict, crops: int, padding: int, seed: int):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # no weights file: the learner has said so; its weights follow
            self.encoder = FrozenEncoder()
        self.encoder.load_state_dict(encoder_state)
        self.crops, self.padding = crops, padding
        self.generator = torch.Generator().manual_seed(seed)

    def __call__(self, pixels: np.ndarray) -> np.ndarray:
        """(n_cam, S, S, 3) uint8 -> (K, n_cam, C, h, w) float16, or (n_cam, C, h, w) for K = 1."""
        maps = stored_maps(self.encoder, torch.from_numpy(pixels)[None], self.crops, self.padding, self.generator)
        return maps[0].numpy()


class FieldsObservation(gym.Wrapper):
    """Emits the stored observation fields instead of the env's observation dict (with
    ``encoding``, the frames' maps in place of the frames), and the :data:`INFO_KEYS` as numpy
    values (their defaults at reset) for TorchRL's info reader."""

    def __init__(self, env: gym.Env, fields: ObservationFields, image_size: int, actor: int = 0,
                 encoding: MapEncoding | None = None):
        super().__init__(env)
        self.fields, self.actor, self.encoding = fields, actor, encoding
        space = fields.space(image_size)
        if encoding is not None:
            example = encoding(np.zeros(space["pixels"].shape, np.uint8))
            spaces = {k: v for k, v in space.spaces.items() if k != "pixels"}
            space = gym.spaces.Dict({**spaces, "maps": gym.spaces.Box(-np.inf, np.inf, example.shape, np.float16)})
        self.observation_space = space

    def _arrays(self, obs: dict) -> dict[str, np.ndarray]:
        arrays = self.fields.arrays(obs)
        if self.encoding is not None:
            arrays["maps"] = self.encoding(arrays.pop("pixels"))
        return arrays

    def _info(self, info: dict) -> dict:
        return {"success": np.asarray(bool(info.get("success", False))),
                "intervention": np.asarray(bool(info.get("intervention", False))),
                "takeover": np.asarray(bool(info.get("takeover", False))),
                "executed_action": np.asarray(info.get("executed_action", np.zeros(6)), np.float32),
                "actor": np.asarray(self.actor, np.int64),
                "takeover_reason": np.asarray(reason_code(info.get("takeover_reason", "")), np.int64),
                "status": np.asarray(status_code(info.get("status")), np.int64),
                "guide_clipped": np.asarray(int(info.get("guide_clipped", 0)), np.int64)}

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        return self._arrays(obs), self._info(info)

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        return self._arrays(obs), reward, terminated, truncated, self._info(info)


def make_acting_env(config: dict, seed: int, demo_mean_steps: float | None = None, actor: int = 0,
                    encoder_state: dict | None = None) -> GymWrapper:
    """The acting side's TorchRL env for a run's config (:meth:`TrainConfig.as_dict`, plain
    data for the process boundary): the training env -> operator session (its supervisor's time
    budget from ``demo_mean_steps``) -> stored fields, tagged with the acting process ``actor``.
    ``encoder_state`` (the learner's frozen encoder, for cached image features): the frames are
    emitted as their stored maps (:class:`MapEncoding`)."""
    cfg = TrainConfig.from_mapping(config)
    torch.set_num_threads(cfg.threads)
    env = make_training_env(cfg)
    session = make_session(cfg, env, seed)
    session.set_demo_time(demo_mean_steps)
    fields = ObservationFields(env.task, pixels=cfg.pixels)
    encoding = (None if encoder_state is None else
                MapEncoding(encoder_state, cfg.agent.cached_crops, cfg.agent.crop_padding, seed))
    wrapped = GymWrapper(FieldsObservation(session, fields, cfg.image_size, actor, encoding))
    spec = Composite(success=Unbounded(shape=(), dtype=torch.bool), intervention=Unbounded(shape=(), dtype=torch.bool),
                     takeover=Unbounded(shape=(), dtype=torch.bool),
                     executed_action=Unbounded(shape=(6,), dtype=torch.float32),
                     actor=Unbounded(shape=(), dtype=torch.int64),
                     takeover_reason=Unbounded(shape=(), dtype=torch.int64),
                     status=Unbounded(shape=(), dtype=torch.int64),
                     guide_clipped=Unbounded(shape=(), dtype=torch.int64))
    wrapped.set_info_dict_reader(default_info_dict_reader(list(INFO_KEYS), spec=spec))
    wrapped.set_seed(seed)
    return wrapped


class ActingModule(nn.Module):
    """Stochastic action (B, 6) from ``observation`` (B, 12) and, for pixels, ``images``: with an
    encoder the frames (B, n_cam, S, S, 3) uint8, through its maps; without one their stored
    maps (:class:`MapEncoding`), of which the frame's (the first of cached crops) is used, as
    the learner's acting does. Unbatched inputs (the collector's single env) give an unbatched
    action."""

    def __init__(self, actor: nn.Module, encoder: FrozenEncoder | None = None):
        super().__init__()
        self.actor, self.encoder = actor, encoder

    def forward(self, observation: torch.Tensor, images: torch.Tensor | None = None) -> torch.Tensor:
        unbatched = observation.dim() == 1
        if unbatched:
            observation, images = observation[None], None if images is None else images[None]
        obs = observation
        if images is not None:
            if self.encoder is not None:
                maps = self.encoder.maps(images)
            else:
                maps = batch_last(images[:, 0] if images.dim() == 6 else images)
            obs = pixel_observation(observation, maps)
        action = self.actor.act(obs)
        return action[0] if unbatched else action


def acting_policy(actor: nn.Module, encoder: FrozenEncoder | None, on_maps: bool = False) -> TensorDictModule:
    """The acting policy module on the acting env's fields: ``pixels`` through ``encoder``, or
    with ``on_maps`` the env's stored ``maps`` (:class:`MapEncoding`)."""
    if on_maps:
        return TensorDictModule(ActingModule(actor), in_keys=["observation", "maps"], out_keys=["action"])
    in_keys = ["observation"] + (["pixels"] if encoder is not None else [])
    return TensorDictModule(ActingModule(actor, encoder), in_keys=in_keys, out_keys=["action"])


def collected_transitions(data: TensorDict) -> TensorDict:
    """Collector steps (B,) -> replay transitions: the executed action (the operator's when it
    intervened), reward, terminated/truncated and the observation fields before and after."""
    nxt = data["next"]
    fields = [k for k in ("observation", "pixels", "maps") if k in data.keys()]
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
    acting process that made it, the take-over reason's code (:func:`reason_code`), the
    ground-truth label's index into :data:`~pakt_env.tasks.base.NEAR_MISS_LABELS` and the guided
    step's components larger than one action (``info["guide_clipped"]``)."""
    nxt = data["next"]
    keys = ("done", "success", "takeover", "actor", "takeover_reason", "status", "guide_clipped")
    return tuple(nxt[k].reshape(-1).numpy() for k in keys)


class RayActing:
    """The learner's view of ``cfg.actors`` Ray acting processes (each with its own env,
    operator and seed, ``episode_seed`` + 100,003 x actor), acting with ``acting_actor``'s
    weights (``publish`` pushes them); evaluations on an env of the learner's own."""

    def __init__(self, cfg: TrainConfig, agent, acting_actor: nn.Module, episode_seed: int,
                 demo_mean_steps: float | None, encoder_state: dict | None):
        from functools import partial

        from torchrl.collectors.distributed import RayCollector

        from pakt_rl.agent.policy import Policy

        makers = [partial(make_acting_env, cfg.as_dict(), episode_seed + 100_003 * actor, demo_mean_steps,
                          actor, encoder_state) for actor in range(cfg.actors)]
        ray_init = ({"address": None, "num_cpus": cfg.actors, "_node_ip_address": "127.0.0.1"}
                    if cfg.ray_address is None else {"address": cfg.ray_address})
        self.policy = acting_policy(acting_actor, agent.encoder, encoder_state is not None)
        self.collector = RayCollector(makers, self.policy, frames_per_batch=cfg.async_frames_per_batch,
                                      total_frames=2 * cfg.max_env_steps * cfg.actors, sync=False,
                                      ray_init_config={**ray_init, "include_dashboard": False, "log_to_driver": False},
                                      remote_configs={"num_cpus": 1, "num_gpus": 0, "memory": None})
        self.shutdown_ray = cfg.ray_address is None  # a local instance is this run's
        self.weights = agent.gradient_steps
        self.publish(None, self.weights)
        self.eval_env = make_training_env(cfg)
        self.eval_policy = Policy(agent, ObservationFields(self.eval_env.task, pixels=cfg.pixels), stores=False)
        self.pending: list = []

    def events(self):
        from pakt_rl.training.actor import ActedStep

        for data in self.collector:
            while self.pending:
                yield self.pending.pop(0)
            done, success, takeover, actor, reason, status, guide_clipped = episode_flags(data)
            steps = collected_transitions(data)
            for i in range(len(steps)):
                yield ActedStep(steps[i:i + 1], bool(success[i]), bool(done[i]), bool(takeover[i]), int(actor[i]),
                                TAKEOVER_REASONS[reason[i]] if reason[i] >= 0 else "",
                                NEAR_MISS_LABELS[status[i]] if status[i] >= 0 else "", bool(guide_clipped[i] > 0),
                                self.weights)
                while self.pending:
                    yield self.pending.pop(0)

    def publish(self, state: dict | None, weights: int) -> None:
        """Push the acting policy's weights (its module holds the published state already)."""
        self.weights = weights
        self.collector.update_policy_weights_(self.policy)

    def request_evaluation(self, trials: int, seed: int, tag) -> None:
        from pakt_rl.training.actor import Evaluated

        self.pending.append(Evaluated(tag, self.evaluate_now(trials, seed, tag)))

    def evaluate_now(self, trials: int, seed: int, tag) -> dict:
        return evaluate(self.eval_policy, self.eval_env, trials, seed=seed)

    def pause(self) -> list:
        pending, self.pending = self.pending, []
        return pending

    def close(self) -> None:
        self.collector.shutdown(shutdown_ray=self.shutdown_ray)
        self.eval_env.close()

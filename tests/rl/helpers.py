"""Small training configurations composed from conf/ exactly as the CLI composes them, and a
policy to publish to acting processes."""

import numpy as np
import torch

from pakt_rl.config import TrainConfig

PUBLISHED_ACTION = float(np.tanh(0.5))


def make_deterministic(actor) -> torch.Tensor:
    """Set ``actor`` to a deterministic policy, a = tanh(0.5) in every dimension; returns that action."""
    with torch.no_grad():
        actor.mean.weight.zero_()
        actor.mean.bias.fill_(0.5)
        actor.log_std.weight.zero_()
        actor.log_std.bias.fill_(-30.0)
    return torch.full((actor.mean.out_features,), PUBLISHED_ACTION)


def hydra_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if value is None:
        return "null"
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(hydra_value(v) for v in value) + "]"
    return str(value)


def train_config(out_dir, task: str = "peg", **settings) -> TrainConfig:
    """``settings`` are Hydra overrides; nested keys use ``__`` for the dot (``agent__hidden``)."""
    overrides = [f"{k.replace('__', '.')}={hydra_value(v)}" for k, v in settings.items()]
    return TrainConfig.compose(task, overrides, out_dir=str(out_dir))


TINY = dict(obs="state", num_demos=2, max_env_steps=160, training_starts=50, eval_period=10**9,
            checkpoint_period=80, batch_size=32, seed=0, progress=False)

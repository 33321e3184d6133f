"""Reading a finished or running training run's checkpoint folder (written by
:class:`~pakt_rl.training.trainer.Trainer`): its policy and configuration, its online buffer."""

from __future__ import annotations

from pathlib import Path

import torch
from tensordict import TensorDict

from pakt_env.errors import ConfigError, MissingFileError
from pakt_env.tasks import get_task
from pakt_rl.agent.buffers import saved_transitions
from pakt_rl.agent.policy import Policy
from pakt_rl.agent.transitions import ObservationFields
from pakt_rl.config import TrainConfig
from pakt_rl.training.setup import make_agent


def load_policy(checkpoint: str | Path) -> tuple[Policy, TrainConfig]:
    """The trained policy and the run's config from a checkpoint folder or its ``state.pt``."""
    path = Path(checkpoint)
    if path.is_dir():
        path = path / "state.pt"
    if not path.is_file():
        raise MissingFileError(f"no checkpoint at {path} (give a run's checkpoint/ folder or its state.pt)")
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
        cfg = TrainConfig.from_mapping(state["config"], "checkpoint config")
    except (KeyError, RuntimeError, EOFError, ValueError) as err:
        raise ConfigError(f"{path} is not a PAKT checkpoint of this version ({err})") from None
    agent = make_agent(cfg)
    agent.load_state_dict_full(state["agent"])
    return Policy(agent, ObservationFields(get_task(cfg.task_name, cfg.task), pixels=cfg.pixels), stores=False), cfg


def saved_online_buffer(checkpoint: str | Path) -> TensorDict:
    """The online replay buffer's transitions that a checkpoint folder saved
    (:meth:`~pakt_rl.agent.buffers.RLPDBuffers.save`), in storage order: the order of the steps
    as long as the run stayed within the buffer's capacity."""
    return saved_transitions(Path(checkpoint) / "buffers", "online")

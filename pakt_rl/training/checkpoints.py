"""Reading a finished or running training run's checkpoint folder (written by
:class:`~pakt_rl.training.trainer.Trainer`): its policy and configuration, its online buffer."""

from __future__ import annotations

import pickle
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

#: What ``state.pt`` says it is. The version is raised whenever what a checkpoint folder holds
#: (``state.pt``'s keys, the config's fields, the buffers' layouts) changes; a checkpoint of
#: another version is refused by name rather than read with guesses.
CHECKPOINT_FORMAT = "pakt-checkpoint"
CHECKPOINT_VERSION = 1
CHECKPOINT_TAG = {"format": CHECKPOINT_FORMAT, "version": CHECKPOINT_VERSION}


def read_checkpoint(checkpoint: str | Path) -> tuple[dict, TrainConfig]:
    """``state.pt`` of a checkpoint folder (or the file itself) and the run's config; a missing
    file, another format or another version is a :class:`~pakt_env.errors.ConfigError`."""
    path = Path(checkpoint)
    if path.is_dir():
        path = path / "state.pt"
    if not path.is_file():
        raise MissingFileError(f"no checkpoint at {path} (give a run's checkpoint/ folder or its state.pt)")
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except (RuntimeError, EOFError, pickle.UnpicklingError) as err:
        raise ConfigError(f"{path} is not a PAKT checkpoint ({err})") from None
    if not isinstance(state, dict) or state.get("format") != CHECKPOINT_FORMAT:
        raise ConfigError(f"{path} is not a PAKT checkpoint of a versioned format (a pakt before checkpoint "
                          "versions wrote it, or another program)")
    if state.get("version") != CHECKPOINT_VERSION:
        raise ConfigError(f"{path} is a checkpoint of format version {state.get('version')}; this pakt reads "
                          f"version {CHECKPOINT_VERSION}: use the pakt version that wrote it")
    return state, TrainConfig.from_mapping(state["config"], f"{path} config")


def load_policy(checkpoint: str | Path) -> tuple[Policy, TrainConfig]:
    """The trained policy and the run's config from a checkpoint folder or its ``state.pt``."""
    state, cfg = read_checkpoint(checkpoint)
    agent = make_agent(cfg)
    agent.load_state_dict_full(state["agent"])
    return Policy(agent, ObservationFields(get_task(cfg.task_name, cfg.task), pixels=cfg.pixels), stores=False), cfg


def saved_online_buffer(checkpoint: str | Path) -> TensorDict:
    """The online replay buffer's transitions that a checkpoint folder saved
    (:meth:`~pakt_rl.agent.buffers.RLPDBuffers.save`), in storage order: the order of the steps
    as long as the run stayed within the buffer's capacity."""
    return saved_transitions(Path(checkpoint) / "buffers", "online")

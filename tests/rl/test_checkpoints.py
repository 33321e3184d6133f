"""Checkpoints carry a format version: this version's is read, any other (or an untagged file)
is refused by name, by pakt-eval's loader and by a resume alike (one reader)."""

import shutil

import pytest
import torch

from pakt_env.errors import ConfigError
from pakt_rl.training.checkpoints import CHECKPOINT_VERSION, load_policy, read_checkpoint
from pakt_rl.training.trainer import Trainer
from tests.rl.helpers import TINY, train_config


def _rewritten(tiny_run, tmp_path, change):
    """A copy of the tiny run's checkpoint folder with ``change(state)`` applied to its state.pt."""
    folder = tmp_path / "run" / "checkpoint"
    shutil.copytree(tiny_run / "checkpoint", folder)
    state = torch.load(folder / "state.pt", weights_only=True)
    change(state)
    torch.save(state, folder / "state.pt")
    return folder


def test_this_versions_checkpoint_is_read_with_its_config(tiny_run):
    state, cfg = read_checkpoint(tiny_run / "checkpoint")
    assert state["version"] == CHECKPOINT_VERSION and cfg.task_name == "peg"
    assert state["counters"]["env_step"] == TINY["max_env_steps"]


@pytest.mark.parametrize(("change", "message"), [
    (lambda s: s.update(version=CHECKPOINT_VERSION + 1), f"format version {CHECKPOINT_VERSION + 1}; this pakt reads"),
    (lambda s: s.update(version=None), "format version None"),
    (lambda s: s.pop("format"), "not a PAKT checkpoint of a versioned format"),
])
def test_another_versions_checkpoint_is_refused_by_eval_and_by_resume(tiny_run, tmp_path, change, message):
    folder = _rewritten(tiny_run, tmp_path, change)
    with pytest.raises(ConfigError, match=message):
        load_policy(folder)
    with pytest.raises(ConfigError, match=message):
        Trainer(train_config(folder.parent, **TINY)).try_resume()


def test_a_file_that_is_not_a_checkpoint_is_refused(tmp_path):
    (tmp_path / "state.pt").write_bytes(b"not a torch file")
    with pytest.raises(ConfigError, match="is not a PAKT checkpoint"):
        read_checkpoint(tmp_path)

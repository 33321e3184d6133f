"""Checkpoints carry a format version: this version's is read, any other (or an untagged file)
is refused by name, by pakt-eval's loader and by a resume alike (one reader)."""

import shutil
from pathlib import Path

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


def test_a_crash_while_a_checkpoint_replaces_the_last_one_resumes_from_the_last_one(tiny_run, tmp_path, monkeypatch):
    """The new checkpoint folder is moved in only after the previous one was moved aside to
    ``checkpoint.old``: a crash between the two moves leaves ``checkpoint.old`` complete, and
    the resumed run starts from it (its step, its networks), not from nothing."""
    import os

    import pakt_env.io

    run = tmp_path / "run"
    shutil.copytree(tiny_run, run)
    trainer = Trainer(train_config(run, **TINY))
    assert trainer.try_resume()
    before = {k: v.clone() for k, v in trainer.agent.state_dict().items()}
    trainer.counters["env_step"] += 1  # what the new checkpoint would have held
    replace = os.replace

    def crash_before_the_new_folder_moves_in(src, dst):
        if Path(dst) == run / "checkpoint" and (run / "checkpoint.old").exists():
            raise KeyboardInterrupt  # the process dies here, between the two moves
        replace(src, dst)

    monkeypatch.setattr(pakt_env.io.os, "replace", crash_before_the_new_folder_moves_in)
    with pytest.raises(KeyboardInterrupt):
        trainer.save_checkpoint()
    monkeypatch.undo()
    assert not (run / "checkpoint").exists() and (run / "checkpoint.old" / "state.pt").exists()
    assert not list(run.glob(".checkpoint.*"))  # the unfinished new one is gone
    resumed = Trainer(train_config(run, **TINY))
    assert resumed.try_resume()
    assert resumed.counters["env_step"] == TINY["max_env_steps"]
    assert all(torch.equal(before[k], v) for k, v in resumed.agent.state_dict().items())

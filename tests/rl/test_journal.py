"""The learner's journal (mode=async): a learner killed between checkpoints loses no step it
had received; the same command replays them and goes on."""

import os
import signal
import subprocess
import sys
import time

import torch

from pakt_rl.training.journal import StepJournal, read_journal
from pakt_rl.training.trainer import Trainer
from tests.rl.helpers import train_config

SETTINGS = dict(obs="state", mode="async", num_demos=1, max_env_steps=150, training_starts=20, eval_period=10**9,
                checkpoint_period=40, batch_size=16, buffer_capacity=500, publish_interval=10, progress=False,
                task__episode_length=30, condition="hybrid")


def test_a_torn_last_record_is_dropped_and_the_others_read_back(tmp_path):
    from tensordict import TensorDict

    from pakt_rl.agent.transitions import transition
    from pakt_rl.training.actor import ActedStep

    fields = TensorDict({"observation": torch.arange(12, dtype=torch.float32)}, batch_size=[])
    steps = [ActedStep(torch.stack([transition(fields, [0.1 * i] * 6, float(i == 2), i == 2, False, i == 1,
                                               fields.clone())]), i == 2, i == 2, i == 1, 0, "", "", False, i, 0.1)
             for i in range(3)]
    journal = StepJournal(tmp_path / "journal.bin")
    for step in steps:
        journal.append(step)
    journal.close()
    data = (tmp_path / "journal.bin").read_bytes()
    (tmp_path / "journal.bin").write_bytes(data[:-5])  # the kill tore the last record
    back = read_journal(tmp_path / "journal.bin")
    assert len(back) == 2
    for a, b in zip(back, steps):
        assert torch.equal(a.transition["action"], b.transition["action"]) and a[1:] == b[1:]


def test_a_learner_killed_between_checkpoints_loses_no_received_step(tmp_path):
    script = tmp_path / "learn.py"
    script.write_text("from tests.rl.helpers import train_config\nfrom tests.rl.test_journal import SETTINGS\n"
                      "from pakt_rl.training.trainer import Trainer\n"
                      "if __name__ == '__main__':\n"
                      f"    Trainer(train_config({str(tmp_path / 'run')!r}, **SETTINGS)).run()\n")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([os.getcwd(), os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.Popen([sys.executable, str(script)], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    journal = tmp_path / "run" / "journal.bin"
    deadline = time.monotonic() + 240
    try:
        # Kill it once a checkpoint exists and the journal holds steps received after it.
        while not ((tmp_path / "run" / "checkpoint").exists() and len(read_journal(journal)) >= 5):
            assert proc.poll() is None and time.monotonic() < deadline, "the learner ended or never checkpointed"
            time.sleep(0.2)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    received = read_journal(journal)
    state = torch.load(tmp_path / "run" / "checkpoint" / "state.pt", weights_only=True)
    checkpointed = state["counters"]["env_step"]
    resumed = Trainer(train_config(tmp_path / "run", **SETTINGS))
    summary = resumed.run()
    resumed.close()
    assert summary["env_steps"] == 150
    assert read_journal(journal) == []  # emptied by the last checkpoint
    online = resumed.buffers.online[:]
    assert len(online) == 150
    # The journal's steps are the buffer's steps right after the checkpoint, in order.
    replayed = torch.cat([s.transition["observation"] for s in received])
    assert torch.equal(online["observation"][checkpointed:checkpointed + len(received)], replayed)
    assert torch.equal(online["action"][checkpointed:checkpointed + len(received)],
                       torch.cat([s.transition["action"] for s in received]))

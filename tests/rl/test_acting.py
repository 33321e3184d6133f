"""Asynchronous acting: an Actor in a process of its own (pakt_rl.training.actor.ProcessActing),
streaming its steps to the learner and taking the weights the learner publishes."""

import subprocess
import sys

import numpy as np
import torch

from pakt_rl.data.demos import load_demos
from pakt_rl.training.trainer import Trainer
from tests.rl.helpers import make_deterministic, train_config


def async_config(tmp_path, **kw):
    cfg = dict(obs="state", mode="async", num_demos=1, max_env_steps=80, training_starts=20, eval_period=10**9,
               checkpoint_period=10**6, batch_size=16, buffer_capacity=500, publish_interval=10, progress=False)
    return train_config(tmp_path, **{**cfg, **kw})


def test_the_acting_process_switches_to_published_weights(tmp_path):
    trainer = Trainer(async_config(tmp_path, interventions=False))
    steps = trainer._acting().events()
    try:
        first = [next(steps) for _ in range(3)]
        assert np.std([s.transition["action"][0].numpy() for s in first]) > 0.05  # the initial stochastic policy
        assert {s.weights for s in first} == {0}
        target = make_deterministic(trainer.agent.actor)
        trainer.agent.gradient_steps = 7  # the publication's tag
        trainer.publish()
        after = [next(steps) for _ in range(15)]
    finally:
        steps.close()
        trainer.close()
    # Steps already in flight may use the old weights and say so; every step acted with the new
    # ones says so too, and after the steps in flight every action is the new one.
    assert after[-1].weights == 7
    for step in after:
        assert step.weights in (0, 7)
        assert torch.allclose(step.transition["action"][0], target, atol=1e-3) == (step.weights == 7)
    # The policy period: the time from one step's start to the next (NaN at an episode's first).
    periods = np.array([s.period_s for s in first[1:] + after])
    assert np.isfinite(periods).all() and (periods > 0).all()


def test_async_training_stores_interventions_in_both_buffers(tmp_path):
    # 3.5 mm per unit action: the simulated hand outruns one action on some guided steps (the
    # env's info["guide_clipped"]), which the run counts across the process boundary.
    trainer = Trainer(async_config(tmp_path, task__action_scale=[0.0035, 0.02]))
    summary = trainer.run()
    trainer.close()
    online = trainer.buffers.online[:]
    corrective = online["intervention"]
    assert summary["env_steps"] == 80 and len(online) == 80 and summary["gradient_steps"] > 0
    assert corrective.any() and trainer.counters["cumulative_interventions"] == int(corrective.sum())
    assert sum(trainer.counters["takeovers_by_reason"].values()) == trainer.counters["cumulative_takeovers"] > 0
    demos = len(load_demos(tmp_path / "demos.safetensors")["transitions"])
    assert len(trainer.buffers.demo) == demos + int(corrective.sum())
    at_bound = int((corrective & (online["action"].abs() == 1.0).any(-1)).sum())
    assert summary["guided_steps_clipped"] == at_bound > 0
    # Consecutive stored steps chain: next observation of one step is the observation of the next.
    same = (online["next", "observation"][:-1] == online["observation"][1:]).all(-1)
    ends = online["terminated"][:-1] | online["truncated"][:-1]
    assert same[~ends].all()


def _script(tmp_path, body: str) -> subprocess.CompletedProcess:
    """Run a training script (tiny async run) in its own interpreter; killed after 180 s."""
    script = tmp_path / "train_script.py"
    script.write_text(
        "from pakt_rl.config import TrainConfig\nfrom pakt_rl.training.trainer import Trainer\n"
        "def train():\n"
        "    cfg = TrainConfig.compose('peg', ['obs=state', 'mode=async', 'num_demos=1', 'max_env_steps=40', "
        "'training_starts=20', 'eval_period=1000000000', 'final_eval_trials=1', 'progress=false'], "
        f"out_dir={str(tmp_path / 'run')!r})\n"
        "    print('summary', Trainer(cfg).run()['env_steps'])\n" + body)
    return subprocess.run([sys.executable, str(script)], capture_output=True, text=True, cwd=tmp_path, timeout=180)


def test_an_async_script_without_main_guard_stops_with_the_reason_instead_of_training_twice(tmp_path):
    """The spawned acting process re-runs the unguarded script: its Trainer ends that process with
    the reason, and the script's own run stops at once (no hang, no second run, no resume advice)."""
    done = _script(tmp_path, "train()\n")
    assert done.returncode == 1 and "summary" not in done.stdout
    assert "a Trainer was built while an acting process re-ran" in done.stderr
    assert "exited (status 1) before it was ready" in done.stderr and "rerun" not in done.stderr


def test_an_async_script_with_main_guard_trains(tmp_path):
    done = _script(tmp_path, "if __name__ == '__main__':\n    train()\n")
    assert done.returncode == 0, done.stderr[-2000:]
    assert "summary 40" in done.stdout


def test_a_trainer_built_while_a_spawned_process_reruns_the_script_ends_that_process(tmp_path):
    """The check inside the acting process, alone (no acting process is started)."""
    script = tmp_path / "child.py"
    script.write_text("import multiprocessing\nmultiprocessing.current_process()._inheriting = True\n"
                      "from pakt_rl.training.trainer import Trainer\nTrainer(None)\n")
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 1 and "a Trainer was built while an acting process re-ran" in done.stderr


def test_async_cached_pixels_are_encoded_on_the_acting_side_as_the_learner_would(tmp_path):
    """With cached image features the acting process stores each frame's maps (frame and crops)
    with the learner's frozen encoder, passed by value: the learner encodes nothing while it
    trains, the stored maps of a frame are the learner's own encoding of it, and each frame is
    stored once."""
    import warnings

    from pakt_rl.agent.encoders import stored_maps
    from pakt_rl.training.actor import actor_from_state

    pixels = dict(obs="pixels", image_size=32, agent__image_features="cached", agent__cached_crops=3,
                  agent__hidden=[32], agent__bottleneck=16, agent__proprio_dim=8, max_env_steps=40)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # randomly initialized encoder
        trainer = Trainer(async_config(tmp_path, **pixels))
        # The acting process's actor, built as it builds it (from the learner's state dicts).
        acting = actor_from_state(trainer.cfg.as_dict(), trainer.agent.state_dict(), trainer.acting_actor.state_dict(),
                                  0, 0, None)
    obs, _ = acting.env.reset(seed=0)
    stored = acting.policy.observe(obs)["maps"]
    acting.close()
    frame = acting.policy.fields(obs)["pixels"]
    assert stored.shape[:2] == (3, 2) and stored.dtype == torch.float16
    # The frame's maps are the learner's own encoding of it (its weights, random ones too, by value).
    torch.testing.assert_close(stored[0], stored_maps(trainer.agent.encoder, frame[None], 1, 0, torch.Generator())[0],
                               rtol=0, atol=0)
    assert not torch.equal(stored[1], stored[0]) and not torch.equal(stored[2], stored[1])  # two crops follow

    encoded, updates = [], []  # frames the learner stored as maps, once training had begun
    storable, update = trainer.agent.storable, trainer.agent.update

    def counting_storable(td, **kw):
        if updates:
            encoded.extend(k for k in (("pixels",), ("next", "pixels")) if k in td.keys(include_nested=True))
        return storable(td, **kw)

    trainer.agent.storable = counting_storable
    trainer.agent.update = lambda sample: (updates.append(1), update(sample))[1]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        trainer.run()
    trainer.close()
    assert updates and not encoded  # nothing encoded by the learner once training began
    online = trainer.buffers.online[:]
    assert len(online) == 40 and online["maps"].shape[1:3] == (3, 2)
    ends = int((online["terminated"] | online["truncated"]).sum())
    assert 41 <= trainer.buffers.online._len <= 40 + ends + 1  # each frame once: obs shared with the last next


def _signal_a_training_script(tmp_path, signum: int, close: bool) -> dict:
    """A long async run in its own process group; once it has logged rows, ``signum`` to the
    whole group (a terminal's Ctrl-C, a service manager's SIGTERM); returns the run's summary.
    ``close``: the script closes the trainer (else multiprocessing ends the acting process)."""
    import json
    import os
    import time

    script = tmp_path / "run.py"
    script.write_text(
        "import json\nfrom pathlib import Path\nfrom tests.rl.test_acting import async_config\n"
        "from pakt_rl.training.trainer import Trainer\n"
        "if __name__ == '__main__':\n"
        f"    trainer = Trainer(async_config(Path({str(tmp_path / 'run')!r}), max_env_steps=100000, "
        "task__episode_length=40))\n"
        "    summary = trainer.run()\n" + ("    trainer.close()\n" if close else "") +
        "    print('SUMMARY', json.dumps(summary))\n")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([os.getcwd(), os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.Popen([sys.executable, str(script)], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    progress = tmp_path / "run" / "progress.csv"
    deadline = time.monotonic() + 240
    while not (progress.exists() and len(progress.read_text().splitlines()) > 2):
        assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read()[-2000:]
        time.sleep(0.2)
    os.killpg(proc.pid, signum)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err[-2000:]
    assert "acting process" not in err  # no lost actor: it was stopped, not killed
    return json.loads(out.split("SUMMARY", 1)[1])


def test_ctrl_c_on_an_async_run_stops_it_with_a_checkpoint_not_a_lost_actor(tmp_path):
    """SIGINT to the whole process group reaches the acting process too: it ignores it, and the
    learner stops it after the steps in flight, as in mode=sync."""
    import signal

    summary = _signal_a_training_script(tmp_path, signal.SIGINT, close=True)
    assert summary["interrupted"] == "SIGINT" and 0 < summary["env_steps"] < 100000


def test_sigterm_to_the_process_group_stops_an_async_run_with_a_checkpoint(tmp_path):
    """SIGTERM to the whole group: the acting process sends its last step and exits; the learner
    stops as interrupted, not as a lost actor; a script that never calls close() still exits
    (multiprocessing terminates the acting process at exit)."""
    import signal

    summary = _signal_a_training_script(tmp_path, signal.SIGTERM, close=False)
    assert summary["interrupted"] == "SIGTERM" and 0 < summary["env_steps"] < 100000


def test_a_long_evaluation_on_the_acting_side_is_not_taken_for_a_stuck_actor(tmp_path, monkeypatch):
    """Evaluations take minutes on a robot (20 rollouts of up to 15 s): the acting process sends a
    sign of life meanwhile, so the learner's silence timeout (1.5 s here) does not fire."""
    import csv
    import time

    import pakt_rl.training.actor as actor_module

    monkeypatch.setattr(actor_module, "ACTOR_TIMEOUT_S", 1.5)
    trainer = Trainer(async_config(tmp_path, max_env_steps=40, eval_period=30, eval_rollouts=2, interventions=False))
    t0 = time.monotonic()
    summary = trainer.run()
    trainer.close()
    # The evaluation requested at step 30 is logged when its result arrives (the learner goes on meanwhile).
    rows = [r for r in csv.DictReader((tmp_path / "progress.csv").open()) if r["eval_success_rate"]]
    assert summary["env_steps"] == 40 and len(rows) == 1 and 30 <= int(rows[0]["env_step"]) <= 40
    assert time.monotonic() - t0 > 1.5  # the run outlasted the timeout

"""The cell's day rehearsed end to end (pakt-rehearse-cell --short): keys, a real-time server with
a simulated person, the classifier from the stand-in's success key, demonstrations, async training
with the learner, its acting process and the server each killed once and the same command run
again, and the evaluation on the cell. A few hundred steps; the CLI as users run it."""

import csv
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("zmq")


def test_the_short_rehearsal_runs_every_stage_and_survives_each_kill(tmp_path):
    from pakt_env.bench.server_process import free_loopback_address

    port = free_loopback_address().rsplit(":", 1)[1]
    view = free_loopback_address().rsplit(":", 1)[1]
    out = tmp_path / "rehearsal"
    bin_dir = Path(sys.executable).parent  # the CLIs of the interpreter that runs the tests
    env = {"PATH": f"{bin_dir}:/usr/bin:/bin"}
    done = subprocess.run([str(bin_dir / "pakt-rehearse-cell"), "--short", "--out", str(out), "--port", port,
                           "--live-view", view], capture_output=True, text=True, timeout=900,
                          env={**__import__("os").environ, **env})
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    timeline = json.loads((out / "timeline.json").read_text())
    stages = {s["stage"]: s for s in timeline["stages"]}
    assert list(stages)[:7] == ["keys", "server", "classifier", "demos", "train", "eval", "end"]
    train = stages["train"]["attempts"]
    assert [(a.get("killed") or {}).get("process") for a in train] == ["learner", "actor", "server", None]
    assert [a["exit_status"] for a in train] == [-9, 75, 75, 0]  # SIGKILL; then one line, exit 75, twice
    # The learner killed between checkpoints: the same command resumed from the checkpoint and
    # replayed the journal, so every step it had received by the kill is in the run.
    log = (out / "train.log").read_text()
    resumed = [int(m) for m in re.findall(r"resuming from step (\d+)", log)]
    replayed = re.findall(r"replaying (\d+) steps a killed learner had received after its checkpoint at step (\d+)",
                          log)
    first = resumed[0] + (int(replayed[0][0]) if replayed and int(replayed[0][1]) == resumed[0] else 0)
    assert first >= train[0]["killed"]["at_env_step"]
    assert "the acting process exited (status -9)" in log and "restart pakt-control-server" in log
    training = timeline["training"]
    assert training["env_steps"] == timeline["settings"]["env_steps"]
    steps = [int(r["env_step"]) for r in csv.DictReader((out / "train" / "progress.csv").open())]
    assert steps == sorted(set(steps)) and steps[-1] <= training["env_steps"]  # one history across four runs
    # The reward was the classifier's; its verdicts are counted against the cell's truth.
    confusion = training["reward_confusion"]
    assert sum(confusion[k] for k in ("true_positive", "false_positive", "false_negative", "true_negative")) > 0
    assert training["acting"]["policy_period_p50_ms"] >= 95
    evaluation = timeline["evaluation"]
    assert evaluation["trials"] == 1 and "reward_confusion" in evaluation
    assert stages["end"]["server"]["fault"] is None
    assert (out / "timeline.png").stat().st_size > 10_000
    if shutil.which("chromium"):
        assert (out / "live_view.png").exists(), timeline["notes"]

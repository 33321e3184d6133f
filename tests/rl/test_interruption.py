"""Runs that survive people: SIGINT writes a checkpoint, SIGKILL loses only the steps since
the last one, and a rerun of the same command continues one consistent history."""

import csv
import json
import signal
import subprocess
import sys
import time

import torch

from pakt_rl.data.demos import load_demos

STEPS = 500  # past the periodic checkpoint from step 200 on: peg episodes end by 150 steps
ARGS = ["+task=peg", "obs=state", "num_demos=2", f"max_env_steps={STEPS}", "checkpoint_period=100",
        "training_starts=40", "batch_size=32", "eval_period=100", "eval_rollouts=1", "final_eval_trials=1",
        "progress=false"]


def start(run):
    code = "import sys; from pakt_rl.cli import train_main; sys.argv[0] = 'pakt-train'; train_main()"
    return subprocess.Popen([sys.executable, "-c", code, *ARGS, f"hydra.run.dir={run}"], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)


def rows(run):
    path = run / "progress.csv"
    return list(csv.DictReader(path.open())) if path.exists() else []


def wait_for(proc, condition, timeout=300):
    t0 = time.time()
    while not condition():
        assert proc.poll() is None, proc.stdout.read()[-3000:]
        assert time.time() - t0 < timeout, "timed out"
        time.sleep(0.05)


def checkpoint_step(run) -> int:
    return torch.load(run / "checkpoint" / "state.pt", weights_only=True)["counters"]["env_step"]


def test_sigint_checkpoints_sigkill_resumes_and_the_log_keeps_one_history(tmp_path):
    run = tmp_path / "run"
    # 1. Ctrl-C once training has begun: the run stops with a checkpoint of the step it stopped at
    # (the first logged episode past training_starts ends by step 40 + 150, before the periodic
    # checkpoint at 200; it may end past the one at 100, so the step is compared, not bounded by 100).
    proc = start(run)
    wait_for(proc, lambda: any(int(r["env_step"]) > 40 for r in rows(run)))
    proc.send_signal(signal.SIGINT)
    out, _ = proc.communicate(timeout=120)
    assert proc.returncode == 130, out[-3000:]
    interrupted_at = checkpoint_step(run)
    summary = json.loads((run / "summary.json").read_text())
    assert summary["interrupted"] == "SIGINT"
    assert interrupted_at == summary["env_steps"]  # the SIGINT checkpoint, not an older periodic one
    assert interrupted_at > 40  # (how far past 40 depends on how fast the signal is handled: not bounded)

    # 2. Resume, then kill -9 past the next periodic checkpoint (an episode end after the SIGINT's).
    proc = start(run)
    wait_for(proc, lambda: (run / "checkpoint" / "state.pt").exists() and checkpoint_step(run) > interrupted_at
             and int(rows(run)[-1]["env_step"]) > checkpoint_step(run))
    proc.kill()
    out, _ = proc.communicate(timeout=60)
    assert f"resuming from step {interrupted_at}" in out
    killed_rows = rows(run)
    periodic = checkpoint_step(run)
    assert periodic in {int(r["env_step"]) for r in killed_rows if r["episode"]}  # taken at an episode end
    assert int(killed_rows[-1]["env_step"]) > periodic  # rows the next run must drop

    # 3. The same command again finishes the run from the periodic checkpoint.
    proc = start(run)
    out, _ = proc.communicate(timeout=600)
    assert proc.returncode == 0, out[-3000:]
    assert f"resuming from step {periodic}" in out
    log = rows(run)
    steps = [int(r["env_step"]) for r in log]
    assert steps == sorted(steps) and len(set(steps)) == len(steps)  # one history, no repeated steps
    cumulative = [int(r["cumulative_interventions"]) for r in log]
    assert cumulative == sorted(cumulative)
    walls = [float(r["wall_s"]) for r in log]
    assert walls == sorted(walls)
    kept = [r for r in killed_rows if int(r["env_step"]) <= periodic]
    assert log[:len(kept)] == kept  # the history up to the checkpoint is untouched
    summary = json.loads((run / "summary.json").read_text())
    assert summary["env_steps"] == STEPS and summary["wall_s"] >= walls[-1] - 1.0
    # Nothing stored is lost: every env step is in the online buffer, the demonstrations load.
    assert json.loads((run / "checkpoint" / "buffers" / "online.json").read_text())["len"] == STEPS
    assert len(load_demos(run / "demos.safetensors")["episodes"]) == 2

"""The critic report compares a run's Q-values with the discounted returns in its own buffer."""

import numpy as np
import pytest
import torch

from pakt_rl.analysis.critic_report import critic_bias, discounted_returns


def test_discounted_returns_end_at_each_episode_and_mark_unknown_ones():
    g = 0.9
    reward = np.array([0, 0, 1, 0, 0, 0, 1, 0, 0], float)
    terminated = np.array([0, 0, 1, 0, 0, 0, 1, 0, 0], bool)
    truncated = np.array([0, 0, 0, 0, 1, 0, 0, 0, 0], bool)  # episode 2 cut off; the last never ends
    returns, complete = discounted_returns(reward, terminated, truncated, g)
    np.testing.assert_allclose(returns, [g * g, g, 1, 0, 0, g, 1, 0, 0])
    np.testing.assert_array_equal(complete, [1, 1, 1, 0, 0, 1, 1, 0, 0])


def test_the_bias_is_the_critics_q_minus_the_return_that_followed(tiny_run):
    from tensordict import TensorDict

    from pakt_rl.training.checkpoints import load_policy

    checkpoint = tiny_run / "checkpoint"
    report = critic_bias(checkpoint, later_fraction=1.0)
    # Independently: a sparse reward of 1 on the terminating success step, so G_t = gamma^(T - t)
    # for the steps of an episode that succeeded at step T, and 0 for one that failed.
    online = TensorDict.load_memmap(checkpoint / "buffers" / "online")
    reward = online["reward"].numpy().ravel()
    terminated, truncated = online["terminated"].numpy().ravel(), online["truncated"].numpy().ravel()
    intervened = online["intervention"].numpy().ravel().astype(bool)
    assert set(np.unique(reward)) <= {0.0, 1.0} and np.all(reward[~terminated.astype(bool)] == 0)
    policy, cfg = load_policy(checkpoint)
    with torch.no_grad():
        q = policy.agent.critic(online["observation"].float(), online["action"].float()).mean(0).numpy()
    gaps, start = {True: [], False: []}, 0
    for end in np.flatnonzero(terminated | truncated):
        if terminated[end]:
            steps = np.arange(start, end + 1)
            g = cfg.agent.gamma ** (end - steps) * reward[end]
            for t, g_t in zip(steps, g, strict=True):
                gaps[bool(intervened[t])].append(q[t] - g_t)
        start = end + 1
    assert gaps[False] and gaps[True]  # the tiny run has both kinds of step
    assert report["policy"]["steps"] == len(gaps[False]) and report["intervened"]["steps"] == len(gaps[True])
    assert report["policy"]["bias"] == pytest.approx(np.mean(gaps[False]), abs=1e-6)
    assert report["intervened"]["bias"] == pytest.approx(np.mean(gaps[True]), abs=1e-6)
    assert report["alpha"] == pytest.approx(policy.agent.alpha.item())
    later = critic_bias(checkpoint, later_fraction=0.25)
    assert later["policy"]["steps"] + later["intervened"]["steps"] <= 0.25 * report["steps"] + 1


def test_update_keeps_reported_runs_and_adds_those_that_still_have_a_checkpoint(tiny_run, tmp_path, capsys):
    """A long study reports each run while its checkpoint exists; checkpoints of earlier runs may be gone."""
    import json
    import shutil

    from pakt_rl.analysis.critic_report import main

    runs, out = tmp_path / "runs", tmp_path / "bias.json"

    def copy_run(name, checkpoint=True):  # the tiny run, as a finished run of a comparison's folder
        shutil.copytree(tiny_run, runs / name, ignore=shutil.ignore_patterns("tensorboard"))
        summary = json.loads((runs / name / "summary.json").read_text())
        summary.setdefault("final_eval", {"success_rate": 0.0, "cycle_time_s": None, "trials": 1})
        (runs / name / "summary.json").write_text(json.dumps(summary))
        if not checkpoint:
            shutil.rmtree(runs / name / "checkpoint")

    copy_run("pakt_seed0")
    main(["--runs", str(runs), "--out", str(out), "--update"])
    first = json.loads(out.read_text())["table"]
    assert list(first) == ["pakt_seed0"]
    shutil.rmtree(runs / "pakt_seed0" / "checkpoint")
    copy_run("baseline_seed0")
    copy_run("hybrid_seed0", checkpoint=False)
    main(["--runs", str(runs), "--out", str(out), "--update"])
    table = json.loads(out.read_text())["table"]
    assert sorted(table) == ["baseline_seed0", "pakt_seed0"] and table["pakt_seed0"] == first["pakt_seed0"]
    assert table["baseline_seed0"] == first["pakt_seed0"]  # the same run copied: the same figures
    assert "hybrid_seed0     no checkpoint: not reported" in capsys.readouterr().out
    with pytest.raises(SystemExit) as stopped:  # without --update every run is computed
        main(["--runs", str(runs), "--out", str(tmp_path / "all.json")])
    assert stopped.value.code == 2 and "hybrid_seed0/checkpoint" in capsys.readouterr().err

"""The motion report: how far one saturated action moves the TCP, and the buffer statistics."""

import numpy as np
import pytest

from pakt_env.envs import PaktEnv
from pakt_rl.analysis.motion_report import buffer_motion, probe


def test_a_saturated_action_moves_the_pakt_stack_at_its_limits_and_c5_less():
    # At the paper's scale one action asks for the velocity limit times the policy period.
    paper = {"action_scale": "paper"}
    pakt = PaktEnv(task="peg", obs_mode="state", controller="pakt", task_params=paper)
    limits = pakt.task.motion_limits
    v_max, a_max, dt = limits.vel_max[0], limits.acc_max[0], pakt.robot.policy_dt
    moved = np.array(probe(pakt, steps=4)) * 1e-3
    # From rest the reference accelerates at a_max for one step (v_max = a_max * dt here), then
    # cruises at v_max: 0.5 a dt^2 in the first step, v dt after; the TCP tracks it to < 1 mm.
    assert moved[0] == pytest.approx(min(0.5 * a_max * dt**2, v_max * dt), abs=1e-3)
    assert np.all(moved[1:] <= v_max * dt + 1e-3) and np.all(moved[1:] >= 0.8 * v_max * dt)
    c5 = np.array(probe(PaktEnv(task="peg", obs_mode="state", controller="c5", task_params=paper), steps=4)) * 1e-3
    assert np.all(c5 < 0.6 * moved[1:].min())  # C5's filtered, clipped target: well under half the motion
    assert np.all(moved <= pakt.action_scale[0] + 1e-3) and np.all(c5 <= pakt.action_scale[0])


def test_buffer_motion_splits_policy_and_intervened_steps(tiny_run):
    from tensordict import TensorDict

    from pakt_rl.training.checkpoints import load_policy

    checkpoint = tiny_run / "checkpoint"
    report = buffer_motion(checkpoint)
    online = TensorDict.load_memmap(checkpoint / "buffers" / "online")
    intervened = online["intervention"].numpy().ravel().astype(bool)
    assert report["policy"]["steps"] == int((~intervened).sum())
    assert report["intervened"]["steps"] == int(intervened.sum()) > 0
    assert report["policy"]["commanded"] == pytest.approx(
        np.linalg.norm(online["action"].numpy()[~intervened, :3], axis=1).mean(), rel=1e-5)
    # The decoded motion is physical: the tiny run's PAKT stack never exceeds its velocity limit.
    _, cfg = load_policy(checkpoint)
    env = PaktEnv(**cfg.env_kwargs())
    bound = (env.task.motion_limits.vel_max[0] * np.sqrt(3) * env.robot.policy_dt + 1e-3) / env.action_scale[0]
    for part in ("policy", "intervened"):
        assert 0.0 < report[part]["moved"] <= bound


def test_the_override_reaches_the_probed_env(tmp_path):
    """``--override task.controller_action_scale.pakt=...`` probes the env a comparison with that override ran in,
    here 3.5 mm per unit action for the PAKT stack alone: under its 10 mm-per-step velocity limit,
    so after the first step the TCP moves the commanded 3.5 mm; C5 keeps the paper's 10 mm and
    realizes far less of it."""
    import json

    from pakt_rl.analysis.motion_report import main

    out = tmp_path / "motion.json"
    override = "task.controller_action_scale.pakt=[0.0035,0.02]"
    main(["--task", "peg", "--override", override, "--out", str(out)])
    report = json.loads(out.read_text())
    assert report["action_scale_mm"] == pytest.approx({"baseline": 10.0, "hybrid": 3.5, "pakt": 3.5})
    assert report["overrides"] == [override]
    pakt = np.array(report["probe_mm_per_step"]["pakt"])
    assert pakt[1:] == pytest.approx(3.5, abs=0.5)
    assert np.all(np.array(report["probe_mm_per_step"]["baseline"]) < 0.8 * 10.0)

"""Evaluation without interventions: deterministic rollouts of a policy and their success rate
and cycle time, with the reward source's verdicts counted against the ground truth."""

from __future__ import annotations

import numpy as np

from pakt_env.envs import PaktEnv
from pakt_env.errors import ConfigError
from pakt_rl.agent.policy import Policy


class RewardConfusion:
    """The reward's success verdict against the ground-truth test, counted per 10 Hz step:
    ``true_positive`` / ``false_positive`` / ``false_negative`` / ``true_negative``, and the
    false positives by the ground-truth label of the state the verdict was given on
    (``false_positive_by_kind``: :data:`~pakt_env.tasks.base.NEAR_MISS_LABELS` other than
    success; where the policy "succeeds" without inserting). ``counts`` is plain data (a run's
    checkpoint keeps it)."""

    CELLS = ("true_positive", "false_positive", "false_negative", "true_negative")

    def __init__(self, counts: dict | None = None):
        self.counts = {**dict.fromkeys(self.CELLS, 0), "false_positive_by_kind": {}}
        if counts:
            self.merge(counts)

    def add(self, verdict: bool, truth: bool, label: str) -> None:
        cell = ("true_" if verdict == truth else "false_") + ("positive" if verdict else "negative")
        self.counts[cell] += 1
        if verdict and not truth:
            kinds = self.counts["false_positive_by_kind"]
            kinds[label] = kinds.get(label, 0) + 1

    def merge(self, counts: dict) -> None:
        for cell in self.CELLS:
            self.counts[cell] += counts[cell]
        kinds = self.counts["false_positive_by_kind"]
        for label, n in counts["false_positive_by_kind"].items():
            kinds[label] = kinds.get(label, 0) + n

    def report(self) -> dict:
        """The counts with ``steps``, ``precision`` and ``recall`` (None where undefined)."""
        c = self.counts
        predicted, actual = c["true_positive"] + c["false_positive"], c["true_positive"] + c["false_negative"]
        return {**c, "false_positive_by_kind": dict(c["false_positive_by_kind"]),
                "steps": sum(c[cell] for cell in self.CELLS),
                "precision": c["true_positive"] / predicted if predicted else None,
                "recall": c["true_positive"] / actual if actual else None}



def deterministic_rollouts(policy: Policy, env: PaktEnv, rollouts: int, seed: int,
                           frames: list | None = None, on_step=None) -> list[dict]:
    """Deterministic rollouts without interventions from ``env.reset(seed=seed + i)``, each
    ending where the env's reward says success or at the time limit: per rollout ``success``
    (the ground-truth test at the last step), ``steps`` (10 Hz), the final TCP position ``tcp_p``
    [m, base frame], ``clipped_steps`` (steps on which the workspace box clipped the target), the
    first and last observations ``start_obs`` / ``end_obs`` and ``reward_confusion``
    (:class:`RewardConfusion` counts of the reward's verdict against the ground truth over its
    steps). With ``frames`` (and ``render_mode="rgb_array"``) the first rollout's frames are appended;
    ``on_step()`` is called after every env step (an acting process's sign of life)."""
    rows = []
    for i in range(rollouts):
        obs, _ = env.reset(seed=seed + i)
        start_obs = obs
        record = frames is not None and i == 0
        if record:
            frames.append(env.render())
        clipped, confusion = 0, RewardConfusion()
        for step in range(env.task.episode_length):  # noqa: B007 (the step count is the length)
            obs, reward, terminated, truncated, info = env.step(policy(obs, deterministic=True))
            if on_step is not None:
                on_step()
            clipped += int(info["workspace_clipped"])
            confusion.add(reward > 0, info["success"], info["status"])
            if record:
                frames.append(env.render())
            if terminated or truncated:
                break
        rows.append({"success": bool(info["success"]), "steps": step + 1, "tcp_p": env.state.tcp_p.copy(),
                     "clipped_steps": clipped, "start_obs": start_obs, "end_obs": obs,
                     "reward_confusion": confusion.counts})
    return rows


def check_rollouts(rollouts, name: str = "rollouts") -> None:
    """An evaluation's count must be a whole number >= 1 (``name``: the option that gave it)."""
    if isinstance(rollouts, bool) or not isinstance(rollouts, int) or rollouts < 1:
        raise ConfigError(f"{name} must be a whole number >= 1, got {rollouts!r}")


def evaluate(policy: Policy, env: PaktEnv, rollouts: int, seed: int, frames: list | None = None,
             on_step=None) -> dict:
    """Success rate (ground truth) and mean cycle time [s] of the successful ones (failures and
    timeouts excluded, as the paper defines it) over :func:`deterministic_rollouts`; with a
    learned reward (``env.reward_fn``) also its ``reward_confusion`` report over all their steps."""
    check_rollouts(rollouts)
    rows = deterministic_rollouts(policy, env, rollouts, seed, frames, on_step)
    cycle_times = [r["steps"] * env.robot.policy_dt for r in rows if r["success"]]
    result = {"success_rate": len(cycle_times) / rollouts,
              "cycle_time_s": float(np.mean(cycle_times)) if cycle_times else None}
    if env.reward_fn is not None:
        confusion = RewardConfusion()
        for r in rows:
            confusion.merge(r["reward_confusion"])
        result["reward_confusion"] = confusion.report()
    return result

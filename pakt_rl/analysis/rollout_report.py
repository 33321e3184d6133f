"""Where a policy's rollouts end: for each deterministic rollout without interventions (the
evaluation's resets), success, length [10 Hz steps], the final TCP distance from the goal in the
base xy plane and its height above the goal [mm], and the steps on which the workspace box
clipped the target. With ``--critics NAME=CHECKPOINT ...`` also what each named run's critic
makes of the rollout's first and last observation, ``V(o) = mean_i Q_i(o, mu(o))`` under that
run's own actor (:meth:`~pakt_rl.agent.policy.Policy.value`): whether a critic has learned that the
place where the policy ends is worse than where it started, and how many of that run's
online-buffer states lie within 5 mm of it (``buffer_near_end``: whether the critic has seen
the place at all). Usage::

    python -m pakt_rl.analysis.rollout_report --checkpoint results/experiment_full/peg/hybrid_seed1/checkpoint \\
        --rollouts 20 --out results/diagnostics/rollouts/peg_hybrid_seed1.json \\
        --critics B=results/experiment_full/peg/baseline_seed1/checkpoint \\
                  H=results/experiment_full/peg/hybrid_seed1/checkpoint
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from pakt_env.envs import PaktEnv
from pakt_env.errors import command_line
from pakt_env.io import atomic_write_json
from pakt_rl.seeds import run_seed

if TYPE_CHECKING:
    from pakt_env.tasks.base import InsertionTask
    from pakt_rl.agent.policy import Policy

def rollout_endings(policy: Callable, env: PaktEnv, rollouts: int, seed: int,
                    critics: Mapping[str, Policy] | None = None) -> list[dict]:
    """One row per :func:`~pakt_rl.training.trainer.deterministic_rollouts` rollout, the final TCP position
    as its distance from the goal in the base xy plane and its height above the goal [mm]; with
    ``critics`` also ``value_start`` / ``value_end``: each named policy's ``value`` of the first
    and last observation."""
    from pakt_rl.training.evaluation import deterministic_rollouts

    goal_p, _ = env.task.goal_tcp_pose()
    rows = []
    for r in deterministic_rollouts(policy, env, rollouts, seed):
        row = {"success": r["success"], "steps": r["steps"],
               "xy_from_goal_mm": float(1e3 * np.linalg.norm(r["tcp_p"][:2] - goal_p[:2])),
               "above_goal_mm": float(1e3 * (r["tcp_p"][2] - goal_p[2])), "clipped_steps": r["clipped_steps"],
               "end_tcp_p": r["tcp_p"].tolist()}
        if critics:
            row["value_start"] = {name: c.value(r["start_obs"]) for name, c in critics.items()}
            row["value_end"] = {name: c.value(r["end_obs"]) for name, c in critics.items()}
        rows.append(row)
    return rows


def buffer_visits(checkpoint: str | Path, task: InsertionTask, points: np.ndarray, radius: float = 0.005) -> list[dict]:
    """For each TCP position of ``points`` (N, 3) [m, base frame]: how many states of the run's
    saved online buffer (``<checkpoint>/buffers/online``; ``task`` as that run configured it, for
    its state encoding) lie within ``radius`` [m] of it, and the fraction of those intervened."""
    from pakt_rl.agent.transitions import StateEncoder
    from pakt_rl.training.checkpoints import saved_online_buffer

    online = saved_online_buffer(checkpoint)
    visited = StateEncoder(task).decode(online["observation"].numpy())[:, :3]
    intervened = online["intervention"].numpy().reshape(-1).astype(bool)
    rows = []
    for p in np.atleast_2d(points):
        near = np.linalg.norm(visited - p, axis=1) < radius
        rows.append({"states": int(near.sum()), "intervened": float(intervened[near].mean()) if near.any() else None})
    return rows


def _named_checkpoint(text: str) -> tuple[str, str]:
    name, sep, path = text.partition("=")
    if not sep or not name or not path:
        raise argparse.ArgumentTypeError(f"expected NAME=CHECKPOINT, got {text!r}")
    return name, path


@command_line("python -m pakt_rl.analysis.rollout_report")
def main(argv: list[str] | None = None) -> None:
    from pakt_env.tasks import get_task
    from pakt_rl.training.checkpoints import load_policy

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--checkpoint", required=True)
    parser.add_argument("--rollouts", type=int, default=20)
    parser.add_argument("--seed", type=int, default=None,
                        help="the first rollout's reset seed (default: the run's final evaluation's, as pakt-eval)")
    parser.add_argument("--out", required=True)
    parser.add_argument("--critics", nargs="+", type=_named_checkpoint, default=[], metavar="NAME=CHECKPOINT",
                        help="runs whose critics value each rollout's first and last observation")
    args = parser.parse_args(argv)
    policy, run = load_policy(args.checkpoint)
    critics, critic_tasks = {}, {}
    for name, path in args.critics:
        critic, critic_run = load_policy(path)
        if critic_run.task_name != run.task_name:
            raise SystemExit(f"--critics {name}: a {critic_run.task_name} run, the checkpoint is {run.task_name}")
        critics[name], critic_tasks[name] = critic, get_task(critic_run.task_name, critic_run.task)
    env = PaktEnv(**run.env_kwargs())
    seed = run_seed(run.seed, "final_evaluation") if args.seed is None else args.seed
    rows = rollout_endings(policy, env, args.rollouts, seed, critics)
    ends = np.array([r["end_tcp_p"] for r in rows])
    for name, path in args.critics:
        for row, visits in zip(rows, buffer_visits(path, critic_tasks[name], ends), strict=True):
            row.setdefault("buffer_near_end", {})[name] = visits
    atomic_write_json(Path(args.out), {"checkpoint": args.checkpoint, "task": run.task_name,
                                       "critics": dict(args.critics), "rollouts": rows})
    for r in rows:
        values = "".join(f"  V_{n} {r['value_start'][n]:.3f} -> {r['value_end'][n]:.3f}"
                         f" ({r['buffer_near_end'][n]['states']} seen)" for n in critics)
        print(f"success {int(r['success'])}  steps {r['steps']:3d}  xy from goal {r['xy_from_goal_mm']:5.1f} mm  "
              f"above goal {r['above_goal_mm']:6.1f} mm  clipped steps {r['clipped_steps']}{values}")


if __name__ == "__main__":
    main()

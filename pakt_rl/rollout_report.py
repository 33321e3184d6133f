"""Where a policy's rollouts end: for each deterministic rollout without interventions (the
evaluation's resets), success, length [10 Hz steps], the final TCP distance from the goal in the
base xy plane and its height above the goal [mm], and the steps on which the workspace box
clipped the target. Usage::

    python -m pakt_rl.rollout_report --checkpoint results/experiment_full/peg/hybrid_seed1/checkpoint \\
        --rollouts 20 --out results/diagnostics/rollouts/peg_hybrid_seed1.json
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path

import numpy as np

from pakt_env.config import load_config
from pakt_env.envs import PaktEnv
from pakt_env.io import atomic_write_json

EVAL_SEED = load_config("eval")["seed"]  # pakt-eval's default first reset seed


def rollout_endings(policy: Callable, env: PaktEnv, rollouts: int, seed: int = EVAL_SEED) -> list[dict]:
    """One row per :func:`~pakt_rl.trainer.deterministic_rollouts` rollout, the final TCP position
    as its distance from the goal in the base xy plane and its height above the goal [mm]."""
    from pakt_rl.trainer import deterministic_rollouts

    goal_p, _ = env.task.goal_tcp_pose()
    return [{"success": r["success"], "steps": r["steps"],
             "xy_from_goal_mm": float(1e3 * np.linalg.norm(r["tcp_p"][:2] - goal_p[:2])),
             "above_goal_mm": float(1e3 * (r["tcp_p"][2] - goal_p[2])), "clipped_steps": r["clipped_steps"]}
            for r in deterministic_rollouts(policy, env, rollouts, seed)]


def main(argv: list[str] | None = None) -> None:
    from pakt_rl.trainer import load_policy

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--checkpoint", required=True)
    parser.add_argument("--rollouts", type=int, default=20)
    parser.add_argument("--seed", type=int, default=EVAL_SEED)
    parser.add_argument("--out", required=True)
    args = parser.parse_args(argv)
    policy, run = load_policy(args.checkpoint)
    rows = rollout_endings(policy, PaktEnv(**run.env_kwargs()), args.rollouts, args.seed)
    atomic_write_json(Path(args.out), {"checkpoint": args.checkpoint, "task": run.task_name, "rollouts": rows})
    for r in rows:
        print(f"success {int(r['success'])}  steps {r['steps']:3d}  xy from goal {r['xy_from_goal_mm']:5.1f} mm  "
              f"above goal {r['above_goal_mm']:6.1f} mm  clipped steps {r['clipped_steps']}")


if __name__ == "__main__":
    main()

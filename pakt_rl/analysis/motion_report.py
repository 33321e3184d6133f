"""How far one normalized action moves the TCP under each condition's controller.

Two measurements. ``probe``: in the env each condition trains in (``conf/condition``), from the
task's nominal reset, the same saturated action (+1 in the TCP's x) for a few 10 Hz steps; the
TCP translation per step [mm] against the commanded ``action_scale_mm`` (per condition: its
controller's scale, :meth:`~pakt_env.tasks.TaskParams.action_scale_for`). ``buffer_motion``:
over a finished run's saved online buffer, the mean norm of the stored translational action
(normalized) and of the TCP translation that followed (``|p' - p| / action_scale``), separately
for policy and intervened steps. Usage::

    python -m pakt_rl.analysis.motion_report --task busbar --runs results/experiment_full/busbar \\
        --out results/diagnostics/motion/busbar.json

``--override`` takes the Hydra overrides a comparison ran with (``pakt-experiment --override``),
e.g. ``task.action_scale=[0.0035,0.02]``, so that the probe steps the env those runs trained in.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from pakt_env.envs import PaktEnv
from pakt_env.errors import command_line
from pakt_env.io import atomic_write_json
from pakt_rl.config import CONDITIONS, TrainConfig


def probe(env: PaktEnv, steps: int = 6) -> list[float]:
    """TCP translation [mm] of each of ``steps`` steps of the action ``(+1, 0, 0, 0, 0, 0)`` from
    the task's nominal reset."""
    env.reset(options={"offset": (0.0, 0.0, 0.0)})
    moved, p = [], env.state.tcp_p.copy()
    for _ in range(steps):
        env.step(np.array([1.0, 0, 0, 0, 0, 0]))
        moved.append(float(1e3 * np.linalg.norm(env.state.tcp_p - p)))
        p = env.state.tcp_p.copy()
    return moved


def buffer_motion(checkpoint: str | Path) -> dict:
    """``buffer_motion`` of the module docstring for one run's checkpoint folder."""
    from pakt_env.tasks import get_task
    from pakt_rl.agent.transitions import StateEncoder
    from pakt_rl.training.checkpoints import load_policy, saved_online_buffer

    _, cfg = load_policy(checkpoint)
    task = get_task(cfg.task_name, cfg.task)
    encoder = StateEncoder(task)
    online = saved_online_buffer(checkpoint)
    moved = np.linalg.norm(encoder.decode(online["next", "observation"].numpy())[:, :3]
                           - encoder.decode(online["observation"].numpy())[:, :3], axis=1)
    moved /= task.params.action_scale_for(cfg.controller["name"])[0]
    commanded = np.linalg.norm(online["action"].numpy()[:, :3], axis=1)
    intervened = online["intervention"].numpy().reshape(-1).astype(bool)
    out = {}
    for name, mask in (("policy", ~intervened), ("intervened", intervened)):
        out[name] = {"steps": int(mask.sum()),
                     "commanded": float(commanded[mask].mean()) if mask.any() else None,
                     "moved": float(moved[mask].mean()) if mask.any() else None}
    return out


@command_line("python -m pakt_rl.analysis.motion_report")
def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--task", required=True)
    parser.add_argument("--runs", help="a comparison's folder of <condition>_seed<seed>/ runs (optional; "
                                           "runs without a checkpoint are left out)")
    parser.add_argument("--override", nargs="*", default=[], metavar="KEY=VALUE",
                        help="Hydra overrides of the probed envs, e.g. task.action_scale=[0.0035,0.02]")
    parser.add_argument("--out", required=True, help="JSON file")
    args = parser.parse_args(argv)
    report = {"task": args.task, "overrides": args.override, "action_scale_mm": {}, "probe_mm_per_step": {},
              "runs": {}}
    for condition in CONDITIONS:
        cfg = TrainConfig.compose(args.task, [f"condition={condition}", "obs=state", *args.override],
                                  out_dir="unused")
        env = PaktEnv(**cfg.env_kwargs())
        moved = report["probe_mm_per_step"][condition] = probe(env)
        report["action_scale_mm"][condition] = scale_mm = 1e3 * env.action_scale[0]
        print(f"probe {condition:8s} ({cfg.controller['name']}): " + " ".join(f"{m:4.1f}" for m in moved)
              + f" mm per step (commanded {scale_mm:.1f})")
    if args.runs:
        from pakt_rl.analysis.experiment import finished_runs

        for run in finished_runs(args.runs):
            if not (run / "checkpoint").is_dir():  # not kept in git; gone with the machine that wrote it
                print(f"{run.name:16s} no checkpoint: not reported")
                continue
            row = report["runs"][run.name] = buffer_motion(run / "checkpoint")
            print(f"{run.name:16s} " + "  ".join(f"{k} n={v['steps']} |a| {v['commanded']:.2f} moved {v['moved']:.2f}"
                                                 for k, v in row.items() if v["steps"]))
    atomic_write_json(Path(args.out), report)


if __name__ == "__main__":
    main()

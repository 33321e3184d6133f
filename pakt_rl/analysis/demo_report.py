"""How each condition's demonstrations move: the TCP's distance from the supervisor's
approach-align-insert path and the size of the stored actions, pooled over a comparison's seeds.

Per condition: demonstrations, mean length [10 Hz steps], the per-demonstration largest
distance from the path (mean and 90th percentile) [mm], the share of steps farther than half
the supervisor's corridor, the mean norm of the translational and rotational normalized
actions, and the share of steps with any action component saturated (``|a_i| > 0.99``).
The path and corridor are the supervisor's (:class:`~pakt_env.operators.intervention.InterventionMonitor`,
``conf/supervisor/default.yaml``). Usage::

    python -m pakt_rl.analysis.demo_report --task peg --runs results/experiment_full/peg \\
        --out results/diagnostics/demo_paths
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from pakt_env.errors import command_line
from pakt_env.io import atomic_write_json
from pakt_env.operators.intervention import InterventionMonitor
from pakt_env.tasks import get_task
from pakt_rl.config import CONDITIONS
from pakt_rl.data.demo_file import decode_state, read_demo_file

SATURATED = 0.99


def demo_paths(path: Path, monitor: InterventionMonitor) -> tuple[list[np.ndarray], np.ndarray]:
    """Per demonstration of one file: the TCP's distance [m] from the path at its start and
    after every step; and the file's actions (N, 6)."""
    arrays, meta, episodes = read_demo_file(path)
    before = decode_state(arrays["observation"], meta["encoder"])[:, :3]
    after = decode_state(arrays["next.observation"], meta["encoder"])[:, :3]
    distances = []
    for episode in episodes:
        steps = slice(episode["start"], episode["start"] + episode["length"])
        positions = np.vstack([before[steps][:1], after[steps]]).astype(float)
        monitor.reset(positions[0])
        distances.append(np.array([monitor.path_distance(p) for p in positions]))
    return distances, arrays["action"]


def statistics(files: list[Path], monitor: InterventionMonitor) -> dict:
    """Pooled figures of the demonstrations in ``files`` (see the module docstring)."""
    distances, actions = [], []
    for path in files:
        d, a = demo_paths(path, monitor)
        distances += d
        actions.append(a)
    action = np.vstack(actions)
    largest = np.array([d.max() for d in distances])
    half = 0.5 * monitor.rule.corridor
    return {
        "files": len(files),
        "demonstrations": len(distances),
        "mean_length_steps": float(np.mean([d.size - 1 for d in distances])),
        "off_path_max_mm_mean": float(1e3 * largest.mean()),
        "off_path_max_mm_p90": float(1e3 * np.percentile(largest, 90)),
        "steps_beyond_half_corridor": float(np.mean(np.concatenate([d[1:] > half for d in distances]))),
        "translation_action_norm_mean": float(np.linalg.norm(action[:, :3], axis=1).mean()),
        "rotation_action_norm_mean": float(np.linalg.norm(action[:, 3:], axis=1).mean()),
        "saturated_steps": float((np.abs(action) > SATURATED).any(axis=1).mean()),
    }


@command_line("python -m pakt_rl.analysis.demo_report")
def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--task", required=True)
    parser.add_argument("--runs", required=True, help="folder with <condition>_seed<k>/demos.safetensors")
    parser.add_argument("--out", default="results/diagnostics/demo_paths")
    args = parser.parse_args(argv)
    monitor = InterventionMonitor(get_task(args.task))
    report = {"task": args.task, "corridor_m": monitor.rule.corridor, "conditions": {}}
    for condition in CONDITIONS:
        files = sorted(Path(args.runs).glob(f"{condition}_seed*/demos.safetensors"))
        if files:
            report["conditions"][condition] = statistics(files, monitor)
    if not report["conditions"]:
        raise SystemExit(f"no <condition>_seed*/demos.safetensors under {args.runs}")
    atomic_write_json(Path(args.out) / f"{args.task}.json", report)
    print(f"{args.task}: corridor {1e3 * monitor.rule.corridor:.0f} mm")
    for condition, s in report["conditions"].items():
        print(f"  {condition:9s} {s['demonstrations']} demos, {s['mean_length_steps']:.1f} steps, off path max "
              f"{s['off_path_max_mm_mean']:.1f} mm (p90 {s['off_path_max_mm_p90']:.1f}), "
              f"{100 * s['steps_beyond_half_corridor']:.1f} % steps beyond half the corridor, "
              f"|a_xyz| {s['translation_action_norm_mean']:.2f}, |a_rot| {s['rotation_action_norm_mean']:.3f}, "
              f"saturated {100 * s['saturated_steps']:.0f} %")


if __name__ == "__main__":
    main()

"""The paper's three-way comparison in simulation: baseline (C5 + SpaceMouse), hybrid (PAKT stack
+ SpaceMouse) and PAKT (PAKT stack + kinesthetic guidance), with the simulated operators, for
one task and several seeds (or, with ``--aggregate``, whatever runs a ``pakt-train -m`` sweep
produced). Prints the paper's results table in the same shape (initial
demonstration time, final success rate over the evaluation trials, average cycle time of the
successful trials, cumulative interventions) and plots success, cycle time and intervention
rate over training (mean and spread over seeds). Usage::

    pakt-experiment --task peg --seeds 0 1 2 --env-steps 6000 --out results/experiment_peg
"""

from __future__ import annotations

import argparse
import csv
import json
import warnings
from pathlib import Path

import numpy as np

from pakt_env.io import atomic_save_figure, atomic_write_json, atomic_write_text
from pakt_rl.config import CONDITIONS, TrainConfig
from pakt_rl.trainer import Trainer, column, trailing_mean


def run_condition(task: str, condition: str, seed: int, env_steps: int, trials: int, out: Path,
                  overrides: list[str] = ()) -> dict:
    """One run of ``conf/condition/<condition>.yaml`` (state observations) with Hydra
    ``overrides``, resumed if its folder holds a checkpoint."""
    cfg = TrainConfig.compose(task, ["obs=state", f"condition={condition}", f"seed={seed}",
                                     f"max_env_steps={env_steps}", "progress=false", *overrides],
                              out_dir=str(out / f"{condition}_seed{seed}"))
    trainer = Trainer(cfg)
    trainer.run()
    trainer.final_evaluation(trials)
    return load_result(Path(cfg.out_dir))


CURVES = (("success", "training success (with interventions)"),
          ("eval_success_rate", "evaluation success (no interventions)"),
          ("cycle_time_s", "cycle time of training successes [s]"),
          ("intervention_rate", "intervention rate"))


def load_result(run_dir: Path) -> dict:
    """A finished run's figures from the final evaluation in its ``summary.json`` (or the
    ``result.json`` that runs of earlier versions wrote)."""
    if (run_dir / "result.json").exists():
        return json.loads((run_dir / "result.json").read_text())
    if not (run_dir / "summary.json").exists():
        raise FileNotFoundError(f"{run_dir}: no result.json or summary.json (run not finished?)")
    summary = json.loads((run_dir / "summary.json").read_text())
    if "final_eval" not in summary:
        raise FileNotFoundError(f"{run_dir}: summary.json has no final evaluation (run interrupted?)")
    return {**summary, "final_success_rate": summary["final_eval"]["success_rate"],
            "final_cycle_time_s": summary["final_eval"]["cycle_time_s"]}


def _episode_curves(run_dir: Path, grid: np.ndarray, window: int = 10) -> dict:
    """Per-episode curves (trailing mean over ``window`` episodes) and the evaluations, on ``grid``."""
    rows = list(csv.DictReader((run_dir / "progress.csv").open()))
    out = {}
    for key, _ in CURVES:
        picked = [r for r in rows if r[key] != ""]
        steps = np.array([float(r["env_step"]) for r in picked])
        vals = column(picked, key)
        vals = vals if key.startswith("eval") else trailing_mean(vals, window)
        out[key] = np.interp(grid, steps, vals, left=np.nan) if len(steps) else np.full_like(grid, np.nan)
    return out


def plot_curves(out: Path, conditions, seeds, env_steps: int) -> None:
    """Mean and spread over seeds of the per-episode curves; runs without a progress.csv are
    skipped with a note."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    grid = np.linspace(0, env_steps, 100)
    fig, axes = plt.subplots(1, len(CURVES), figsize=(19, 3.8))
    for c in conditions:
        runs = [out / f"{c}_seed{s}" for s in seeds]
        missing = [r.name for r in runs if not (r / "progress.csv").exists()]
        if missing:
            print(f"curves: skipping {', '.join(missing)} (no progress.csv)")
        curves = [_episode_curves(r, grid) for r in runs if (r / "progress.csv").exists()]
        if not curves:
            continue
        for ax, (key, _) in zip(axes, CURVES):
            stack = np.array([cv[key] for cv in curves])
            with np.errstate(invalid="ignore"), warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)  # grid points before the first value
                m, sd = np.nanmean(stack, 0), np.nanstd(stack, 0)
            ax.plot(grid, m, label=f"{c} ({len(curves)} seed{'s' if len(curves) > 1 else ''})")
            ax.fill_between(grid, m - sd, m + sd, alpha=0.2)
    for ax, (_, title) in zip(axes, CURVES):
        ax.set(xlabel="env step", title=title)
        ax.legend(fontsize=8)
    fig.tight_layout()
    atomic_save_figure(fig, out / "curves.png", dpi=100)
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--task", default="peg")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--env-steps", type=int, default=6000)
    parser.add_argument("--trials", type=int, default=100, help="final evaluation trials")
    parser.add_argument("--eval-period", type=int, default=2000)
    parser.add_argument("--conditions", nargs="+", default=list(CONDITIONS), choices=list(CONDITIONS))
    parser.add_argument("--num-demos", type=int, default=20)
    parser.add_argument("--override", nargs="*", default=[], metavar="KEY=VALUE",
                        help="Hydra overrides for every run, e.g. supervisor.max_contact_force=80 agent.lr=1e-4")
    parser.add_argument("--aggregate", action="store_true",
                        help="no training: build the table and curves from finished runs under --out "
                             "(<condition>_seed<seed>/: pakt-experiment runs, or a pakt-train sweep's <task>/ folder)")
    parser.add_argument("--out", default="results/experiment")
    args = parser.parse_args(argv)
    out = Path(args.out)
    if args.aggregate:
        try:
            results = {c: [load_result(out / f"{c}_seed{s}") for s in args.seeds] for c in args.conditions}
        except FileNotFoundError as err:
            raise SystemExit(f"pakt-experiment: error: {err}") from None
    else:
        overrides = [f"eval_period={args.eval_period}", f"num_demos={args.num_demos}", *args.override]
        results = {c: [run_condition(args.task, c, s, args.env_steps, args.trials, out, overrides)
                       for s in args.seeds] for c in args.conditions}

    def mean(c, key):
        vals = [r[key] for r in results[c] if r[key] is not None]
        return float(np.mean(vals)) if vals else None

    table = {c: {"initial_demo_time_s": mean(c, "initial_demo_time_s"),
                 "success_rate": mean(c, "final_success_rate"), "cycle_time_s": mean(c, "final_cycle_time_s"),
                 "cumulative_interventions": mean(c, "cumulative_interventions")}
             for c in args.conditions}
    fmt = lambda v, f: "–" if v is None else f.format(v)  # noqa: E731
    letters = {"baseline": "B", "hybrid": "H", "pakt": "P"}
    head = " / ".join(letters[c] for c in args.conditions)
    md = [f"Task {args.task}, seeds {args.seeds}, {args.env_steps} env steps per run, final evaluation over "
          f"{args.trials} trials (means over seeds).", "",
          f"| Task | Initial demonstration time [s] ({head}) | Success rate ({head}) | "
          f"Average cycle time [s] ({head}) | Cumulative interventions ({head}) |",
          "|---|---|---|---|---|",
          f"| {args.task} | " + " | ".join(" / ".join(fmt(table[c][k], f) for c in args.conditions) for k, f in (
              ("initial_demo_time_s", "{:.1f}"), ("success_rate", "{:.2f}"), ("cycle_time_s", "{:.2f}"),
              ("cumulative_interventions", "{:.0f}"))) + " |"]
    atomic_write_text(out / "results.md", "\n".join(md) + "\n")
    atomic_write_json(out / "results.json", {"table": table, "runs": results, "args": vars(args)})
    print("\n".join(md))

    plot_curves(out, args.conditions, args.seeds, args.env_steps)


if __name__ == "__main__":
    main()

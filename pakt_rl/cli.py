"""Hydra command lines (the only Hydra mains): pakt-record-demos, pakt-train-classifier,
pakt-train, pakt-eval.

Configs live in ``conf/``; the task is selected with ``+task=<name>`` and is required.
"""

from __future__ import annotations

import sys
from importlib import resources
from pathlib import Path

import hydra
import numpy as np
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from pakt_env.config import available
from pakt_env.io import atomic_write_json
from pakt_rl.agent import RLPDConfig
from pakt_rl.data import record_demos, save_demos
from pakt_rl.trainer import TrainConfig, Trainer, evaluate, load_policy

CONF_DIR = str(resources.files("pakt_env.conf"))


def _require_task(cfg: DictConfig, command: str) -> str:
    task = cfg.get("task")
    if task is None:
        sys.exit(f"{command} needs a task: add +task=<name> with one of: {', '.join(available('task'))}")
    return task["name"]


def _run_dir() -> Path:
    return Path(HydraConfig.get().runtime.output_dir)


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="record_demos")
def record_demos_main(cfg: DictConfig) -> None:
    task = _require_task(cfg, "pakt-record-demos")
    demos = record_demos(task, cfg.operator.name, cfg.num_demos, seed=cfg.seed, controller=cfg.controller.name,
                         obs=cfg.obs, image_size=cfg.image_size)
    out = Path(cfg.out) if cfg.out else _run_dir() / "demos.pt"
    save_demos(demos, out)
    times = [e["demo_time_s"] for e in demos["episodes"]]
    print(f"{len(times)} demonstrations of {task} ({cfg.operator.name}, {cfg.controller.name}) in "
          f"{demos['meta']['attempts']} attempts: total demonstration time {sum(times):.1f} s, "
          f"mean {np.mean(times):.2f} s -> {out}")


def train_config(cfg: DictConfig, task: str, out_dir: Path) -> TrainConfig:
    agent = OmegaConf.to_container(cfg.agent, resolve=True)
    agent["hidden"] = tuple(agent["hidden"])
    keys = ("obs", "image_size", "device", "mode", "async_frames_per_batch", "seed", "num_demos", "demos_path", "max_env_steps", "max_gradient_steps", "batch_size",
            "demo_fraction", "buffer_capacity", "training_starts", "updates_per_step", "publish_interval",
            "eval_period", "eval_rollouts", "checkpoint_period", "interventions", "classifier")
    return TrainConfig(task=task, controller=cfg.controller.name, operator=cfg.operator.name,
                       out_dir=str(out_dir), agent=RLPDConfig(**agent), **{k: cfg[k] for k in keys})


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="train")
def train_main(cfg: DictConfig) -> None:
    task = _require_task(cfg, "pakt-train")
    out = _run_dir()
    trainer = Trainer(train_config(cfg, task, out))
    summary = trainer.run(progress=cfg.progress)
    final = evaluate(trainer.eval_policy, trainer.eval_env, cfg.final_eval_trials, seed=999_000)
    summary["final_eval"] = {"trials": cfg.final_eval_trials, **final}
    atomic_write_json(out / "summary.json", summary)
    print(f"{cfg.condition} on {task}: final success {final['success_rate']:.2f}, cycle time "
          f"{final['cycle_time_s']} s, cumulative interventions {summary['cumulative_interventions']}, "
          f"initial demonstration time {summary['initial_demo_time_s']:.1f} s -> {out}")


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="classifier")
def train_classifier_main(cfg: DictConfig) -> None:
    from pakt_rl.classifier import SuccessClassifier, collect_dataset, evaluate_classifier, save_classifier, train_classifier

    task = _require_task(cfg, "pakt-train-classifier")
    out = _run_dir()
    train = collect_dataset(task, cfg.num_positives, cfg.num_negatives, seed=cfg.seed, image_size=cfg.image_size)
    heldout = collect_dataset(task, cfg.heldout_positives, cfg.heldout_negatives, seed=cfg.seed + 1,
                              image_size=cfg.image_size)
    model = SuccessClassifier(cfg.image_size, cfg.encoder_weights, seed=cfg.seed)
    losses = train_classifier(model, train, cfg.iterations, cfg.batch_size, cfg.lr, seed=cfg.seed)
    report = {"task": task, "train": {"n": int(len(train["label"])), "positives": int(train["label"].sum()),
                                      "final_loss": losses[-1]},
              "heldout": evaluate_classifier(model, heldout, cfg.threshold),
              "encoder_weights": cfg.encoder_weights}
    save_classifier(model, out / "classifier.pt", {"task": task, "threshold": cfg.threshold,
                                                   "encoder_weights": cfg.encoder_weights})
    atomic_write_json(out / "classifier_report.json", report)
    h = report["heldout"]
    print(f"{task}: held-out precision {h['precision']:.3f}, recall {h['recall']:.3f} at "
          f"sigmoid > {cfg.threshold} over {h['n']} frames -> {out}")


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="eval")
def eval_main(cfg: DictConfig) -> None:
    from pakt_env.envs import PaktEnv

    task = _require_task(cfg, "pakt-eval")
    policy, run_cfg = load_policy(cfg.checkpoint)
    controller = run_cfg["controller"]
    env = PaktEnv(task, controller=controller, obs_mode=run_cfg["obs"], image_size=run_cfg["image_size"])
    result = evaluate(policy, env, cfg.trials, seed=cfg.seed)
    report = {"task": task, "controller": controller, "checkpoint": str(cfg.checkpoint),
              "trials": cfg.trials, **result, "trained_with": {k: run_cfg[k] for k in ("task", "controller", "operator")}}
    out = Path(cfg.out) if cfg.out else _run_dir() / "eval.json"
    atomic_write_json(out, report)
    if cfg.video:
        _video(policy, task, run_cfg, cfg.seed, out.with_suffix(".mp4"))
    print(f"{task}: success rate {result['success_rate']:.2f} over {cfg.trials} trials, "
          f"average cycle time of successes {result['cycle_time_s']} s -> {out}")


def _video(policy, task: str, run_cfg: dict, seed: int, path: Path) -> None:
    import imageio.v2 as imageio

    from pakt_env.envs import PaktEnv

    frames: list = []
    env = PaktEnv(task, controller=run_cfg["controller"], obs_mode=run_cfg["obs"], image_size=run_cfg["image_size"],
                  render_mode="rgb_array")
    evaluate(policy, env, 1, seed, frames)
    imageio.mimsave(path, frames, fps=10)

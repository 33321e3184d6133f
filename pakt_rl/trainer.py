"""Human-in-the-loop RLPD training in simulation.

Per env step: the acting policy (a copy of the actor, refreshed every ``publish_interval``
steps) proposes an action; the operator session's
:class:`~pakt_env.operators.InterventionMonitor` decides whether the simulated operator takes
over; the transition stores the executed action (the interface's ``intervene_action`` when the
operator acted) and goes to the online buffer, and to the demo buffer too when it was an
intervention. After ``training_starts`` online transitions, every env step makes
``updates_per_step`` RLPD gradient steps. ``mode="sync"`` acts in this process (reproducible
under a seed); ``mode="async"`` acts in its own process (:mod:`pakt_rl.acting`). Evaluation
every ``eval_period`` gradient steps (``eval_rollouts`` deterministic rollouts, no
interventions, ground-truth success). The policy observes the state vector (``obs="state"``)
or the two wrist images and the state (``obs="pixels"``; replay buffers then live on disk as
memmaps under ``<out>/replay``). The training reward is the ground-truth test or, with
``classifier``, the learned classifier on the wrist images. Checkpoints (agent, optimizers,
temperature, both buffers, counters, RNG states) are written atomically and a run resumes
from its last one.
"""

from __future__ import annotations

import copy
import csv
import io
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch

from pakt_env.envs import PaktEnv
from pakt_env.envs.pakt_env import CAMERAS
from pakt_env.io import atomic_save_figure, atomic_write_bytes, atomic_write_json
from pakt_env.operators import InterventionRule
from pakt_env.tasks import get_task
from pakt_rl.agent import RLPDAgent, RLPDConfig
from pakt_rl.buffers import RLPDBuffers
from pakt_rl.data import (ObservationFields, OperatorSession, load_demos, record_demos, save_demos, training_env,
                          transition)
from pakt_rl.policy import Policy

OBS = ("state", "pixels")
MODES = ("sync", "async")

CSV_FIELDS = ("env_step", "gradient_step", "episode", "success", "cycle_time_s", "interventions",
              "cumulative_interventions", "intervention_rate", "eval_success_rate", "eval_cycle_time_s",
              "critic_loss", "actor_loss", "temperature", "wall_s")


@dataclass
class TrainConfig:
    """One training run. ``condition`` fixes controller and operator (baseline: c5 +
    spacemouse, hybrid: pakt + spacemouse, pakt: pakt + kinesthetic)."""

    task: str = "peg"
    controller: str = "pakt"
    operator: str = "kinesthetic"
    obs: str = "state"
    image_size: int = 128  # pixels only
    mode: str = "sync"  # "sync": acting and learning in one process; "async": acting in its own process
    async_frames_per_batch: int = 1  # env steps per message from the acting process
    device: str = "auto"  # "auto": cuda if available, else cpu
    seed: int = 0
    num_demos: int = 20
    demos_path: str | None = None
    max_env_steps: int = 1_000_000
    max_gradient_steps: int = 1_000_000
    batch_size: int = 256
    demo_fraction: float = 0.5
    buffer_capacity: int = 200_000
    training_starts: int = 100
    updates_per_step: int = 1
    publish_interval: int = 50
    eval_period: int = 2000
    eval_rollouts: int = 5
    checkpoint_period: int = 5000
    interventions: bool = True
    classifier: str | None = None  # success-classifier file: reward from the learned classifier
    out_dir: str = "outputs/train"
    agent: RLPDConfig = field(default_factory=RLPDConfig)
    intervention_rule: InterventionRule = field(default_factory=InterventionRule)

    def __post_init__(self):
        if self.obs not in OBS:
            raise ValueError(f"unknown obs {self.obs!r}; valid: {', '.join(OBS)}")
        if self.mode not in MODES:
            raise ValueError(f"unknown mode {self.mode!r}; valid: {', '.join(MODES)}")

    @property
    def pixels(self) -> bool:
        return self.obs == "pixels"

    @property
    def torch_device(self) -> torch.device:
        if self.device == "auto":
            return torch.device("cuda" if torch.cuda.is_available() else "cpu")
        return torch.device(self.device)


def make_agent(cfg: TrainConfig, generator: torch.Generator | None = None) -> RLPDAgent:
    agent = RLPDAgent(12, 6, cfg.agent, cameras=len(CAMERAS) if cfg.pixels else 0, image_size=cfg.image_size,
                      generator=generator)
    return agent.to(cfg.torch_device)


def evaluate(policy: Policy, env: PaktEnv, rollouts: int, seed: int, frames: list | None = None) -> dict:
    """Deterministic rollouts without interventions: success rate and mean cycle time [s] of
    the successful ones (failures and timeouts excluded, as the paper defines it). With
    ``frames`` (and ``render_mode="rgb_array"``) the first rollout's frames are appended."""
    successes, cycle_times = 0, []
    for i in range(rollouts):
        obs, _ = env.reset(seed=seed + i)
        record = frames is not None and i == 0
        if record:
            frames.append(env.render())
        for step in range(env.task.episode_length):
            obs, _, terminated, truncated, info = env.step(policy(obs, deterministic=True))
            if record:
                frames.append(env.render())
            if terminated or truncated:
                break
        if info["success"]:
            successes += 1
            cycle_times.append((step + 1) * env.robot.policy_dt)
    return {"success_rate": successes / rollouts,
            "cycle_time_s": float(np.mean(cycle_times)) if cycle_times else None}


class Trainer:
    def __init__(self, cfg: TrainConfig):
        self.cfg = cfg
        self.out = Path(cfg.out_dir)
        self.out.mkdir(parents=True, exist_ok=True)
        torch.manual_seed(cfg.seed)
        self.generator = torch.Generator().manual_seed(cfg.seed)
        self.rng = np.random.default_rng(cfg.seed)
        self.env = training_env(cfg.task, cfg.controller, cfg.obs, cfg.image_size, cfg.classifier)
        self.eval_env = PaktEnv(cfg.task, controller=cfg.controller, obs_mode=cfg.obs, image_size=cfg.image_size)
        self.session = OperatorSession(self.env, cfg.operator, seed=cfg.seed,
                                       rule=cfg.intervention_rule if cfg.interventions else None)
        self.agent = make_agent(cfg, self.generator)
        self.acting_actor = copy.deepcopy(self.agent.actor).requires_grad_(False)
        fields = ObservationFields(self.env.task, pixels=cfg.pixels)
        self.policy = Policy(self.agent, fields, actor=self.acting_actor)
        self.eval_policy = Policy(self.agent, fields)
        self.buffers = RLPDBuffers(cfg.buffer_capacity, cfg.batch_size, self.generator, cfg.demo_fraction,
                                   scratch_dir=str(self.out / "replay") if cfg.pixels else None)
        self.counters = {"env_step": 0, "episode": 0, "cumulative_interventions": 0}
        self.last = {}
        self.demo_time_s = None

    # -- persistence ----------------------------------------------------------------------
    @property
    def checkpoint_dir(self) -> Path:
        return self.out / "checkpoint"

    def save_checkpoint(self) -> None:
        self.buffers.save(self.checkpoint_dir / "buffers")
        state = {"agent": self.agent.state_dict_full(), "counters": self.counters,
                 "demo_time_s": self.demo_time_s, "torch_rng": torch.get_rng_state(),
                 "generator": self.generator.get_state(), "numpy_rng": self.rng.bit_generator.state,
                 "config": asdict(self.cfg)}
        buf = io.BytesIO()
        torch.save(state, buf)
        atomic_write_bytes(self.checkpoint_dir / "state.pt", buf.getvalue())

    def try_resume(self) -> bool:
        path = self.checkpoint_dir / "state.pt"
        if not path.exists():
            return False
        state = torch.load(path, map_location="cpu", weights_only=False)
        self.agent.load_state_dict_full(state["agent"])
        self.acting_actor.load_state_dict(self.agent.actor.state_dict())
        self.counters = state["counters"]
        self.demo_time_s = state["demo_time_s"]
        torch.set_rng_state(state["torch_rng"])
        self.generator.set_state(state["generator"])
        self.rng.bit_generator.state = state["numpy_rng"]
        self.buffers.load(self.checkpoint_dir / "buffers")
        return True

    # -- data -----------------------------------------------------------------------------
    def load_demonstrations(self) -> None:
        cfg = self.cfg
        path = Path(cfg.demos_path) if cfg.demos_path else self.out / "demos.pt"
        if path.exists():
            demos = load_demos(path)
            meta = demos["meta"]
            if meta["obs"] != cfg.obs or (cfg.pixels and meta["image_size"] != cfg.image_size):
                raise ValueError(f"{path} holds obs={meta['obs']} demonstrations (image size {meta.get('image_size')}); "
                                 f"this run needs obs={cfg.obs}" + (f" at {cfg.image_size} px" if cfg.pixels else ""))
        else:
            demos = record_demos(cfg.task, cfg.operator, cfg.num_demos, seed=cfg.seed, controller=cfg.controller,
                                 obs=cfg.obs, image_size=cfg.image_size)
            save_demos(demos, path)
        self.buffers.add_demo(self.agent.storable(demos["transitions"]))
        self.demo_time_s = float(sum(e["demo_time_s"] for e in demos["episodes"]))

    # -- acting ---------------------------------------------------------------------------
    def _episode_seed(self) -> int:
        return self.cfg.seed * 1_000_003 + self.counters["episode"]

    def _sync_steps(self):
        """Acting in this process: yields (transition [1], success, done) per env step; the
        acting actor is refreshed by :meth:`publish`."""
        self.publish = lambda: self.acting_actor.load_state_dict(self.agent.actor.state_dict())
        obs, _ = self.session.reset(seed=self._episode_seed())
        observed = self.policy.observe(obs)
        while True:
            next_obs, reward, terminated, truncated, info = self.session.step(self.policy.act(observed))
            next_observed = self.policy.observe(next_obs)
            yield (torch.stack([transition(observed, info["executed_action"], reward, terminated, truncated,
                                           info["intervention"], next_observed)]), info["success"], terminated or truncated)
            observed = next_observed
            if terminated or truncated:
                obs, _ = self.session.reset(seed=self._episode_seed())
                observed = self.policy.observe(obs)

    def _async_steps(self):
        """Acting in its own process (TorchRL AsyncCollector); :meth:`publish` pushes the
        actor's weights with the multiprocess weight-sync scheme."""
        from functools import partial

        from torchrl.collectors import AsyncCollector
        from torchrl.weight_update import MultiProcessWeightSyncScheme

        from pakt_rl.acting import acting_policy, collected_transitions, episode_flags, make_acting_env

        cfg = self.cfg
        make_env = partial(make_acting_env, cfg.task, cfg.controller, cfg.operator, cfg.obs, cfg.image_size,
                           self._episode_seed(), asdict(cfg.intervention_rule) if cfg.interventions else None,
                           cfg.classifier)
        collector = AsyncCollector(make_env, acting_policy(self.agent.actor, self.agent.encoder),
                                   frames_per_batch=cfg.async_frames_per_batch, total_frames=-1,
                                   weight_sync_schemes={"policy": MultiProcessWeightSyncScheme()})
        self.publish = collector.update_policy_weights_
        try:
            for data in collector:
                done, success = episode_flags(data)
                steps = collected_transitions(data)
                for i in range(len(steps)):
                    yield steps[i:i + 1], bool(success[i]), bool(done[i])
        finally:
            collector.shutdown()

    # -- loop -----------------------------------------------------------------------------
    def run(self, progress: bool = True) -> dict:
        from torch.utils.tensorboard import SummaryWriter
        from tqdm import tqdm

        cfg = self.cfg
        resumed = self.try_resume()
        if not resumed:
            self.load_demonstrations()
        writer = SummaryWriter(str(self.out / "tensorboard"))
        csv_path = self.out / "progress.csv"
        new_csv = not csv_path.exists() or not resumed
        csv_file = csv_path.open("w" if new_csv else "a", newline="")
        log = csv.DictWriter(csv_file, CSV_FIELDS)
        if new_csv:
            log.writeheader()
        bar = tqdm(total=cfg.max_env_steps, initial=self.counters["env_step"], disable=not progress,
                   desc=f"{cfg.task}/{cfg.controller}/{cfg.operator}")
        t0 = time.perf_counter()
        steps = self._async_steps() if cfg.mode == "async" else self._sync_steps()
        ep_steps = ep_interventions = 0
        last_eval_step = self.agent.gradient_steps
        while self.counters["env_step"] < cfg.max_env_steps and self.agent.gradient_steps < cfg.max_gradient_steps:
            step, success, done = next(steps)
            intervened = bool(step["intervention"][0])
            self.buffers.add(self.agent.storable(step))
            self.counters["env_step"] += 1
            ep_steps += 1
            ep_interventions += int(intervened)
            self.counters["cumulative_interventions"] += int(intervened)
            bar.update(1)
            if len(self.buffers.online) >= cfg.training_starts:
                for _ in range(cfg.updates_per_step):
                    self.last = self.agent.update(self.buffers.sample)
            if self.counters["env_step"] % cfg.publish_interval == 0:
                self.publish()
            row = None
            if done:
                self.counters["episode"] += 1
                row = {"episode": self.counters["episode"], "success": int(success),
                       "cycle_time_s": ep_steps * self.env.robot.policy_dt if success else "",
                       "interventions": ep_interventions, "intervention_rate": ep_interventions / ep_steps}
                ep_steps = ep_interventions = 0
            if self.agent.gradient_steps - last_eval_step >= cfg.eval_period:
                last_eval_step = self.agent.gradient_steps
                ev = evaluate(self.eval_policy, self.eval_env, cfg.eval_rollouts, seed=10_000 + self.agent.gradient_steps)
                row = row or {}
                row.update(eval_success_rate=ev["success_rate"], eval_cycle_time_s=ev["cycle_time_s"] or "")
                writer.add_scalar("eval/success_rate", ev["success_rate"], self.agent.gradient_steps)
            if row is not None:
                row.update(env_step=self.counters["env_step"], gradient_step=self.agent.gradient_steps,
                           cumulative_interventions=self.counters["cumulative_interventions"],
                           wall_s=round(time.perf_counter() - t0, 1),
                           **{k: self.last.get(k, "") for k in ("critic_loss", "actor_loss", "temperature")})
                log.writerow(row)
                csv_file.flush()
                for key in ("success", "intervention_rate", "cumulative_interventions", "critic_loss", "temperature"):
                    if row.get(key, "") != "":
                        writer.add_scalar(f"train/{key}", row[key], self.counters["env_step"])
            if self.counters["env_step"] % cfg.checkpoint_period == 0:
                self.save_checkpoint()
        steps.close()
        bar.close()
        csv_file.close()
        writer.close()
        self.save_checkpoint()
        summary = {"env_steps": self.counters["env_step"], "gradient_steps": self.agent.gradient_steps,
                   "episodes": self.counters["episode"], "initial_demo_time_s": self.demo_time_s,
                   "cumulative_interventions": self.counters["cumulative_interventions"],
                   "wall_s": time.perf_counter() - t0}
        atomic_write_json(self.out / "summary.json", summary)
        plot_curves(csv_path, self.out / "training_curves.png")
        return summary


def column(rows: list[dict], key: str) -> np.ndarray:
    """A progress.csv column as floats, empty cells as NaN."""
    return np.array([float(r[key]) if r[key] != "" else np.nan for r in rows])


def trailing_mean(vals: np.ndarray, window: int) -> np.ndarray:
    """Mean of the last ``window`` non-NaN values at each index (NaN where there is none)."""
    out = np.full(len(vals), np.nan)
    for i in range(len(vals)):
        recent = vals[max(0, i - window + 1): i + 1]
        if np.any(~np.isnan(recent)):
            out[i] = np.nanmean(recent)
    return out


def plot_curves(csv_path: Path, png_path: Path, window: int = 10) -> None:
    """Success, cycle time and intervention rate over env steps (moving average over episodes)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in csv.DictReader(csv_path.open()) if r["episode"]]
    steps = np.array([float(r["env_step"]) for r in rows])
    fig, axes = plt.subplots(1, 3, figsize=(14, 3.5))
    if not rows:
        fig.suptitle("no finished episode yet")
    for ax, key, label in zip(axes, ("success", "cycle_time_s", "intervention_rate"),
                              ("success (train episodes)", "cycle time of successes [s]", "intervention rate")):
        vals = column(rows, key)
        smooth = trailing_mean(vals, window)
        ax.plot(steps, vals, ".", alpha=0.3)
        ax.plot(steps, smooth)
        ax.set(xlabel="env step", title=label)
    fig.tight_layout()
    atomic_save_figure(fig, png_path, dpi=100)
    plt.close(fig)


def load_policy(checkpoint: str | Path) -> tuple[Policy, dict]:
    """The trained policy and the run's config (a dict) from a checkpoint folder or its
    ``state.pt``."""
    path = Path(checkpoint)
    if path.is_dir():
        path = path / "state.pt"
    if not path.exists():
        raise FileNotFoundError(f"no checkpoint at {path}")
    state = torch.load(path, map_location="cpu", weights_only=False)
    run = state["config"]
    cfg = TrainConfig(**{**run, "agent": RLPDConfig(**{**run["agent"], "hidden": tuple(run["agent"]["hidden"])}),
                         "intervention_rule": InterventionRule(**run["intervention_rule"])})
    agent = make_agent(cfg)
    agent.load_state_dict_full(state["agent"])
    return Policy(agent, ObservationFields(get_task(cfg.task), pixels=cfg.pixels)), run


"""Human-in-the-loop RLPD training in simulation.

Per env step: the acting policy (a copy of the actor, refreshed every ``publish_interval``
steps) proposes an action; the operator session's
:class:`~pakt_env.operators.InterventionMonitor` decides whether the simulated operator takes
over; the transition stores the executed action (the interface's ``intervene_action`` when the
operator acted) and goes to the online buffer, and to the demo buffer too when it was an
intervention. After ``training_starts`` online transitions, every env step makes
``updates_per_step`` RLPD gradient steps. ``mode="sync"`` acts in this process (reproducible
under a seed); ``mode="async"`` acts in its own process (:mod:`pakt_rl.training.acting`). Evaluation
every ``eval_period`` env steps (``eval_rollouts`` deterministic rollouts, no
interventions, ground-truth success). The policy observes the state vector (``obs="state"``)
or the two wrist images and the state (``obs="pixels"``; replay buffers then live on disk as
memmaps under ``<out>/replay``). The training reward is the ground-truth test or, with
``classifier``, the learned classifier on the wrist images. Checkpoints (agent, optimizers,
temperature, both buffers, counters, RNG states including the simulated operator's, wall time)
are written atomically at the first episode end from every ``checkpoint_period`` env steps on
and on SIGINT / SIGTERM; a rerun into the same folder resumes from the last one and cuts
``progress.csv`` and TensorBoard back to its step, so the logs hold one history. Resumed from a
periodic checkpoint, a ``mode=sync`` run continues exactly as the uninterrupted run; after a
signal the interrupted episode starts again from its reset.
"""

from __future__ import annotations

import ast
import copy
import csv
import io
import json
import logging
import multiprocessing
import os
import shutil
import signal
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import NamedTuple

import numpy as np
import torch
from tensordict import TensorDict

from pakt_env.envs import PaktEnv
from pakt_env.envs.pakt_env import ACTION_DIM
from pakt_env.io import atomic_write_bytes, atomic_write_json, existing_dir, replace_dir
from pakt_env.operators.intervention import TAKEOVER_REASONS
from pakt_env.remote.client import ServerUnavailable
from pakt_env.tasks import NEAR_MISS_LABELS
from pakt_rl.agent.buffers import RLPDBuffers
from pakt_rl.agent.classifier import RewardConfusion
from pakt_rl.agent.policy import Policy
from pakt_rl.agent.transitions import ObservationFields, transition
from pakt_rl.config import TrainConfig
from pakt_rl.data.demos import load_demos, record_demos, save_demos
from pakt_rl.training.acting import acting_policy, collected_transitions, episode_flags, make_acting_env
from pakt_rl.training.curves import plot_curves
from pakt_rl.training.evaluation import evaluate
from pakt_rl.training.runtime import keep_freed_memory
from pakt_rl.training.setup import make_agent, make_session, make_training_env

log = logging.getLogger(__name__)


class LinkLost(ConnectionError):
    """The robot's control server stopped answering; the run's checkpoint holds every
    transition up to the last completed step."""


def fresh_counters() -> dict:
    """A run's counters before its first step (checkpointed, summed over resumes)."""
    return {"env_step": 0, "episode": 0, "cumulative_interventions": 0, "cumulative_takeovers": 0,
            "takeovers_by_reason": dict.fromkeys(TAKEOVER_REASONS, 0), "wall_s": 0.0,
            "reward_confusion": RewardConfusion().counts, "guided_steps_clipped": 0}


class ActedStep(NamedTuple):
    """One env step as the learner receives it: the transition [1], the ground-truth success
    test and the state's label (``status``, one of :data:`~pakt_env.tasks.base.NEAR_MISS_LABELS`)
    after the step, the episode's end, whether an intervention event (``takeover``) began and by
    which supervisor rule (``reason``, ``""`` for none or a person), the acting process
    (``actor``) that made it, and whether a guided step was larger than one action, so that its
    stored action (clipped) does not reproduce it in full (``guide_clipped``, the env's
    ``info["guide_clipped"] > 0``). The transition's reward is the reward source's verdict (the
    learned classifier's with ``classifier``), never replaced by the ground truth."""

    transition: TensorDict
    success: bool
    done: bool
    takeover: bool
    actor: int
    reason: str
    status: str
    guide_clipped: bool

CSV_FIELDS = ("env_step", "gradient_step", "episode", "success", "reward_success", "cycle_time_s", "interventions",
              "cumulative_interventions", "intervention_rate", "takeovers", "takeover_reasons", "cumulative_takeovers",
              "eval_success_rate", "eval_cycle_time_s", "critic_loss", "actor_loss", "temperature", "wall_s")
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
FINAL_EVAL_SEED = 999_000  # the same evaluation reset states for every run and condition


def _unguarded_main_call() -> str | None:
    """``file:line`` of the main script's module-level statement that is running this code,
    when that statement is not inside ``if __name__ == "__main__":`` (a spawned acting process
    would re-run it); None otherwise (a guarded script, a console entry point, ``-m``, tests)."""
    main = sys.modules.get("__main__")
    path = getattr(main, "__file__", None)
    frame = sys._getframe(1)
    while frame is not None and not (frame.f_globals is getattr(main, "__dict__", None)
                                     and frame.f_code.co_name == "<module>"):
        frame = frame.f_back
    if path is None or frame is None or not Path(path).is_file():
        return None
    line = frame.f_lineno

    def is_main_guard(test) -> bool:
        return (isinstance(test, ast.Compare) and isinstance(test.left, ast.Name) and test.left.id == "__name__"
                and any(isinstance(c, ast.Constant) and c.value == "__main__" for c in test.comparators))

    for node in ast.walk(ast.parse(Path(path).read_text())):
        if isinstance(node, ast.If) and is_main_guard(node.test) and node.lineno <= line <= node.end_lineno:
            return None
    return f"{path}:{line}"


def _exit_if_reimported_by_a_spawned_process() -> None:
    """A process spawned for acting (``mode=async``/``distributed``) first re-runs the main
    script; a script that builds a Trainer outside ``if __name__ == "__main__":`` would then
    train again inside it. End that process with the reason (multiprocessing marks the phase
    with ``_inheriting``, as its own check does)."""
    if getattr(multiprocessing.current_process(), "_inheriting", False):
        main = getattr(sys.modules.get("__main__"), "__file__", "the main script")
        print(f"pakt: a Trainer was built while an acting process re-ran {main} (mode=async or distributed "
              "spawns one); put the script's training code under `if __name__ == \"__main__\":`.",
              file=sys.stderr, flush=True)
        os._exit(1)


class Trainer:
    def __init__(self, cfg: TrainConfig):
        _exit_if_reimported_by_a_spawned_process()
        if cfg.mode != "sync" and (where := _unguarded_main_call()) is not None:
            raise RuntimeError(f"mode={cfg.mode} spawns acting processes, which re-run the main script; {where} "
                               'would start training again in each. Put it under `if __name__ == "__main__":`.')
        if cfg.out_dir is None:
            raise ValueError("TrainConfig.out_dir must be set (the CLI sets it to Hydra's run directory)")
        self.cfg = cfg
        self.out = Path(cfg.out_dir)
        self.out.mkdir(parents=True, exist_ok=True)
        torch.set_num_threads(cfg.threads)  # chosen, not inherited (see conf/train.yaml)
        keep_freed_memory()  # pixel batches reuse freed memory instead of faulting in fresh pages
        torch.manual_seed(cfg.seed)
        self.generator = torch.Generator().manual_seed(cfg.seed)
        self.rng = np.random.default_rng(cfg.seed)
        self.env = make_training_env(cfg)
        # One robot cell (a control server, the cell's cameras): the run evaluates on its training env;
        # in simulation on one of its own, with the same reward (a learned one ends episodes there too).
        self.eval_env = self.env if cfg.one_cell else make_training_env(cfg)
        self.session = make_session(cfg, self.env, cfg.seed)
        self.agent = make_agent(cfg, self.generator)
        self.acting_actor = copy.deepcopy(self.agent.actor).requires_grad_(False)
        fields = ObservationFields(self.env.task, pixels=cfg.pixels)
        self.policy = Policy(self.agent, fields, actor=self.acting_actor)
        self.eval_policy = Policy(self.agent, fields, stores=False)
        self.buffers = RLPDBuffers(cfg.buffer_capacity, cfg.batch_size, self.generator, cfg.demo_fraction,
                                   scratch_dir=str(self.out / "replay") if cfg.pixels else None,
                                   frame_once=cfg.pixels)
        self.counters = fresh_counters()
        self.last = {}
        self.demo_time_s = None
        self.demo_mean_steps: float | None = None  # the operator's mean demonstration length: supervisor budget
        self._stop_signal: int | None = None
        self._interrupted = False  # set when an evaluation on the training env cut its episode short

    # -- persistence ----------------------------------------------------------------------
    @property
    def checkpoint_dir(self) -> Path:
        return self.out / "checkpoint"

    def save_checkpoint(self) -> None:
        """Agent, optimizers, temperature, both buffers, counters and RNG states, written into a
        temporary folder that then replaces ``checkpoint/`` (a crash leaves a complete one)."""
        tmp = Path(tempfile.mkdtemp(dir=self.out, prefix=".checkpoint."))
        try:
            self.buffers.save(tmp / "buffers")
            state = {"agent": self.agent.state_dict_full(), "acting_actor": self.acting_actor.state_dict(),
                     "counters": self.counters,
                     "demo_time_s": self.demo_time_s, "demo_mean_steps": self.demo_mean_steps,
                     "torch_rng": torch.get_rng_state(),
                     "generator": self.generator.get_state(), "numpy_rng": self.rng.bit_generator.state,
                     "operator_rng": self.session.random_state(),
                     "config": self.cfg.as_dict()}
            buf = io.BytesIO()
            torch.save(state, buf)
            atomic_write_bytes(tmp / "state.pt", buf.getvalue())
            replace_dir(tmp, self.checkpoint_dir)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise

    def try_resume(self) -> bool:
        folder = existing_dir(self.checkpoint_dir)
        if folder is None:
            return False
        state = torch.load(folder / "state.pt", map_location="cpu", weights_only=True)
        stored = TrainConfig.from_mapping(state["config"], "checkpoint config")
        if (stored.task_name, stored.obs, stored.controller["name"]) != (self.cfg.task_name, self.cfg.obs,
                                                                         self.cfg.controller["name"]):
            raise ValueError(f"{folder} holds a {stored.task_name}/{stored.controller['name']}/obs={stored.obs} run; "
                             f"this run is {self.cfg.task_name}/{self.cfg.controller['name']}/obs={self.cfg.obs}: "
                             "use another run folder")
        self.agent.load_state_dict_full(state["agent"])
        # The weights last published to the acting side (a checkpoint before it was kept: the actor's).
        self.acting_actor.load_state_dict(state.get("acting_actor", self.agent.actor.state_dict()))
        self.counters = {**fresh_counters(), **state["counters"]}  # a counter added since: from zero
        self.demo_time_s = state["demo_time_s"]
        self._set_demo_time(state.get("demo_mean_steps"))
        torch.set_rng_state(state["torch_rng"])
        self.generator.set_state(state["generator"])
        self.rng.bit_generator.state = state["numpy_rng"]
        self.session.set_random_state(state.get("operator_rng"))  # absent in checkpoints before it was kept
        self.buffers.load(folder / "buffers")
        return True

    # -- data -----------------------------------------------------------------------------
    def load_demonstrations(self) -> None:
        cfg = self.cfg
        path = Path(cfg.demos_path) if cfg.demos_path else self.out / "demos.safetensors"
        if path.exists():
            demos = load_demos(path)
            meta = demos["meta"]
            if meta["task"] != cfg.task_name:
                raise ValueError(f"{path} holds {meta['task']} demonstrations; this run trains {cfg.task_name}")
            if meta["obs"] != cfg.obs or (cfg.pixels and meta["image_size"] != cfg.image_size):
                need = f"obs={cfg.obs}" + (f" at {cfg.image_size} px" if cfg.pixels else "")
                raise ValueError(f"{path} holds obs={meta['obs']} demonstrations "
                                 f"(image size {meta.get('image_size')}); this run needs {need}")
            log.info("loaded %d demonstrations from %s", len(demos["episodes"]), path)
        else:
            log.info("recording %d %s demonstrations (%s, %s) -> %s", cfg.num_demos, cfg.operator_name,
                     cfg.task_name, cfg.controller["name"], path)
            # On one robot cell the demonstrations are recorded on the run's own env; in simulation
            # on a fresh one (with the ground-truth success, whatever the run's reward).
            env = self.env if cfg.one_cell else PaktEnv(**cfg.env_kwargs())
            try:
                demos = record_demos(env, cfg.operator_name, cfg.num_demos, seed=cfg.seed,
                                     operator_model=cfg.operator_model)
            finally:
                if env is not self.env:
                    env.close()
            save_demos(demos, path)
        self.buffers.add_demo(self.agent.storable(demos["transitions"]))
        self.demo_time_s = float(sum(e["demo_time_s"] for e in demos["episodes"]))
        self._set_demo_time(float(np.mean([e["length"] for e in demos["episodes"]])))

    def _set_demo_time(self, mean_steps: float | None) -> None:
        """The supervisor's time budget is a multiple of the operator's own mean demonstration."""
        self.demo_mean_steps = mean_steps
        self.session.set_demo_time(mean_steps)

    def _check_disk(self) -> None:
        """Pixel runs keep both buffers on disk: refuse to start (before recording anything)
        when the free space under the run folder cannot hold them at ``buffer_capacity``."""
        if not self.cfg.pixels:
            return
        space = self.policy.fields.space(self.cfg.image_size)
        fields = TensorDict({k: torch.zeros(v.shape, dtype=getattr(torch, v.dtype.name)) for k, v in space.items()})
        example = self.agent.storable(torch.stack([transition(fields, np.zeros(ACTION_DIM), 0.0, False, False, False,
                                                              fields.clone())]))[0]
        needed = self.buffers.bytes_needed(example)
        free = shutil.disk_usage(self.out).free
        log.info("pixel replay buffers: %.1f GB on disk at buffer_capacity=%d (%.1f GB free under %s)",
                 needed / 1e9, self.cfg.buffer_capacity, free / 1e9, self.out)
        if needed > free:
            fits = int(self.cfg.buffer_capacity * free / needed)
            raise ValueError(f"pixel replay buffers need {needed / 1e9:.1f} GB at buffer_capacity="
                             f"{self.cfg.buffer_capacity}, {free / 1e9:.1f} GB are free under {self.out}: "
                             f"set buffer_capacity<={fits} or free disk space")

    # -- acting ---------------------------------------------------------------------------
    def _episode_seed(self) -> int:
        return self.cfg.seed * 1_000_003 + self.counters["episode"]

    def _sync_steps(self):
        """Acting in this process: yields an :class:`ActedStep` per env step (actor 0: the only
        one); the acting actor is refreshed by :meth:`publish`."""
        self.publish = lambda: self.acting_actor.load_state_dict(self.agent.actor.state_dict())
        obs, _ = self.session.reset(seed=self._episode_seed())
        observed = self.policy.observe(obs)
        while True:
            if self._interrupted:  # an evaluation used this env: the next episode starts afresh
                self._interrupted = False
                obs, _ = self.session.reset(seed=self._episode_seed())
                observed = self.policy.observe(obs)
            next_obs, reward, terminated, truncated, info = self.session.step(self.policy.act(observed))
            next_observed = self.policy.observe(next_obs)
            step = transition(observed, info["executed_action"], reward, terminated, truncated,
                              info["intervention"], next_observed)
            yield ActedStep(torch.stack([step]), info["success"], terminated or truncated, info["takeover"], 0,
                            info["takeover_reason"], info["status"] or "", info.get("guide_clipped", 0) > 0)
            observed = next_observed
            if terminated or truncated:
                obs, _ = self.session.reset(seed=self._episode_seed())
                observed = self.policy.observe(obs)

    def _acting_encoder_state(self) -> dict | None:
        """The frozen encoder's weights (on the CPU) for acting processes that emit stored maps:
        with cached image features they encode each frame once, beside the learner; None
        otherwise (state, or raw frames augmented per batch)."""
        if not self.cfg.pixels or self.cfg.agent.image_features != "cached":
            return None
        return {k: v.cpu() for k, v in self.agent.encoder.state_dict().items()}

    def _async_steps(self):
        """Acting in its own process (TorchRL AsyncCollector); :meth:`publish` pushes the
        actor's weights with the multiprocess weight-sync scheme."""
        from functools import partial

        from torchrl.collectors import AsyncCollector
        from torchrl.weight_update import MultiProcessWeightSyncScheme


        cfg = self.cfg
        state = self._acting_encoder_state()
        make_env = partial(make_acting_env, cfg.as_dict(), self._episode_seed(), self.demo_mean_steps,
                           encoder_state=state)
        collector = AsyncCollector(make_env, acting_policy(self.agent.actor, self.agent.encoder, state is not None),
                                   frames_per_batch=cfg.async_frames_per_batch, total_frames=-1,
                                   weight_sync_schemes={"policy": MultiProcessWeightSyncScheme()})
        self.publish = collector.update_policy_weights_
        try:
            yield from self._collected(collector)
        finally:
            collector.shutdown()

    def _distributed_steps(self):
        """``actors`` acting processes on Ray (TorchRL RayCollector), each with its own env,
        operator and seed; :meth:`publish` pushes the actor's weights to all of them."""
        from functools import partial

        from torchrl.collectors.distributed import RayCollector


        cfg = self.cfg
        state = self._acting_encoder_state()
        makers = [partial(make_acting_env, cfg.as_dict(), self._episode_seed() + 100_003 * actor, self.demo_mean_steps,
                          actor, state) for actor in range(cfg.actors)]
        ray_init = ({"address": None, "num_cpus": cfg.actors, "_node_ip_address": "127.0.0.1"}
                    if cfg.ray_address is None else {"address": cfg.ray_address})
        policy = acting_policy(self.agent.actor, self.agent.encoder, state is not None)
        collector = RayCollector(makers, policy, frames_per_batch=cfg.async_frames_per_batch,
                                 total_frames=2 * cfg.max_env_steps * cfg.actors, sync=False,
                                 ray_init_config={**ray_init, "include_dashboard": False, "log_to_driver": False},
                                 remote_configs={"num_cpus": 1, "num_gpus": 0, "memory": None})
        self.publish = lambda: collector.update_policy_weights_(policy)
        self.publish()
        try:
            yield from self._collected(collector)
        finally:
            collector.shutdown(shutdown_ray=cfg.ray_address is None)  # a local instance is this run's

    @staticmethod
    def _collected(collector):
        """A collector's batches as single :class:`ActedStep` s."""

        for data in collector:
            done, success, takeover, actor, reason, status, guide_clipped = episode_flags(data)
            steps = collected_transitions(data)
            for i in range(len(steps)):
                yield ActedStep(steps[i:i + 1], bool(success[i]), bool(done[i]), bool(takeover[i]), int(actor[i]),
                                TAKEOVER_REASONS[reason[i]] if reason[i] >= 0 else "",
                                NEAR_MISS_LABELS[status[i]] if status[i] >= 0 else "", bool(guide_clipped[i] > 0))

    # -- loop -----------------------------------------------------------------------------
    def _open_log(self, resumed: bool):
        """``progress.csv`` as a writer. On resume the rows written after the checkpoint (by the
        run that was killed) are dropped, so the file holds one history."""
        path = self.out / "progress.csv"
        rows = []
        if resumed and path.exists():
            rows = [r for r in csv.DictReader(path.open()) if int(r["env_step"]) <= self.counters["env_step"]]
        tmp = path.with_name(f".{path.name}.tmp")
        with tmp.open("w", newline="") as f:
            writer = csv.DictWriter(f, CSV_FIELDS)
            writer.writeheader()
            writer.writerows(rows)
        tmp.replace(path)
        csv_file = path.open("a", newline="")
        return csv_file, csv.DictWriter(csv_file, CSV_FIELDS)

    def _on_signal(self, signum, frame) -> None:
        self._stop_signal = signum

    def run(self) -> dict:
        """Train until ``max_env_steps`` / ``max_gradient_steps`` (resuming from the run
        folder's checkpoint if there is one). SIGINT / SIGTERM stop at the next env step with a
        checkpoint; the summary then has ``interrupted`` set to the signal's name."""
        from torch.utils.tensorboard import SummaryWriter
        from tqdm import tqdm

        cfg = self.cfg
        resumed = self.try_resume()
        if resumed:
            log.info("resuming from step %d (checkpoint in %s)", self.counters["env_step"], self.checkpoint_dir)
        else:
            self._check_disk()
            self.load_demonstrations()
        atomic_write_json(self.out / "config.json", cfg.as_dict())  # the composed configuration of this run
        log.info("training %s/%s/%s, obs=%s, %d env steps (the first steps compile the controller kernels "
                 "unless cached)", cfg.task_name, cfg.controller["name"], cfg.operator_name, cfg.obs, cfg.max_env_steps)
        # purge_step drops TensorBoard events a killed run wrote after its checkpoint.
        writer = SummaryWriter(str(self.out / "tensorboard"), purge_step=self.counters["env_step"] if resumed else None)
        csv_file, progress_log = self._open_log(resumed)
        # Signals reach only the main thread; a run started from another thread is stopped by its caller.
        in_main = threading.current_thread() is threading.main_thread()
        previous = {s: signal.signal(s, self._on_signal) for s in STOP_SIGNALS} if in_main else {}
        bar = tqdm(total=cfg.max_env_steps, initial=self.counters["env_step"], disable=not cfg.progress,
                   desc=f"{cfg.task_name}/{cfg.controller['name']}/{cfg.operator_name}")
        t0, wall0 = time.perf_counter(), self.counters["wall_s"]
        acting = {"sync": self._sync_steps, "async": self._async_steps, "distributed": self._distributed_steps}
        steps = acting[cfg.mode]()
        episodes: dict[int, dict[str, int]] = {}  # per acting process: the running episode's counts
        reached = None  # env step of the evaluation that met stop_at_eval_success
        confusion = RewardConfusion(self.counters["reward_confusion"])  # the run's so far (a resumed one's too)
        self.counters["reward_confusion"] = confusion.counts  # counted into the checkpointed counters
        lost: ServerUnavailable | None = None  # the control server stopped answering
        checkpoint_due = False
        try:
            while (self.counters["env_step"] < cfg.max_env_steps and self.agent.gradient_steps < cfg.max_gradient_steps
                   and self._stop_signal is None and reached is None):
                step, success, done, takeover, actor, reason, status, guide_clipped = next(steps)
                intervened = bool(step["intervention"][0])
                rewarded = bool(step["reward"][0] > 0)
                confusion.add(rewarded, success, status)
                self.buffers.add(self.agent.storable(step))
                self.counters["env_step"] += 1
                episode = episodes.setdefault(actor, {"steps": 0, "interventions": 0, "takeovers": 0, "reasons": []})
                episode["steps"] += 1
                episode["interventions"] += int(intervened)
                self.counters["cumulative_interventions"] += int(intervened)
                self.counters["guided_steps_clipped"] += int(guide_clipped)
                episode["takeovers"] += int(takeover)
                self.counters["cumulative_takeovers"] += int(takeover)
                if reason:
                    episode["reasons"].append(reason)
                    self.counters["takeovers_by_reason"][reason] += 1
                bar.update(1)
                if len(self.buffers.online) >= cfg.training_starts:
                    for _ in range(cfg.updates_per_step):
                        self.last = self.agent.update(self.buffers.sample)
                if self.counters["env_step"] % cfg.publish_interval == 0:
                    self.publish()
                self.counters["wall_s"] = wall0 + time.perf_counter() - t0
                row = None
                evaluating = self.counters["env_step"] % cfg.eval_period == 0
                if evaluating and self.eval_env is self.env and not done:
                    done = self._interrupted = True  # evaluated on the same robot: the episode ends here
                if done:
                    self.counters["episode"] += 1
                    episode = episodes.pop(actor)
                    row = {"episode": self.counters["episode"], "success": int(success),
                           "reward_success": int(rewarded),
                           "cycle_time_s": episode["steps"] * self.env.robot.policy_dt if success else "",
                           "interventions": episode["interventions"],
                           "intervention_rate": episode["interventions"] / episode["steps"],
                           "takeovers": episode["takeovers"], "takeover_reasons": " ".join(episode["reasons"])}
                if evaluating:
                    ev = evaluate(self.eval_policy, self.eval_env, cfg.eval_rollouts,
                                  seed=10_000 + self.counters["env_step"])
                    if cfg.stop_at_eval_success is not None and ev["success_rate"] >= cfg.stop_at_eval_success:
                        reached = self.counters["env_step"]
                    row = row or {}
                    row.update(eval_success_rate=ev["success_rate"], eval_cycle_time_s=ev["cycle_time_s"] or "")
                if row is not None:
                    row.update(env_step=self.counters["env_step"], gradient_step=self.agent.gradient_steps,
                               cumulative_interventions=self.counters["cumulative_interventions"],
                               cumulative_takeovers=self.counters["cumulative_takeovers"],
                               wall_s=round(self.counters["wall_s"], 1),
                               **{k: self.last.get(k, "") for k in ("critic_loss", "actor_loss", "temperature")})
                    progress_log.writerow(row)
                    csv_file.flush()
                    for key in ("success", "intervention_rate", "cumulative_interventions", "eval_success_rate",
                                "eval_cycle_time_s", "critic_loss", "temperature"):
                        if row.get(key, "") != "":
                            writer.add_scalar(f"{'eval' if key.startswith('eval') else 'train'}/{key}", row[key],
                                              self.counters["env_step"])
                # At the first episode end from each multiple of checkpoint_period on: a checkpoint
                # between episodes holds everything the run's future depends on, so a run resumed
                # from it continues exactly as the uninterrupted one (mode=sync).
                checkpoint_due = checkpoint_due or self.counters["env_step"] % cfg.checkpoint_period == 0
                if checkpoint_due and done:
                    self.save_checkpoint()
                    checkpoint_due = False
        except ServerUnavailable as err:  # acting or evaluating on a served robot: keep what was collected
            lost = err
        finally:
            for s, handler in previous.items():
                signal.signal(s, handler)
            steps.close()
            bar.close()
            csv_file.close()
            writer.close()
        self.save_checkpoint()
        if lost is not None:
            raise LinkLost(f"{lost}; checkpoint written at env step {self.counters['env_step']} (every transition "
                           "up to the last completed step): restart pakt-control-server, then rerun the same command "
                           "to resume")
        summary = {"env_steps": self.counters["env_step"], "gradient_steps": self.agent.gradient_steps,
                   "episodes": self.counters["episode"], "initial_demo_time_s": self.demo_time_s,
                   "cumulative_interventions": self.counters["cumulative_interventions"],
                   "cumulative_takeovers": self.counters["cumulative_takeovers"],
                   "takeovers_by_reason": self.counters["takeovers_by_reason"],
                   "guided_steps_clipped": self.counters["guided_steps_clipped"],
                   "wall_s": round(self.counters["wall_s"], 1)}
        if cfg.classifier:
            summary["reward_confusion"] = confusion.report()
        if reached is not None:
            summary["stopped_at_eval_success"] = reached
            log.info("evaluation success >= %g at step %d: stopping", cfg.stop_at_eval_success, reached)
        if self._stop_signal is not None:
            summary["interrupted"] = signal.Signals(self._stop_signal).name
            log.warning("stopped by %s at step %d; checkpoint written, rerun the same command to resume",
                        summary["interrupted"], self.counters["env_step"])
        atomic_write_json(self.out / "summary.json", summary)
        plot_curves(self.out / "progress.csv", self.out / "training_curves.png")
        return summary


    def close(self) -> None:
        """Close the run's envs (a control server's robot is released for its next client)."""
        for env in {id(self.env): self.env, id(self.eval_env): self.eval_env}.values():
            env.close()

    def final_evaluation(self, trials: int) -> dict:
        """The run's final evaluation (``trials`` deterministic rollouts without interventions,
        from the fixed seed :data:`FINAL_EVAL_SEED`), added to ``summary.json``; returns the summary."""
        path = self.out / "summary.json"
        summary = json.loads(path.read_text())
        log.info("final evaluation: %d trials without interventions", trials)
        summary["final_eval"] = {"trials": trials, **evaluate(self.eval_policy, self.eval_env, trials,
                                                              seed=FINAL_EVAL_SEED)}
        atomic_write_json(path, summary)
        return summary

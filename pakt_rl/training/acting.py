"""``mode=distributed``: ``actors`` acting processes on Ray (local, or on the machines of a Ray
cluster), each an :class:`~pakt_rl.training.actor.Actor` with its own env, operator and seeds
(the same env-step-to-transition code as ``mode=sync`` and ``mode=async``), weights pushed through
Ray's object store every ``publish_interval`` env steps. :class:`RayActing` is the learner's view of
them, with the interface of :mod:`pakt_rl.training.actor`'s acting sides. Results are not
reproducible step for step (the learner and the actors race). Every step says which acting
process (``actor``) made it, so that episodes of several actors stay apart; the evaluations run in
the learner's process on an env of its own (simulation only: one robot cell has one acting process).
"""

from __future__ import annotations

import torch

from pakt_rl.agent.policy import Policy
from pakt_rl.agent.transitions import ObservationFields
from pakt_rl.config import TrainConfig
from pakt_rl.training.actor import ActedStep, Evaluated, actor_from_state, unwire, wire
from pakt_rl.training.evaluation import evaluate
from pakt_rl.training.setup import make_training_env


class RayWorker:
    """One acting process on Ray: an :class:`Actor` built from plain data (the run's config, the
    agent's and the acting weights' state dicts), stepped ``frames`` steps per call."""

    def __init__(self, config: dict, model_state: dict, acting_state: dict, weights: int, episode: int,
                 demo_mean_steps: float | None, actor_id: int):
        self.actor = actor_from_state(config, model_state, acting_state, weights, episode, demo_mean_steps,
                                      actor_id=actor_id)

    def steps(self, frames: int) -> list[tuple[dict, tuple]]:
        out = []
        for _ in range(frames):
            step = self.actor.step()
            out.append((wire(step.transition), tuple(step[1:])))
        return out

    def load_weights(self, state: dict, weights: int) -> None:
        self.actor.load_weights(state, weights)

    def close(self) -> None:
        self.actor.close()


class RayActing:
    """The learner's view of ``cfg.actors`` :class:`RayWorker` s, each asked for
    ``async_frames_per_batch`` steps at a time; evaluations on an env of the learner's own."""

    def __init__(self, cfg: TrainConfig, agent, acting_actor: torch.nn.Module, episode: int,
                 demo_mean_steps: float | None, weights: int):
        import ray

        self.ray = ray
        self.own_ray = not ray.is_initialized() and cfg.ray_address is None  # a local instance is this run's
        if not ray.is_initialized():
            init = ({"address": None, "num_cpus": cfg.actors, "_node_ip_address": "127.0.0.1"}
                    if cfg.ray_address is None else {"address": cfg.ray_address})
            ray.init(**init, include_dashboard=False, log_to_driver=False)
        model = {k: v.detach().cpu() for k, v in agent.state_dict().items()}
        acting = {k: v.detach().cpu() for k, v in acting_actor.state_dict().items()}
        worker = ray.remote(num_cpus=1)(RayWorker)
        self.workers = [worker.remote(cfg.as_dict(), model, acting, weights, episode, demo_mean_steps, i)
                        for i in range(cfg.actors)]
        self.frames = cfg.async_frames_per_batch
        self.in_flight = {w.steps.remote(self.frames): w for w in self.workers}
        self.eval_env = make_training_env(cfg)
        self.eval_policy = Policy(agent, ObservationFields(self.eval_env.task, pixels=cfg.pixels), stores=False)
        self.pending: list = []

    def events(self):
        while True:
            while self.pending:
                yield self.pending.pop(0)
            ready, _ = self.ray.wait(list(self.in_flight), num_returns=1)
            worker = self.in_flight.pop(ready[0])
            batch = self.ray.get(ready[0])
            self.in_flight[worker.steps.remote(self.frames)] = worker
            for arrays, rest in batch:
                yield ActedStep(unwire(arrays, 1), *rest)
                while self.pending:
                    yield self.pending.pop(0)

    def publish(self, state: dict, weights: int) -> None:
        """Every acting process takes ``state`` (once in the object store) before its next batch."""
        ref = self.ray.put({k: v.detach().cpu().clone() for k, v in state.items()})
        for worker in self.workers:
            worker.load_weights.remote(ref, weights)

    def request_evaluation(self, trials: int, seed: int, tag) -> None:
        self.pending.append(Evaluated(tag, self.evaluate_now(trials, seed, tag)))

    def evaluate_now(self, trials: int, seed: int, tag) -> dict:
        return evaluate(self.eval_policy, self.eval_env, trials, seed=seed)

    def pause(self) -> list:
        pending, self.pending = self.pending, []
        return pending

    def close(self) -> None:
        for worker in self.workers:
            try:
                self.ray.get(worker.close.remote(), timeout=30)
            except Exception:  # a worker that died already has nothing to close
                pass
            self.ray.kill(worker)
        self.eval_env.close()
        if self.own_ray:
            self.ray.shutdown()

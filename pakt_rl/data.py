"""Transitions, scripted demonstration recording and the on-disk demonstration format.

Observation vector (``obs=state``): :class:`StateEncoder` of ``[tcp_pose (6), tcp_vel (6)]``
as float32, see ``pakt_env.envs.pakt_env`` for units and frames.

Demonstration file (``torch.save`` of a dict, written atomically):

* ``transitions``: TensorDict [N] with ``observation`` (N, 12) float32 (encoded), ``action`` (N, 6)
  float32 (normalized body-frame actions as stored by the interface), ``reward`` (N,),
  ``terminated`` / ``truncated`` / ``intervention`` (N,) bool, ``("next", "observation")``;
* ``episodes``: one dict per demonstration: ``start``, ``length``, ``success``, ``seed``,
  ``demo_time_s`` (simulated seconds);
* ``meta``: task, operator, controller, obs mode, format version.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import torch
from tensordict import TensorDict

from pakt_env.control.limits import MotionLimits
from pakt_env.envs import PaktEnv
from pakt_env.io import atomic_write_bytes
from pakt_env.operators import KinestheticOperator, SpaceMouseOperator
from pakt_env.tasks import InsertionTask
from pakt_env.wrappers import GuideMode, SpaceMouseIntervention

FORMAT_VERSION = 1
OPERATORS = ("kinesthetic", "spacemouse")


class StateEncoder:
    """The policy's state observation (12,) float32: ``tcp_pose`` relative to the task's nominal
    reset pose and ``tcp_vel``, each divided by a task scale so that the reset spread and the
    velocity limits are of order one (raw positions vary by centimetres around 0.5 m, which an
    MLP barely resolves). Scales: the reset ranges (x, y; z uses the xy range; angles the yaw
    range) and the reference generator's maximum velocities."""

    def __init__(self, task: InsertionTask):
        p, _ = task.reset_tcp_pose()
        self.center = np.concatenate([p, np.zeros(3)]).astype(np.float32)
        lim = MotionLimits.from_groups(**task.config["reference_limits"])
        self.scale = np.concatenate([[task.reset_xy_range] * 3, [task.reset_yaw_range] * 3,
                                     lim.vel_max]).astype(np.float32)

    def __call__(self, obs: dict) -> np.ndarray:
        raw = np.concatenate([obs["tcp_pose"] - self.center, obs["tcp_vel"]])
        return (raw / self.scale).astype(np.float32)


def transition(encode, obs, action, reward, terminated, truncated, intervention, next_obs) -> TensorDict:
    return TensorDict({
        "observation": torch.from_numpy(encode(obs)),
        "action": torch.as_tensor(np.asarray(action, dtype=np.float32)),
        "reward": torch.tensor(float(reward)),
        "terminated": torch.tensor(bool(terminated)),
        "truncated": torch.tensor(bool(truncated)),
        "intervention": torch.tensor(bool(intervention)),
        ("next", "observation"): torch.from_numpy(encode(next_obs)),
    }, batch_size=[])


class OperatorSession:
    """A simulated operator attached to an env through its interface: ``take_over()`` and
    ``hand_back()`` toggle who acts; ``step(policy_action)`` steps the wrapped env."""

    def __init__(self, env: PaktEnv, operator: str, seed: int):
        if operator not in OPERATORS:
            raise ValueError(f"unknown operator {operator!r}; valid: {', '.join(OPERATORS)}")
        self.kind = operator
        if operator == "kinesthetic":
            self.env = GuideMode(env)
            self.operator = KinestheticOperator(self.env, seed=seed)
        else:
            self.operator = SpaceMouseOperator(env, seed=seed, active=False)
            self.env = SpaceMouseIntervention(env, self.operator)
        self.active = False

    def reset(self, seed: int):
        self.hand_back()
        obs, info = self.env.reset(seed=seed)
        self.operator.reset()
        return obs, info

    def take_over(self) -> None:
        if not self.active:
            if self.kind == "kinesthetic":
                self.operator.engage(self.env)
            else:
                self.operator.reset()
                self.operator.active = True
            self.active = True

    def hand_back(self) -> None:
        if self.active:
            if self.kind == "kinesthetic":
                self.operator.release(self.env)
            else:
                self.operator.active = False
            self.active = False

    def step(self, policy_action):
        return self.env.step(policy_action)


def record_demos(task: str, operator: str, num_demos: int, seed: int = 0, controller: str = "pakt",
                 max_attempts: int | None = None) -> dict:
    """Record ``num_demos`` successful scripted demonstrations (failed attempts are discarded
    and counted, as the paper excludes practice rollouts)."""
    env = PaktEnv(task, controller=controller, obs_mode="state")
    session = OperatorSession(env, operator, seed)
    encode = StateEncoder(env.task)
    rows, episodes, attempts = [], [], 0
    max_attempts = max_attempts or 3 * num_demos
    while len(episodes) < num_demos and attempts < max_attempts:
        episode_seed = seed * 100_003 + attempts
        attempts += 1
        obs, _ = session.reset(seed=episode_seed)
        session.take_over()
        episode = []
        for _ in range(env.task.episode_length):
            next_obs, reward, terminated, truncated, info = session.step(np.zeros(6))
            episode.append(transition(encode, obs, info["intervene_action"], reward, terminated, truncated, True,
                                      next_obs))
            obs = next_obs
            if terminated or truncated:
                break
        if info["success"]:
            episodes.append({"start": len(rows), "length": len(episode), "success": True,
                             "seed": episode_seed, "demo_time_s": len(episode) * env.robot.policy_dt})
            rows.extend(episode)
    if len(episodes) < num_demos:
        raise RuntimeError(f"only {len(episodes)} of {num_demos} demonstrations succeeded in {attempts} attempts")
    return {
        "transitions": torch.stack(rows),
        "episodes": episodes,
        "meta": {"task": task, "operator": operator, "controller": controller, "obs": "state",
                 "attempts": attempts, "format_version": FORMAT_VERSION,
                 "encoder": {"center": encode.center.tolist(), "scale": encode.scale.tolist()}},
    }


def save_demos(demos: dict, path: str | Path) -> Path:
    buf = io.BytesIO()
    torch.save(demos, buf)
    return atomic_write_bytes(path, buf.getvalue())


def load_demos(path: str | Path) -> dict:
    demos = torch.load(Path(path), weights_only=False)
    if demos.get("meta", {}).get("format_version") != FORMAT_VERSION:
        raise ValueError(f"{path}: not a PAKT demonstration file of format {FORMAT_VERSION}")
    return demos

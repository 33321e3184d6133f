"""Transitions, scripted demonstration recording and the on-disk demonstration format.

Observation fields (:class:`ObservationFields`): ``observation`` = :class:`StateEncoder` of
``[tcp_pose (6), tcp_vel (6)]`` as float32 (see ``pakt_env.envs.pakt_env`` for units and
frames) and, with pixels, ``pixels`` (2, S, S, 3) uint8 = the ``wrist_1``, ``wrist_2`` images.

Demonstration file (``torch.save`` of a dict, written atomically):

* ``transitions``: TensorDict [N] with ``observation`` (N, 12) float32 (encoded), with pixels
  also ``pixels`` (N, 2, S, S, 3) uint8, ``action`` (N, 6)
  float32 (normalized body-frame actions as stored by the interface), ``reward`` (N,),
  ``terminated`` / ``truncated`` / ``intervention`` (N,) bool, ``next`` with the same observation
  fields;
* ``episodes``: one dict per demonstration: ``start``, ``length``, ``success``, ``seed``,
  ``demo_time_s`` (simulated seconds);
* ``meta``: task, operator, controller, obs mode (``state`` / ``pixels``), image size, format version.
"""

from __future__ import annotations

import io
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from tensordict import TensorDict

from pakt_env.control.limits import MotionLimits
from pakt_env.envs import PaktEnv
from pakt_env.envs.pakt_env import CAMERAS
from pakt_env.io import atomic_write_bytes
from pakt_env.operators import InterventionMonitor, InterventionRule, KinestheticOperator, SpaceMouseOperator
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


def training_env(task: str, controller: str, obs: str, image_size: int, classifier: str | None = None) -> PaktEnv:
    """The env a training run acts in: observations as the policy needs them, or, with a
    ``classifier`` file, pixels whose wrist images give the learned reward
    (``sigmoid(f) > threshold``)."""
    if not classifier:
        return PaktEnv(task, controller=controller, obs_mode=obs, image_size=image_size)
    from pakt_rl.classifier import ClassifierReward, load_classifier

    model, meta = load_classifier(classifier)
    if obs == "pixels" and meta["image_size"] != image_size:
        raise ValueError(f"classifier was trained on {meta['image_size']} px images, policy uses {image_size}")
    return PaktEnv(task, controller=controller, obs_mode="pixels", image_size=meta["image_size"],
                   reward_fn=ClassifierReward(model, meta["threshold"]))


class ObservationFields:
    """Env observation dict -> the stored observation fields: ``observation`` (12,) float32 and,
    when ``pixels``, ``pixels`` (2, S, S, 3) uint8 (``wrist_1``, ``wrist_2``)."""

    def __init__(self, task: InsertionTask, pixels: bool = False):
        self.encode, self.pixels = StateEncoder(task), pixels

    def arrays(self, obs: dict) -> dict[str, np.ndarray]:
        fields = {"observation": self.encode(obs)}
        if self.pixels:
            fields["pixels"] = np.stack([obs[cam] for cam in CAMERAS])
        return fields

    def space(self, image_size: int) -> gym.spaces.Dict:
        spaces = {"observation": gym.spaces.Box(-np.inf, np.inf, (12,), np.float32)}
        if self.pixels:
            spaces["pixels"] = gym.spaces.Box(0, 255, (len(CAMERAS), image_size, image_size, 3), np.uint8)
        return gym.spaces.Dict(spaces)

    def __call__(self, obs: dict) -> TensorDict:
        """The fields as a TensorDict without batch size."""
        return TensorDict({k: torch.from_numpy(v) for k, v in self.arrays(obs).items()}, batch_size=[])


def transition(fields: TensorDict, action, reward, terminated, truncated, intervention,
               next_fields: TensorDict) -> TensorDict:
    """One transition from the observation fields before and after the step."""
    td = fields.clone(recurse=False)
    td.update({
        "action": torch.as_tensor(np.asarray(action, dtype=np.float32)),
        "reward": torch.tensor(float(reward)),
        "terminated": torch.tensor(bool(terminated)),
        "truncated": torch.tensor(bool(truncated)),
        "intervention": torch.tensor(bool(intervention)),
        "next": next_fields,
    })
    return td


class OperatorSession(gym.Wrapper):
    """A simulated operator attached to a :class:`PaktEnv` through its real interface (guide
    mode for ``kinesthetic``, the SpaceMouse wrapper for ``spacemouse``). ``take_over()`` and
    ``hand_back()`` toggle who acts; with an intervention ``rule`` every step first asks the
    :class:`~pakt_env.operators.InterventionMonitor` and toggles accordingly. ``step`` adds
    ``info["executed_action"]``: the operator's ``intervene_action`` when it acted, else the
    policy action."""

    def __init__(self, env: PaktEnv, operator: str, seed: int, rule: InterventionRule | None = None):
        if operator not in OPERATORS:
            raise ValueError(f"unknown operator {operator!r}; valid: {', '.join(OPERATORS)}")
        self.kind, self.robot_env = operator, env
        if operator == "kinesthetic":
            interface = GuideMode(env)
            self.operator = KinestheticOperator(interface, seed=seed)
        else:
            self.operator = SpaceMouseOperator(env, seed=seed, active=False)
            interface = SpaceMouseIntervention(env, self.operator)
        super().__init__(interface)
        self.monitor = InterventionMonitor(env.task, rule) if rule is not None else None
        self.active = False

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        self.hand_back()
        obs, info = self.env.reset(seed=seed, options=options)
        self.operator.reset()
        if self.monitor is not None:
            self.monitor.reset(self.robot_env.plant.tcp_pose()[0])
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
        if self.monitor is not None:
            p, R = self.robot_env.plant.tcp_pose()
            if self.monitor.update(p, R, self.robot_env.stack.wrench_estimate):
                self.take_over()
            else:
                self.hand_back()
        obs, reward, terminated, truncated, info = self.env.step(policy_action)
        info["executed_action"] = (info["intervene_action"] if info["intervention"]
                                   else np.asarray(policy_action, np.float32))
        return obs, reward, terminated, truncated, info


def record_demos(task: str, operator: str, num_demos: int, seed: int = 0, controller: str = "pakt",
                 max_attempts: int | None = None, obs: str = "state", image_size: int = 128) -> dict:
    """Record ``num_demos`` successful scripted demonstrations (failed attempts are discarded
    and counted, as the paper excludes practice rollouts); ``obs="pixels"`` stores the wrist
    images too."""
    env = PaktEnv(task, controller=controller, obs_mode=obs, image_size=image_size)
    session = OperatorSession(env, operator, seed)
    fields = ObservationFields(env.task, pixels=obs == "pixels")
    rows, episodes, attempts = [], [], 0
    max_attempts = max_attempts or 3 * num_demos
    while len(episodes) < num_demos and attempts < max_attempts:
        episode_seed = seed * 100_003 + attempts
        attempts += 1
        first, _ = session.reset(seed=episode_seed)
        current = fields(first)
        session.take_over()
        episode = []
        for _ in range(env.task.episode_length):
            next_obs, reward, terminated, truncated, info = session.step(np.zeros(6))
            after = fields(next_obs)
            episode.append(transition(current, info["intervene_action"], reward, terminated, truncated, True, after))
            current = after
            if terminated or truncated:
                break
        if info["success"]:
            episodes.append({"start": len(rows), "length": len(episode), "success": True,
                             "seed": episode_seed, "demo_time_s": len(episode) * env.robot.policy_dt})
            rows.extend(episode)
    env.close()
    if len(episodes) < num_demos:
        raise RuntimeError(f"only {len(episodes)} of {num_demos} demonstrations succeeded in {attempts} attempts")
    return {
        "transitions": torch.stack(rows),
        "episodes": episodes,
        "meta": {"task": task, "operator": operator, "controller": controller, "obs": obs,
                 "image_size": image_size if obs == "pixels" else None,
                 "attempts": attempts, "format_version": FORMAT_VERSION,
                 "encoder": {"center": fields.encode.center.tolist(), "scale": fields.encode.scale.tolist()}},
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

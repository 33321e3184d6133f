"""What a stored transition holds: the policy's observation fields and the transition itself.

Observation fields (:class:`ObservationFields`): ``observation`` = :class:`StateEncoder` of
``[tcp_pose (6), tcp_vel (6)]`` as float32 (units and frames: ``pakt_env.envs.pakt_env``) and,
with pixels, ``pixels`` (n_cam, S, S, 3) uint8 = the ``wrist_1``, ``wrist_2`` images.
A transition (:func:`transition`) adds ``action`` (6,) float32 (normalized body-frame action as
executed: the operator's ``intervene_action`` when it acted), ``reward``, ``terminated``
(success), ``truncated`` (timeout), ``intervention`` and ``next`` with the same fields.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import torch
from tensordict import TensorDict

from pakt_env.envs.pakt_env import CAMERAS
from pakt_env.tasks import InsertionTask

#: A transition's own fields beside its observation fields and ``next`` (:func:`transition`).
TRANSITION_FIELDS = ("action", "reward", "terminated", "truncated", "intervention")


class StateEncoder:
    """The policy's state observation (12,) float32: ``tcp_pose`` relative to the task's nominal
    reset pose and ``tcp_vel``, each divided by a task scale so that the reset spread and the
    velocity limits are of order one (raw positions vary by centimetres around 0.5 m, which an
    MLP barely resolves). Scales: the reset ranges (x, y; z uses the xy range; angles the yaw
    range) and the reference generator's maximum velocities."""

    size = 12

    def __init__(self, task: InsertionTask):
        p, _ = task.reset_tcp_pose()
        self.center = np.concatenate([p, np.zeros(3)]).astype(np.float32)
        self.scale = np.concatenate([[task.reset_xy_range] * 3, [task.reset_yaw_range] * 3,
                                     task.motion_limits.vel_max]).astype(np.float32)

    def __call__(self, obs: dict) -> np.ndarray:
        raw = np.concatenate([obs["tcp_pose"] - self.center, obs["tcp_vel"]])
        return (raw / self.scale).astype(np.float32)

    def metadata(self) -> dict[str, list[float]]:
        """``center`` and ``scale`` as plain lists: what a demonstration file stores and
        :func:`~pakt_rl.data.demo_file.decode_state` inverts the encoding with."""
        return {"center": self.center.tolist(), "scale": self.scale.tolist()}

    def decode(self, encoded: np.ndarray) -> np.ndarray:
        """``[tcp_pose, tcp_vel]`` of encoded observations (..., 12): :func:`~pakt_rl.data.demo_file.decode_state`."""
        from pakt_rl.data.demo_file import decode_state

        return decode_state(encoded, self.metadata())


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
        spaces = {"observation": gym.spaces.Box(-np.inf, np.inf, (StateEncoder.size,), np.float32)}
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

"""Scripted demonstration recording and the on-disk demonstration format.

A demonstration file is one `safetensors <https://github.com/huggingface/safetensors>`_ file
(no pickled code; loads with ``safetensors.torch.load_file`` in any language binding), written
atomically. Tensors, N transitions in recording order (fields: :mod:`pakt_rl.transitions`):

=====================  =====================  ==================================================
key                    shape, dtype           meaning
=====================  =====================  ==================================================
observation            (N, 12) float32        encoded state (``StateEncoder``)
pixels                 (N, 2, S, S, 3) uint8  wrist_1, wrist_2 images (``obs=pixels`` only)
action                 (N, 6) float32         normalized body-frame action as executed
reward                 (N,) float32           1 on success
terminated, truncated  (N,) bool              success / timeout
intervention           (N,) bool              the operator acted (always true in demonstrations)
next.observation, ...  as above               the fields after the step
=====================  =====================  ==================================================

Metadata (the safetensors header's string map): ``format`` = ``pakt-demos``,
``format_version``, and JSON strings ``meta`` (task, operator, controller, obs, image_size,
attempts, the state encoder's centre and scale) and ``episodes`` (one object per
demonstration: ``start``, ``length``, ``success``, ``seed``, ``demo_time_s``).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import torch
from safetensors.torch import load_file, save
from tensordict import TensorDict

from pakt_env.envs import PaktEnv
from pakt_env.io import atomic_write_bytes
from pakt_env.operators.session import OperatorSession
from pakt_rl.transitions import ObservationFields, transition

FORMAT = "pakt-demos"
FORMAT_VERSION = 2
SEPARATOR = "."


def record_demos(env_kwargs: dict[str, Any], operator: str, num_demos: int, seed: int = 0,
                 operator_model=None, max_attempts: int | None = None) -> dict:
    """Record ``num_demos`` successful scripted demonstrations in a :class:`PaktEnv` built from
    ``env_kwargs`` (failed attempts are discarded and counted, as the paper excludes practice
    rollouts); ``obs_mode="pixels"`` stores the wrist images too. Returns ``transitions``
    (TensorDict [N]), ``episodes`` and ``meta`` (see the module docstring)."""
    env = PaktEnv(**env_kwargs)
    session = OperatorSession(env, operator, seed, model=operator_model)
    pixels = env.obs_mode == "pixels"
    fields = ObservationFields(env.task, pixels=pixels)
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
        "meta": {"task": env.task.name, "operator": operator, "controller": env.stack.params.name,
                 "obs": env.obs_mode, "image_size": env.image_size if pixels else None, "attempts": attempts,
                 "encoder": {"center": fields.encode.center.tolist(), "scale": fields.encode.scale.tolist()}},
    }


def save_demos(demos: dict, path: str | Path) -> Path:
    """Write ``demos`` (as :func:`record_demos` returns) atomically to ``path`` (.safetensors)."""
    tensors = {k: v.contiguous() for k, v in demos["transitions"].flatten_keys(SEPARATOR).items()}
    metadata = {"format": FORMAT, "format_version": str(FORMAT_VERSION),
                "meta": json.dumps(demos["meta"]), "episodes": json.dumps(demos["episodes"])}
    return atomic_write_bytes(path, save(tensors, metadata=metadata))


def load_demos(path: str | Path) -> dict:
    """Read a demonstration file back (bit-identical tensors); a file of another format or
    version raises ``ValueError`` naming it."""
    from safetensors import safe_open

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no demonstration file at {path}")
    try:
        with safe_open(str(path), framework="pt") as f:
            metadata = f.metadata() or {}
    except Exception as err:  # safetensors raises its own error types for a foreign file
        raise ValueError(f"{path}: not a safetensors demonstration file ({err})") from None
    if metadata.get("format") != FORMAT or metadata.get("format_version") != str(FORMAT_VERSION):
        raise ValueError(f"{path}: not a {FORMAT} file of format version {FORMAT_VERSION} "
                         f"(found {metadata.get('format')!r} version {metadata.get('format_version')!r})")
    flat = load_file(str(path))
    n = len(flat["action"])
    transitions = TensorDict(flat, batch_size=[n]).unflatten_keys(SEPARATOR)
    return {"transitions": transitions, "episodes": json.loads(metadata["episodes"]),
            "meta": json.loads(metadata["meta"])}

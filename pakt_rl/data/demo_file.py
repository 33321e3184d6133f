"""The on-disk demonstration format: one `safetensors <https://github.com/huggingface/safetensors>`_
file, no pickled code, written atomically. Needs only NumPy and safetensors (the LeRobot
exporter reads it in an environment without the rest of PAKT).

Tensors, N transitions in recording order (fields: :mod:`pakt_rl.agent.transitions`):

=====================  =====================  ==================================================
key                    shape, dtype           meaning
=====================  =====================  ==================================================
observation            (N, 12) float32        encoded state (``StateEncoder``, see ``encoder`` below)
pixels                 (N, 2, S, S, 3) uint8  wrist_1, wrist_2 images (``obs=pixels`` only)
action                 (N, 6) float32         normalized body-frame action as executed
reward                 (N,) float32           1 on success
terminated, truncated  (N,) bool              success / timeout
intervention           (N,) bool              the operator acted (always true in demonstrations)
next.observation, ...  as above               the fields after the step
=====================  =====================  ==================================================

Metadata (the safetensors header's string map): ``format`` = ``pakt-demos``,
``format_version``, and JSON strings ``meta`` (task, operator, controller, obs, image_size,
attempts, ``encoder``: the state encoder's ``center`` (6,) of ``tcp_pose`` and ``scale`` (12,),
so that ``observation * scale + [center, 0, 0, 0, 0, 0, 0]`` gives ``[tcp_pose, tcp_vel]``,
see :func:`decode_state`) and ``episodes`` (one
object per demonstration: ``start``, ``length``, ``success``, ``seed``, ``demo_time_s``).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from pakt_env.errors import ConfigError, MissingFileError

FORMAT = "pakt-demos"
FORMAT_VERSION = 2
SEPARATOR = "."


def decode_state(observation: np.ndarray, encoder: dict[str, Any]) -> np.ndarray:
    """``[tcp_pose (6), tcp_vel (6)]`` (m, rad, m/s, rad/s; frames: ``pakt_env.envs.pakt_env``)
    from encoded observations (..., 12) and the file's ``meta["encoder"]``."""
    offset = np.concatenate([np.asarray(encoder["center"], np.float32), np.zeros(6, np.float32)])
    return (observation * np.asarray(encoder["scale"], np.float32) + offset).astype(np.float32)


def write_demo_file(path: str | Path, arrays: dict[str, np.ndarray], meta: dict[str, Any],
                    episodes: list[dict[str, Any]]) -> Path:
    """Write flat ``arrays`` (keys as in the table) with ``meta`` and ``episodes`` atomically."""
    from safetensors.numpy import save

    from pakt_env.io import atomic_write_bytes

    metadata = {"format": FORMAT, "format_version": str(FORMAT_VERSION),
                "meta": json.dumps(meta), "episodes": json.dumps(episodes)}
    return atomic_write_bytes(path, save({k: np.ascontiguousarray(v) for k, v in arrays.items()}, metadata=metadata))


def read_demo_file(path: str | Path) -> tuple[dict[str, np.ndarray], dict[str, Any], list[dict[str, Any]]]:
    """``(arrays, meta, episodes)`` of a demonstration file; a file of another format or
    version raises :class:`~pakt_env.errors.ConfigError` naming it."""
    from safetensors import safe_open
    from safetensors.numpy import load_file

    path = Path(path)
    if not path.is_file():
        raise MissingFileError(f"no demonstration file at {path}")
    try:
        with safe_open(str(path), framework="np") as f:
            metadata = f.metadata() or {}
    except Exception as err:  # safetensors raises its own error types for a foreign file
        raise ConfigError(f"{path}: not a safetensors demonstration file ({err})") from None
    if metadata.get("format") != FORMAT or metadata.get("format_version") != str(FORMAT_VERSION):
        raise ConfigError(f"{path}: not a {FORMAT} file of format version {FORMAT_VERSION} "
                         f"(found {metadata.get('format')!r} version {metadata.get('format_version')!r})")
    return load_file(str(path)), json.loads(metadata["meta"]), json.loads(metadata["episodes"])

"""Demonstration recording (a simulated operator, or a person at a real cell); the file format is
:mod:`pakt_rl.data.demo_file`."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from tensordict import TensorDict

from pakt_env.envs import PaktEnv
from pakt_env.errors import LinkError, PaktError
from pakt_env.operators import InputDevice, Switch
from pakt_env.operators.session import OperatorSession
from pakt_rl.agent.transitions import ObservationFields, transition
from pakt_rl.data.demo_file import SEPARATOR, read_demo_file, write_demo_file
from pakt_rl.seeds import run_seed


class DemonstrationError(PaktError, RuntimeError):
    """The simulated operator did not succeed often enough (e.g. episodes too short)."""


class DemonstrationsInterrupted(LinkError):
    """The robot's control server stopped answering; ``demos`` holds the demonstrations finished
    before (the one in progress is dropped), in :func:`record_demos`' form."""

    def __init__(self, message: str, demos: dict):
        super().__init__(message)
        self.demos = demos


def record_demos(env: PaktEnv, operator: str, num_demos: int, seed: int = 0, operator_model=None,
                 max_attempts: int | None = None, dead_man: Switch | None = None, resume: dict | None = None,
                 device: InputDevice | None = None, store_pixels: bool | None = None) -> dict:
    """Record ``num_demos`` successful demonstrations in ``env`` (failed attempts are discarded
    and counted, as the paper excludes practice rollouts); an env with ``obs_mode="pixels"``
    stores the wrist images too. A ``person`` guides the robot while holding the dead-man switch
    (``dead_man``, default: opened from ``operator_model``) or drives it with a SpaceMouse or
    keyboard (``device``, likewise); the steps between presses, or with the device at rest, hold
    the robot and are stored as zero actions; ``store_pixels`` (None: as the env observes) stores
    the state only where the env renders images for its reward alone (a classifier); success is
    the env's (on a robot: its classifier's).
    ``resume``: demonstrations already recorded (a :class:`DemonstrationsInterrupted`'s), which
    the recording continues from, attempt seeds included. Returns ``transitions`` (TensorDict
    [N]), ``episodes`` and ``meta``. A control server that stops answering raises
    :class:`DemonstrationsInterrupted` with the finished ones."""
    from pakt_env.remote.client import ServerUnavailable

    session = OperatorSession(env, operator, run_seed(seed, "demonstrations"), model=operator_model, dead_man=dead_man,
                              device=device)
    pixels = env.obs_mode == "pixels" if store_pixels is None else store_pixels
    fields = ObservationFields(env.task, pixels=pixels)
    rows, episodes, attempts = [], [], 0
    if resume is not None and resume["episodes"]:
        rows, episodes = list(resume["transitions"].unbind(0)), list(resume["episodes"])
        attempts = resume["meta"]["attempts"]
    max_attempts = max_attempts or 3 * num_demos

    def result() -> dict:
        return {"transitions": torch.stack(rows) if rows else None, "episodes": episodes,
                "meta": {"task": env.task.name, "operator": operator, "controller": env.controller_name,
                         "obs": "pixels" if pixels else "state", "image_size": env.image_size if pixels else None,
                         "attempts": attempts, "encoder": fields.encode.metadata()}}

    counter = [attempts]
    try:
        _record(session, env, fields, num_demos, seed, max_attempts, rows, episodes, counter)
    except ServerUnavailable as err:
        attempts = counter[0] - 1  # the attempt in progress is dropped and tried again on resume
        raise DemonstrationsInterrupted(f"{err}; {len(episodes)} of {num_demos} demonstrations were finished",
                                        result()) from None
    attempts = counter[0]
    if len(episodes) < num_demos:
        raise DemonstrationError(f"only {len(episodes)} of {num_demos} demonstrations succeeded in {attempts} "
                                 f"attempts of at most {env.task.episode_length} steps")
    return result()


def _record(session, env, fields, num_demos, seed, max_attempts, rows, episodes, attempts) -> None:
    """The attempts of :func:`record_demos`; ``attempts`` is a one-element counter (the attempt
    in progress included) so that an interrupted recording knows where it stood."""
    while len(episodes) < num_demos and attempts[0] < max_attempts:
        episode_seed = run_seed(seed, "demonstrations", attempts[0])
        attempts[0] += 1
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
        if reward > 0:  # the env's success: the ground-truth test, or its reward_fn (a classifier) where given
            episodes.append({"start": len(rows), "length": len(episode), "success": True,
                             "seed": episode_seed, "demo_time_s": len(episode) * env.robot.policy_dt})
            rows.extend(episode)


def save_demos(demos: dict, path: str | Path) -> Path:
    """Write ``demos`` (as :func:`record_demos` returns) atomically to ``path`` (.safetensors)."""
    arrays = {k: v.contiguous().numpy() for k, v in demos["transitions"].flatten_keys(SEPARATOR).items()}
    return write_demo_file(path, arrays, demos["meta"], demos["episodes"])


def load_demos(path: str | Path) -> dict:
    """Read a demonstration file back as :func:`record_demos` returned it (bit-identical)."""
    arrays, meta, episodes = read_demo_file(path)
    flat = {k: torch.from_numpy(v) for k, v in arrays.items()}
    transitions = TensorDict(flat, batch_size=[len(flat["action"])]).unflatten_keys(SEPARATOR)
    return {"transitions": transitions, "episodes": episodes, "meta": meta}

"""The success classifier's training frames and their labels.

Dataset (``collect_dataset``): in simulation the "success button" is the ground-truth test.
(a) short scripted kinesthetic rollouts, every frame labelled by the test, continuing a few
steps after success while the operator holds the part seated (positives); (b) states placed
directly (``InsertionTask.sample_pose``): seated parts (positives) and the task's named near
misses — incomplete, asymmetric, misaligned, wrong slot — and free states (hard negatives).
Every label comes from the ground-truth test, never from the intended kind.

On a real cell (``collect_labelled_frames``) a person labels: the person moves the robot by hand
(dead-man switch) through successes, near misses and free states and holds the success key while
the task is done, as the paper's operator does.
"""

from __future__ import annotations

import numpy as np

from pakt_env.envs import PaktEnv
from pakt_env.envs.pakt_env import CAMERAS
from pakt_env.errors import ConfigError
from pakt_env.operators import KinestheticOperator, Switch
from pakt_env.tasks.base import NEAR_MISS_LABELS
from pakt_env.wrappers import DeadManGuidance, GuideMode
from pakt_rl.seeds import run_seed

HOLD_STEPS = 10  # steps recorded after success with the part held seated


def _frame(env: PaktEnv) -> np.ndarray:
    return np.stack([env.camera_image(cam, env.image_size) for cam in CAMERAS])


def collect_dataset(task: str, n_pos: int, n_neg: int, seed: int, image_size: int,
                    rollout_fraction: float = 0.5, task_params: dict | None = None) -> dict:
    """``images`` (N, 2, S, S, 3) uint8, ``label`` (N,) bool, ``kind`` (N,) index into
    :data:`NEAR_MISS_LABELS` (the ground-truth state label); ``task_params`` override the
    task's ``conf/task`` parameters (reset ranges, episode length)."""
    rng = np.random.default_rng(seed)
    env = PaktEnv(task, obs_mode="pixels", image_size=image_size, task_params=task_params)
    images, labels = [], []

    def add(status):
        images.append(_frame(env))
        labels.append(NEAR_MISS_LABELS.index(status.label))

    # (a) scripted rollouts
    guide = GuideMode(env)
    episode = 0
    while len(images) < rollout_fraction * (n_pos + n_neg):
        episode_seed = run_seed(seed, "classifier", episode)  # the operator's noise and the reset
        op = KinestheticOperator(guide, seed=episode_seed)
        guide.reset(seed=episode_seed)
        op.engage(guide)
        held = 0
        for _ in range(env.task.episode_length):
            env.step(np.zeros(6))
            add(env.status)
            held += env.status.success
            if held >= HOLD_STEPS:
                break
        op.release(guide)
        episode += 1
    # (b) placed states: balance the classes toward the requested counts
    kinds = ["incomplete", "asymmetric", "misaligned", "free"]
    if len(env.task.holes) > len(env.task.pins):
        kinds.append("wrong_slot")
    while sum(1 for x in labels if x == 0) < n_pos or sum(1 for x in labels if x != 0) < n_neg:
        need_pos = sum(1 for x in labels if x == 0) < n_pos
        enough_neg = sum(1 for x in labels if x != 0) >= n_neg
        kind = "success" if need_pos and (rng.random() < 0.5 or enough_neg) else kinds[rng.integers(len(kinds))]
        p, R = env.task.sample_pose(kind, rng)
        env.plant.reset(env.model.inverse_kinematics(p, R, env.robot.home_q))
        add(env.task.evaluate(env.plant.model, env.plant.data))
    env.close()
    kind = np.array(labels)
    return {"images": np.stack(images), "label": kind == 0, "kind": kind}


def never_success(obs: dict) -> bool:
    """The reward while a person labels frames: no episode ends on success."""
    return False


def collect_labelled_frames(env: PaktEnv, dead_man: Switch, success: Switch, n_pos: int, n_neg: int,
                            seed: int = 0, max_steps: int = 20_000) -> dict:
    """Frames a person labels on ``env`` (pixel mode; on a robot with ``reward_fn=never_success``):
    the robot follows the person's push while ``dead_man`` is held and holds still otherwise; each
    10 Hz step's wrist images are stored with ``success.pressed()`` as the label until there are
    ``n_pos`` positives and ``n_neg`` negatives (frames of a class already complete are skipped).
    An episode ends at the task's length and the robot moves to the next reset pose. Returns
    :func:`collect_dataset`'s fields; ``kind`` is 0 for positives and -1 (not known) for negatives.
    More than ``max_steps`` steps raise ``TimeoutError``."""
    if env.obs_mode != "pixels":
        raise ConfigError("labelled frames need an env with obs_mode='pixels'")
    guidance = DeadManGuidance(env, dead_man)
    episode = 0
    guidance.reset(seed=run_seed(seed, "classifier", episode))
    images, labels = [], []
    count = {True: 0, False: 0}
    wanted = {True: n_pos, False: n_neg}
    for _ in range(max_steps):
        obs, _, terminated, truncated, _ = guidance.step(np.zeros(6))
        label = success.pressed()
        if count[label] < wanted[label]:
            images.append(np.stack([obs[cam] for cam in CAMERAS]))
            labels.append(label)
            count[label] += 1
            if count == wanted:
                positive = np.array(labels)
                return {"images": np.stack(images), "label": positive, "kind": np.where(positive, 0, -1)}
        if terminated or truncated:
            episode += 1
            guidance.reset(seed=run_seed(seed, "classifier", episode))
    raise TimeoutError(f"{count[True]} of {n_pos} positives and {count[False]} of {n_neg} negatives labelled in "
                       f"{max_steps} steps")

"""Learned success classifier (paper appendix "Reward and Success Classification").

Model: the frozen ResNet-10 on each wrist camera, spatial learned embeddings (8 per channel)
into a 256-d bottleneck per camera, a two-layer MLP head to one logit; binary cross-entropy,
Adam 3e-4, 100 iterations; reward ``sigmoid(f(o)) > 0.85``. The encoder is frozen, so its
feature maps are computed once per image and cached for training.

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

import io
import pickle
from pathlib import Path

import numpy as np
import torch
from torch import nn

from pakt_env.envs import PaktEnv
from pakt_env.envs.pakt_env import CAMERAS
from pakt_env.errors import ConfigError, MissingFileError
from pakt_env.io import atomic_write_bytes
from pakt_env.operators import KinestheticOperator, Switch
from pakt_env.tasks.base import NEAR_MISS_LABELS
from pakt_env.wrappers import DeadManGuidance, GuideMode
from pakt_rl.agent.encoders import FrozenEncoder, SpatialLearnedEmbeddings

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
        op = KinestheticOperator(guide, seed=seed * 7919 + episode)
        guide.reset(seed=seed * 7919 + episode)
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
    guidance.reset(seed=seed)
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
            guidance.reset(seed=seed + episode)
    raise TimeoutError(f"{count[True]} of {n_pos} positives and {count[False]} of {n_neg} negatives labelled in "
                       f"{max_steps} steps")


class SuccessClassifier(nn.Module):
    """Logit of success from the two wrist images (B, 2, S, S, 3) uint8, or from cached encoder
    maps (B, 2, 512, h, w). Initial weights (and a random encoder) are drawn from ``seed``."""

    def __init__(self, image_size: int = 128, encoder_weights: str | None = None, hidden: int = 256, seed: int = 0):
        super().__init__()
        with torch.random.fork_rng():
            torch.manual_seed(seed)
            self.encoder = FrozenEncoder(encoder_weights)
            side = int(np.ceil(image_size / 32))
            self.pool = nn.ModuleList([SpatialLearnedEmbeddings(512, side, side) for _ in CAMERAS])
            self.head = nn.Sequential(nn.Linear(256 * len(CAMERAS), hidden), nn.LayerNorm(hidden), nn.Tanh(),
                                      nn.Linear(hidden, 1))
        self.image_size = image_size

    def encode(self, images: torch.Tensor) -> torch.Tensor:
        return self.encoder.maps(images, chunk=128)

    def logits_from_maps(self, maps: torch.Tensor) -> torch.Tensor:
        z = torch.cat([pool(maps[:, i]) for i, pool in enumerate(self.pool)], dim=-1)
        return self.head(z).squeeze(-1)

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        return self.logits_from_maps(self.encode(images))


def train_classifier(model: SuccessClassifier, data: dict, iterations: int, batch_size: int, lr: float,
                     seed: int) -> list[float]:
    """Adam on binary cross-entropy over cached encoder maps; returns the loss per iteration."""
    g = torch.Generator().manual_seed(seed)
    maps = model.encode(torch.from_numpy(data["images"]))
    labels = torch.from_numpy(data["label"]).float()
    params = [p for p in model.parameters() if p.requires_grad]
    opt = torch.optim.Adam(params, lr=lr)
    losses = []
    for _ in range(iterations):
        idx = torch.randint(0, len(labels), (min(batch_size, len(labels)),), generator=g)
        loss = nn.functional.binary_cross_entropy_with_logits(model.logits_from_maps(maps[idx]), labels[idx])
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        losses.append(loss.item())
    return losses


@torch.no_grad()
def evaluate_classifier(model: SuccessClassifier, data: dict, threshold: float) -> dict:
    """Precision and recall of ``sigmoid(f) > threshold`` against the ground truth, and the
    false-positive rate of each near-miss kind."""
    prob = torch.sigmoid(model(torch.from_numpy(data["images"]))).numpy()
    pred, truth = prob > threshold, data["label"]
    tp, fp, fn = int((pred & truth).sum()), int((pred & ~truth).sum()), int((~pred & truth).sum())
    report = {"threshold": threshold, "n": int(len(truth)), "positives": int(truth.sum()),
              "precision": tp / max(tp + fp, 1), "recall": tp / max(tp + fn, 1),
              "false_positive_rate_by_kind": {}}
    for k, name in enumerate(NEAR_MISS_LABELS[1:], start=1):
        mask = data["kind"] == k
        if mask.any():
            report["false_positive_rate_by_kind"][name] = {"n": int(mask.sum()), "rate": float(pred[mask].mean())}
    return report


class ClassifierReward:
    """``reward_fn`` for :class:`~pakt_env.envs.PaktEnv` in pixel mode: success iff
    ``sigmoid(f(o)) > threshold``; ``probability``: the last call's ``sigmoid(f(o))`` (None
    before the first)."""

    def __init__(self, model: SuccessClassifier, threshold: float):
        self.model, self.threshold = model.eval(), threshold
        self.probability: float | None = None

    @torch.no_grad()
    def __call__(self, obs: dict) -> bool:
        device = next(self.model.parameters()).device
        images = torch.from_numpy(np.stack([obs[c] for c in CAMERAS]))[None].to(device)
        self.probability = float(torch.sigmoid(self.model(images)).item())
        return self.probability > self.threshold



class RewardConfusion:
    """The reward's success verdict against the ground-truth test, counted per 10 Hz step:
    ``true_positive`` / ``false_positive`` / ``false_negative`` / ``true_negative``, and the
    false positives by the ground-truth label of the state the verdict was given on
    (``false_positive_by_kind``: :data:`~pakt_env.tasks.base.NEAR_MISS_LABELS` other than
    success; where the policy "succeeds" without inserting). ``counts`` is plain data (a run's
    checkpoint keeps it)."""

    CELLS = ("true_positive", "false_positive", "false_negative", "true_negative")

    def __init__(self, counts: dict | None = None):
        self.counts = {**dict.fromkeys(self.CELLS, 0), "false_positive_by_kind": {}}
        if counts:
            self.merge(counts)

    def add(self, verdict: bool, truth: bool, label: str) -> None:
        cell = ("true_" if verdict == truth else "false_") + ("positive" if verdict else "negative")
        self.counts[cell] += 1
        if verdict and not truth:
            kinds = self.counts["false_positive_by_kind"]
            kinds[label] = kinds.get(label, 0) + 1

    def merge(self, counts: dict) -> None:
        for cell in self.CELLS:
            self.counts[cell] += counts[cell]
        kinds = self.counts["false_positive_by_kind"]
        for label, n in counts["false_positive_by_kind"].items():
            kinds[label] = kinds.get(label, 0) + n

    def report(self) -> dict:
        """The counts with ``steps``, ``precision`` and ``recall`` (None where undefined)."""
        c = self.counts
        predicted, actual = c["true_positive"] + c["false_positive"], c["true_positive"] + c["false_negative"]
        return {**c, "false_positive_by_kind": dict(c["false_positive_by_kind"]),
                "steps": sum(c[cell] for cell in self.CELLS),
                "precision": c["true_positive"] / predicted if predicted else None,
                "recall": c["true_positive"] / actual if actual else None}


def save_classifier(model: SuccessClassifier, path: str | Path, meta: dict) -> Path:
    """Head and pooling weights; the frozen encoder too unless it came from ``encoder_weights``
    (a random encoder must be saved to reproduce the classifier)."""
    keep_encoder = not meta.get("encoder_weights")
    state = {k: v for k, v in model.state_dict().items() if keep_encoder or not k.startswith("encoder.")}
    buf = io.BytesIO()
    torch.save({"state": state, "meta": {**meta, "image_size": model.image_size}}, buf)
    return atomic_write_bytes(path, buf.getvalue())


def classifier_reward(path: str | Path, device: str | torch.device = "cpu") -> tuple[ClassifierReward, int]:
    """The ``reward_fn`` of a saved classifier (``sigmoid(f(o)) > `` its threshold), evaluated on
    ``device``, and the image size [px] it was trained on."""
    model, meta = load_classifier(path)
    return ClassifierReward(model.to(device), meta["threshold"]), meta["image_size"]


def load_classifier(path: str | Path, encoder_weights: str | None = None) -> tuple[SuccessClassifier, dict]:
    """A classifier saved by :func:`save_classifier` and its ``meta`` (threshold, image size)."""
    path = Path(path)
    if not path.is_file():
        raise MissingFileError(f"no classifier at {path} (pakt-train-classifier writes classifier.pt)")
    try:
        blob = torch.load(path, map_location="cpu", weights_only=True)
        meta, state = blob["meta"], blob["state"]
        image_size = meta["image_size"]
    except (KeyError, TypeError, RuntimeError, EOFError, pickle.UnpicklingError) as err:
        raise ConfigError(f"{path} is not a PAKT classifier of this version ({err})") from None
    weights = encoder_weights or meta.get("encoder_weights")
    model = SuccessClassifier(image_size, weights)
    missing, unexpected = model.load_state_dict(state, strict=False)
    if unexpected or any(not k.startswith("encoder.") for k in missing) or (missing and not weights):
        raise ConfigError(f"{path}: classifier state does not match "
                          f"(missing {missing[:3]}, unexpected {unexpected[:3]})")
    return model.eval(), meta

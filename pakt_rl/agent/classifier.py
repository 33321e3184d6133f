"""Learned success classifier (paper appendix "Reward and Success Classification").

Model: the frozen ResNet-10 on each wrist camera, spatial learned embeddings (8 per channel)
into a 256-d bottleneck per camera, a two-layer MLP head to one logit; binary cross-entropy,
Adam 3e-4, 100 iterations; reward ``sigmoid(f(o)) > 0.85``. The encoder is frozen, so its
feature maps are computed once per image and cached for training.

The training frames and their labels come from :mod:`pakt_rl.data.classifier_frames`.
"""

from __future__ import annotations

import io
import pickle
from pathlib import Path

import numpy as np
import torch
from torch import nn

from pakt_env.envs.pakt_env import CAMERAS
from pakt_env.errors import ConfigError, MissingFileError
from pakt_env.io import atomic_write_bytes
from pakt_env.tasks.base import NEAR_MISS_LABELS
from pakt_rl.agent.encoders import FrozenEncoder, SpatialLearnedEmbeddings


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

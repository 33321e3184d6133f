"""Actor and critic networks of the RLPD agent (paper table "Actor, critic, and optimization
details"): MLPs [256, 256] with LayerNorm and tanh, a tanh-squashed Gaussian policy with an
``exp``-parameterized standard deviation clamped to [1e-5, 5], and an ensemble of critics.

Each network owns its observation features (HIL-SERL's ``EncodingWrapper``): the state vector
itself (``obs=state``), or, with pixels, the frozen ResNet-10 maps of every camera pooled by the
network's own spatial learned embeddings (256 each) next to the state through its own small
proprioception layer (64, LayerNorm, tanh). The frozen ResNet runs outside the networks (see
:class:`pakt_rl.agent.rlpd.RLPDAgent`), so actor and critic share its maps.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from tensordict import TensorDict
from torch import nn
from torchrl.modules import TanhNormal

from pakt_rl.agent.encoders import SpatialLearnedEmbeddings

Observation = torch.Tensor | TensorDict  # (B, state_dim) or {"state": (B, d), "maps": (B, n_cam, C, h, w)}
LOG_2, HALF_LOG_2PI = math.log(2.0), 0.5 * math.log(2.0 * math.pi)


def pixel_observation(state: torch.Tensor, maps: torch.Tensor) -> TensorDict:
    """The pixel networks' input: state (B, d) and frozen-encoder maps (B, n_cam, C, h, w)."""
    return TensorDict({"state": state, "maps": maps}, batch_size=state.shape[:1])


def mlp(in_dim: int, hidden: tuple[int, ...], out_dim: int | None = None) -> nn.Sequential:
    """Linear -> LayerNorm -> tanh per hidden layer, then an optional linear head."""
    layers: list[nn.Module] = []
    for h in hidden:
        layers += [nn.Linear(in_dim, h), nn.LayerNorm(h), nn.Tanh()]
        in_dim = h
    if out_dim is not None:
        layers.append(nn.Linear(in_dim, out_dim))
    return nn.Sequential(*layers)


class StateFeatures(nn.Module):
    """The state vector (B, state_dim) as it is."""

    def __init__(self, state_dim: int):
        super().__init__()
        self.out_dim = state_dim

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return obs


class PixelFeatures(nn.Module):
    """``[SLE_1(maps_1), ..., SLE_n(maps_n), tanh(LN(W s))]`` from frozen encoder maps
    (B, n_cam, C, h, w) and the state (B, state_dim)."""

    def __init__(self, state_dim: int, n_cameras: int, map_shape: tuple[int, int, int],
                 num_spatial_blocks: int = 8, bottleneck: int = 256, proprio_dim: int = 64):
        super().__init__()
        self.pools = nn.ModuleList([SpatialLearnedEmbeddings(*map_shape, num_spatial_blocks, bottleneck)
                                    for _ in range(n_cameras)])
        self.proprio = nn.Sequential(nn.Linear(state_dim, proprio_dim), nn.LayerNorm(proprio_dim), nn.Tanh())
        self.out_dim = n_cameras * bottleneck + proprio_dim

    def forward(self, obs: TensorDict) -> torch.Tensor:
        maps = obs["maps"]
        return torch.cat([pool(maps[:, i]) for i, pool in enumerate(self.pools)] + [self.proprio(obs["state"])], dim=-1)


class TanhGaussianActor(nn.Module):
    """``pi(a | o)``: Gaussian in pre-squash space, ``a = tanh(u)`` in [-1, 1]^|A|."""

    def __init__(self, features: nn.Module, act_dim: int, hidden=(256, 256), std_min=1e-5, std_max=5.0):
        super().__init__()
        self.features = features
        self.body = mlp(features.out_dim, hidden)
        self.mean = nn.Linear(hidden[-1], act_dim)
        self.log_std = nn.Linear(hidden[-1], act_dim)
        self.log_std_min, self.log_std_max = math.log(std_min), math.log(std_max)

    def distribution(self, obs: Observation) -> TanhNormal:
        h = self.body(self.features(obs))
        log_std = self.log_std(h).clamp(self.log_std_min, self.log_std_max)
        return TanhNormal(self.mean(h), log_std.exp(), upscale=1.0)

    def sample(self, obs: Observation) -> tuple[torch.Tensor, torch.Tensor]:
        """Reparameterized action ``a = tanh(mu + sigma eps)`` and its log-probability
        ``log N(u; mu, sigma) - sum log(1 - tanh(u)^2)``, the tanh term in its stable form
        ``2 (log 2 - u - softplus(-2u))``: what :meth:`distribution`'s ``rsample`` and
        ``log_prob`` give (the same noise draw), in a few tensor ops instead of a transformed
        distribution per call (the update samples four times per gradient step)."""
        h = self.body(self.features(obs))
        mean = self.mean(h)
        log_std = self.log_std(h).clamp(self.log_std_min, self.log_std_max)
        eps = torch.empty_like(mean).normal_()
        u = mean + log_std.exp() * eps
        log_prob = (-0.5 * eps.square() - log_std - HALF_LOG_2PI - 2.0 * (LOG_2 - u - F.softplus(-2.0 * u))).sum(-1)
        return torch.tanh(u), log_prob

    @torch.no_grad()
    def act(self, obs: Observation, deterministic: bool = False) -> torch.Tensor:
        dist = self.distribution(obs)
        return dist.deterministic_sample if deterministic else dist.sample()


class CriticEnsemble(nn.Module):
    """``n`` critics ``Q_i(o, a)`` on one shared feature module (as HIL-SERL shares the critic
    encoder across its ensemble); returns (n, batch)."""

    def __init__(self, features: nn.Module, act_dim: int, n: int = 2, hidden=(256, 256)):
        super().__init__()
        self.features = features
        self.critics = nn.ModuleList([mlp(features.out_dim + act_dim, hidden, 1) for _ in range(n)])

    def forward(self, obs: Observation, action: torch.Tensor) -> torch.Tensor:
        x = torch.cat([self.features(obs), action], dim=-1)
        return torch.stack([q(x).squeeze(-1) for q in self.critics])

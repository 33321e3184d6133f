"""Actor and critic networks of the RLPD agent (paper table "Actor, critic, and optimization
details"): MLPs [256, 256] with LayerNorm and tanh, a tanh-squashed Gaussian policy with an
``exp``-parameterized standard deviation clamped to [1e-5, 5], and an ensemble of critics."""

from __future__ import annotations

import torch
from torch import nn
from torchrl.modules import TanhNormal


def mlp(in_dim: int, hidden: tuple[int, ...], out_dim: int | None = None) -> nn.Sequential:
    """Linear -> LayerNorm -> tanh per hidden layer, then an optional linear head."""
    layers: list[nn.Module] = []
    for h in hidden:
        layers += [nn.Linear(in_dim, h), nn.LayerNorm(h), nn.Tanh()]
        in_dim = h
    if out_dim is not None:
        layers.append(nn.Linear(in_dim, out_dim))
    return nn.Sequential(*layers)


class TanhGaussianActor(nn.Module):
    """``pi(a | s)``: Gaussian in pre-squash space, ``a = tanh(u)`` in [-1, 1]^|A|."""

    def __init__(self, obs_dim: int, act_dim: int, hidden=(256, 256), std_min=1e-5, std_max=5.0):
        super().__init__()
        self.body = mlp(obs_dim, hidden)
        self.mean = nn.Linear(hidden[-1], act_dim)
        self.log_std = nn.Linear(hidden[-1], act_dim)
        self.log_std_min, self.log_std_max = float(torch.log(torch.tensor(std_min))), float(torch.log(torch.tensor(std_max)))

    def distribution(self, obs: torch.Tensor) -> TanhNormal:
        h = self.body(obs)
        log_std = self.log_std(h).clamp(self.log_std_min, self.log_std_max)
        return TanhNormal(self.mean(h), log_std.exp(), upscale=1.0)

    def sample(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Reparameterized action and its log-probability (with the tanh correction)."""
        dist = self.distribution(obs)
        action = dist.rsample()
        return action, dist.log_prob(action)

    @torch.no_grad()
    def act(self, obs: torch.Tensor, deterministic: bool = False) -> torch.Tensor:
        dist = self.distribution(obs)
        return dist.deterministic_sample if deterministic else dist.sample()


class CriticEnsemble(nn.Module):
    """``n`` independent critics ``Q_i(s, a)``; returns (n, batch)."""

    def __init__(self, obs_dim: int, act_dim: int, n: int = 2, hidden=(256, 256)):
        super().__init__()
        self.critics = nn.ModuleList([mlp(obs_dim + act_dim, hidden, 1) for _ in range(n)])

    def forward(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        x = torch.cat([obs, action], dim=-1)
        return torch.stack([q(x).squeeze(-1) for q in self.critics])

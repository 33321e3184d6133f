"""The acting side's view of an agent: raw env observation dict -> normalized action.

``observe`` builds the stored observation fields once per frame (state vector, and the wrist
images or, with cached image features, their frozen-encoder maps), so the same fields feed the
actor and the replay buffer without encoding a frame twice. ``actor`` may be a copy of the
agent's actor (the acting side's published weights); ``stores=False`` (evaluation: nothing is
stored) skips the cached crops, which only updates use.
"""

from __future__ import annotations

import numpy as np
import torch
from tensordict import TensorDict

from pakt_env.errors import ConfigError
from pakt_rl.agent.rlpd import RLPDAgent
from pakt_rl.agent.transitions import ObservationFields


class Policy:
    def __init__(self, agent: RLPDAgent, fields: ObservationFields, actor: torch.nn.Module | None = None,
                 stores: bool = True):
        if bool(agent.cameras) != fields.pixels:
            raise ConfigError(f"agent has {agent.cameras} cameras but the observation fields "
                             f"{'include' if fields.pixels else 'exclude'} pixels")
        self.agent, self.fields, self.stores = agent, fields, stores
        self.actor = agent.actor if actor is None else actor

    def observe(self, obs: dict) -> TensorDict:
        """Stored observation fields of one env observation."""
        return self.agent.storable(self.fields(obs).unsqueeze(0), crops=self.stores)[0]

    def act(self, observed: TensorDict, deterministic: bool = False) -> np.ndarray:
        """Action (6,) in [-1, 1] from :meth:`observe`'s fields."""
        action = self.actor.act(self.agent.observation(observed.unsqueeze(0)), deterministic=deterministic)
        return action[0].cpu().numpy()

    def __call__(self, obs: dict, deterministic: bool = False) -> np.ndarray:
        return self.act(self.observe(obs), deterministic)

    @torch.no_grad()
    def value(self, obs: dict) -> float:
        """``V(o) = mean_i Q_i(o, mu(o))``: the critic ensemble's mean value of the actor's
        deterministic action at one env observation (the agent's critic, not a published copy)."""
        net_obs = self.agent.observation(self.observe(obs).unsqueeze(0))
        action = self.agent.actor.act(net_obs, deterministic=True)
        return float(self.agent.critic(net_obs, action).mean())

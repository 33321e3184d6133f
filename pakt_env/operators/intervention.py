"""When a (simulated) operator takes over during training, and when it hands back.

Take over when the policy leaves a corridor around the approach-align-insert path, stalls
(no progress toward the goal for a while), or pushes too hard on the environment; hand back
once the correction is done: the part aligned and started into the hole, on the path, after at
least ``min_takeover_steps``; the policy then finishes the insertion itself. Decisions are made
once per 10 Hz step from the measured TCP pose and the
estimated external force, i.e. what a human supervisor sees and feels.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from pakt_env.config import build_dataclass, load_config, merge
from pakt_env.operators.simulated import InsertionPath
from pakt_env.tasks.base import InsertionTask


@dataclass(frozen=True)
class InterventionRule:
    """Thresholds (values: ``conf/supervisor/default.yaml``): ``corridor`` [m] around the path;
    ``stall_steps`` steps without ``min_progress`` [m] toward the goal; ``max_force`` [N] on the
    estimated contact force; hand back within ``corridor * handback_fraction`` of the path once
    the part has entered the hole, and not before ``min_takeover_steps`` steps."""

    corridor: float
    stall_steps: int
    min_progress: float
    max_force: float
    handback_fraction: float
    min_takeover_steps: int

    @classmethod
    def load(cls, name: str = "default", overrides: Mapping[str, Any] | None = None) -> InterventionRule:
        """``conf/supervisor/<name>.yaml`` with overrides (unknown keys and wrong types are errors)."""
        return build_dataclass(cls, merge(load_config(f"supervisor/{name}"), overrides, "supervisor"), "supervisor")


def _segment_distance(x: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    ab = b - a
    t = np.clip((x - a) @ ab / max(ab @ ab, 1e-12), 0.0, 1.0)
    return float(np.linalg.norm(x - (a + t * ab)))


class InterventionMonitor:
    """Tracks one episode; :meth:`update` returns whether the operator intervenes this step."""

    def __init__(self, task: InsertionTask, rule: InterventionRule | None = None):
        self.rule = rule or InterventionRule.load()
        self.path = InsertionPath(task)
        self.intervening = False
        self.reason: str | None = None
        self._start = None
        self._best = np.inf
        self._since_progress = 0
        self._takeover_steps = 0

    def reset(self, p_start: np.ndarray) -> None:
        """New episode starting at TCP position ``p_start``."""
        self.path.reset()
        self._start = np.asarray(p_start, dtype=float).copy()
        self.intervening, self.reason = False, None
        self._best, self._since_progress = np.inf, 0

    def path_distance(self, p: np.ndarray) -> float:
        """Distance [m] from the polyline start -> hover point -> goal."""
        return min(_segment_distance(p, self._start, self.path.hover_p),
                   _segment_distance(p, self.path.hover_p, self.path.goal_p))

    def update(self, p: np.ndarray, R: np.ndarray, force_estimate: np.ndarray) -> bool:
        rule = self.rule
        off_path = self.path_distance(p)
        to_goal = float(np.linalg.norm(p - self.path.goal_p))
        if to_goal < self._best - rule.min_progress:
            self._best, self._since_progress = to_goal, 0
        else:
            self._since_progress += 1
        self.path.target(p, R)  # updates the aligned ("inserting") state
        if self.intervening:
            self._takeover_steps += 1
            if (off_path < rule.handback_fraction * rule.corridor and self.path.entered(p)
                    and self._takeover_steps >= rule.min_takeover_steps):
                self.intervening, self.reason = False, None
                self._best, self._since_progress = to_goal, 0
        else:
            if off_path > rule.corridor:
                self.reason = "corridor"
            elif self._since_progress >= rule.stall_steps:
                self.reason = "stall"
            elif np.linalg.norm(force_estimate[:3]) > rule.max_force:
                self.reason = "force"
            self.intervening = self.reason is not None
            self._takeover_steps = 0
        return self.intervening

"""When a (simulated) supervisor takes over during training, and when it hands back.

Decisions are made once per 10 Hz step from task state only: the TCP pose, the episode's
elapsed steps and the ground-truth contact force between part/robot and the environment. No
controller's own force estimate enters, so the same task states give the same decisions under
every controller (the baseline's clipped C5 and the PAKT stack reach different *estimates* in
the same contact). Triggers (``reason``):

* ``corridor``: the TCP is farther than ``corridor`` from the approach-align-insert path;
* ``stall``: no ``min_progress`` toward the goal for ``stall_steps`` steps;
* ``time``: the episode has used ``time_budget_factor`` times the operator's own mean
  demonstration time (stays active to the end of the episode);
* ``unsafe``: the contact force exceeded ``max_contact_force`` for ``unsafe_steps`` steps in a row.

Hand back as soon as no trigger is active (the corridor with hysteresis: within
``handback_fraction * corridor``; the stall cleared once the part has made progress since the
take-over), after at least ``min_takeover_steps`` steps. ``takeovers`` counts the intervention
events of the episode.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from pakt_env.config import build_with_overrides, load_config
from pakt_env.errors import ConfigError
from pakt_env.operators.simulated import InsertionPath
from pakt_env.tasks.base import InsertionTask


@dataclass(frozen=True)
class InterventionRule:
    """Thresholds (values and meaning: ``conf/supervisor/default.yaml``); lengths in m,
    forces in N, times in 10 Hz steps or multiples of the mean demonstration time."""

    corridor: float
    handback_fraction: float
    stall_steps: int
    min_progress: float
    time_budget_factor: float
    max_contact_force: float
    unsafe_steps: int
    min_takeover_steps: int

    def __post_init__(self):
        if not (self.corridor > 0 and 0 < self.handback_fraction <= 1 and self.min_progress >= 0
                and self.time_budget_factor > 0 and self.max_contact_force > 0):
            raise ConfigError(f"invalid supervisor thresholds: {self}")
        if min(self.stall_steps, self.unsafe_steps, self.min_takeover_steps) < 1:
            raise ConfigError("supervisor step counts must be >= 1")

    @classmethod
    def load(cls, name: str = "default", overrides: Mapping[str, Any] | None = None) -> InterventionRule:
        """``conf/supervisor/<name>.yaml`` with overrides (unknown keys and wrong types are errors)."""
        return build_with_overrides(cls, load_config(f"supervisor/{name}"), overrides, "supervisor")


def _segment_distance(x: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    ab = b - a
    t = np.clip((x - a) @ ab / max(ab @ ab, 1e-12), 0.0, 1.0)
    return float(np.linalg.norm(x - (a + t * ab)))


TAKEOVER_REASONS = ("unsafe", "time", "corridor", "stall")  # the rules, in the order they are checked


class InterventionMonitor:
    """Tracks one episode; :meth:`update` returns whether the operator intervenes this step."""

    def __init__(self, task: InsertionTask, rule: InterventionRule | None = None):
        self.rule = rule or InterventionRule.load()
        self.path = InsertionPath(task)
        self.time_budget_steps: int | None = None  # set from the operator's demonstrations
        self.intervening = False
        self.reason: str | None = None
        self.takeovers = 0
        self._start = None
        self._best = np.inf
        self._since_progress = 0
        self._takeover_steps = 0
        self._steps = 0
        self._unsafe = 0

    def set_demo_time(self, mean_demo_steps: float) -> None:
        """The operator's own mean demonstration length [10 Hz steps]: the time budget."""
        self.time_budget_steps = int(round(self.rule.time_budget_factor * mean_demo_steps))

    def reset(self, p_start: np.ndarray) -> None:
        """New episode starting at TCP position ``p_start``."""
        self.path.reset()
        self._start = np.asarray(p_start, dtype=float).copy()
        self.intervening, self.reason, self.takeovers = False, None, 0
        self._best, self._since_progress, self._steps, self._unsafe = np.inf, 0, 0, 0

    def path_distance(self, p: np.ndarray) -> float:
        """Distance [m] from the polyline start -> hover point -> goal."""
        return min(_segment_distance(p, self._start, self.path.hover_p),
                   _segment_distance(p, self.path.hover_p, self.path.goal_p))

    def _trigger(self, off_path: float, corridor: float, stall_steps: int) -> str | None:
        if self._unsafe >= self.rule.unsafe_steps:
            return "unsafe"
        if self.time_budget_steps is not None and self._steps > self.time_budget_steps:
            return "time"
        if off_path > corridor:
            return "corridor"
        if self._since_progress >= stall_steps:
            return "stall"
        return None

    def update(self, p: np.ndarray, R: np.ndarray, contact_force: float) -> bool:
        """One step: TCP pose ``(p, R)`` (base frame) and the ground-truth contact force [N]."""
        rule = self.rule
        self._steps += 1
        self._unsafe = self._unsafe + 1 if contact_force > rule.max_contact_force else 0
        to_goal = float(np.linalg.norm(p - self.path.goal_p))
        if to_goal < self._best - rule.min_progress:
            self._best, self._since_progress = to_goal, 0
        else:
            self._since_progress += 1
        self.path.target(p, R)  # updates the aligned ("inserting") state
        off_path = self.path_distance(p)
        if self.intervening:
            self._takeover_steps += 1
            # Cleared: back near the path, under the force limit, within time, and progress made
            # since the take-over (the stall counter restarted below it).
            if (self._takeover_steps >= rule.min_takeover_steps
                    and self._trigger(off_path, rule.handback_fraction * rule.corridor, self._takeover_steps) is None):
                self.intervening, self.reason = False, None
        else:
            self.reason = self._trigger(off_path, rule.corridor, rule.stall_steps)
            if self.reason is not None:
                self.intervening, self._takeover_steps = True, 0
                self.takeovers += 1
                self._since_progress = 0
        return self.intervening

"""Torque safety layer: the last check before a torque reaches the robot.

* A non-finite command is refused: the layer sends the hold torque instead (joint damping plus
  gravity where the controller owns gravity), counts the fault and keeps its message.
* Per-joint torque-rate limit (Franka: 1000 Nm/s, i.e. 1 Nm per 1 ms tick) relative to the torque
  sent at the previous tick, then the joint torque limits (87, 87, 87, 87, 12, 12, 12 Nm).
The output is always finite and within the limits.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from pakt_env.robot.params import RobotParams


@njit(cache=True)
def _filter(tau, tau_hold, last, max_step, limit):
    """Hold-on-non-finite, rate limit around ``last``, clip to ``limit``; updates ``last``.
    Returns whether ``tau`` was refused."""
    refused = not np.all(np.isfinite(tau))
    if refused:
        tau = tau_hold if np.all(np.isfinite(tau_hold)) else np.zeros(7)
    for i in range(7):
        last[i] = min(max(tau[i], last[i] - max_step, -limit[i]), last[i] + max_step, limit[i])
    return refused


class TorqueSafetyLayer:
    """Filters joint torque commands (7,) [Nm] tick by tick."""

    def __init__(self, robot: RobotParams):
        self.limit = robot.joint_torque_limit.copy()
        self.max_step = robot.torque_rate_limit * robot.control_dt
        self.last = np.zeros(7)
        self.faults = 0
        self.last_fault: str | None = None

    def reset(self, tau_now: np.ndarray) -> None:
        """Start from the torque the robot applies now (e.g. gravity), clearing faults."""
        self.last[:] = np.clip(np.nan_to_num(tau_now), -self.limit, self.limit)
        self.faults = 0
        self.last_fault = None

    def apply(self, tau: np.ndarray, tau_hold: np.ndarray) -> np.ndarray:
        """Safe version of ``tau``; ``tau_hold`` replaces a non-finite command."""
        if tau.shape != (7,):
            raise ValueError(f"joint torque must have shape (7,), got {tau.shape}")
        if _filter(tau, tau_hold, self.last, self.max_step, self.limit):
            self.faults += 1
            self.last_fault = f"non-finite torque command {tau}; sent the hold torque instead"
        return self.last.copy()

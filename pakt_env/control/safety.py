"""Torque safety layer: the last check before a torque reaches the robot.

* The command is the controller torque plus the gravity torque the controller must add (zero
  when the robot compensates gravity itself).
* A non-finite command is refused: the layer sends the hold torque instead (joint damping plus
  that gravity torque), counts the fault and keeps its message.
* Per-joint torque-rate limit (Franka: 1000 Nm/s, i.e. 1 Nm per 1 ms tick) relative to the torque
  sent at the previous tick, then the joint torque limits (87, 87, 87, 87, 12, 12, 12 Nm).
The output is always finite and within the limits.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from pakt_env.control.packing import packed, packed_fields, part, scalar, spans
from pakt_env.errors import ConfigError
from pakt_env.robot.params import RobotParams


@njit(cache=True)
def _filter(tau, dq, gravity, hold_damping, last, max_step, limit):
    """``tau + gravity``, or the hold torque ``gravity - D dq`` if that is not finite; rate
    limit around ``last``, clip to ``limit``; updates ``last``. Returns whether it refused."""
    cmd = tau + gravity
    refused = not np.all(np.isfinite(cmd))
    if refused:
        cmd = gravity - hold_damping * dq
        if not np.all(np.isfinite(cmd)):
            cmd = np.zeros(7)
    for i in range(7):
        last[i] = min(max(cmd[i], last[i] - max_step, -limit[i]), last[i] + max_step, limit[i])
    return refused


# The packed parameters: joint torque limits (7) [Nm], hold damping [Nm s/rad], torque step per tick [Nm].
TORQUE_LIMIT, HOLD_DAMPING, MAX_STEP, PARAMS_SIZE = spans(7, 1, 1)


@njit(cache=True)
def safety_filter(params, last, tau, dq, gravity):
    """:func:`_filter` with the packed ``params`` of a :class:`TorqueSafetyLayer`."""
    return _filter(tau, dq, gravity, scalar(params, HOLD_DAMPING), last, scalar(params, MAX_STEP),
                   part(params, TORQUE_LIMIT))


class TorqueSafetyLayer:
    """Filters joint torque commands (7,) [Nm] tick by tick."""

    def __init__(self, robot: RobotParams, *, state_storage: np.ndarray | None = None,
                 params_storage: np.ndarray | None = None):
        """``state_storage`` holds :attr:`last`, the torque sent at the previous tick."""
        self.limit = robot.joint_torque_limit.copy()
        self.hold_damping = float(robot.hold_damping)
        self.max_step = robot.torque_rate_limit * robot.control_dt
        self.params = packed_fields(PARAMS_SIZE, {TORQUE_LIMIT: self.limit, HOLD_DAMPING: self.hold_damping,
                                                  MAX_STEP: self.max_step}, params_storage, "safety parameters")
        self.last = packed(np.zeros(7), state_storage, "safety state")
        self.faults = 0
        self.last_fault: str | None = None

    def reset(self, tau_now: np.ndarray) -> None:
        """Start from the torque the robot applies now (e.g. gravity), clearing faults."""
        self.last[:] = np.clip(np.nan_to_num(tau_now), -self.limit, self.limit)
        self.faults = 0
        self.last_fault = None

    def record_refusal(self, tau: np.ndarray) -> None:
        """Count a refused (non-finite) command ``tau``."""
        self.faults += 1
        self.last_fault = f"non-finite torque command {tau}; sent the hold torque instead"

    def apply(self, tau: np.ndarray, dq: np.ndarray, gravity: np.ndarray) -> np.ndarray:
        """Safe joint torque (7,) for the controller torque ``tau``, joint velocity ``dq`` and
        the ``gravity`` torque the command must include."""
        if tau.shape != (7,):
            raise ConfigError(f"joint torque must have shape (7,), got {tau.shape}")
        if safety_filter(self.params, self.last, tau, dq, gravity):
            self.record_refusal(tau)
        return self.last.copy()

"""External-wrench estimation from joint signals (generalized-momentum observer, De Luca).

``r = K_O (M dq - p_0 - int (tau_m + C^T dq - g + r) dt)`` converges to ``tau_ext`` with the
first-order bandwidth ``K_O``; ``tau_m`` is the torque the motors applied (gravity included).
The TCP wrench follows from the dynamically consistent inverse ``F = Lam J M^-1 tau_ext``,
exact for ``tau_ext = J^T F``. Sign: ``F`` is the wrench the environment (or the operator's hand)
exerts *on* the robot at the TCP, base axes, ``[f; m]`` — the opposite of libfranka's
``O_F_ext_hat_K``. Like the real robot, the observer cannot tell hand from contact forces.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from pakt_env.control.linalg import mv
from pakt_env.robot.model import RobotDynamics


@njit(cache=True)
def _observer_step(M, C, g, dq, tau_m, p0, integral, r, gain, dt, Lam, JM_inv):
    integral += (tau_m + mv(C.T, dq) - g + r) * dt
    r[:] = gain * (mv(M, dq) - p0 - integral)
    return mv(Lam, mv(JM_inv, r))


class MomentumObserver:
    """Estimates ``tau_ext`` (7,) [Nm] and the TCP wrench (6,) [N, Nm] once per tick."""

    def __init__(self, gain: float, dt: float):
        if not gain > 0:
            raise ValueError(f"observer gain must be positive, got {gain}")
        self.gain = float(gain)
        self.dt = float(dt)
        self.p0 = np.zeros(7)
        self.integral = np.zeros(7)
        self.tau_ext = np.zeros(7)
        self.wrench = np.zeros(6)

    def reset(self, dyn: RobotDynamics) -> None:
        """Start with zero estimate at the current momentum."""
        self.p0[:] = dyn.M @ dyn.dq
        self.integral[:] = 0.0
        self.tau_ext[:] = 0.0
        self.wrench = np.zeros(6)

    def update(self, dyn: RobotDynamics, tau_motor: np.ndarray) -> np.ndarray:
        """Advance with the motor torque applied over the last tick; return the TCP wrench
        estimate ``Lam J M^-1 tau_ext`` (also kept in :attr:`wrench`)."""
        self.wrench = _observer_step(dyn.M, dyn.C, dyn.g, dyn.dq, tau_motor, self.p0, self.integral,
                                     self.tau_ext, self.gain, self.dt, dyn.Lam, dyn.JM_inv)
        return self.wrench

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
from pakt_env.control.packing import packed, part, spans
from pakt_env.errors import ConfigError
from pakt_env.robot.model import RobotDynamics

# The packed state: initial momentum p0 (7), the integral (7), tau_ext (7) [Nm], TCP wrench (6) [N, Nm].
P0, INTEGRAL, TAU_EXT, WRENCH, STATE_SIZE = spans(7, 7, 7, 6)


@njit(cache=True)
def observer_step(state, gain, dt, M, C, g, dq, tau_m, Lam, JM_inv):
    """Advance the packed ``state`` one tick with the motor torque ``tau_m`` applied over it."""
    p0, integral, r = part(state, P0), part(state, INTEGRAL), part(state, TAU_EXT)
    integral += (tau_m + mv(C.T, dq) - g + r) * dt
    r[:] = gain * (mv(M, dq) - p0 - integral)
    part(state, WRENCH)[:] = mv(Lam, mv(JM_inv, r))


class MomentumObserver:
    """Estimates ``tau_ext`` (7,) [Nm] and the TCP wrench (6,) [N, Nm] once per tick; the state
    (``p0``, ``integral``, ``tau_ext``, ``wrench``) is views into one array, :attr:`state`."""

    def __init__(self, gain: float, dt: float, state_storage: np.ndarray | None = None):
        if not gain > 0:
            raise ConfigError(f"observer gain must be positive, got {gain}")
        self.gain = float(gain)
        self.dt = float(dt)
        self.state = packed(np.zeros(STATE_SIZE), state_storage, "observer state")
        self.p0, self.integral = part(self.state, P0), part(self.state, INTEGRAL)
        self.tau_ext, self.wrench = part(self.state, TAU_EXT), part(self.state, WRENCH)

    def reset(self, dyn: RobotDynamics) -> None:
        """Start with zero estimate at the current momentum."""
        self.state[:] = 0.0
        self.p0[:] = dyn.M @ dyn.dq

    def update(self, dyn: RobotDynamics, tau_motor: np.ndarray) -> np.ndarray:
        """Advance with the motor torque applied over the last tick; return the TCP wrench
        estimate ``Lam J M^-1 tau_ext`` (:attr:`wrench`, overwritten by the next update)."""
        observer_step(self.state, self.gain, self.dt, dyn.M, dyn.C, dyn.g, dyn.dq, tau_motor, dyn.Lam, dyn.JM_inv)
        return self.wrench

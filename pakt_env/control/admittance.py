"""Admittance controller: maps the estimated external wrench to a desired motion.

``a_ad = M_a^-1 (f_ext - D_a v_ad - K_a e_ad)`` with ``e_ad = Log(T_ad T_EE^-1)`` (pose error at
the TCP, see :mod:`pakt_env.control.lie`), twist integrated per tick and the pose moved with the
exponential map. The admittance twist is bounded by the reference generator's velocity limits,
so the virtual pose cannot run away from the limited reference while the operator pushes.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from pakt_env.control.lie import exp3, pose_error
from pakt_env.control.limits import MotionLimits
from pakt_env.control.linalg import mm
from pakt_env.control.packing import MOTION_SIZE, motion, packed, packed_fields, part, scalar, spans
from pakt_env.errors import ConfigError
from pakt_env.robot.params import as_vector


@njit(cache=True)
def _admittance_step(p, R, v, a, wrench, p_ee, R_ee, m_inv, d, k, dt, vmin, vmax):
    e = pose_error(p, R, p_ee, R_ee)
    a[:] = m_inv * (wrench - d * v - k * e)
    for i in range(6):
        v[i] = min(max(v[i] + a[i] * dt, vmin[i]), vmax[i])
    p += v[:3] * dt
    R[:, :] = mm(exp3(v[3:] * dt), R)


STATE_SIZE = MOTION_SIZE  # the virtual pose, twist and acceleration (packing.MOTION_*)
# The packed parameters: 1 / mass, damping, stiffness (6 each), tick dt [s], twist bounds (6 each).
INVERSE_MASS, DAMPING, STIFFNESS, DT, VEL_MIN, VEL_MAX, PARAMS_SIZE = spans(6, 6, 6, 1, 6, 6)


@njit(cache=True)
def admittance_step(state, params, wrench, p_ee, R_ee):
    """:func:`_admittance_step` on the packed ``state`` and ``params`` of an :class:`Admittance`."""
    p, R, v, a = motion(state)
    _admittance_step(p, R, v, a, wrench, p_ee, R_ee, part(params, INVERSE_MASS), part(params, DAMPING),
                     part(params, STIFFNESS), scalar(params, DT), part(params, VEL_MIN), part(params, VEL_MAX))


class Admittance:
    """Diagonal admittance ``(M_a, D_a, K_a)``, each (6,) in [kg | kg m^2], [N s/m | Nm s/rad],
    [N/m | Nm/rad]; state ``(p, R, v, a)`` in base axes at the TCP, views into :attr:`state`."""

    def __init__(self, mass, damping, stiffness, limits: MotionLimits, dt: float, *,
                 state_storage: np.ndarray | None = None, params_storage: np.ndarray | None = None):
        self.mass = as_vector("admittance mass", mass, 6, positive=True)
        self.damping = as_vector("admittance damping", damping, 6)
        self.stiffness = as_vector("admittance stiffness", stiffness, 6)
        if np.any(self.damping < 0) or np.any(self.stiffness < 0):
            raise ConfigError("admittance damping and stiffness must be non-negative")
        self.limits = limits
        self.dt = float(dt)
        self.params = packed_fields(PARAMS_SIZE, {
            INVERSE_MASS: 1.0 / self.mass, DAMPING: self.damping, STIFFNESS: self.stiffness, DT: self.dt,
            VEL_MIN: limits.vel_min, VEL_MAX: limits.vel_max}, params_storage, "admittance parameters")
        self.state = packed(np.zeros(STATE_SIZE), state_storage, "admittance state")
        self.p, self.R, self.v, self.a = motion(self.state)
        self.R[:, :] = np.eye(3)

    def reset(self, p: np.ndarray, R: np.ndarray) -> None:
        """Start at pose ``(p, R)`` with zero twist and acceleration (bumpless entry)."""
        self.p[:] = p
        self.R[:, :] = R
        self.v[:] = 0.0
        self.a[:] = 0.0

    def step(self, wrench: np.ndarray, p_ee: np.ndarray, R_ee: np.ndarray) -> None:
        """Advance one tick under the external ``wrench`` [N, Nm] acting on the robot at the TCP."""
        admittance_step(self.state, self.params, wrench, p_ee, R_ee)

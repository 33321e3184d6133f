"""Reference generator: third-order critically damped filter on SE(3) with limits.

``jerk = 3w (a_d - a) + 3w^2 (v_d - v) + w^3 e(T_d, T_ref)`` (triple pole at ``-w``), integrated
jerk -> acceleration -> twist -> pose once per controller tick. Limits are enforced at every
integration step, per base axis, with signed asymmetric velocity / acceleration bounds and a
symmetric jerk bound. The acceleration is also bounded so that the twist can be brought to its
limit with the available jerk (``a <= sqrt(2 j_max (v_max - v))``): the filter state never
leaves the limits and never winds up, so saturated moves do not overshoot.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from pakt_env.control.lie import exp3, pose_error
from pakt_env.control.limits import MotionLimits
from pakt_env.control.linalg import mm
from pakt_env.control.packing import MOTION_SIZE, motion, packed, packed_fields, part, scalar, spans
from pakt_env.errors import ConfigError

# Indices into the saturation counters: ticks on which any axis hit the bound.
SAT_VELOCITY, SAT_ACCELERATION, SAT_JERK = 0, 1, 2


@njit(cache=True)
def _reference_step(p, R, v, a, p_d, R_d, v_d, a_d, w, dt, vmin, vmax, amin, amax, jmax, sat):
    e = pose_error(p_d, R_d, p, R)
    jerk = 3.0 * w * (a_d - a) + 3.0 * w * w * (v_d - v) + w * w * w * e
    hit_v = hit_a = hit_j = False
    for i in range(6):
        a_new = a[i] + jerk[i] * dt
        # Window reachable with the jerk bound, inside the acceleration bound.
        lo = max(amin[i], a[i] - jmax[i] * dt)
        hi = min(amax[i], a[i] + jmax[i] * dt)
        if a_new < a[i] - jmax[i] * dt or a_new > a[i] + jmax[i] * dt:
            hit_j = True
        elif a_new < amin[i] or a_new > amax[i]:
            hit_a = True
        # Accelerations that keep the twist inside its bounds and brakeable with the jerk bound.
        hi_v = min((vmax[i] - v[i]) / dt, np.sqrt(2.0 * jmax[i] * max(vmax[i] - v[i], 0.0)))
        lo_v = max((vmin[i] - v[i]) / dt, -np.sqrt(2.0 * jmax[i] * max(v[i] - vmin[i], 0.0)))
        if a_new > hi_v or a_new < lo_v:
            hit_v = True
        a_new = min(max(a_new, lo_v), hi_v)
        a_new = min(max(a_new, lo), hi)
        a[i] = a_new
        v[i] = min(max(v[i] + a_new * dt, vmin[i]), vmax[i])
    p += v[:3] * dt
    R[:, :] = mm(exp3(v[3:] * dt), R)
    sat[SAT_VELOCITY] += hit_v
    sat[SAT_ACCELERATION] += hit_a
    sat[SAT_JERK] += hit_j


STATE_SIZE = MOTION_SIZE  # the reference pose, twist and acceleration (packing.MOTION_*)
# The packed parameters: bandwidth w [rad/s], tick dt [s], then the limits (6 each, base axes).
BANDWIDTH, DT, VEL_MIN, VEL_MAX, ACC_MIN, ACC_MAX, JERK_MAX, PARAMS_SIZE = spans(1, 1, 6, 6, 6, 6, 6)


@njit(cache=True)
def reference_step(state, params, p_d, R_d, v_d, a_d, sat):
    """:func:`_reference_step` on the packed ``state`` and ``params`` of a :class:`ReferenceGenerator`."""
    p, R, v, a = motion(state)
    _reference_step(p, R, v, a, p_d, R_d, v_d, a_d, scalar(params, BANDWIDTH), scalar(params, DT),
                    part(params, VEL_MIN), part(params, VEL_MAX), part(params, ACC_MIN), part(params, ACC_MAX),
                    part(params, JERK_MAX), sat)


class ReferenceGenerator:
    """Limited third-order reference on SE(3); state ``(p, R, v, a)`` in base axes at the TCP,
    views into one array (:attr:`state`; parameters packed in :attr:`params`).

    ``saturation`` counts, since the last :meth:`reset` or :meth:`take_saturation`, the ticks on
    which any axis hit the velocity, acceleration or jerk bound (in that order).
    """

    def __init__(self, bandwidth: float, limits: MotionLimits, dt: float, *, state_storage: np.ndarray | None = None,
                 params_storage: np.ndarray | None = None, saturation_storage: np.ndarray | None = None):
        if not bandwidth > 0 or not dt > 0:
            raise ConfigError(f"bandwidth and dt must be positive, got {bandwidth}, {dt}")
        self.bandwidth = float(bandwidth)
        self.limits = limits
        self.dt = float(dt)
        self.params = packed_fields(PARAMS_SIZE, {
            BANDWIDTH: self.bandwidth, DT: self.dt, VEL_MIN: limits.vel_min, VEL_MAX: limits.vel_max,
            ACC_MIN: limits.acc_min, ACC_MAX: limits.acc_max, JERK_MAX: limits.jerk_max}, params_storage,
            "reference parameters")
        self.state = packed(np.zeros(STATE_SIZE), state_storage, "reference state")
        self.p, self.R, self.v, self.a = motion(self.state)
        self.R[:, :] = np.eye(3)
        self.saturation = np.zeros(3, dtype=np.int64) if saturation_storage is None else saturation_storage
        self.saturation[:] = 0

    def reset(self, p: np.ndarray, R: np.ndarray) -> None:
        """Start at pose ``(p, R)`` with zero twist and acceleration."""
        self.p[:] = p
        self.R[:, :] = R
        self.v[:] = 0.0
        self.a[:] = 0.0
        self.saturation[:] = 0

    def step(self, p_d, R_d, v_d, a_d) -> None:
        """Advance one tick toward the desired pose, twist [m/s, rad/s] and acceleration."""
        reference_step(self.state, self.params, p_d, R_d, v_d, a_d, self.saturation)

    def take_saturation(self) -> np.ndarray:
        """Return and clear the saturation counters ``[velocity, acceleration, jerk]``."""
        counts = self.saturation.copy()
        self.saturation[:] = 0
        return counts

"""Workspace safety box: every commanded target pose is clipped to a per-task box (as HIL-SERL
clips every commanded pose to its task's ``ABS_POSE_LIMIT``), for every controller and for the
admittance's virtual pose in guide mode.

The box is stated about a centre pose ``(p_c, R_c)`` (the task's goal TCP pose): position
offsets ``p - p_c`` [m] and the rotation vector ``log(R R_c^T)`` [rad], both in base axes, each
component within ``[low, high]``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from pakt_env.control.lie import exp3, log3
from pakt_env.control.linalg import mm
from pakt_env.control.packing import matrix3, packed_fields, part, spans
from pakt_env.errors import ConfigError
from pakt_env.robot.params import as_vector

TOLERANCE = 1e-9  # [m, rad]: round-off of exp/log is not a violation


@njit(cache=True)
def clip_pose(p, R, p_c, R_c, lo, hi, clipped):
    """Clip ``(p, R)`` in place to the box; ``clipped`` (6,) marks the axes that were clipped.
    Returns whether any was."""
    any_clipped = False
    for i in range(3):
        d = p[i] - p_c[i]
        c = min(max(d, lo[i]), hi[i])
        clipped[i] = abs(c - d) > TOLERANCE
        if clipped[i]:
            p[i] = p_c[i] + c
        any_clipped |= clipped[i]
    r = log3(mm(R, R_c.T))
    rot_clipped = False
    for i in range(3):
        c = min(max(r[i], lo[3 + i]), hi[3 + i])
        clipped[3 + i] = abs(c - r[i]) > TOLERANCE
        rot_clipped |= clipped[3 + i]
        r[i] = c
    if rot_clipped:
        R[:, :] = mm(exp3(r), R_c)
    return any_clipped or rot_clipped


# The packed parameters: centre position (3) [m], centre rotation (9, row-major), low and high (6 each).
CENTER_P, CENTER_R, LOW, HIGH, PARAMS_SIZE = spans(3, 9, 6, 6)


@njit(cache=True)
def clip_to_box(p, R, params, clipped):
    """:func:`clip_pose` with the packed ``params`` of a :class:`WorkspaceBox`."""
    return clip_pose(p, R, part(params, CENTER_P), matrix3(params, CENTER_R), part(params, LOW), part(params, HIGH),
                     clipped)


class WorkspaceBox:
    """``low`` / ``high`` (6,): ``[dx, dy, dz (m); rx, ry, rz (rad)]`` about ``(p_c, R_c)``."""

    def __init__(self, center_p, center_R, low, high):
        self.center_p = as_vector("workspace centre", center_p, 3)
        self.center_R = np.asarray(center_R, dtype=float).reshape(3, 3)
        self.low = as_vector("workspace low", low, 6)
        self.high = as_vector("workspace high", high, 6)
        if np.any(self.low > 0) or np.any(self.high < 0):
            raise ConfigError(f"workspace box must contain its centre: low {self.low} <= 0 <= high {self.high}")
        self.params = packed_fields(PARAMS_SIZE, {CENTER_P: self.center_p, CENTER_R: self.center_R, LOW: self.low,
                                                  HIGH: self.high}, None, "workspace parameters")
        self.last_clipped = np.zeros(6, dtype=np.bool_)

    def clip(self, p: np.ndarray, R: np.ndarray) -> bool:
        """Clip ``(p, R)`` in place; :attr:`last_clipped` marks the clipped axes."""
        return bool(clip_to_box(p, R, self.params, self.last_clipped))

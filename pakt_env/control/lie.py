"""SO(3) / pose helpers shared by every controller block (numba-compiled, pure numpy).

Conventions used throughout ``pakt_env.control``:

* A pose is ``(p, R)``: TCP position ``p`` (3,) [m] and rotation ``R`` (3, 3) of the TCP frame,
  both expressed in the base (world) frame.
* A twist / wrench is ``[v; w]`` (linear first), expressed at the TCP point in base-aligned axes
  (Pinocchio's ``LOCAL_WORLD_ALIGNED``).
* The pose error of a desired pose w.r.t. a current one is
  ``e = [p_d - p ; log3(R_d R^T)]``: the paper's ``Log(T_d T^-1)`` taken at the TCP point rather
  than about the base origin, so that translational gains and per-axis limits keep their meaning.
* A pose moves with a twist ``V`` over ``dt`` as ``p += v dt``, ``R = exp3(w dt) R``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from pakt_env.control.linalg import mm

_SMALL_ANGLE = 1e-6


@njit(cache=True)
def skew(w):
    """Skew-symmetric matrix ``[w]_x`` with ``[w]_x a = w x a``."""
    return np.array(((0.0, -w[2], w[1]), (w[2], 0.0, -w[0]), (-w[1], w[0], 0.0)))


@njit(cache=True)
def exp3(w):
    """Rotation matrix of the rotation vector ``w`` [rad] (Rodrigues)."""
    theta = np.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
    W = skew(w)
    if theta < _SMALL_ANGLE:
        return np.eye(3) + W + 0.5 * mm(W, W)
    a = np.sin(theta) / theta
    b = (1.0 - np.cos(theta)) / (theta * theta)
    return np.eye(3) + a * W + b * mm(W, W)


@njit(cache=True)
def log3(R):
    """Rotation vector [rad] of ``R``, angle in [0, pi]."""
    cos_theta = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    cos_theta = min(1.0, max(-1.0, cos_theta))
    theta = np.arccos(cos_theta)
    vee = np.array((R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]))
    if theta < _SMALL_ANGLE:
        return 0.5 * (1.0 + theta * theta / 6.0) * vee
    if np.pi - theta < 1e-4:
        # Near pi the antisymmetric part vanishes: read the axis from the symmetric part.
        B = 0.5 * (R + R.T) - cos_theta * np.eye(3)
        k = np.argmax(np.array((B[0, 0], B[1, 1], B[2, 2])))
        axis = B[:, k] / np.sqrt(max(B[k, k] * (1.0 - cos_theta), 1e-300))
        axis = axis / np.linalg.norm(axis)
        if axis @ vee < 0.0:
            axis = -axis
        return theta * axis
    return (0.5 * theta / np.sin(theta)) * vee


@njit(cache=True)
def pose_error(p_d, R_d, p, R):
    """``e = [p_d - p ; log3(R_d R^T)]`` (6,), twist-like, base-aligned axes at the TCP."""
    e = np.empty(6)
    e[:3] = p_d - p
    e[3:] = log3(mm(R_d, R.T))
    return e


@njit(cache=True)
def body_delta(p, R, p_t, R_t):
    """Body-frame delta ``T^-1 T_t`` of a target pose as ``[R^T (p_t - p) ; log3(R^T R_t)]``."""
    d = np.empty(6)
    d[:3] = R.T @ (p_t - p)
    d[3:] = log3(R.T @ R_t)
    return d


@njit(cache=True)
def compose_body_delta(p, R, delta):
    """Target ``T_t = T exp(delta)`` of a body-frame delta ``[dp ; dtheta]`` (translation
    and rotation vector in the current TCP frame). Returns ``(p_t, R_t)``."""
    return p + R @ delta[:3], R @ exp3(delta[3:])



def euler_zyx(R: np.ndarray) -> np.ndarray:
    """ZYX Euler angles ``(yaw, pitch, roll)`` [rad] with ``R = Rz(yaw) Ry(pitch) Rx(roll)``;
    yaw and roll in (-pi, pi], pitch in [-pi/2, pi/2]."""
    yaw = np.arctan2(R[1, 0], R[0, 0])
    pitch = np.arcsin(np.clip(-R[2, 0], -1.0, 1.0))
    roll = np.arctan2(R[2, 1], R[2, 2])
    return np.array([yaw, pitch, roll])

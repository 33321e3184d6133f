"""The HIL-SERL Cartesian impedance law (C3, C4, C5), as serl_franka_controllers implements it.

Per tick, in serl's order: the error is *measured minus desired*,
``error = [p - p_f ; -R vec(q^-1 q_f)]`` (the rotation part is the vector part of the error
quaternion, ``sin(theta/2)`` times the axis, about half the angle, in base axes), clipped per
axis to ``[-clip_neg, +clip_pos]`` (C5: ``clip_pos_x`` bounds the pull toward a target in -x,
``clip_neg_x`` toward one in +x); the integral adds the clipped error every tick with no ``dt``
and is clamped (translation 0.1, rotation 0.3; C4) and is zeroed whenever a new target arrives;
the wrench is ``f = -K error - D J dq - K_i error_int``; the nullspace uses the kinematic
projector ``I - J^T pinv(J^T)`` with a damped pseudo-inverse; Coriolis is compensated, gravity
is not (the robot adds it). After the torque, the filtered target moves a fraction ``alpha``
toward the commanded one (``p_f += alpha (p_t - p_f)``, rotation along the geodesic). The
1 Nm/tick torque-rate limit is the stack's safety layer. Not reproduced: serl also ramps the
gains from zero through the same filter when the controller starts.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from pakt_env.control.lie import exp3, log3

PINV_DAMPING = 0.2  # damping of pseudoInverse(J^T) in franka_example_controllers


@njit(cache=True)
def filter_target(p_f, R_f, p_t, R_t, alpha):
    """Move the filtered target ``(p_f, R_f)`` a fraction ``alpha`` toward ``(p_t, R_t)``."""
    p_f += alpha * (p_t - p_f)
    R_f[:, :] = exp3(alpha * log3(R_t @ R_f.T)) @ R_f


@njit(cache=True)
def quaternion_vector_error(p_d, R_d, p, R):
    """``[p_d - p ; vec(quat error)]`` in base axes; rotation part is ``sin(theta/2)`` * axis."""
    e = np.empty(6)
    e[:3] = p_d - p
    r = log3(R_d @ R.T)
    theta = np.sqrt(r @ r)
    e[3:] = r * (0.5 if theta < 1e-9 else np.sin(0.5 * theta) / theta)
    return e


@njit(cache=True)
def hilserl_torque(q, dq, p, R, J, C, twist, p_f, R_f, K, D, clip_neg, clip_pos,
                   k_i, e_int, int_clamp, q_null, k_null, d_null):
    """``(tau, f_spring)``: C3/C4/C5 joint torque (7,) without gravity and the spring wrench
    ``-K error`` (6,) after clipping; updates the integral ``e_int`` in place."""
    error = -quaternion_vector_error(p_f, R_f, p, R)  # measured minus desired
    error = np.minimum(np.maximum(error, -clip_neg), clip_pos)
    for i in range(6):
        e_int[i] = min(max(e_int[i] + error[i], -int_clamp[i]), int_clamp[i])
    f_spring = -K * error
    f = f_spring - D * twist - k_i * e_int
    JT_pinv = np.linalg.solve(J @ J.T + PINV_DAMPING**2 * np.eye(6), J)  # (6, 7) = pinv(J^T)
    tau0 = k_null * (q_null - q) - d_null * dq
    tau_null = tau0 - J.T @ (JT_pinv @ tau0)
    return J.T @ f + tau_null + C @ dq, f_spring

"""Cartesian impedance laws C1 (PAKT) and C2 (its ablation), pure functions of robot state.

C1 (paper Eq. "impedance_controller")::

    tau = J^T [Lam a_ref + D(Lam, K, zeta) e_dot + K e - Lam Jdot dq + 0.5 Lamdot e_dot]
          + N^T (K_n (q_n - q) - D_n dq) + C dq

with ``e = [p_ref - p; log3(R_ref R^T)]``, ``e_dot = v_ref - J dq``,
``Lamdot = -Lam (Jdot M^-1 J^T + J M^-1 Jdot^T - J M^-1 Mdot M^-1 J^T) Lam``, ``Mdot = C + C^T``
and the dynamically consistent nullspace ``N = I - M^-1 J^T Lam J``.
C2: ``f = -D(Lam, K, zeta) J dq + K e`` on the raw target, same nullspace and Coriolis terms.
Gravity is added by the control stack (or by the robot itself).
"""

from __future__ import annotations

from numba import njit

from pakt_env.control.damping import apply_damping
from pakt_env.control.lie import pose_error
from pakt_env.control.linalg import mv


@njit(cache=True)
def lambda_dot(Lam, J, Jdot, M_inv, JM_inv, C):
    """Time derivative of the Cartesian inertia ``Lam`` (6, 6) along the current motion."""
    Mdot = C + C.T
    X = Jdot @ M_inv @ J.T
    inner = X + X.T - JM_inv @ Mdot @ JM_inv.T
    return -Lam @ inner @ Lam


@njit(cache=True)
def lambda_dot_times(Lam, Jdot, JM_inv, C, x):
    """``Lamdot x`` from matrix-vector products (same formula as :func:`lambda_dot`, using
    ``M^-1 J^T = (J M^-1)^T``)."""
    y = mv(Lam, x)
    u = mv(JM_inv.T, y)
    inner = mv(Jdot, u) + mv(JM_inv, mv(Jdot.T, y) - mv(C, u) - mv(C.T, u))
    return -mv(Lam, inner)


@njit(cache=True)
def dynamically_consistent_nullspace_torque(q, dq, J, Lam, JM_inv, q_null, k_null, d_null):
    """``N^T (K_n (q_n - q) - D_n dq)`` with ``N^T = I - J^T Lam J M^-1``."""
    tau0 = k_null * (q_null - q) - d_null * dq
    return tau0 - mv(J.T, mv(Lam, mv(JM_inv, tau0)))


@njit(cache=True)
def c1_torque(q, dq, p, R, J, Jdot, C, Lam, JM_inv, twist,
              p_ref, R_ref, v_ref, a_ref, K, zeta, Y, q_null, k_null, d_null):
    """C1 joint torque (7,) without gravity; ``Y`` is the damping design's warm start."""
    e = pose_error(p_ref, R_ref, p, R)
    e_dot = v_ref - twist
    f = (
        mv(Lam, a_ref - mv(Jdot, dq))
        + apply_damping(Lam, K, zeta, Y, e_dot)
        + K * e
        + 0.5 * lambda_dot_times(Lam, Jdot, JM_inv, C, e_dot)
    )
    tau = mv(J.T, f) + mv(C, dq)
    return tau + dynamically_consistent_nullspace_torque(q, dq, J, Lam, JM_inv, q_null, k_null, d_null)


@njit(cache=True)
def c2_torque(q, dq, p, R, J, C, Lam, JM_inv, twist, p_t, R_t, K, zeta, Y, q_null, k_null, d_null):
    """C2 joint torque (7,) without gravity; ``Y`` is the damping design's warm start."""
    e = pose_error(p_t, R_t, p, R)
    f = K * e - apply_damping(Lam, K, zeta, Y, twist)
    tau = mv(J.T, f) + mv(C, dq)
    return tau + dynamically_consistent_nullspace_torque(q, dq, J, Lam, JM_inv, q_null, k_null, d_null)

"""Controller objects C1-C5: hold gains and per-law state, map robot state + target to torque.

``torque(dyn, p, R, v, a)`` takes the :class:`~pakt_env.robot.RobotDynamics` of this tick and a
target pose ``(p, R)`` with twist ``v`` and acceleration ``a`` (base axes at the TCP; C2-C5 ignore
``v`` and ``a``), and returns the joint torque (7,) [Nm] *without gravity*. Each object keeps its
state in one array (:attr:`~CartesianController.state`, the attributes are views into it) and its
gains in another (:attr:`~CartesianController.params`), so that the compiled 1 kHz tick
(:func:`controller_torque`) takes them as two arguments.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from pakt_env.control.hilserl import filter_target, hilserl_torque
from pakt_env.control.impedance import c1_torque, c2_torque
from pakt_env.control.packing import matrix3, packed, packed_fields, part, scalar, spans
from pakt_env.control.params import ControllerParams
from pakt_env.robot.model import RobotDynamics
from pakt_env.robot.params import RobotParams

LAW_C1, LAW_C2, LAW_HILSERL = 0, 1, 2

# C1 / C2 (DesignedDampingLaw): state = nullspace configuration q_null (7) [rad], the damping's
# modal basis (6x6 row-major); gains = stiffness, damping factors (6 each), nullspace stiffness
# and damping.
Q_NULL, MODAL_BASIS, DD_STATE_SIZE = spans(7, 36)
DD_STIFFNESS, DD_DAMPING_FACTORS, DD_K_NULL, DD_D_NULL, DD_PARAMS_SIZE = spans(6, 6, 1, 1)
# C3-C5 (HilSerlImpedance): state = q_null (7, the same span), the filtered target (3 + 9), the error
# integral (6), the spring wrench K e after clipping (6); gains = stiffness, damping, clip negative /
# positive, integral gain and clamp (6 each), target filter, nullspace stiffness and damping.
HS_Q_NULL, P_FILTERED, R_FILTERED, ERROR_INTEGRAL, SPRING_WRENCH, HS_STATE_SIZE = spans(7, 3, 9, 6, 6)
assert HS_Q_NULL == Q_NULL  # the common part reads q_null through Q_NULL for every law
(HS_STIFFNESS, HS_DAMPING, HS_CLIP_NEGATIVE, HS_CLIP_POSITIVE, HS_INTEGRAL_GAIN, HS_INTEGRAL_CLAMP, HS_TARGET_FILTER,
 HS_K_NULL, HS_D_NULL, HS_PARAMS_SIZE) = spans(6, 6, 6, 6, 6, 6, 1, 1, 1)


@njit(cache=True)
def controller_torque(law, state, params, q, dq, p, R, J, Jdot, C, Lam, JM_inv, twist, p_ref, R_ref, v_ref, a_ref):
    """Joint torque (7,) without gravity of the law ``law`` with packed ``state`` / ``params``
    (layouts: :class:`DesignedDampingLaw`, :class:`HilSerlImpedance`); updates the state."""
    q_null = part(state, Q_NULL)
    if law == LAW_HILSERL:
        p_f, R_f = part(state, P_FILTERED), matrix3(state, R_FILTERED)
        tau, spring = hilserl_torque(q, dq, p, R, J, C, twist, p_f, R_f, part(params, HS_STIFFNESS),
                                     part(params, HS_DAMPING), part(params, HS_CLIP_NEGATIVE),
                                     part(params, HS_CLIP_POSITIVE), part(params, HS_INTEGRAL_GAIN),
                                     part(state, ERROR_INTEGRAL), part(params, HS_INTEGRAL_CLAMP), q_null,
                                     scalar(params, HS_K_NULL), scalar(params, HS_D_NULL))
        part(state, SPRING_WRENCH)[:] = spring
        filter_target(p_f, R_f, p_ref, R_ref, scalar(params, HS_TARGET_FILTER))  # after the torque, as serl
        return tau
    Y = part(state, MODAL_BASIS).reshape(6, 6)
    K, zeta = part(params, DD_STIFFNESS), part(params, DD_DAMPING_FACTORS)
    k_null, d_null = scalar(params, DD_K_NULL), scalar(params, DD_D_NULL)
    if law == LAW_C1:
        return c1_torque(q, dq, p, R, J, Jdot, C, Lam, JM_inv, twist, p_ref, R_ref, v_ref, a_ref, K, zeta, Y,
                         q_null, k_null, d_null)
    return c2_torque(q, dq, p, R, J, C, Lam, JM_inv, twist, p_ref, R_ref, K, zeta, Y, q_null, k_null, d_null)


class CartesianController:
    """Common part: the ``config`` (a row of the paper's controller table), the packed state and
    gains, and the nullspace configuration ``q_null`` (span :data:`Q_NULL`, set on :meth:`reset`)."""

    law_id: int
    state_size: int  # of the packed state and gains
    params_size: int

    def __init__(self, params: ControllerParams, robot: RobotParams, state_storage: np.ndarray | None = None):
        self.config = params
        self.k_null = float(robot.nullspace_stiffness)
        self.d_null = float(robot.nullspace_damping)
        self.state = packed(np.zeros(self.state_size), state_storage, "controller state")
        self.q_null = part(self.state, Q_NULL)
        self.q_null[:] = robot.home_q

    def reset(self, dyn: RobotDynamics) -> None:
        """Take the current joint configuration as the nullspace (elbow) reference."""
        self.q_null[:] = dyn.q

    def torque(self, dyn: RobotDynamics, p, R, v, a) -> np.ndarray:
        """Joint torque (7,) [Nm] without gravity toward the target ``(p, R, v, a)``."""
        return controller_torque(self.law_id, self.state, self.params, dyn.q, dyn.dq, dyn.p, dyn.R, dyn.J,
                                 dyn.Jdot, dyn.C, dyn.Lam, dyn.JM_inv, dyn.twist, p, R, v, a)

    def new_target(self) -> None:
        """A new 10 Hz target has arrived (C3-C5 zero their integral, as serl does)."""


class DesignedDampingLaw(CartesianController):
    """C1 (``law_id`` LAW_C1: fully compensated impedance tracking the reference generator's
    output) and C2 (LAW_C2: ``f = -D(Lam, K, zeta) xdot + K e`` on the raw target), both with
    double-diagonalization damping whose modal basis (span :data:`MODAL_BASIS`) is carried
    between ticks; the layouts are :data:`Q_NULL` ... :data:`DD_PARAMS_SIZE`."""

    state_size, params_size = DD_STATE_SIZE, DD_PARAMS_SIZE

    def __init__(self, params: ControllerParams, robot: RobotParams, *, state_storage: np.ndarray | None = None,
                 params_storage: np.ndarray | None = None):
        self.law_id = LAW_C1 if params.law == "c1" else LAW_C2
        super().__init__(params, robot, state_storage)
        self.params = packed_fields(DD_PARAMS_SIZE, {
            DD_STIFFNESS: params.stiffness, DD_DAMPING_FACTORS: params.damping_factors, DD_K_NULL: self.k_null,
            DD_D_NULL: self.d_null}, params_storage, "controller parameters")
        self.modal_basis = part(self.state, MODAL_BASIS).reshape(6, 6)
        self.modal_basis[:, :] = np.eye(6)

    def reset(self, dyn):
        super().reset(dyn)
        self.modal_basis[:, :] = np.eye(6)


class HilSerlImpedance(CartesianController):
    """C3 / C4 / C5 (see :mod:`pakt_env.control.hilserl`). State: ``q_null``, the filtered target
    ``p_filtered`` (3), ``R_filtered`` (9), ``error_integral`` (6) and ``spring_wrench`` (6, ``K e``
    after clipping at the last tick); the layouts are :data:`P_FILTERED` ... :data:`HS_PARAMS_SIZE`."""

    law_id = LAW_HILSERL
    state_size, params_size = HS_STATE_SIZE, HS_PARAMS_SIZE

    def __init__(self, params: ControllerParams, robot: RobotParams, *, state_storage: np.ndarray | None = None,
                 params_storage: np.ndarray | None = None):
        super().__init__(params, robot, state_storage)
        self.params = packed_fields(HS_PARAMS_SIZE, {
            HS_STIFFNESS: params.stiffness, HS_DAMPING: params.damping, HS_CLIP_NEGATIVE: params.clip_negative,
            HS_CLIP_POSITIVE: params.clip_positive, HS_INTEGRAL_GAIN: params.integral_gain,
            HS_INTEGRAL_CLAMP: params.integral_clamp, HS_TARGET_FILTER: params.target_filter,
            HS_K_NULL: self.k_null, HS_D_NULL: self.d_null}, params_storage, "controller parameters")
        self.p_filtered = part(self.state, P_FILTERED)
        self.R_filtered = matrix3(self.state, R_FILTERED)
        self.error_integral = part(self.state, ERROR_INTEGRAL)
        self.spring_wrench = part(self.state, SPRING_WRENCH)
        self.R_filtered[:, :] = np.eye(3)

    def reset(self, dyn):
        super().reset(dyn)
        self.p_filtered[:] = dyn.p
        self.R_filtered[:, :] = dyn.R
        self.error_integral[:] = 0.0
        self.spring_wrench[:] = 0.0

    def new_target(self) -> None:
        self.error_integral[:] = 0.0


LAW_CLASSES = {"c1": DesignedDampingLaw, "c2": DesignedDampingLaw, "hilserl": HilSerlImpedance}


def make_controller(params: ControllerParams, robot: RobotParams, **storage) -> CartesianController:
    """The controller object for ``params.law`` (``storage``: ``state_storage`` / ``params_storage``
    of the law class's :attr:`~CartesianController.state_size` and ``params_size``)."""
    return LAW_CLASSES[params.law](params, robot, **storage)

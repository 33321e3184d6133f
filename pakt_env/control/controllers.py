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
from pakt_env.control.packing import packed
from pakt_env.control.params import ControllerParams
from pakt_env.robot.model import RobotDynamics
from pakt_env.robot.params import RobotParams

LAW_C1, LAW_C2, LAW_HILSERL = 0, 1, 2


@njit(cache=True)
def controller_torque(law, state, params, q, dq, p, R, J, Jdot, C, Lam, JM_inv, twist, p_ref, R_ref, v_ref, a_ref):
    """Joint torque (7,) without gravity of the law ``law`` with packed ``state`` / ``params``
    (layouts: :class:`DesignedDampingLaw`, :class:`HilSerlImpedance`); updates the state."""
    q_null = state[0:7]
    if law == LAW_HILSERL:
        p_f, R_f = state[7:10], state[10:19].reshape(3, 3)
        tau, spring = hilserl_torque(q, dq, p, R, J, C, twist, p_f, R_f, params[0:6], params[6:12],
                                     params[12:18], params[18:24], params[24:30], state[19:25], params[30:36],
                                     q_null, params[37], params[38])
        state[25:31] = spring
        filter_target(p_f, R_f, p_ref, R_ref, params[36])  # after the torque, as serl
        return tau
    Y = state[7:43].reshape(6, 6)
    if law == LAW_C1:
        return c1_torque(q, dq, p, R, J, Jdot, C, Lam, JM_inv, twist, p_ref, R_ref, v_ref, a_ref,
                         params[0:6], params[6:12], Y, q_null, params[12], params[13])
    return c2_torque(q, dq, p, R, J, C, Lam, JM_inv, twist, p_ref, R_ref, params[0:6], params[6:12], Y,
                     q_null, params[12], params[13])


class CartesianController:
    """Common part: the ``config`` (a row of the paper's controller table), the packed state and
    gains, and the nullspace configuration ``q_null`` (state[0:7], set on :meth:`reset`)."""

    law_id: int
    state_size: int  # of the packed state and gains
    params_size: int

    def __init__(self, params: ControllerParams, robot: RobotParams, state_storage: np.ndarray | None = None):
        self.config = params
        self.k_null = float(robot.nullspace_stiffness)
        self.d_null = float(robot.nullspace_damping)
        self.state = packed(np.zeros(self.state_size), state_storage, "controller state")
        self.q_null = self.state[0:7]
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
    double-diagonalization damping whose modal basis (state[7:43]) is carried between ticks.
    Params: stiffness (6), damping factors (6), nullspace stiffness, nullspace damping."""

    state_size, params_size = 43, 14

    def __init__(self, params: ControllerParams, robot: RobotParams, *, state_storage: np.ndarray | None = None,
                 params_storage: np.ndarray | None = None):
        self.law_id = LAW_C1 if params.law == "c1" else LAW_C2
        super().__init__(params, robot, state_storage)
        self.params = packed(np.concatenate([params.stiffness, params.damping_factors, [self.k_null, self.d_null]]),
                             params_storage, "controller parameters")
        self.modal_basis = self.state[7:43].reshape(6, 6)
        self.modal_basis[:, :] = np.eye(6)

    def reset(self, dyn):
        super().reset(dyn)
        self.modal_basis[:, :] = np.eye(6)


class HilSerlImpedance(CartesianController):
    """C3 / C4 / C5 (see :mod:`pakt_env.control.hilserl`). State: ``q_null``, the filtered target
    ``p_filtered`` (3), ``R_filtered`` (9), ``error_integral`` (6) and ``spring_wrench`` (6, ``K e``
    after clipping at the last tick). Params: stiffness, damping, clip negative / positive,
    integral gain and clamp (6 each), target filter, nullspace stiffness and damping."""

    law_id = LAW_HILSERL
    state_size, params_size = 31, 39

    def __init__(self, params: ControllerParams, robot: RobotParams, *, state_storage: np.ndarray | None = None,
                 params_storage: np.ndarray | None = None):
        super().__init__(params, robot, state_storage)
        self.params = packed(np.concatenate([params.stiffness, params.damping, params.clip_negative,
                                             params.clip_positive, params.integral_gain, params.integral_clamp,
                                             [params.target_filter, self.k_null, self.d_null]]),
                             params_storage, "controller parameters")
        self.p_filtered = self.state[7:10]
        self.R_filtered = self.state[10:19].reshape(3, 3)
        self.error_integral = self.state[19:25]
        self.spring_wrench = self.state[25:31]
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

"""Controller objects C1-C5: hold gains and per-law state, map robot state + target to torque.

``torque(dyn, p, R, v, a)`` takes the :class:`~pakt_env.robot.RobotDynamics` of this tick and a
target pose ``(p, R)`` with twist ``v`` and acceleration ``a`` (base axes at the TCP; C2-C5 ignore
``v`` and ``a``), and returns the joint torque (7,) [Nm] *without gravity*.
"""

from __future__ import annotations

import numpy as np

from pakt_env.control.hilserl import filter_target, hilserl_torque
from pakt_env.control.impedance import c1_torque, c2_torque
from pakt_env.control.params import ControllerParams
from pakt_env.robot.model import RobotDynamics
from pakt_env.robot.params import RobotParams


class CartesianController:
    """Common part: parameters and the nullspace configuration (set on :meth:`reset`)."""

    def __init__(self, params: ControllerParams, robot: RobotParams):
        self.params = params
        self.stiffness = params.stiffness
        self.k_null = float(robot.nullspace_stiffness)
        self.d_null = float(robot.nullspace_damping)
        self.q_null = robot.home_q.copy()

    def reset(self, dyn: RobotDynamics) -> None:
        """Take the current joint configuration as the nullspace (elbow) reference."""
        self.q_null[:] = dyn.q

    def torque(self, dyn: RobotDynamics, p, R, v, a) -> np.ndarray:
        raise NotImplementedError

    def new_target(self) -> None:
        """A new 10 Hz target has arrived (C3-C5 zero their integral, as serl does)."""


class _DesignedDamping(CartesianController):
    """Laws with double-diagonalization damping; carry the modal basis between ticks."""

    def __init__(self, params: ControllerParams, robot: RobotParams):
        super().__init__(params, robot)
        self.modal_basis = np.eye(6)

    def reset(self, dyn):
        super().reset(dyn)
        self.modal_basis[:, :] = np.eye(6)


class PaktImpedance(_DesignedDamping):
    """C1: fully compensated impedance tracking the reference generator's output."""

    def torque(self, dyn, p, R, v, a):
        return c1_torque(
            dyn.q, dyn.dq, dyn.p, dyn.R, dyn.J, dyn.Jdot, dyn.C, dyn.Lam, dyn.JM_inv,
            dyn.twist, p, R, v, a, self.stiffness, self.params.damping_factors, self.modal_basis,
            self.q_null, self.k_null, self.d_null,
        )


class DesignedDampingImpedance(_DesignedDamping):
    """C2: ``f = -D(Lam, K, zeta) xdot + K e`` on the raw target."""

    def torque(self, dyn, p, R, v, a):
        return c2_torque(
            dyn.q, dyn.dq, dyn.p, dyn.R, dyn.J, dyn.C, dyn.Lam, dyn.JM_inv, dyn.twist, p, R,
            self.stiffness, self.params.damping_factors, self.modal_basis, self.q_null,
            self.k_null, self.d_null,
        )


class HilSerlImpedance(CartesianController):
    """C3 / C4 / C5 (see :mod:`pakt_env.control.hilserl`). ``spring_wrench`` is ``K e`` after
    clipping at the last tick."""

    def __init__(self, params: ControllerParams, robot: RobotParams):
        super().__init__(params, robot)
        self.p_filtered = np.zeros(3)
        self.R_filtered = np.eye(3)
        self.error_integral = np.zeros(6)
        self.spring_wrench = np.zeros(6)

    def reset(self, dyn):
        super().reset(dyn)
        self.p_filtered[:] = dyn.p
        self.R_filtered[:, :] = dyn.R
        self.error_integral[:] = 0.0
        self.spring_wrench[:] = 0.0

    def torque(self, dyn, p, R, v, a):
        prm = self.params
        tau, self.spring_wrench = hilserl_torque(
            dyn.q, dyn.dq, dyn.p, dyn.R, dyn.J, dyn.C, dyn.twist, self.p_filtered, self.R_filtered,
            self.stiffness, prm.damping, prm.clip_negative, prm.clip_positive, prm.integral_gain,
            self.error_integral, prm.integral_clamp, self.q_null, self.k_null, self.d_null,
        )
        filter_target(self.p_filtered, self.R_filtered, p, R, prm.target_filter)  # after the torque, as serl
        return tau

    def new_target(self) -> None:
        self.error_integral[:] = 0.0


_LAW_CLASSES = {"c1": PaktImpedance, "c2": DesignedDampingImpedance, "hilserl": HilSerlImpedance}


def make_controller(params: ControllerParams, robot: RobotParams) -> CartesianController:
    """The controller object for ``params.law``."""
    return _LAW_CLASSES[params.law](params, robot)

"""Rigid-body model of the Panda arm. No simulator import.

Pinocchio parses the URDF and owns frames, payload and inverse kinematics; the 1 kHz
evaluation runs the same model in compiled code (:mod:`pakt_env.robot.chain`, checked against
Pinocchio's algorithms to 1e-10). All task-space quantities are at the TCP point in base-aligned
axes (``LOCAL_WORLD_ALIGNED``), twists ``[v; w]``. ``M`` is the joint-space inertia, ``C``
Pinocchio's Coriolis matrix (so that ``Mdot = C + C^T``), ``g`` the gravity torque, ``J`` the
(6, 7) TCP Jacobian and ``Jdot`` its time derivative along ``dq``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from pakt_env.control.lie import pose_error
from pakt_env.errors import ConfigError
from pakt_env.robot.assets import robot_urdf
from pakt_env.robot.chain import BUFFER_SIZE, FIELDS, chain_dynamics, pack_chain, unpack
from pakt_env.robot.params import RobotParams

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
TCP_FRAME = "pakt_tcp"


class RobotDynamics:
    """Kinematics and dynamics at one ``(q, dq)``; filled in place by :meth:`PandaModel.update`.

    ``p`` (3,) [m], ``R`` (3, 3), ``J``, ``Jdot`` (6, 7), ``M``, ``M_inv``, ``C`` (7, 7), ``g``
    (7,) [Nm], ``Lam = (J M^-1 J^T)^-1`` (6, 6), ``JM_inv = J M^-1`` (6, 7) and ``twist = J dq``
    (6,) are views into one buffer that the next update overwrites: copy what must outlive it."""

    __slots__ = ("q", "dq", "buffer", "p", "R", "J", "Jdot", "M", "M_inv", "C", "g", "Lam", "JM_inv", "twist")

    def __init__(self):
        self.q = self.dq = None  # the arrays of the last update
        self.buffer = np.zeros(BUFFER_SIZE)
        for name, view in zip(FIELDS, unpack(self.buffer)):
            setattr(self, name, view)


class PandaModel:
    """Pinocchio model of the 7-DoF arm with the rigid hand; TCP frame ``pakt_tcp``."""

    nq = 7

    def __init__(self, params: RobotParams | None = None, urdf: str | None = None,
                 payload: tuple[float, np.ndarray] | None = None):
        """``payload``: mass [kg] and centre of mass [m] in the TCP frame of a grasped part,
        added to the last link (like the Franka's payload setting); a point mass."""
        self.params = params or RobotParams.load()
        self.model = pin.buildModelFromXML(urdf or robot_urdf(self.params.urdf))
        if self.model.nq != self.nq:
            raise RuntimeError(f"expected a 7-DoF arm, the URDF has nq={self.model.nq}")
        if not self.model.existFrame(self.params.tcp_frame):
            frames = ", ".join(f.name for f in self.model.frames)
            raise ConfigError(f"unknown TCP frame {self.params.tcp_frame!r}; frames: {frames}")
        parent = self.model.frames[self.model.getFrameId(self.params.tcp_frame)]
        offset = pin.SE3(np.eye(3), self.params.tcp_offset)
        self.tcp_id = self.model.addFrame(
            pin.Frame(
                TCP_FRAME,
                parent.parentJoint,
                self.model.getFrameId(self.params.tcp_frame),
                parent.placement * offset,
                pin.FrameType.OP_FRAME,
            )
        )
        if payload is not None:
            mass, com = payload
            if not mass >= 0:
                raise ConfigError(f"payload mass must be non-negative, got {mass}")
            tcp = self.model.frames[self.tcp_id]
            inertia = pin.Inertia(float(mass), tcp.placement.act(np.asarray(com, dtype=float)), np.zeros((3, 3)))
            self.model.inertias[tcp.parentJoint] += inertia
        self.data = self.model.createData()
        self.chain = pack_chain(self.model, self.tcp_id)
        self.q_lower = self.model.lowerPositionLimit.copy()
        self.q_upper = self.model.upperPositionLimit.copy()

    def update(self, q: np.ndarray, dq: np.ndarray, out: RobotDynamics | None = None) -> RobotDynamics:
        """Evaluate kinematics and dynamics at ``(q, dq)`` [rad, rad/s]."""
        dyn = out if out is not None else RobotDynamics()
        chain_dynamics(self.chain, q, dq, dyn.buffer)
        dyn.q, dyn.dq = q, dq
        return dyn

    def inverse_kinematics(self, p: np.ndarray, R: np.ndarray, q0: np.ndarray,
                           tol: float = 1e-10, max_iter: int = 200) -> np.ndarray:
        """Joint configuration with TCP pose ``(p, R)``, by damped least squares from ``q0``
        with a secondary pull toward ``q0`` (keeps the elbow). Raises if it does not converge."""
        q = np.array(q0, dtype=float)
        for _ in range(max_iter):
            p_q, R_q = self.tcp_pose(q)
            e = pose_error(p, R, p_q, R_q)
            if e @ e < tol:
                return q
            pin.computeJointJacobians(self.model, self.data, q)
            J = pin.getFrameJacobian(self.model, self.data, self.tcp_id, _LWA)
            J_pinv = J.T @ np.linalg.inv(J @ J.T + 1e-6 * np.eye(6))
            q = q + J_pinv @ e + (np.eye(7) - J_pinv @ J) @ (0.1 * (q0 - q))
            q = np.clip(q, self.q_lower, self.q_upper)
        raise RuntimeError(f"inverse kinematics did not converge for p={p}, residual {np.sqrt(e @ e):.2e}")

    def tcp_pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """TCP ``(p, R)`` in the base frame at ``q``."""
        pin.framesForwardKinematics(self.model, self.data, q)
        placement = self.data.oMf[self.tcp_id]
        return placement.translation.copy(), placement.rotation.copy()

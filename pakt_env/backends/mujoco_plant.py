"""MuJoCo plant of the Panda, compiled from the same URDF as the Pinocchio model.

Torque motors on the 7 joints (Franka effort limits as actuator force ranges), the hand rigid,
the controller ticking at exactly ``1 / dt`` with ``substeps`` physics steps per tick. Robot
geoms collide with the environment but not with each other. With ``gravity_by_robot`` the plant
compensates gravity itself through its actuators (MuJoCo ``gravcomp`` routed through the
actuators), as the real Franka does, so the controller must not add it again.

Plant/model mismatch for robustness studies: ``mass_scale`` scales every link's mass and
inertia; :class:`PlantFidelity` (``conf/plant/*.yaml``) switches on reflected rotor inertia,
viscous and Coulomb joint friction, a torque delay, measurement noise and an unmodelled
payload. All act in the plant only: the controller's model never sees them.
"""

from __future__ import annotations

import re
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from pakt_env.config import build_with_overrides, load_config
from pakt_env.errors import ConfigError
from pakt_env.robot.assets import panda_urdf
from pakt_env.robot.backend import RobotBackend, RobotState
from pakt_env.robot.params import RobotParams

ROBOT_CONTYPE, ROBOT_CONAFFINITY = 2, 1  # robot geoms touch environment geoms only
ENV_CONTYPE, ENV_CONAFFINITY = 1, 2
JOINT_NAMES = tuple(f"panda_joint{i}" for i in range(1, 8))
TCP_SITE = "tcp"
_MUJOCO_URDF_EXTENSION = (
    '<mujoco><compiler discardvisual="true" fusestatic="false" balanceinertia="false"/></mujoco>'
)


@dataclass(frozen=True)
class PlantFidelity:
    """Plant-only effects (values and sources: ``conf/plant/<name>.yaml``): ``armature``
    [kg m^2] per joint, ``joint_damping`` [Nm s/rad], ``joint_friction`` (7,) [Nm] Coulomb,
    ``torque_delay_ticks`` [1 ms ticks], ``q_noise`` [rad] and ``dq_noise`` [rad/s] (std of the
    measured state's white noise, drawn from ``seed``), ``payload_error`` [kg] at the TCP."""

    name: str
    armature: float
    joint_damping: float
    joint_friction: tuple[float, ...]
    torque_delay_ticks: int
    q_noise: float
    dq_noise: float
    payload_error: float
    seed: int

    def __post_init__(self):
        friction = tuple(float(f) for f in self.joint_friction)
        if len(friction) != 7 or min(friction) < 0:
            raise ConfigError(f"plant.joint_friction must be 7 values >= 0, got {self.joint_friction}")
        object.__setattr__(self, "joint_friction", friction)
        for key in ("armature", "joint_damping", "q_noise", "dq_noise", "payload_error"):
            if getattr(self, key) < 0:
                raise ConfigError(f"plant.{key} must be >= 0, got {getattr(self, key)}")
        if self.torque_delay_ticks < 0:
            raise ConfigError(f"plant.torque_delay_ticks must be >= 0, got {self.torque_delay_ticks}")

    @classmethod
    def load(cls, name: str = "perfect", overrides: Mapping[str, Any] | None = None) -> PlantFidelity:
        """``conf/plant/<name>.yaml`` with overrides (unknown keys and wrong types are errors)."""
        return build_with_overrides(cls, load_config(f"plant/{name}"), overrides, "plant", name=name)


def build_panda_spec(
    robot: RobotParams,
    *,
    timestep: float,
    gravity_by_robot: bool,
    fidelity: PlantFidelity,
    mass_scale: float = 1.0,
) -> mujoco.MjSpec:
    """MjSpec of the Panda on a fixed base at the world origin, with motors and a TCP site."""
    # MuJoCo's URDF extension block: keep the fixed-joint bodies (hand, TCP) as bodies.
    if not robot.urdf.startswith("example-robot-data/"):
        raise ConfigError(f"the simulated plant is the Panda of example-robot-data; robot urdf {robot.urdf!r} "
                         "is for a real robot's controller model (pakt-control-server --backend fr3)")
    urdf = re.sub(r"(<robot [^>]*>)", r"\1" + _MUJOCO_URDF_EXTENSION, panda_urdf(robot.urdf), count=1)
    spec = mujoco.MjSpec.from_string(urdf)
    spec.option.timestep = timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    for body in spec.bodies:
        if body.name == "world":
            continue
        body.mass *= mass_scale
        body.inertia = np.asarray(body.inertia) * mass_scale  # URDF inertials use fullinertia
        body.fullinertia = np.asarray(body.fullinertia) * mass_scale
    for geom in spec.geoms:
        geom.contype, geom.conaffinity = ROBOT_CONTYPE, ROBOT_CONAFFINITY
    limits = dict(zip(JOINT_NAMES, robot.joint_torque_limit))
    friction = dict(zip(JOINT_NAMES, fidelity.joint_friction))
    for joint in spec.joints:
        joint.damping = [fidelity.joint_damping, 0.0, 0.0]  # linear viscous term only
        joint.frictionloss = friction[joint.name]
        joint.armature = fidelity.armature
        joint.actgravcomp = gravity_by_robot
        act = spec.add_actuator(name=f"motor_{joint.name}", target=joint.name)
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        act.set_to_motor()
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.ctrlrange = [-limits[joint.name], limits[joint.name]]
    tcp_body = spec.body(robot.tcp_frame)
    if tcp_body is None:
        raise ConfigError(f"TCP frame {robot.tcp_frame!r} is not a body of the plant")
    tcp_body.add_site(name=TCP_SITE, pos=robot.tcp_offset)
    if fidelity.payload_error > 0:  # an unmodelled point mass at the TCP
        extra = tcp_body.add_body(name="payload_error", pos=robot.tcp_offset)
        extra.mass = fidelity.payload_error
        extra.inertia = [1e-6, 1e-6, 1e-6]
    return spec


def _subtree_bodies(root: mujoco.MjsBody) -> list[mujoco.MjsBody]:
    bodies, stack = [], [root]
    while stack:
        body = stack.pop()
        bodies.append(body)
        stack.extend(body.bodies)
    return bodies


class MujocoPanda(RobotBackend):
    """Simulated Panda. ``scene`` (optional) adds environment geometry to the spec before
    compiling; environment geoms should use ``ENV_CONTYPE`` / ``ENV_CONAFFINITY``."""

    def __init__(
        self,
        robot: RobotParams | None = None,
        *,
        timestep: float = 1e-3,
        gravity_by_robot: bool = False,
        mass_scale: float = 1.0,
        fidelity: PlantFidelity | None = None,
        scene: Callable[[mujoco.MjSpec], None] | None = None,
    ):
        self.robot = robot or RobotParams.load()
        self.gravity_by_robot = gravity_by_robot
        ratio = self.robot.control_dt / timestep
        self.substeps = int(round(ratio))
        if self.substeps < 1 or abs(ratio - self.substeps) > 1e-9:
            raise ConfigError(
                f"physics timestep {timestep} must divide the controller tick {self.robot.control_dt}"
            )
        self.fidelity = fidelity or PlantFidelity.load()
        self.spec = build_panda_spec(self.robot, timestep=timestep, gravity_by_robot=gravity_by_robot,
                                     fidelity=self.fidelity, mass_scale=mass_scale)
        if scene is not None:
            scene(self.spec)
        if gravity_by_robot:  # the robot compensates gravity of everything it carries
            for body in _subtree_bodies(self.spec.body("panda_link0")):
                body.gravcomp = 1.0
        self.model = self.spec.compile()
        self.data = mujoco.MjData(self.model)
        self.joint_qpos = np.array([self.model.joint(n).qposadr[0] for n in JOINT_NAMES])
        self.joint_dof = np.array([self.model.joint(n).dofadr[0] for n in JOINT_NAMES])
        self.actuators = np.array([self.model.actuator(f"motor_{n}").id for n in JOINT_NAMES])
        self.tcp_site = self.model.site(TCP_SITE).id
        self.tcp_body = self.model.site_bodyid[self.tcp_site]
        self._robot_bodies = self._subtree(self.model.body("panda_link0").id)
        self._wrench = np.zeros(6)
        self._wrench_fn: Callable[[MujocoPanda], np.ndarray] | None = None
        self._wrench_active = False
        self._qfrc = np.zeros(self.model.nv)
        self._noise_rng = np.random.default_rng(self.fidelity.seed)
        self._pending: deque = deque()  # torques waiting out the delay
        self.reset(self.robot.home_q)

    # -- RobotBackend -------------------------------------------------------------------
    @property
    def dt(self) -> float:
        return self.robot.control_dt

    def read_state(self) -> RobotState:
        d, f = self.data, self.fidelity
        # Fancy indexing returns copies: the state does not alias the simulator's buffers.
        q, dq = d.qpos[self.joint_qpos], d.qvel[self.joint_dof]
        if f.q_noise:
            q += self._noise_rng.normal(0.0, f.q_noise, 7)
        if f.dq_noise:
            dq += self._noise_rng.normal(0.0, f.dq_noise, 7)
        return RobotState(q=q, dq=dq, tau_motor=d.qfrc_actuator[self.joint_dof], time=float(d.time))

    def write_torque(self, tau: np.ndarray) -> None:
        tau = np.asarray(tau, dtype=float)
        # A sum is non-finite iff an entry is (or it overflows): a cheap per-tick guard.
        if tau.shape != (7,) or not np.isfinite(tau.sum()):
            raise ConfigError(f"joint torque must be 7 finite values, got {tau}")
        delay = self.fidelity.torque_delay_ticks
        if delay:
            self._pending.append(tau.copy())
            if len(self._pending) <= delay:
                return  # the first ticks keep the torque applied before
            tau = self._pending.popleft()
        self.data.ctrl[self.actuators] = tau

    def tick(self) -> None:
        if self._wrench_fn is not None:
            self._apply_tcp_wrench(self._wrench_fn(self))
        elif self._wrench_active:
            self._apply_tcp_wrench(self._wrench)
        for _ in range(self.substeps):
            mujoco.mj_step(self.model, self.data)

    # -- simulation-only ----------------------------------------------------------------
    def reset(self, q: np.ndarray, dq: np.ndarray | None = None) -> None:
        """Set the joint state, zero the controls and the applied wrench, recompute."""
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[self.joint_qpos] = q
        self.data.qvel[self.joint_dof] = 0.0 if dq is None else dq
        self._wrench[:] = 0.0
        self._wrench_fn = None
        self._wrench_active = False
        self._pending.clear()
        mujoco.mj_forward(self.model, self.data)

    def set_tcp_wrench(self, wrench: np.ndarray | Callable[[MujocoPanda], np.ndarray]) -> None:
        """Apply a wrench ``[f; m]`` [N, Nm] to the robot at the TCP, base axes, from the next
        tick on: a constant (6,) array, or a callable evaluated every tick (e.g. a hand)."""
        if callable(wrench):
            self._wrench_fn = wrench
            return
        wrench = np.asarray(wrench, dtype=float)
        if wrench.shape != (6,) or not np.all(np.isfinite(wrench)):
            raise ConfigError(f"TCP wrench must be 6 finite values, got {wrench}")
        self._wrench_fn = None
        self._wrench[:] = wrench
        self._wrench_active = True  # stays on for one more tick after a zero wrench clears it

    def tcp_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Simulated TCP ``(p, R)`` in the world frame."""
        return self.data.site_xpos[self.tcp_site].copy(), self.data.site_xmat[self.tcp_site].reshape(3, 3).copy()

    def contact_wrench(self) -> np.ndarray:
        """Ground-truth wrench [N, Nm] that environment contacts exert on the robot, world
        axes, moments about the TCP."""
        m, d = self.model, self.data
        total = np.zeros(6)
        local = np.zeros(6)
        p_tcp = d.site_xpos[self.tcp_site]
        for i in range(d.ncon):
            con = d.contact[i]
            b1 = m.geom_bodyid[con.geom1] in self._robot_bodies
            b2 = m.geom_bodyid[con.geom2] in self._robot_bodies
            if b1 == b2:
                continue
            mujoco.mj_contactForce(m, d, i, local)
            frame = con.frame.reshape(3, 3)  # rows: normal, tangent1, tangent2 (world)
            force = frame.T @ local[:3]  # force of geom1 on geom2, world axes
            if b1:  # the robot is geom1: it receives the opposite force
                force = -force
            total[:3] += force
            total[3:] += np.cross(con.pos - p_tcp, force)
        return total

    def _apply_tcp_wrench(self, wrench: np.ndarray) -> None:
        self._qfrc[:] = 0.0
        if np.any(wrench):
            mujoco.mj_applyFT(self.model, self.data, wrench[:3], wrench[3:],
                              self.data.site_xpos[self.tcp_site], self.tcp_body, self._qfrc)
        else:
            self._wrench_active = False
        self.data.qfrc_applied[:] = self._qfrc

    def _subtree(self, root: int) -> frozenset[int]:
        bodies = {root}
        for b in range(self.model.nbody):
            parent = b
            while parent not in (0, root):
                parent = self.model.body_parentid[parent]
            if parent == root:
                bodies.add(b)
        return frozenset(bodies)

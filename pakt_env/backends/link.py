"""Everything below the 10 Hz policy behind one interface: the robot link.

A :class:`RobotLink` takes one command per policy period (a body-frame delta of the TCP, or
none while the operator guides the robot) and runs the 1 kHz control stack on a robot for that
period; it reports a :class:`LinkState`. :class:`StackLink` is the link of this process: a
:class:`~pakt_env.control.stack.ControlStack` closing the loop on any
:class:`~pakt_env.backends.base.RobotBackend`, tick by tick (so a real-time server can pace the
ticks itself). :class:`pakt_env.backends.simulated.SimulatedRobot` adds the MuJoCo scene of a
task; :class:`pakt_env.remote.client.RemoteRobot` is the same interface over the network to a
control server (:mod:`pakt_env.remote.server`). Imports neither MuJoCo, Gymnasium nor torch.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass, field

import numpy as np

from pakt_env.control.lie import pose_error
from pakt_env.control.limits import MotionLimits
from pakt_env.control.reference import ReferenceGenerator
from pakt_env.control.stack import GUIDE, ControlStack
from pakt_env.robot.backend import RobotBackend
from pakt_env.robot.model import PandaModel


@dataclass
class LinkState:
    """What the env learns from the robot side after a reset or a policy period.

    ``tcp_p`` (3,) [m] and ``tcp_R`` (3, 3): measured TCP pose, base frame; ``tcp_twist`` (6,)
    ``[v (m/s); w (rad/s)]``, base axes at the TCP; ``ctrl_p``/``ctrl_R``: the TCP pose the
    controller computed at its last tick (the guided step's realized delta is taken between two
    of these); ``wrench_estimate`` (6,) [N, Nm]: the observer's external wrench at the TCP;
    ``saturation`` (3,): ticks of the period on the reference generator's velocity,
    acceleration, jerk limit; ``workspace_clipped``: policy targets / guide ticks clipped to the
    safety box; ``safety_faults``: torques the safety layer refused since the reset; ``time``
    [s] robot time. Simulation only (else None): ``contact_wrench`` (6,) ground truth of the
    part/robot against the environment, ``success`` and ``status`` of the task's test.
    ``server``: what a control server adds (held after a lost heartbeat, loop timing, faults)."""

    tcp_p: np.ndarray
    tcp_R: np.ndarray
    tcp_twist: np.ndarray
    ctrl_p: np.ndarray
    ctrl_R: np.ndarray
    wrench_estimate: np.ndarray
    saturation: np.ndarray
    workspace_clipped: int
    safety_faults: int
    time: float
    contact_wrench: np.ndarray | None = None
    success: bool | None = None
    status: str | None = None
    server: dict = field(default_factory=dict)


class RobotLink(abc.ABC):
    """The robot side of an env: reset to a TCP pose, run one policy period, guide mode."""

    #: Whether the link reports the simulator's ground truth (contact wrench, task success).
    ground_truth: bool = False

    @abc.abstractmethod
    def reset(self, p: np.ndarray, R: np.ndarray) -> LinkState:
        """Bring the TCP to pose ``(p, R)`` (base frame) in policy mode, holding it."""

    @abc.abstractmethod
    def step(self, delta: np.ndarray | None) -> LinkState:
        """One policy period: command the body-frame TCP delta ``[dp (m); dtheta (rad)]``
        (``None``: no new target; what guide mode uses), then run the period's ticks."""

    @abc.abstractmethod
    def set_guiding(self, engaged: bool) -> None:
        """Dead-man: guide mode on (admittance drives the reference) or off (hold)."""

    def set_hand_wrench(self, wrench) -> None:
        """Inject a physical wrench at the TCP (simulation only)."""
        raise NotImplementedError(f"{type(self).__name__} cannot inject forces: a person pushes the real robot")

    def render(self, camera: str, size: int) -> np.ndarray:
        """RGB image (size, size, 3) uint8 of a named camera."""
        raise NotImplementedError(f"{type(self).__name__} has no cameras")

    def close(self) -> None:  # noqa: B027 (most links hold nothing to release)
        """Release the link's resources."""


def task_stack(task, controller: str, robot, *, controller_params=None,
               gravity_by_robot: bool) -> tuple[ControlStack, PandaModel]:
    """The run's control stack for ``task`` (an :class:`~pakt_env.tasks.base.InsertionTask`):
    ``controller`` (a ``conf/controller`` name, ``controller_params`` overriding its keys) with the
    task's motion limits and workspace box on the model of ``robot`` (a
    :class:`~pakt_env.robot.RobotParams`) carrying the task's payload; the one place a robot link
    of any backend, simulated or real, gets its stack."""
    from pakt_env.control.params import ControllerParams

    model = PandaModel(robot, payload=task.payload)
    stack = ControlStack(ControllerParams.load(controller, controller_params), task.motion_limits, robot=robot,
                         model=model, gravity_by_robot=gravity_by_robot, workspace=task.workspace_box())
    return stack, model


class StackLink(RobotLink):
    """The control stack on a robot backend in this process; ticks at the caller's pace."""

    def __init__(self, stack: ControlStack, backend: RobotBackend, model: PandaModel, ticks_per_period: int):
        self.stack, self.backend, self.model = stack, backend, model
        self.ticks_per_period = ticks_per_period

    @property
    def guiding(self) -> bool:
        return self.stack.mode == GUIDE

    def command(self, delta: np.ndarray | None) -> None:
        """The period's command (see :meth:`RobotLink.step`)."""
        if delta is not None and not self.guiding:
            self.stack.command_action(delta)

    def tick(self) -> None:
        """One 1 kHz tick: :meth:`control`, then :meth:`advance`."""
        self.control()
        self.advance()

    def control(self) -> None:
        """Read the state, compute this tick's torque, write it."""
        self.backend.write_torque(self.stack.tick(self.backend.read_state()))

    def advance(self) -> None:
        """Advance to the next tick (a real robot: wait for its next state)."""
        self.backend.tick()

    #: Whether :meth:`reset` places the robot at once (simulation) rather than moving it there.
    teleports = True
    #: Whether a reset move is under way (only a robot that moves to its reset pose has one).
    moving = False

    def hold(self) -> None:
        """Leave guide mode if engaged and hold the measured pose (lost heartbeat, faults)."""
        self.stack.hold()

    def close(self) -> None:
        """Stop the backend's control (a real robot leaves torque control)."""
        close = getattr(self.backend, "close", None)
        if close is not None:
            close()

    def step(self, delta: np.ndarray | None) -> LinkState:
        self.command(delta)
        for _ in range(self.ticks_per_period):
            self.tick()
        return self.report()

    def set_guiding(self, engaged: bool) -> None:
        if engaged and not self.guiding:
            self.stack.engage_guide()
        elif not engaged and self.guiding:
            self.stack.release_guide()

    def measured_tcp(self, dyn) -> tuple[np.ndarray, np.ndarray]:
        """The measured TCP pose from the kinematics ``dyn`` of the measured joints."""
        return dyn.p.copy(), dyn.R.copy()

    def report(self) -> LinkState:
        """The state now; consumes the saturation and workspace-clip counters."""
        state = self.backend.read_state()
        dyn = self.model.update(state.q, state.dq)
        p, R = self.measured_tcp(dyn)
        stack = self.stack
        return LinkState(tcp_p=p, tcp_R=R, tcp_twist=dyn.twist.copy(), ctrl_p=stack.dyn.p.copy(),
                         ctrl_R=stack.dyn.R.copy(), wrench_estimate=stack.wrench_estimate.copy(),
                         saturation=stack.take_saturation(), workspace_clipped=stack.take_workspace_clips(),
                         safety_faults=stack.safety.faults, time=float(state.time))


class RealRobot(StackLink):
    """A real robot: no ground truth, and a reset *moves* the TCP to the requested pose through
    a reference generator with conservative ``reset_limits`` (whatever the run's controller and
    limits), the run's controller tracking the moving pose. The move ends once the reference
    has arrived and the TCP has come to rest (below 1 mm/s for ``SETTLE_TICKS``); the pose then
    reached is what the episode starts from (unmodelled friction leaves a static offset), and
    ``reset_error`` holds its distance ``(m, rad)`` to the request. A rest farther than
    ``tolerance`` from it, or a move longer than ``timeout_s``, raises ``TimeoutError``. A
    real-time server ticks the link itself: it calls :meth:`begin_reset` and keeps ticking until
    :attr:`moving` is False."""

    ground_truth = False
    teleports = False
    SETTLE_TICKS = 100

    def __init__(self, stack: ControlStack, backend: RobotBackend, model: PandaModel, ticks_per_period: int, *,
                 reset_limits: MotionLimits, reset_bandwidth: float, tolerance: tuple[float, float],
                 timeout_s: float):
        super().__init__(stack, backend, model, ticks_per_period)
        self.mover = ReferenceGenerator(reset_bandwidth, reset_limits, backend.dt)
        self.tolerance, self.timeout_ticks = tolerance, int(round(timeout_s / backend.dt))
        self.reset_error = (0.0, 0.0)
        self._goal: tuple[np.ndarray, np.ndarray] | None = None
        self._move_ticks = self._still_ticks = 0
        self._zero6 = np.zeros(6)

    @property
    def moving(self) -> bool:
        return self._goal is not None

    def warm_up(self) -> None:
        """Run the loop's compiled kernels once without commanding the robot (the first call
        of each loads it: hundreds of ms a robot in torque control would not wait). Ends with
        the stack reset to the measured state."""
        state = self.backend.read_state()
        self.stack.reset(state)
        self.stack.tick(state)
        self.mover.reset(self.stack.dyn.p, self.stack.dyn.R)
        self.mover.step(self.stack.dyn.p, self.stack.dyn.R, self._zero6, self._zero6)
        pose_error(self.stack.dyn.p, self.stack.dyn.R, self.mover.p, self.mover.R)
        self.report()
        self.stack.reset(state)

    def begin_reset(self, p: np.ndarray, R: np.ndarray) -> None:
        """Start the move to ``(p, R)`` from the measured pose, in policy mode (the safety layer
        keeps its last torque: resetting it mid-control would be a torque step)."""
        self.stack.hold()
        self.mover.reset(self.stack.dyn.p, self.stack.dyn.R)
        self._goal, self._move_ticks, self._still_ticks = (np.array(p, float), np.array(R, float)), 0, 0

    def control(self) -> None:
        if self._goal is None:
            super().control()
            return
        p, R = self._goal
        self.mover.step(p, R, self._zero6, self._zero6)
        self.stack.command_pose(self.mover.p, self.mover.R)
        super().control()
        self._move_ticks += 1
        arrived = np.linalg.norm(pose_error(p, R, self.mover.p, self.mover.R)) < 1e-6
        still = np.linalg.norm(self.stack.dyn.twist[:3]) < 1e-3  # m/s
        self._still_ticks = self._still_ticks + 1 if arrived and still else 0
        e = pose_error(p, R, self.stack.dyn.p, self.stack.dyn.R)
        self.reset_error = (float(np.linalg.norm(e[:3])), float(np.linalg.norm(e[3:])))
        if self._still_ticks >= self.SETTLE_TICKS or self._move_ticks >= self.timeout_ticks:
            self._goal = None
            self.stack.hold()
            far = self.reset_error[0] > self.tolerance[0] or self.reset_error[1] > self.tolerance[1]
            if far or self._still_ticks < self.SETTLE_TICKS:
                raise TimeoutError(f"reset move ended {self.reset_error[0] * 1e3:.1f} mm, {self.reset_error[1]:.3f} "
                                   f"rad from the pose after {self._move_ticks} ticks (tolerance "
                                   f"{self.tolerance[0] * 1e3:.0f} mm, {self.tolerance[1]} rad)")

    def reset(self, p: np.ndarray, R: np.ndarray) -> LinkState:
        self.begin_reset(p, R)
        while self.moving:
            self.tick()
        return self.report()

    def report(self) -> LinkState:
        state = super().report()
        state.server["reset_error"] = list(self.reset_error)
        return state

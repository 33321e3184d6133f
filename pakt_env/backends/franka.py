"""Real Franka robots as :class:`~pakt_env.backends.base.RobotBackend` s, in torque control.

:class:`FrankaBackend`: a Franka Research 3 through ``pylibfranka`` (libfranka's own Python
bindings, robot server protocol 10; FR3 only). :class:`~pakt_env.backends.panda.PandaBackend`:
a Panda (system 4.x) through ``panda-python``'s libfranka 0.9 bindings. What both share
(:class:`LibfrankaBackend`): the robot adds gravity compensation itself (``gravity_by_robot``),
so the stack must not; the robot paces the loop: ``tick`` blocks until the next 1 ms state
(``paced_by_robot``), and a period longer than one tick counts the ticks missed. Each command is
bounded once more against the torque the robot last applied (``tau_J_d``), beside the stack's
safety layer: a step over 1 Nm per cycle trips ``controller_torque_discontinuity``. The
measured joint torque ``tau_J`` feeds our momentum observer; the robot's own ``O_F_ext_hat_K`` is
reported beside our estimate with its sign flipped, because libfranka's is the wrench the robot
exerts on the environment and ours the one the environment exerts on the robot (design notes 5).
A reflex or a communication error raises :class:`FrankaFault`; ``recover`` runs libfranka's
automatic error recovery and restarts torque control, and is only called on an explicit request.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass

import numpy as np

from pakt_env.config import build_with_overrides, load_config
from pakt_env.errors import ConfigError, RobotError
from pakt_env.robot.backend import RobotBackend, RobotState


class FrankaFault(RobotError):
    """The robot stopped (reflex, communication or limit error); the message names the errors."""


@dataclass(frozen=True)
class CollisionBehavior:
    """``set_collision_behavior`` thresholds (values: ``conf/hardware/<robot>.yaml``): joint torques
    (7) [Nm] and Cartesian forces/torques (6) [N, Nm]; above ``upper`` the robot stops with a
    reflex, above ``lower`` it reports contact."""

    lower_torque: tuple[float, ...]
    upper_torque: tuple[float, ...]
    lower_force: tuple[float, ...]
    upper_force: tuple[float, ...]

    def __post_init__(self):
        for key, size in (("lower_torque", 7), ("upper_torque", 7), ("lower_force", 6), ("upper_force", 6)):
            value = tuple(float(v) for v in getattr(self, key))
            if len(value) != size or min(value) <= 0:
                raise ConfigError(f"hardware.collision.{key} must be {size} positive values, got {value}")
            object.__setattr__(self, key, value)
        if any(lo > hi for lo, hi in zip(self.lower_torque + self.lower_force, self.upper_torque + self.upper_force)):
            raise ConfigError("hardware.collision: every lower threshold must be <= its upper one")

    @classmethod
    def load(cls, overrides=None, robot: str = "fr3") -> CollisionBehavior:
        return build_with_overrides(cls, load_config(f"hardware/{robot}")["collision"], overrides,
                                    "hardware.collision")


def _error_names(errors) -> list[str]:
    return sorted(name for name in dir(errors) if not name.startswith("_") and getattr(errors, name) is True)


class LibfrankaBackend(RobotBackend):
    """What the libfranka robots share: the last robot state ``_state`` (libfranka's
    ``RobotState``), the torque bound against ``tau_J_d``, error names and the robot's own wrench
    estimate. ``gravity_of(q) -> (7,)``: only for simulators whose ``tau_J`` mirrors the command
    (franka-sim, franky-sim): the measured torque is then the command plus the gravity the robot
    compensates; a real robot's torque sensors measure it directly (None). ``torque_rate_limit``
    [Nm/s] bounds every command against the torque the robot reports it applied (``tau_J_d``),
    as libfranka's ``limitRate`` does: the stack's safety layer bounds the change between *our*
    commands, but after a late cycle the robot may not have applied the previous one."""

    gravity_by_robot = True
    paced_by_robot = True
    #: ``conf/hardware/<hardware>.yaml`` holds the robot's default collision thresholds.
    hardware = "fr3"

    def __init__(self, robot, collision: CollisionBehavior | None, torque_rate_limit: float, gravity_of=None):
        c = collision or CollisionBehavior.load(robot=self.hardware)
        robot.set_collision_behavior(list(c.lower_torque), list(c.upper_torque), list(c.lower_force),
                                     list(c.upper_force))
        self.robot = robot
        self._state = robot.read_once()
        self._gravity_of = gravity_of
        self._max_step = torque_rate_limit * self.dt
        self.missed_ticks = 0

    @property
    def dt(self) -> float:
        return 1e-3

    def read_state(self) -> RobotState:
        s = self._state
        q, tau = np.array(s.q), np.array(s.tau_J)
        if self._gravity_of is not None:
            tau = tau + self._gravity_of(q)
        return RobotState(q=q, dq=np.array(s.dq), tau_motor=tau, time=s.time.to_sec())

    def bounded(self, tau: np.ndarray) -> list[float]:
        """``tau`` within ``torque_rate_limit * dt`` of the torque the robot last applied."""
        applied = np.array(self._state.tau_J_d)
        return np.clip(np.asarray(tau, dtype=float), applied - self._max_step, applied + self._max_step).tolist()

    def count_missed(self, period_s: float) -> None:
        self.missed_ticks += max(0, int(round(period_s / self.dt)) - 1)

    @staticmethod
    def error_flags(state) -> list[str]:
        """The current and last-motion error flags set in a libfranka ``RobotState``."""
        return sorted(set(_error_names(state.current_errors)) | set(_error_names(state.last_motion_errors)))

    def errors(self) -> list[str]:
        """The robot's error flags that are set."""
        return self.error_flags(self._state if self.controlling else self.robot.read_once())

    def robot_wrench_estimate(self) -> np.ndarray:
        """The robot's own external-wrench estimate, flipped to our sign (on the robot), TCP
        point, base axes."""
        return -np.array(self._state.O_F_ext_hat_K)

    @property
    @abc.abstractmethod
    def controlling(self) -> bool:
        """Torque control is running."""


class FrankaBackend(LibfrankaBackend):
    """An FR3 at ``ip`` in torque control through pylibfranka: ``readOnce`` / ``writeOnce``
    (``writeOnce`` itself does not rate-limit). ``realtime`` makes libfranka enforce a
    real-time scheduler (``RealtimeConfig.kEnforce``; needs an RT kernel), else it is ignored."""

    def __init__(self, ip: str, *, realtime: bool = False, collision: CollisionBehavior | None = None,
                 torque_rate_limit: float = 950.0, gravity_of=None):
        import pylibfranka

        self._lib = pylibfranka
        config = pylibfranka.RealtimeConfig.kEnforce if realtime else pylibfranka.RealtimeConfig.kIgnore
        try:
            robot = pylibfranka.Robot(ip, config)
        except pylibfranka.NetworkException as err:
            raise FrankaFault(f"cannot reach the robot at {ip}: {err}") from None
        self._control = None
        super().__init__(robot, collision, torque_rate_limit, gravity_of)

    @property
    def controlling(self) -> bool:
        return self._control is not None

    def start(self) -> None:
        """Enter torque control (the robot must be idle, its brakes open, FCI active)."""
        try:
            self._control = self.robot.start_torque_control()
            self._state, _ = self._control.readOnce()
        except (self._lib.ControlException, self._lib.CommandException) as err:
            raise FrankaFault(f"cannot start torque control: {err}") from None

    def write_torque(self, tau: np.ndarray) -> None:
        if self._control is None:
            raise FrankaFault("torque control is not running (start() or recover() first)")
        try:
            self._control.writeOnce(self._lib.Torques(self.bounded(tau)))
        except self._lib.ControlException as err:
            self._control = None
            raise FrankaFault(f"{err} {self.errors()}") from None

    def tick(self) -> None:
        try:
            self._state, period = self._control.readOnce()
        except self._lib.ControlException as err:
            self._control = None
            raise FrankaFault(f"{err} {self.errors()}") from None
        self.count_missed(period.to_sec())

    def recover(self) -> None:
        """libfranka's automatic error recovery, then torque control again."""
        try:
            self.robot.automatic_error_recovery()
        except (self._lib.CommandException, self._lib.NetworkException) as err:
            raise FrankaFault(f"automatic error recovery failed: {err}") from None
        self.start()

    def close(self) -> None:
        """Leave torque control and drop the connection."""
        try:
            if self._control is not None:
                self.robot.stop()
        finally:
            self._control = None
            self.robot = None

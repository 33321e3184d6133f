"""Robot-backend interface: what the 1 kHz controller needs from a robot, nothing more.

A backend reads the joint state, takes one joint-torque command per tick and advances time by
one controller tick (1 ms). Simulated and real robots implement the same four calls.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass

import numpy as np


@dataclass
class RobotState:
    """Joint state at one tick: ``q`` [rad], ``dq`` [rad/s], ``tau_motor`` [Nm] (torque the
    motors applied over the last tick, including the robot's own gravity compensation),
    ``time`` [s]."""

    q: np.ndarray
    dq: np.ndarray
    tau_motor: np.ndarray
    time: float


class RobotBackend(abc.ABC):
    """A torque-controlled 7-DoF arm ticking at the controller rate."""

    #: True when the robot adds gravity compensation to the commanded torque itself (Franka).
    gravity_by_robot: bool = False
    #: True when :meth:`tick` blocks until the robot's next state (a real robot keeps the time).
    paced_by_robot: bool = False
    #: Controller periods the robot reports missed (a real robot's count; a simulator misses none).
    missed_ticks: int = 0

    @abc.abstractmethod
    def read_state(self) -> RobotState:
        """Joint state at the current tick."""

    @abc.abstractmethod
    def write_torque(self, tau: np.ndarray) -> None:
        """Joint torque (7,) [Nm] to apply during the next tick (gravity excluded if
        :attr:`gravity_by_robot`)."""

    @abc.abstractmethod
    def tick(self) -> None:
        """Advance by one controller period."""

    @property
    @abc.abstractmethod
    def dt(self) -> float:
        """Controller period [s]."""

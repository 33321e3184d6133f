"""A Panda (Franka Emika, system 4.x) as a :class:`~pakt_env.backends.base.RobotBackend`,
through panda-python's bindings of libfranka 0.9.2 (``panda_py.libfranka``; extra ``panda``).

libfranka 0.9 has no ``readOnce``/``writeOnce``: ``Robot.control(callback)`` runs the 1 kHz loop
itself and calls ``callback(state, period) -> Torques`` every cycle. :class:`PandaBackend` runs
that loop in a thread of its own and offers the FR3's pull interface on top of it: the callback
publishes each state and waits up to ``reply_budget_s`` for the torque that the server's loop
computes from that state (:meth:`~PandaBackend.write_torque`), bounds it against ``tau_J_d`` and
returns it. A torque that misses the budget is replaced by the newest one there is and the cycle
counts as missed (``missed_ticks``, with the periods the robot reports missed). libfranka's own
rate limiter stays on as a second bound; its low-pass filter is off (cutoff 1 kHz), so the
stack's torques go out as computed. A reflex or communication error ends libfranka's loop; the
next :meth:`~PandaBackend.tick` raises :class:`~pakt_env.backends.franka.FrankaFault`, and only an
explicit :meth:`~PandaBackend.recover` restarts control.
"""

from __future__ import annotations

import threading

import numpy as np

from pakt_env.backends.franka import CollisionBehavior, FrankaFault, LibfrankaBackend
from pakt_env.robot.backend import RobotState

NO_FILTER_HZ = 1000.0  # libfranka's maximum cutoff frequency: its torque low-pass filter off


class PandaBackend(LibfrankaBackend):
    """A Panda at ``ip`` in torque control. ``realtime`` makes libfranka enforce a real-time
    scheduler (needs an RT kernel). ``reply_budget_s``: how long a cycle waits for its torque;
    ``state_timeout_s``: how long :meth:`tick` waits for the next state before it faults.
    ``robot``: a libfranka 0.9 ``Robot`` to drive instead of connecting to ``ip``."""

    hardware = "panda"

    def __init__(self, ip: str, *, realtime: bool = False, collision: CollisionBehavior | None = None,
                 torque_rate_limit: float = 950.0, gravity_of=None, reply_budget_s: float = 5e-4,
                 state_timeout_s: float = 0.1, robot=None):
        import panda_py.libfranka as lf

        self._lf = lf
        if robot is None:
            config = lf.RealtimeConfig.kEnforce if realtime else lf.RealtimeConfig.kIgnore
            try:
                robot = lf.Robot(ip, config)
            except RuntimeError as err:  # panda-python raises libfranka's errors as RuntimeError
                raise FrankaFault(f"cannot reach the robot at {ip}: {err}") from None
        self.reply_budget_s, self.state_timeout_s = reply_budget_s, state_timeout_s
        self._cv = threading.Condition()
        self._thread: threading.Thread | None = None
        self._fault: str | None = None
        self._stopping = False
        self._seq = self._read_seq = self._torque_seq = 0  # state counter; state read; state the torque is for
        self._period = 0.0
        self._torque = np.zeros(7)
        super().__init__(robot, collision, torque_rate_limit, gravity_of)

    @property
    def controlling(self) -> bool:
        return self._thread is not None and self._thread.is_alive() and self._fault is None

    def start(self) -> None:
        """Start libfranka's control loop and wait for its first state."""
        if self.controlling:
            raise FrankaFault("torque control is already running")
        with self._cv:
            self._fault, self._stopping = None, False
            self._torque, self._torque_seq = np.zeros(7), self._seq  # nothing but the robot's gravity
        self._thread = threading.Thread(target=self._run, name="libfranka-0.9-control", daemon=True)
        self._thread.start()
        self.tick()

    def _run(self) -> None:
        try:
            self.robot.control(self._on_cycle, limit_rate=True, cutoff_frequency=NO_FILTER_HZ)
            error = None if self._stopping else "libfranka's control loop ended"
        except RuntimeError as err:
            error = str(err)
        if error is not None:
            try:
                error += f" {self.error_flags(self.robot.read_once())}"
            except RuntimeError:
                pass
        with self._cv:
            self._fault = error
            self._cv.notify_all()

    def _on_cycle(self, state, period):
        """libfranka's callback (its thread, every 1 ms): publish ``state``, wait for its torque."""
        with self._cv:
            self._state, self._period = state, period.to_sec()
            self._seq += 1
            seq = self._seq
            self._cv.notify_all()
            if not self._cv.wait_for(lambda: self._torque_seq >= seq or self._stopping, self.reply_budget_s):
                self.missed_ticks += 1  # the newest torque there is goes out instead
            command = self._lf.Torques(self.bounded(self._torque))
            return self._lf.motion_finished(command) if self._stopping else command

    def read_state(self) -> RobotState:
        with self._cv:
            self._read_seq = self._seq
            return super().read_state()

    def write_torque(self, tau: np.ndarray) -> None:
        with self._cv:
            if self._fault is not None or not self.controlling:
                raise FrankaFault(self._fault or "torque control is not running (start() or recover() first)")
            self._torque, self._torque_seq = np.asarray(tau, dtype=float).copy(), self._read_seq
            self._cv.notify_all()

    def tick(self) -> None:
        with self._cv:
            if not self._cv.wait_for(lambda: self._seq > self._read_seq or self._fault is not None,
                                     self.state_timeout_s):
                raise FrankaFault(f"no robot state for {self.state_timeout_s} s")
            if self._fault is not None:
                raise FrankaFault(self._fault)
            self.count_missed(self._period)

    def recover(self) -> None:
        """libfranka's automatic error recovery, then torque control again."""
        if self._thread is not None:
            self._thread.join(timeout=1.0)
        try:
            self.robot.automatic_error_recovery()
            self._state = self.robot.read_once()
        except RuntimeError as err:
            raise FrankaFault(f"automatic error recovery failed: {err}") from None
        self.start()

    def close(self) -> None:
        """End libfranka's loop (``motion_finished``) and drop the connection."""
        with self._cv:
            self._stopping = True
            self._cv.notify_all()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
        self._thread, self.robot = None, None

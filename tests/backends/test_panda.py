"""The Panda backend (panda-python's libfranka 0.9) without a Panda: panda-python's own objects
where they work offline (``Torques``, ``Duration``, ``motion_finished``, ``Robot`` failing to
connect), and libfranka 0.9's control-loop contract (``Robot.control(callback)`` calling back
every cycle until ``motion_finished``, raising on a reflex) played by ``CycleRobot``. Untested
without a Panda: the real robot's timing, reflexes and its ``RobotState``."""

import threading
import time
from types import SimpleNamespace

import numpy as np
import pytest

lf = pytest.importorskip("panda_py.libfranka")

from pakt_env.backends.franka import FrankaFault  # noqa: E402
from pakt_env.backends.panda import NO_FILTER_HZ, PandaBackend  # noqa: E402

FLAGS = ("joint_reflex", "communication_constraints_violation")


def flags(**set_):
    return SimpleNamespace(**{name: set_.get(name, False) for name in FLAGS})


class CycleRobot:
    """libfranka 0.9's ``Robot`` as far as the backend uses it: ``control`` calls ``callback(state,
    period)`` every ``period_s`` and sends what it returns; the state reports the last command as
    ``tau_J_d``; a reflex at cycle ``reflex_at`` raises as panda-python does (RuntimeError)."""

    def __init__(self, period_s=1e-3, reflex_at=None):
        self.period_s, self.reflex_at = period_s, reflex_at
        self.sent, self.control_calls, self.recoveries, self.collision = [], [], 0, None
        self.cycle, self.last = 0, np.zeros(7)
        self.errors = flags()

    def state(self):
        q = np.full(7, 0.001 * self.cycle)  # the cycle number, readable from the state
        return SimpleNamespace(q=q.tolist(), dq=[0.0] * 7, tau_J=self.last.tolist(), tau_J_d=self.last.tolist(),
                               time=lf.Duration(self.cycle), O_F_ext_hat_K=[1.0, 0, 0, 0, 0, 0],
                               current_errors=self.errors, last_motion_errors=flags())

    def set_collision_behavior(self, *thresholds):
        self.collision = thresholds

    def read_once(self):
        return self.state()

    def control(self, callback, limit_rate=True, cutoff_frequency=100.0):
        self.control_calls.append((limit_rate, cutoff_frequency))
        while True:
            start = time.perf_counter()
            self.cycle += 1
            command = callback(self.state(), lf.Duration(1))
            assert isinstance(command, lf.Torques)
            self.last = np.array(command.tau_J)
            self.sent.append((self.cycle, self.last.copy()))
            if command.motion_finished:
                return
            if self.cycle == self.reflex_at:
                self.errors = flags(joint_reflex=True)
                raise RuntimeError("libfranka: Motion aborted by reflex! ['joint_reflex']")
            while time.perf_counter() - start < self.period_s:
                time.sleep(1e-4)

    def automatic_error_recovery(self):
        self.recoveries += 1
        self.errors = flags()


def controller(state):
    """A torque that names the state it was computed from (q = 0.001 x cycle), small steps."""
    return np.full(7, 0.5 * state.q[0] / 0.001 % 1.0)


def run_loop(backend, ticks):
    """What the server's paced loop does: read, compute, write, wait for the next state."""
    for _ in range(ticks):
        backend.write_torque(controller(backend.read_state()))
        backend.tick()


def test_every_cycle_sends_the_torque_computed_from_its_own_state():
    robot = CycleRobot(period_s=2e-3)
    # A budget no stall of a loaded test machine reaches: this test is about which state each
    # command is computed from (the next one counts the cycles that miss the real budget).
    backend = PandaBackend("sim", robot=robot, reply_budget_s=0.5)
    backend.start()
    run_loop(backend, 100)
    backend.close()
    assert robot.control_calls == [(True, NO_FILTER_HZ)]  # libfranka's rate limiter on, its filter off
    assert robot.collision[0] == [20.0, 20.0, 18.0, 18.0, 16.0, 14.0, 12.0]  # conf/hardware/panda.yaml
    cycles = dict(robot.sent)
    assert backend.missed_ticks == 0
    # Cycle k (after the start-up cycle) sends the torque computed from cycle k's state.
    for k in range(2, 100):
        assert np.allclose(cycles[k], np.full(7, 0.5 * k % 1.0)), k
    assert robot.cycle < 110 and not backend.controlling  # close() ended libfranka's loop


def test_commands_are_bounded_against_the_applied_torque_and_late_cycles_are_counted():
    robot = CycleRobot(period_s=2e-3)
    backend = PandaBackend("sim", robot=robot, reply_budget_s=0.02, torque_rate_limit=950.0)
    backend.start()
    backend.read_state()
    backend.write_torque(np.full(7, 30.0))  # a 0 -> 30 Nm step
    backend.tick()
    assert np.allclose(robot.sent[-1][1], 0.95)  # 950 Nm/s x 1 ms above tau_J_d = 0
    backend.read_state()
    backend.write_torque(np.full(7, 30.0))
    backend.tick()
    assert np.allclose(robot.sent[-1][1], 1.9)
    stalled = CycleRobot(period_s=1e-3)
    slow = PandaBackend("sim", robot=stalled, reply_budget_s=5e-4)
    slow.start()
    slow.read_state()
    first, missed_before = stalled.cycle, slow.missed_ticks
    # The server's loop stalls until the robot has run 10 cycles (polled, however loaded the
    # machine): those cycles go out with the newest torque there is, and each counts as missed.
    deadline = time.monotonic() + 10.0
    while stalled.cycle - first < 10 and time.monotonic() < deadline:
        time.sleep(1e-3)
    at_least = stalled.cycle - first
    slow.write_torque(np.zeros(7))
    slow.tick()
    at_most = stalled.cycle - first
    assert at_least >= 10, "the simulated robot's 1 kHz thread did not run"
    assert at_least - 1 <= slow.missed_ticks - missed_before <= at_most + 1
    backend.close()
    slow.close()


def test_a_reflex_is_reported_refuses_torques_and_recovers_only_on_request():
    robot = CycleRobot(period_s=1e-3, reflex_at=30)
    backend = PandaBackend("sim", robot=robot, reply_budget_s=0.5)  # about the reflex, not the budget
    backend.start()
    with pytest.raises(FrankaFault, match=r"aborted by reflex.*joint_reflex"):
        run_loop(backend, 100)
    assert not backend.controlling and robot.recoveries == 0
    with pytest.raises(FrankaFault, match="reflex"):
        backend.write_torque(np.zeros(7))
    robot.reflex_at = None
    backend.recover()
    assert robot.recoveries == 1 and backend.controlling and backend.errors() == []
    run_loop(backend, 20)
    assert len(robot.control_calls) == 2
    backend.close()


def test_a_silent_robot_faults_and_an_unreachable_one_is_named():
    robot = CycleRobot()
    backend = PandaBackend("sim", robot=robot, state_timeout_s=0.05)
    gate = threading.Event()
    robot.control = lambda callback, **_: gate.wait(2.0)  # a loop that never calls back
    with pytest.raises(FrankaFault, match="no robot state for 0.05 s"):
        backend.start()
    gate.set()
    with pytest.raises(FrankaFault, match="cannot reach the robot at 127.0.0.1"):
        PandaBackend("127.0.0.1")  # panda-python's own Robot: nothing serves FCI here
    assert np.allclose(PandaBackend("sim", robot=CycleRobot()).robot_wrench_estimate()[0], -1.0)  # our sign

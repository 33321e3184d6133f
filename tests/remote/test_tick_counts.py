"""The real-time loop's own timing report, on a clock the test controls: a tick that starts more
than LATE_S after its deadline is counted late, and one that starts whole periods behind also
counts those periods missed and restarts the schedule there (so one stall is counted once)."""

import types

import numpy as np

from pakt_env.bench.server_process import free_loopback_address
from pakt_env.remote import realtime
from pakt_env.remote.realtime import LATE_S
from pakt_env.remote.server import ControlServer

DT = 1e-3


class Clock:
    """Time that moves only when the loop reads it (a little, as reading takes), sleeps or works."""

    def __init__(self):
        self.t = 0.0

    def perf_counter(self) -> float:
        self.t += 2e-5
        return self.t

    def sleep(self, seconds: float) -> None:
        self.t += max(0.0, seconds)


class Link:
    """A link whose control() takes ``cost[tick]`` seconds of the clock; stops the loop after the last."""

    def __init__(self, server, clock, costs):
        self.server, self.clock, self.costs, self.tick = server, clock, costs, 0
        self.stack = types.SimpleNamespace(robot=types.SimpleNamespace(control_dt=DT, policy_dt=0.1))
        self.backend = types.SimpleNamespace(paced_by_robot=False, missed_ticks=0)
        self.moving, self.ground_truth = False, False

    def control(self):
        self.clock.t += self.costs[self.tick]
        self.tick += 1
        if self.tick == len(self.costs):
            self.server._stop.set()

    def advance(self):
        pass


def test_late_and_missed_ticks_are_counted_once_per_stall(monkeypatch):
    clock = Clock()
    monkeypatch.setattr(realtime, "time", types.SimpleNamespace(perf_counter=clock.perf_counter, sleep=clock.sleep))
    server = ControlServer(free_loopback_address(), realtime=True)
    try:
        costs = np.full(400, 1e-4)  # 0.1 ms of work per 1 ms tick: on time
        costs[[50, 120]] = 1.0e-3 + LATE_S + 2e-4  # the next tick starts 0.7 ms late: late, nothing missed
        costs[[200, 300]] = 5.3e-3  # the next starts 4.3 ms late: late, 4 whole periods missed
        server.link, server.stepping = Link(server, clock, costs), True  # stepping: no heartbeat hold
        server._control_loop()
        assert server.ticks == len(costs) and server.fault is None
        schedule = server.schedule
        assert schedule.late_ticks == 4
        assert schedule.missed_ticks == 2 * 4
        assert 4.2e-3 < schedule.max_late < 4.4e-3
        info = server._server_info()
        assert (info["late_ticks"], info["missed_ticks"]) == (4, 8)
    finally:
        server.link = None
        server.close()

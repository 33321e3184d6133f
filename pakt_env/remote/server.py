"""``pakt-control-server``: the 1 kHz control stack and a robot behind a ZeroMQ REP socket.

The paper's layout: this process runs beside the robot (a real-time PC), the policy, the env and
the trainer on another machine (:class:`pakt_env.remote.client.RemoteRobot`, or
``gym.make(..., server="tcp://HOST:PORT")``). Messages: :mod:`pakt_env.remote.protocol`.

Two clocks:

* ``lockstep`` (the simulated robot's default): time advances only with commands; a ``step``
  runs the period's 100 ticks as fast as the machine allows and replies. Deterministic: the same
  seeds give the same trajectories as the env's embedded simulation.
* ``realtime``: a control thread ticks every 1 ms of wall time whether or not commands arrive
  (what a robot needs); a ``step`` applies its command at the next tick and replies at the end
  of its period. Periods follow a fixed schedule while the client keeps the rate: a command that
  arrives within ``--period-slack-ms`` (20 ms) of the last step's reply acts until 100 ticks after
  that reply, as a robot's actor that sleeps to its 10 Hz does, so the client's compute between
  steps does not lengthen the period; the first step after a reset or a hold, and any later
  command, gets 100 ticks from its arrival. Late ticks (started > 0.5 ms after their deadline) and whole missed periods
  are counted and reported; a general-purpose machine without a real-time kernel cannot hold hard
  real time, so these counts are figures, not guarantees.

Backends: ``mujoco`` (the task's :class:`~pakt_env.backends.simulated.SimulatedRobot`, either
clock), ``fr3`` (a real FR3 through :mod:`pakt_env.backends.franka`) and ``panda`` (a real Panda
through :mod:`pakt_env.backends.panda`), both realtime only: the robot paces the loop; reset
moves go through a conservative reference generator.

Safety on the server, whatever the client does: no ``step`` for ``heartbeat_periods`` policy
periods after the last reply -> leave guide mode, hold the measured pose and report ``holding``
until the next command (a simulated hand, injected for tests, lets go too); every torque passes
the stack's safety layer (non-finite commands refused, rate limit, joint torque limits), on the
FR3 also bounded against the torque the robot reports it applied; a robot fault (reflex,
communication error) stops the loop and is reported until an explicit ``recover``. Every
request gets one reply, whatever it holds: a malformed or failing one gets an ``error`` reply
and changes nothing or, where it had started a motion, leaves the robot holding its measured
pose. One client owns the robot at a time (the protocol's sessions, ``--lease-s``); requests
above ``protocol.MAX_MESSAGE_BYTES`` are dropped by the transport; configuration values outside
their stated bounds are refused by name.

Security model: a server bound beyond loopback (a robot network's interface) must have CURVE
keys (:mod:`pakt_env.remote.keys`, ``--server-key``, ``--client-keys``): every message is then
encrypted and authenticated, and a client whose public key is not in the admitted folder gets no
reply at all. Loopback may stay open (whoever runs code on the control PC owns it anyway). It
protects the robot from strangers on the network and from a second client taking it mid-run;
it does not protect against an admitted client that misbehaves (its requests are still bounded
and checked), nor against anyone with the control PC's keys or root on it.
"""

from __future__ import annotations

import argparse
import datetime
import gc
import logging
import math
import os
import secrets
import socket
import subprocess
import sys
import threading
import time
from collections import deque
from contextlib import contextmanager

import numpy as np

from pakt_env.errors import ConfigError, PaktError, command_line
from pakt_env.remote import protocol
from pakt_env.remote.keys import ServerKeys, is_local, write_key_pair
from pakt_env.remote.protocol import ProtocolError

log = logging.getLogger(__name__)

LATE_S = 0.5e-3  # a tick that starts this much after its deadline is late
CONFIG_KEYS = ("task", "task_params", "controller", "controller_params", "robot_params", "plant_params",
               "gravity_by_robot", "physics_timestep")


def simulated_link(config: dict):
    """The MuJoCo backend: the task's simulated robot built from a ``configure`` message."""
    from pakt_env.backends.simulated import SimulatedRobot
    from pakt_env.robot import RobotParams
    from pakt_env.tasks import get_task

    task = get_task(config["task"], config["task_params"] or None)
    return SimulatedRobot(task, config["controller"], robot=RobotParams.load(**(config["robot_params"] or {})),
                          controller_params=config["controller_params"] or None,
                          plant_params=config["plant_params"] or None,
                          gravity_by_robot=bool(config["gravity_by_robot"]),
                          physics_timestep=float(config["physics_timestep"]))


def franka_link(config: dict, robot_ip: str | None, commanded_torque: bool = False, hardware_name: str = "fr3"):
    """A real Franka (``hardware_name`` ``fr3``: pylibfranka; ``panda``: panda-python): the run's
    stack with the robot compensating gravity, reset moves with ``conf/hardware/<name>.yaml``'s
    conservative limits. The client's plant settings (simulation only) are ignored."""
    from pakt_env.backends.franka import CollisionBehavior
    from pakt_env.backends.link import RealRobot
    from pakt_env.config import load_config
    from pakt_env.control.limits import MotionLimits
    from pakt_env.control.params import ControllerParams
    from pakt_env.control.stack import ControlStack
    from pakt_env.robot import PandaModel, RobotParams
    from pakt_env.tasks import get_task

    if not robot_ip:
        raise ProtocolError(f"the {hardware_name} backend needs the robot's address (pakt-control-server --robot-ip)")
    task = get_task(config["task"], config["task_params"] or None)
    hardware = load_config(f"hardware/{hardware_name}")
    robot = RobotParams.load(**{**(config["robot_params"] or {}), "torque_rate_limit": hardware["torque_rate_limit"]})
    model = PandaModel(robot, payload=task.payload)
    stack = ControlStack(ControllerParams.load(config["controller"], config["controller_params"] or None),
                         task.motion_limits, robot=robot, model=model, gravity_by_robot=True,
                         workspace=task.workspace_box())
    gravity_of = None
    if commanded_torque:  # a simulator whose tau_J mirrors the command: add the compensated gravity
        gravity_model = PandaModel(robot, payload=task.payload)
        gravity_of = lambda q: gravity_model.update(q, np.zeros(7)).g  # noqa: E731
    collision = CollisionBehavior.load(robot=hardware_name)
    if hardware_name == "panda":
        from pakt_env.backends.panda import PandaBackend

        backend = PandaBackend(robot_ip, collision=collision, torque_rate_limit=robot.torque_rate_limit,
                               gravity_of=gravity_of, reply_budget_s=hardware["reply_budget_s"])
    else:
        from pakt_env.backends.franka import FrankaBackend

        backend = FrankaBackend(robot_ip, collision=collision, torque_rate_limit=robot.torque_rate_limit,
                                gravity_of=gravity_of)
    link = RealRobot(stack, backend, model, robot.ticks_per_action,
                     reset_limits=MotionLimits.from_groups(**hardware["reset_limits"]),
                     reset_bandwidth=ControllerParams.load("pakt").reference_bandwidth,
                     tolerance=tuple(hardware["reset_tolerance"]), timeout_s=hardware["reset_timeout_s"])
    link.warm_up()  # load every compiled kernel of the loop before the robot waits for torques
    backend.start()
    stack.reset(backend.read_state())
    return link


def check_config(config: dict) -> None:
    """Refuse a ``configure.config`` with missing or unknown keys, or values that would stall or
    break the server, naming key and bound: ``physics_timestep`` within
    :data:`~pakt_env.remote.protocol.PHYSICS_TIMESTEP_BOUNDS` and an integer number of simulator
    steps per 1 ms tick; the groups must be objects (or null). The backend checks the rest."""
    missing = [k for k in CONFIG_KEYS if k not in config]
    unknown = [k for k in config if k not in CONFIG_KEYS]
    if missing or unknown:
        raise ProtocolError(f"configure.config: missing {missing}, unknown {unknown}")
    low, high = protocol.PHYSICS_TIMESTEP_BOUNDS
    dt = config["physics_timestep"]
    if isinstance(dt, bool) or not isinstance(dt, (int, float)) or not math.isfinite(dt) or not low <= dt <= high:
        raise ProtocolError(f"configure.config.physics_timestep must be a number in [{low:g}, {high:g}] s, got {dt!r}")
    substeps = 1e-3 / dt
    if abs(substeps - round(substeps)) > 1e-9 * substeps:
        raise ProtocolError(f"configure.config.physics_timestep must divide the 1 ms tick, got {dt!r}")
    for key in ("task_params", "controller_params", "robot_params", "plant_params"):
        if config[key] is not None and not isinstance(config[key], dict):
            raise ProtocolError(f"configure.config.{key} must be an object or null, got {type(config[key]).__name__}")
    for key in ("task", "controller"):
        if not isinstance(config[key], str):
            raise ProtocolError(f"configure.config.{key} must be a name, got {config[key]!r}")
    gravity = config["gravity_by_robot"]
    if not isinstance(gravity, bool):
        raise ProtocolError(f"configure.config.gravity_by_robot must be true or false, got {gravity!r}")


BACKENDS = {"mujoco": lambda config, options: simulated_link(config),
            "fr3": lambda config, options: franka_link(config, options.get("robot_ip"),
                                                       options.get("commanded_torque", False), "fr3"),
            "panda": lambda config, options: franka_link(config, options.get("robot_ip"),
                                                         options.get("commanded_torque", False), "panda")}
REAL_TIME_ONLY = ("fr3", "panda")  # a robot's clock does not wait for commands
SIMULATED = ("mujoco",)  # backends that report the simulator's ground truth (contact, task success)


def raise_to_realtime_priority() -> str:
    """Run the calling thread under ``SCHED_FIFO`` at its highest priority, as libfranka's own
    control loop does (``setCurrentThreadToHighestSchedulerPriority``), so that other processes
    cannot delay a tick; returns the policy it runs under (logged, reported in ``info``). Needs
    root or an ``rtprio`` limit (``/etc/security/limits.conf``); without them the thread keeps
    the normal policy and a loaded machine can make the robot drop commands."""
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(os.sched_get_priority_max(os.SCHED_FIFO)))
    except (AttributeError, OSError) as err:  # not Linux, or not permitted
        log.warning("the 1 kHz loop keeps the normal scheduler (%s): give the user an rtprio limit "
                    "(a real-time kernel's set-up) so that no other process can delay a tick", err)
        return "normal"
    log.info("the 1 kHz loop runs under SCHED_FIFO at priority %d", os.sched_getparam(0).sched_priority)
    return "fifo"


class ControlServer:
    """Serves one robot link at ``address`` (``tcp://127.0.0.1:5555``; bind another interface
    only on a robot network). ``realtime`` selects the clock (module docstring); ``lease_s`` [s]
    how long an owner's silence keeps its session from another client; ``period_slack_s`` [s]
    how late after a step's reply the next command may come and still act on the fixed period
    schedule (realtime); ``simulated_person``: a rehearsal's person stands beside the simulated
    robot and pushes it by hand while the client's dead-man switch holds guide mode (a
    :class:`~pakt_env.operators.simulated.KinestheticOperator` toward the task's insertion path,
    its wrench in the server's physics only: the stack measures it through its momentum
    observer, as on a robot)."""

    def __init__(self, address: str = "tcp://127.0.0.1:5555", *, backend: str = "mujoco", realtime: bool = False,
                 heartbeat_periods: float = 2.0, robot_ip: str | None = None, commanded_torque: bool = False,
                 lease_s: float = 10.0, keys: ServerKeys | None = None, period_slack_s: float = 0.02,
                 simulated_person: bool = False):
        import zmq

        if backend not in BACKENDS:
            raise ConfigError(f"unknown backend {backend!r}; available: {', '.join(BACKENDS)}")
        if simulated_person and backend not in SIMULATED:
            raise ConfigError(f"a simulated person pushes a simulated robot: --simulated-person needs a simulated "
                             f"backend ({', '.join(SIMULATED)}), not {backend}")
        if backend in REAL_TIME_ONLY and not realtime:
            raise ConfigError(f"the {backend} backend runs in real time: pass realtime=True (--realtime)")
        if not lease_s > 0:
            raise ConfigError(f"lease_s must be > 0 s, got {lease_s}")
        if not 0 <= period_slack_s < 0.1:
            raise ConfigError(f"period_slack_s must be in [0, 0.1) s (under one policy period), got {period_slack_s}")
        if keys is None and not is_local(address):
            raise ConfigError(f"binding {address} beyond loopback needs CURVE keys: --server-key FILE.key_secret "
                             "--client-keys DIR (pakt-control-server keygen DIR --name NAME writes them)")
        self.backend, self.realtime = backend, realtime
        self.simulated_person = simulated_person
        self.hand = None  # the simulated person's hand on the configured robot (simulated_person)
        self.options = {"robot_ip": robot_ip, "commanded_torque": commanded_torque}
        self.fault: str | None = None
        self.heartbeat_periods = heartbeat_periods
        self.lease_s = float(lease_s)
        self.session: str | None = None  # the owner's token
        self.owner: dict | None = None  # {"client", "since"} of the owner
        self.owner_seen = 0.0  # perf_counter of the owner's last request
        # A context of its own: the CURVE authenticator (ZAP handler) then guards this socket only.
        self.context = zmq.Context() if keys is not None else zmq.Context.instance()
        self.socket = self.context.socket(zmq.REP)
        self.socket.setsockopt(zmq.LINGER, 0)
        self.socket.setsockopt(zmq.MAXMSGSIZE, protocol.MAX_MESSAGE_BYTES)
        self.auth = keys.apply(self.context, self.socket) if keys is not None else None
        self.socket.bind(address)
        self.address = self.socket.getsockopt_string(zmq.LAST_ENDPOINT)
        self.link = None
        self.lock = threading.Condition()
        self.ticks = 0
        self.holding = False
        self.holds = 0
        self.late_ticks = self.missed_ticks = 0
        self.max_late = 0.0
        self.scheduler = "normal"  # the 1 kHz loop's scheduling policy (raise_to_realtime_priority)
        self.intervals: deque = deque(maxlen=10_000)
        self.last_command = time.perf_counter()  # the last step's reply (or another command)
        self.stepping = False
        self.period_end: int | None = None  # the tick at which the last step's period ended (realtime)
        self.period_slack_ticks = int(round(period_slack_s * 1000))  # [ticks of 1 ms]
        self._stop = threading.Event()
        self._loop: threading.Thread | None = None

    # -- the 1 kHz loop (realtime) --------------------------------------------------------
    def _control_loop(self) -> None:
        robot = self.link.stack.robot
        dt, timeout = robot.control_dt, self.heartbeat_periods * robot.policy_dt
        paced = self.link.backend.paced_by_robot  # the robot's readOnce keeps time
        if paced:  # a robot drops a command that misses its 1 ms cycle and stops after 20 in a row
            self.scheduler = raise_to_realtime_priority()
        deadline = last_start = time.perf_counter()
        while not self._stop.is_set():
            if self.fault is not None:  # stopped: nothing is commanded until an explicit recover
                self._stop.wait(0.01)
                deadline = last_start = time.perf_counter()
                continue
            now = time.perf_counter()
            if now < deadline and not paced:
                time.sleep(max(0.0, deadline - now - 2e-4))
                while time.perf_counter() < deadline:  # the last 0.2 ms: spin
                    pass
                now = time.perf_counter()
            late = now - deadline
            if paced:  # the robot reports missed periods itself (backend.missed_ticks)
                deadline = now
            elif late > LATE_S:
                self.late_ticks += 1
                self.max_late = max(self.max_late, late)
            if not paced and late > dt:  # whole periods behind: count them and restart the schedule here
                self.missed_ticks += int(late / dt)
                deadline = now
            self.intervals.append(now - last_start)
            last_start = now
            with self.lock:
                silent = not self.stepping and now - self.last_command > timeout
                if silent and not self.holding and not self.link.moving:
                    self._hold("no command for %.0f ms" % (1e3 * (now - self.last_command)))
                try:
                    self.link.control()
                    if not paced:  # a simulator steps under the lock: requests must not see it mid-step
                        self.link.advance()
                except (RuntimeError, TimeoutError) as err:  # FrankaFault (reflex, communication), reset timeout
                    self._on_fault(err)
                    continue
            if paced:
                try:  # outside the lock: a robot's readOnce blocks (keeping the GIL) until its next state
                    self.link.advance()
                except RuntimeError as err:
                    with self.lock:
                        self._on_fault(err)
                    continue
            with self.lock:
                self.ticks += 1
                self.lock.notify_all()
            if self.ticks == 1:  # the first tick loads the compiled kernels: the schedule starts after it
                self.intervals.clear()
                deadline = last_start = time.perf_counter()
            deadline += dt

    def _on_fault(self, err: Exception) -> None:
        self.fault = str(err)
        log.error("robot fault, holding off until recover: %s", err)
        self.lock.notify_all()

    def _hold(self, why: str, level: int = logging.WARNING) -> None:
        self.link.hold()
        self.period_end = None
        if self.link.ground_truth:
            self.link.set_hand_wrench(np.zeros(6))  # a simulated hand lets go with its client
        self.holding = True
        self.holds += 1
        log.log(level, "holding the measured pose: %s", why)

    def _server_info(self) -> dict:
        robot_missed = self.link.backend.missed_ticks if self.link is not None else 0
        info = {"mode": "realtime" if self.realtime else "lockstep", "holding": self.holding, "holds": self.holds,
                "ticks": self.ticks, "late_ticks": self.late_ticks, "missed_ticks": self.missed_ticks + robot_missed,
                "max_late_ms": 1e3 * self.max_late, "fault": self.fault, "scheduler": self.scheduler}
        if self.realtime and self.intervals:  # tick-to-tick periods of the last 10,000 ticks
            ms = 1e3 * np.array(self.intervals)
            info.update({f"tick_period_{name}_ms": float(np.percentile(ms, q))
                         for name, q in (("p50", 50), ("p99", 99), ("p99.9", 99.9), ("max", 100))})
        return info

    def _state(self, state=None) -> dict:
        state = state if state is not None else self.link.report()
        state.server = {**state.server, **self._server_info()}
        return {"type": "state", "state": protocol.state_to_wire(state)}

    # -- requests -------------------------------------------------------------------------
    def handle(self, raw: bytes) -> tuple[dict, list[bytes]]:
        """One request -> its reply and the reply's binary frames (images); never raises: any
        failure of a request is its ``error`` reply, and a motion it had started holds."""
        kind = None
        try:
            message = protocol.decode(raw, protocol.REQUESTS)
            kind = message["type"]
            busy = self._not_the_owner(message)
            if busy is not None:
                return busy, []
            if kind == "image":
                return self._image(message)
            return self._dispatch(message), []
        except ProtocolError as err:
            return {"type": "error", "error": str(err)}, []
        except Exception as err:  # whatever a request raises, the server answers the next one
            if kind in ("reset", "step", "guide", "recover"):
                self._hold_for_request(f"{kind} failed ({err})")
            log.warning("%s request failed: %s: %s", kind, type(err).__name__, err)
            return {"type": "error", "error": f"{type(err).__name__}: {err}".splitlines()[0]}, []

    def _hold_for_request(self, why: str, level: int = logging.WARNING) -> None:
        """:meth:`_hold` from a request (a failed motion request, a session's end), if a robot
        is configured. A fault stays a fault: the realtime loop has stopped commanding and
        reports it until ``recover``; a hold that fails becomes one."""
        if self.link is None or self.fault is not None:
            return
        try:
            with self.lock:
                self._hold(why, level)
        except Exception as hold_err:  # the link itself is broken: report it as a fault
            self._on_fault(RuntimeError(f"{why} and the hold failed ({hold_err})"))

    def _not_the_owner(self, message: dict) -> dict | None:
        """The ``busy`` reply for a request that needs the owner's session and lacks it (None:
        serve it). A lapsed owner's session ends only when another client configures."""
        kind, now = message["type"], time.perf_counter()
        if kind in protocol.READ_ONLY:
            return None
        if self.session is not None and message.get("session") == self.session:
            self.owner_seen = now
            return None
        lapsed = self.session is not None and now - self.owner_seen > self.lease_s
        if kind == "configure" and (self.session is None or lapsed):
            return None
        if self.session is None:
            return {"type": "error", "error": f"{kind} before configure: no session (send configure first)"}
        return {"type": "error", "owner": dict(self.owner),
                "error": (f"busy: the robot is owned by client {self.owner['client']!r} since {self.owner['since']}; "
                          f"its session ends with its release, or when another client configures after it has "
                          f"been silent for {self.lease_s:g} s")}

    def _image(self, message: dict) -> tuple[dict, list[bytes]]:
        camera, size = protocol.image_request(message)
        if self.link is None:
            raise ProtocolError("image before configure")
        with self.lock:
            image = self.link.render(camera, size)
        return {"type": "image", "shape": list(image.shape)}, [np.ascontiguousarray(image, dtype=np.uint8).tobytes()]

    def _dispatch(self, message: dict) -> dict:
        kind = message["type"]
        if kind == "hello":
            return {"type": "ok", "server": "pakt-control-server", "backend": self.backend,
                    "mode": "realtime" if self.realtime else "lockstep", "version": protocol.VERSION,
                    "ground_truth": self.backend in SIMULATED, "owner": self.owner, "lease_s": self.lease_s,
                    "simulated_person": self.simulated_person}
        if kind == "configure":
            config, client = message.get("config"), message.get("client")
            if not isinstance(config, dict):
                raise ProtocolError("configure.config must be an object")
            check_config(config)
            if not isinstance(client, str) or not 0 < len(client) <= 200:
                raise ProtocolError(f"configure.client must name the client (1-200 characters), got {client!r}")
            self._end_session()  # the previous owner's (lapsed, or its own) session ends here
            self._configure(config)
            self.session = secrets.token_hex(16)
            self.owner = {"client": client,
                          "since": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")}
            self.owner_seen = time.perf_counter()
            log.info("robot configured; owner %r", client)
            return {"type": "ok", "session": self.session}
        if kind == "release":
            self._end_session()
            return {"type": "ok"}
        if self.link is None:
            raise ProtocolError(f"{kind} before configure")
        if self.fault is not None and kind in ("reset", "step", "guide"):
            raise ProtocolError(f"robot fault: {self.fault}; send recover first")
        if kind == "reset":
            p, R = protocol.vector(message, "p", 3), protocol.rotation(message, "R")
            with self.lock:
                self.holding = False
                self.period_end = None  # the first step after a reset starts its own period
                self.last_command = time.perf_counter()
                if self.link.teleports or not self.realtime:
                    return self._state(self.link.reset(p, R))
                self.link.begin_reset(p, R)  # the control loop moves the robot there
                while self.link.moving and self.fault is None:
                    self.last_command = time.perf_counter()
                    if not self.lock.wait(timeout=1.0):
                        raise RuntimeError("the control loop stopped ticking")
                if self.fault is not None:
                    raise ProtocolError(f"robot fault during the reset move: {self.fault}")
                return self._state()
        if kind == "step":
            delta = None if message.get("delta") is None else protocol.vector(message, "delta", 6)
            return self._step(delta)
        if kind == "guide":
            engaged = protocol.flag(message, "engaged")
            with self.lock:
                self.link.set_guiding(engaged)
                if self.hand is not None:  # the person grabs the robot with the switch, lets go with it
                    if engaged:
                        self.hand.reset()
                    self.link.set_hand_wrench(self.hand.wrench if engaged else np.zeros(6))
                self.last_command = time.perf_counter()
                return self._state()
        if kind == "wrench":
            wrench = protocol.vector(message, "wrench", 6)
            with self.lock:
                self.link.set_hand_wrench(wrench)
            return {"type": "ok"}
        if kind == "state":
            with self.lock:
                return self._state()
        # recover: the robot's own error recovery only here, on request
        with self.lock:
            if self.fault is not None and hasattr(self.link.backend, "recover"):
                self.link.backend.recover()
                self.link.stack.reset(self.link.backend.read_state())
            self.fault = None
            self.link.hold()
            self.holding = False
            self.last_command = time.perf_counter()
            return self._state()

    def _end_session(self) -> None:
        """No owner any more; a configured robot holds its measured pose."""
        if self.session is not None:
            log.info("session of %r ended", self.owner["client"])
        self.session = self.owner = None
        self._hold_for_request("the session ended", logging.INFO)  # routine: a release, a new owner

    def _configure(self, config: dict) -> None:
        self._stop_loop()
        if self.link is not None:
            self.link.close()
            self.link = None  # a robot takes one connection: release it before connecting again
            gc.collect()
        self.link = BACKENDS[self.backend](config, self.options)
        if self.simulated_person:
            from pakt_env.operators.simulated import KinestheticOperator

            self.hand = KinestheticOperator(task=self.link.task, control_dt=self.link.robot.control_dt,
                                            seed=secrets.randbelow(2**31))
        self.fault = None
        self.ticks = self.late_ticks = self.missed_ticks = self.holds = 0
        self.holding, self.max_late = False, 0.0
        self.intervals.clear()
        self.last_command = time.perf_counter()
        if self.realtime:
            # pylibfranka's readOnce keeps the GIL while it waits: switch often enough that
            # requests are answered within a tick or two.
            sys.setswitchinterval(2e-4)
            self._stop.clear()
            self._loop = threading.Thread(target=self._control_loop, name="pakt-1kHz", daemon=True)
            self._loop.start()

    def _step(self, delta) -> dict:
        if not self.realtime:
            self.holding = False
            state = self.link.step(delta)
            self.ticks += self.link.ticks_per_period
            return self._state(state)
        with self.lock:
            self.link.command(delta)
            self.holding = False
            self.stepping = True  # the heartbeat counts from the reply: a slow period is not a silent client
            period = self.link.ticks_per_period
            # Periods on a fixed schedule for a client that keeps the rate: a command within the
            # slack after the last step's reply acts until the period's end, one policy period
            # after that reply; a later one (a client that computes longer) starts its own period.
            on_schedule = self.period_end is not None and self.ticks - self.period_end <= self.period_slack_ticks
            end = self.period_end + period if on_schedule else self.ticks + period
            try:
                while self.ticks < end and self.fault is None:
                    if not self.lock.wait(timeout=1.0):
                        raise RuntimeError("the control loop stopped ticking")
            finally:
                self.stepping = False
                self.last_command = time.perf_counter()
            self.period_end = end if self.fault is None else None
            if self.fault is not None:
                raise ProtocolError(f"robot fault during the step: {self.fault}; send recover")
            return self._state()

    # -- serving --------------------------------------------------------------------------
    def serve(self, stop: threading.Event | None = None, max_requests: int | None = None,
              poll_ms: int = 50) -> int:
        """Answer requests until ``stop`` is set or ``max_requests`` were answered; returns how many."""
        import zmq

        answered = 0
        poller = zmq.Poller()
        poller.register(self.socket, zmq.POLLIN)
        try:
            while (stop is None or not stop.is_set()) and (max_requests is None or answered < max_requests):
                if not poller.poll(poll_ms):
                    continue
                request = self.socket.recv_multipart()
                if len(request) == 1:
                    reply, frames = self.handle(request[0])
                else:
                    reply, frames = {"type": "error", "error": f"a request is one frame, got {len(request)}"}, []
                self.socket.send_multipart([protocol.encode(reply), *frames])
                answered += 1
        finally:  # images are rendered in this thread, so its GL context is released here
            release = getattr(self.link, "close_renderer", None)
            if release is not None:
                release()
        return answered

    def _stop_loop(self) -> None:
        if self._loop is not None:
            self._stop.set()
            self._loop.join(timeout=2.0)
            self._loop = None

    def close(self) -> None:
        self._stop_loop()
        if self.link is not None:
            self.link.close()
        self.socket.close(0)
        if self.auth is not None:
            self.auth.stop()
            self.context.term()


def warm_kernels() -> None:
    """Load the stack's compiled kernels (both controller families) on a throwaway simulated
    robot before serving: the first use after an install compiles them (one
    to two minutes on 2 cores), which inside a request would outlast a client's timeout."""
    for controller in ("pakt", "c5"):
        link = simulated_link({"task": "peg", "task_params": None, "controller": controller, "controller_params": None,
                               "robot_params": None, "plant_params": None, "gravity_by_robot": False,
                               "physics_timestep": 5e-4})
        try:
            link.reset(*link.task.reset_tcp_pose())
            link.step(np.full(6, 0.1))
        finally:
            link.close()


def free_loopback_address() -> str:
    """A ``tcp://127.0.0.1:PORT`` address with a port free right now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp://127.0.0.1:{s.getsockname()[1]}"


@contextmanager
def local_server(*args: str, startup_s: float = 300.0):
    """A ``pakt-control-server`` process (``args``: its options) on a free loopback port, for
    tests and benchmarks; yields ``(address, process)`` once it serves, kills it at exit. Its
    log is drained in the background, so a talkative server never blocks on a full pipe."""
    address = free_loopback_address()
    proc = subprocess.Popen([sys.executable, "-m", "pakt_env.remote.server", "--address", address, *args],
                            stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + startup_s
        while "serving" not in proc.stderr.readline():
            if proc.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"pakt-control-server did not start (exit status {proc.poll()})")
        threading.Thread(target=proc.stderr.read, daemon=True).start()
        yield address, proc
    finally:
        proc.kill()
        proc.wait(timeout=10)


def keygen_main(argv: list[str]) -> None:
    parser = argparse.ArgumentParser(prog="pakt-control-server keygen",
                                     description="write a CURVE key pair: DIR/NAME.key (public) and "
                                                 "DIR/NAME.key_secret (readable by its owner only)")
    parser.add_argument("folder")
    parser.add_argument("--name", default="server", help="the pair's name (server, or a client machine's)")
    args = parser.parse_args(argv)
    try:
        public, secret = write_key_pair(args.folder, args.name)
    except FileExistsError as err:
        parser.error(str(err))
    print(f"public key {public} (hand it out), secret key {secret} (keep it on this machine)")


@command_line("pakt-control-server")
def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["keygen"]:
        keygen_main(argv[1:])
        return
    parser = argparse.ArgumentParser(prog="pakt-control-server", description=__doc__.split("\n\n")[0],
                                     epilog="pakt-control-server keygen DIR --name NAME: write a CURVE key pair")
    parser.add_argument("--address", default="tcp://127.0.0.1:5555",
                        help="ZeroMQ endpoint to bind (default: loopback only; a robot network needs its interface)")
    parser.add_argument("--backend", default="mujoco", choices=sorted(BACKENDS))
    parser.add_argument("--realtime", action="store_true", help="tick at 1 kHz of wall time (default: lockstep)")
    parser.add_argument("--heartbeat-periods", type=float, default=2.0,
                        help="policy periods without a command before the server holds the pose")
    parser.add_argument("--robot-ip", default=None, help="the robot's address (fr3 and panda backends)")
    parser.add_argument("--commanded-torque", action="store_true",
                        help="the robot's tau_J mirrors the command (franka-sim, franky-sim): add model gravity")
    parser.add_argument("--lease-s", type=float, default=10.0,
                        help="seconds of an owner's silence after which another client may configure the robot")
    parser.add_argument("--period-slack-ms", type=float, default=20.0,
                        help="realtime: a command this soon after the last step's reply keeps the fixed 100 ms "
                             "schedule (its reply at the period's end); a later one starts its own period")
    parser.add_argument("--simulated-person", action="store_true",
                        help="rehearsal (simulated backend): a simulated person pushes the robot by hand while the "
                             "client's dead-man switch holds guide mode")
    parser.add_argument("--server-key", default=None, help="CURVE: this server's .key_secret file")
    parser.add_argument("--client-keys", default=None, help="CURVE: folder of the admitted clients' public .key files")
    args = parser.parse_args(argv)
    if (args.server_key is None) != (args.client_keys is None):
        parser.error("--server-key and --client-keys go together")
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(message)s")
    try:
        keys = ServerKeys(args.server_key, args.client_keys) if args.server_key else None
        server = ControlServer(args.address, backend=args.backend, realtime=args.realtime,
                               heartbeat_periods=args.heartbeat_periods, robot_ip=args.robot_ip,
                               commanded_torque=args.commanded_torque, lease_s=args.lease_s, keys=keys,
                               period_slack_s=args.period_slack_ms / 1e3, simulated_person=args.simulated_person)
    except (PaktError, OSError) as err:
        parser.error(str(err))
    log.info("loading the controller kernels (compiled once after an install: one to two minutes on 2 cores)")
    warm_kernels()
    log.info("serving %s (%s, %s%s%s)", server.address, args.backend, "realtime" if args.realtime else "lockstep",
             ", CURVE" if keys else "", ", a simulated person" if args.simulated_person else "")
    try:
        server.serve()
    except KeyboardInterrupt:
        pass
    finally:
        server.close()


if __name__ == "__main__":
    main()

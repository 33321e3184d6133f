"""RemoteRobot: the env's robot link to a ``pakt-control-server`` (see
:mod:`pakt_env.remote.server`), one ZeroMQ REQ socket.

Every request waits at most ``timeout`` seconds for its reply; a server that does not answer (it
was killed, the network is down) raises :class:`ServerUnavailable` naming the address, and the
link is closed (on the server side the missing heartbeat makes the robot hold). An ``error``
reply raises :class:`ServerError` with the server's one-line reason, :class:`ServerBusy` when
another client owns the robot; an owner that is a dead process of this machine (a killed acting
process) is waited for until the server's lease lets its session go. The link owns the robot
from its ``configure`` until :meth:`RemoteRobot.close` releases it.
"""

from __future__ import annotations

import os
import socket
import time

import numpy as np

from pakt_env.backends.link import LinkState, RobotLink
from pakt_env.errors import ConfigError, LinkError, RobotError
from pakt_env.remote import protocol
from pakt_env.remote.keys import ClientKeys


class ServerUnavailable(LinkError):
    """The control server did not answer in time."""


class ServerError(RobotError):
    """The control server refused a request."""


class ServerBusy(ServerError):
    """Another client owns the robot (``owner``: its ``client`` and ``since``)."""

    def __init__(self, message: str, owner: dict):
        super().__init__(message)
        self.owner = owner


def client_name() -> str:
    """How this process names itself to a server: ``pakt_env <host>:<pid>``."""
    return f"pakt_env {socket.gethostname()}:{os.getpid()}"


def _dead_local_client(name: str) -> bool:
    """Whether ``name`` (:func:`client_name`) is a process of this machine that no longer runs."""
    prefix = f"pakt_env {socket.gethostname()}:"
    if not name.startswith(prefix) or not name[len(prefix):].isdigit():
        return False
    try:
        os.kill(int(name[len(prefix):]), 0)
    except ProcessLookupError:
        return True
    except PermissionError:  # alive, another user's
        return False
    return False


def server_report(address: str, keys: ClientKeys | None = None, timeout: float = 10.0) -> dict:
    """A server's own figures (``holds``, ``holding``, ``ticks``, late and missed ticks, ``fault``
    ...: a ``state`` reply's ``server`` part) through a read-only request, which needs no
    session: what a monitor or a benchmark reads beside the owner. :class:`ServerUnavailable`
    without a reply in ``timeout`` s; :class:`ServerError` before any robot is configured."""
    import zmq

    socket = zmq.Context.instance().socket(zmq.REQ)
    socket.setsockopt(zmq.LINGER, 0)
    if keys is not None:
        keys.apply(socket)
    socket.connect(address)
    try:
        socket.send(protocol.encode({"type": "state"}))
        if not socket.poll(int(timeout * 1000)):
            raise ServerUnavailable(f"control server {address} did not answer a 'state' request within {timeout:g} s")
        reply = protocol.decode(socket.recv_multipart()[0], ("state", "error"))
        if reply["type"] == "error":
            raise ServerError(f"control server {address}: {reply.get('error')}")
        return reply["state"]["server"]
    finally:
        socket.close(0)


class RemoteRobot(RobotLink):
    """A robot link served at ``address`` (``tcp://HOST:PORT``), configured at connect with
    ``configuration`` (the env's task, controller, robot and plant settings); ``keys`` for a
    CURVE server (:mod:`pakt_env.remote.keys`)."""

    def __init__(self, address: str, *, timeout: float = 5.0, configuration: dict, keys: ClientKeys | None = None):
        import zmq

        if not isinstance(address, str) or not address.startswith(("tcp://", "ipc://", "inproc://")):
            raise ConfigError(f"server must be a ZeroMQ address such as tcp://127.0.0.1:5555, got {address!r}")
        if not timeout > 0:
            raise ConfigError(f"server timeout must be > 0 s, got {timeout}")
        self.address, self.timeout = address, float(timeout)
        self.socket = zmq.Context.instance().socket(zmq.REQ)
        self.socket.setsockopt(zmq.LINGER, 0)
        if keys is not None:
            keys.apply(self.socket)
        self.socket.connect(address)
        self.session: str | None = None
        name = client_name()
        hello = self.request({"type": "hello", "client": name})
        self.server_info = {k: hello.get(k) for k in ("server", "backend", "mode", "version", "simulated_person")}
        self.ground_truth = bool(hello.get("ground_truth"))
        deadline = time.monotonic() + float(hello.get("lease_s") or 0.0) + 2.0
        while True:
            try:
                self.session = self.request({"type": "configure", "client": name, "config": configuration})["session"]
                break
            except ServerBusy as busy:
                # The owner is a process of this machine that has died (a killed acting process):
                # its session lapses after the server's lease; wait for that, not for a person.
                if not _dead_local_client(busy.owner.get("client", "")) or time.monotonic() > deadline:
                    raise
                time.sleep(0.5)

    def request(self, message: dict) -> dict:
        """Send one request, return its reply (``ok`` or ``state``)."""
        return self._exchange(message)[0]

    def _exchange(self, message: dict) -> tuple[dict, list[bytes]]:
        import zmq

        if self.socket is None:
            raise ServerUnavailable(f"the link to {self.address} is closed")
        if self.session is not None:
            message = {**message, "session": self.session}
        # A request socket queues nothing until a connection is up, and a server that refuses this
        # client's CURVE key never lets one come up: bounded like the reply, or send waits forever.
        self.socket.setsockopt(zmq.SNDTIMEO, int(self.timeout * 1000))
        try:
            self.socket.send(protocol.encode(message))
        except zmq.Again:
            self.session = None
            self.close()
            raise ServerUnavailable(f"control server {self.address} took no {message['type']!r} request within "
                                    f"{self.timeout:g} s (is pakt-control-server running, and does it admit this "
                                    "client's CURVE key?)") from None
        if not self.socket.poll(int(self.timeout * 1000), zmq.POLLIN):
            self.session = None  # no release: the socket still waits for this reply
            self.close()
            raise ServerUnavailable(f"control server {self.address} did not answer a {message['type']!r} request "
                                    f"within {self.timeout:g} s (is pakt-control-server running?)")
        header, *frames = self.socket.recv_multipart()
        reply = protocol.decode(header, ("ok", "state", "image", "error"))
        if reply["type"] == "error":
            text = f"control server {self.address}: {reply.get('error')}"
            raise ServerBusy(text, reply["owner"]) if "owner" in reply else ServerError(text)
        return reply, frames

    def _state(self, message: dict) -> LinkState:
        reply = self.request(message)
        if reply["type"] != "state":
            raise protocol.ProtocolError(f"expected a state reply to {message['type']!r}, got {reply['type']!r}")
        return protocol.state_from_wire(reply["state"])

    def reset(self, p: np.ndarray, R: np.ndarray) -> LinkState:
        return self._state({"type": "reset", "p": np.asarray(p, float).tolist(),
                            "R": np.asarray(R, float).ravel().tolist()})

    def step(self, delta: np.ndarray | None) -> LinkState:
        return self._state({"type": "step", "delta": None if delta is None else np.asarray(delta, float).tolist()})

    def set_guiding(self, engaged: bool) -> None:
        self._state({"type": "guide", "engaged": bool(engaged)})

    def set_hand_wrench(self, wrench) -> None:
        """A constant injected wrench (6,) [N, Nm] at the TCP, world axes (simulated servers only;
        per-tick callbacks run only in the embedded simulation)."""
        if callable(wrench):
            raise TypeError("a per-tick wrench callback runs only in the embedded simulation; "
                            "send a constant (6,) wrench to a control server")
        self.request({"type": "wrench", "wrench": np.asarray(wrench, float).tolist()})

    def render(self, camera: str, size: int) -> np.ndarray:
        """The served robot's camera image (size, size, 3) uint8 (a simulated server renders it)."""
        reply, frames = self._exchange({"type": "image", "camera": camera, "size": int(size)})
        return protocol.image_from_wire(reply, frames)

    def state(self) -> LinkState:
        """The state now, without a command (not a heartbeat)."""
        return self._state({"type": "state"})

    def recover(self) -> LinkState:
        """Clear a hold or fault on the server; it holds the measured pose."""
        return self._state({"type": "recover"})

    def close(self) -> None:
        """Release the robot (the server holds its pose; another client may configure it) and
        close the socket; a server that does not answer within a second is left to its lease."""
        if self.socket is None:
            return
        if self.session is not None:
            self.timeout = min(self.timeout, 1.0)
            try:
                self.request({"type": "release"})
            except (ServerError, ServerUnavailable, protocol.ProtocolError):
                pass
            self.session = None
        if self.socket is not None:
            self.socket.close(0)
            self.socket = None

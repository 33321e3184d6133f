"""The control server as a trusted system, from a raw ZeroMQ client written from the protocol
docstring: no request stops it, one client owns the robot, oversized requests are not read.
Every server binds 127.0.0.1 only; every serving loop is bounded by a stop event."""

import threading
import time
import types

import numpy as np
import pytest

zmq = pytest.importorskip("zmq")

from pakt_env.remote import protocol  # noqa: E402
from pakt_env.remote.robots import CONFIG_KEYS  # noqa: E402
from pakt_env.remote.server import ControlServer  # noqa: E402

CONFIG = {"task": "peg", "task_params": {}, "controller": "pakt", "controller_params": {}, "robot_params": {},
          "plant_params": {}, "gravity_by_robot": False, "physics_timestep": 5e-4}
assert set(CONFIG) == set(CONFIG_KEYS)
DOWN = [1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0]  # tool pointing down


@pytest.fixture
def server():
    """A lockstep MuJoCo server in a thread (lease 0.5 s, so that lapsing is quick to test)."""
    srv = ControlServer("tcp://127.0.0.1:*", lease_s=0.5)
    stop = threading.Event()
    thread = threading.Thread(target=srv.serve, args=(stop,), daemon=True)
    thread.start()
    yield srv
    stop.set()
    thread.join(timeout=5)
    srv.close()


class RawClient:
    """REQ socket speaking protocol version 2 by hand; ``session`` is sent when set."""

    def __init__(self, address: str, name: str):
        self.sock = zmq.Context.instance().socket(zmq.REQ)
        self.sock.setsockopt(zmq.LINGER, 0)
        self.sock.connect(address)
        self.name, self.session = name, None

    def ask(self, message: dict, timeout_ms: int = 30_000) -> dict:
        if self.session is not None:
            message = {"session": self.session, **message}
        self.sock.send(protocol.encode(message))
        assert self.sock.poll(timeout_ms), f"no reply to {message['type']}"
        return protocol.decode(self.sock.recv_multipart()[0])

    def configure(self, **config) -> dict:
        reply = self.ask({"type": "configure", "client": self.name, "config": {**CONFIG, **config}})
        if reply["type"] == "ok":
            self.session = reply["session"]
        return reply

    def close(self):
        self.sock.close(0)


def finite_state(client: RawClient) -> dict:
    reply = client.ask({"type": "state"})
    assert reply["type"] == "state", reply
    values = [v for key, v in reply["state"].items() if isinstance(v, list) for v in v]
    assert values and np.all(np.isfinite(values))
    return reply["state"]


def reset_pose(client: RawClient) -> dict:
    return client.ask({"type": "reset", "p": [0.5, 0.0, 0.25], "R": DOWN})


def test_no_request_stops_the_server_and_failed_motions_hold(server):
    a = RawClient(server.address, "a")
    try:
        assert a.configure()["type"] == "ok"
        assert reset_pose(a)["type"] == "state"
        for p in ([5.0, 5.0, 5.0], [0.5, 0.0, -0.5]):  # unreachable, below the table: inverse kinematics fails
            reply = a.ask({"type": "reset", "p": p, "R": DOWN})
            assert reply["type"] == "error" and "inverse kinematics" in reply["error"], reply
            finite_state(a)
        # An unexpected exception inside a step (here a broken link) is an error reply, and the robot holds.
        step, holds = server.link.step, []
        hold = server.link.hold
        server.link.step = lambda delta: 1 / 0
        server.link.hold = lambda: (holds.append(True), hold())[1]
        reply = a.ask({"type": "step", "delta": [0.001, 0, 0, 0, 0, 0]})
        assert reply["type"] == "error" and reply["error"] == "ZeroDivisionError: division by zero"
        assert holds == [True] and server.holding
        server.link.step, server.link.hold = step, hold
        assert a.ask({"type": "step", "delta": [0.001, 0, 0, 0, 0, 0]})["type"] == "state"  # served again
        assert reset_pose(a)["type"] == "state"
    finally:
        a.close()


@pytest.mark.parametrize("value, why", [(0, "in [0.0001, 0.001] s, got 0"), (1e-9, "got 1e-09"),
                                        ("x", "got 'x'"), (True, "got True"), (3e-4, "must divide the 1 ms tick")])
def test_configuration_values_are_checked_against_their_bounds(server, value, why):
    a = RawClient(server.address, "a")
    try:
        t0 = time.monotonic()
        reply = a.configure(physics_timestep=value)
        assert reply["type"] == "error" and "configure.config.physics_timestep must" in reply["error"], reply
        assert why in reply["error"] and time.monotonic() - t0 < 5.0
        assert a.configure()["type"] == "ok"  # and the next valid request is served
    finally:
        a.close()


def test_one_client_owns_the_robot_until_it_releases_it(server):
    a, b = RawClient(server.address, "trainer on policy-pc"), RawClient(server.address, "intruder")
    try:
        assert a.configure()["type"] == "ok" and reset_pose(a)["type"] == "state"
        owner = b.ask({"type": "hello", "client": "intruder"})["owner"]
        assert owner["client"] == "trainer on policy-pc" and owner["since"].startswith("20")
        before = finite_state(b)  # read-only requests are anyone's
        for message in ({"type": "configure", "client": "intruder", "config": CONFIG},
                        {"type": "step", "delta": [0.01, 0, 0, 0, 0, 0]},
                        {"type": "reset", "p": [0.5, 0, 0.3], "R": DOWN},
                        {"type": "guide", "engaged": True}, {"type": "wrench", "wrench": [50.0, 0, 0, 0, 0, 0]},
                        {"type": "recover"}, {"type": "release"}, {"type": "image", "camera": "wrist_1", "size": 32},
                        {"type": "step", "delta": None, "session": "0" * 32}):
            reply = b.ask(message)
            assert reply["type"] == "error" and reply["error"].startswith("busy: the robot is owned by client "
                                                                          "'trainer on policy-pc' since 20"), reply
            assert reply["owner"] == owner
        assert finite_state(b)["tcp_p"] == before["tcp_p"]  # nothing the intruder sent moved the robot
        assert a.ask({"type": "step", "delta": [0.001, 0, 0, 0, 0, 0]})["type"] == "state"  # the owner is served
        assert a.ask({"type": "release"})["type"] == "ok" and server.holding
        assert b.ask({"type": "hello", "client": "intruder"})["owner"] is None
        assert b.configure()["type"] == "ok"  # now b owns it, and a is the one refused
        reply = a.ask({"type": "step", "delta": None})
        assert reply["type"] == "error" and "owned by client 'intruder'" in reply["error"]
    finally:
        a.close()
        b.close()


def test_a_silent_owner_keeps_its_session_until_another_client_takes_the_lapsed_lease(monkeypatch):
    """On a server clock the test moves (a 30 s lease, aged in jumps of 31 s): no sleep, and no
    stall of a loaded machine between two requests can lapse the lease by accident."""
    from pakt_env.remote import lease as lease_module

    offset = [0.0]
    monkeypatch.setattr(lease_module, "time", types.SimpleNamespace(
        perf_counter=lambda: time.perf_counter() + offset[0], sleep=time.sleep, monotonic=time.monotonic))
    srv = ControlServer("tcp://127.0.0.1:*", lease_s=30.0)
    stop = threading.Event()
    thread = threading.Thread(target=srv.serve, args=(stop,), daemon=True)
    thread.start()
    a, b = RawClient(srv.address, "a"), RawClient(srv.address, "b")
    try:
        assert a.configure()["type"] == "ok" and reset_pose(a)["type"] == "state"
        offset[0] += 31.0  # past the lease; nobody else asked: the owner goes on
        assert a.ask({"type": "step", "delta": None})["type"] == "state"
        assert b.configure()["type"] == "error"  # within the lease again after that step
        offset[0] += 31.0
        assert b.configure()["type"] == "ok"  # lapsed: b takes the robot, a's session has ended
        assert "owned by client 'b'" in a.ask({"type": "step", "delta": None})["error"]
    finally:
        a.close()
        b.close()
        stop.set()
        thread.join(timeout=5)
        srv.close()


def test_a_request_above_the_size_limit_is_not_read_and_the_server_goes_on(server):
    big = RawClient(server.address, "big")
    try:
        big.sock.send(protocol.encode({"type": "hello", "client": "x" * (2 * protocol.MAX_MESSAGE_BYTES)}))
        assert not big.sock.poll(1000)  # dropped by the transport: no reply
    finally:
        big.close()
    c = RawClient(server.address, "c")
    try:
        assert c.ask({"type": "hello", "client": "c"})["type"] == "ok"
        just_below = "y" * (protocol.MAX_MESSAGE_BYTES - 100)
        assert c.ask({"type": "hello", "client": just_below})["type"] == "ok"
    finally:
        c.close()


def test_curve_keys_admit_listed_clients_only_and_beyond_loopback_they_are_required(tmp_path):
    import stat

    from pakt_env.envs import PaktEnv
    from pakt_env.remote.cli import main as server_main
    from pakt_env.remote.keys import ClientKeys, ServerKeys, write_key_pair

    server_public, server_secret = write_key_pair(tmp_path / "server", "server")
    client_public, client_secret = write_key_pair(tmp_path / "client", "policy-pc")
    _, stranger_secret = write_key_pair(tmp_path / "stranger", "stranger")
    assert stat.S_IMODE(server_secret.stat().st_mode) == 0o600 and stat.S_IMODE(client_secret.stat().st_mode) == 0o600
    with pytest.raises(FileExistsError, match="never overwritten"):
        write_key_pair(tmp_path / "server", "server")
    admitted = tmp_path / "admitted"
    admitted.mkdir()
    (admitted / client_public.name).write_bytes(client_public.read_bytes())
    # Beyond loopback, no keys: refused before anything is bound.
    with pytest.raises(ValueError, match=r"beyond loopback needs CURVE keys: --server-key"):
        ControlServer("tcp://0.0.0.0:5555")
    with pytest.raises(SystemExit):
        server_main(["--address", "tcp://0.0.0.0:5555"])
    server_secret.chmod(0o644)
    with pytest.raises(PermissionError, match="readable by others"):
        ServerKeys(str(server_secret), str(admitted))
    server_secret.chmod(0o600)

    srv = ControlServer("tcp://127.0.0.1:*", keys=ServerKeys(str(server_secret), str(admitted)))
    stop = threading.Event()
    thread = threading.Thread(target=srv.serve, args=(stop,), daemon=True)
    thread.start()
    try:
        def hello(secret=None) -> bool:
            sock = zmq.Context.instance().socket(zmq.REQ)
            sock.setsockopt(zmq.LINGER, 0)
            if secret is not None:
                ClientKeys(str(server_public), str(secret)).apply(sock)
            sock.connect(srv.address)
            sock.setsockopt(zmq.SNDTIMEO, 1500)  # a refused handshake leaves nothing to queue the request in
            try:
                sock.send(protocol.encode({"type": "hello", "client": "probe"}))
            except zmq.Again:
                sock.close(0)
                return False
            answered = bool(sock.poll(1500))
            sock.close(0)
            return answered

        assert hello(client_secret)  # an admitted key is served
        assert not hello(stranger_secret)  # a key not in the folder gets nothing
        assert not hello()  # nor does a client without CURVE
        # The env through the encrypted link, as a trainer would configure it.
        keys = {"server_public": str(server_public), "client_secret": str(client_secret)}
        env = PaktEnv(task="peg", obs_mode="state", server=srv.address, server_keys=keys)
        env.reset(seed=0)
        obs, *_ = env.step(np.zeros(6))
        assert np.all(np.isfinite(obs["tcp_pose"]))
        env.close()
        # A client whose key is not admitted gets a clear error within its timeout, never a hang.
        from pakt_env.remote.client import ServerUnavailable

        stranger = {"server_public": str(server_public), "client_secret": str(stranger_secret)}
        outcome = []

        def refused_client():
            try:
                PaktEnv(task="peg", obs_mode="state", server=srv.address, server_keys=stranger, server_timeout=1.5)
            except ServerUnavailable as err:
                outcome.append(str(err))

        attempt = threading.Thread(target=refused_client, daemon=True)
        attempt.start()
        attempt.join(timeout=10.0)
        assert not attempt.is_alive(), "a client with a refused key hung"
        assert len(outcome) == 1 and "'hello' request within 1.5 s" in outcome[0]
        with pytest.raises(ValueError, match="server_keys needs server_public and client_secret"):
            PaktEnv(task="peg", obs_mode="state", server=srv.address, server_keys={"server_public": "x"})
    finally:
        stop.set()
        thread.join(timeout=5)
        srv.close()


def test_a_request_that_cannot_even_be_queued_fails_within_the_timeout():
    """A request socket with no connection up (a server refusing this client's CURVE key
    never brings one up) cannot queue a request: the link says so within its timeout instead of
    waiting in send forever."""
    from pakt_env.remote.client import RemoteRobot, ServerUnavailable

    link = object.__new__(RemoteRobot)  # the exchange alone, on a socket that never connected
    link.address, link.timeout, link.session = "tcp://127.0.0.1:1", 0.3, None
    link.socket = zmq.Context.instance().socket(zmq.REQ)
    link.socket.setsockopt(zmq.LINGER, 0)
    outcome = []

    def request():
        try:
            link.request({"type": "hello", "client": "probe"})
        except ServerUnavailable as err:
            outcome.append(str(err))

    attempt = threading.Thread(target=request, daemon=True)  # a send that waits forever fails the test
    attempt.start()
    attempt.join(timeout=5.0)
    assert not attempt.is_alive(), "the request waited in send"
    assert len(outcome) == 1 and "took no 'hello' request within 0.3 s" in outcome[0]
    assert link.socket is None  # and the link is closed


def test_every_request_type_of_the_protocol_has_its_handler():
    assert set(ControlServer.HANDLERS) | {"image"} == set(protocol.REQUESTS)

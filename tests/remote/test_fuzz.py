"""Fuzzing a control-server process over loopback (bounded in count and time): seeded hostile
requests of every type (as the owner, so they reach the handlers, and as a stranger) and random
bytes. After each, the server answers ``state`` with finite numbers and its process is alive;
a second client is refused throughout."""

import time

import numpy as np
import pytest

zmq = pytest.importorskip("zmq")

from pakt_env.bench.server_process import local_server  # noqa: E402
from pakt_env.remote import protocol  # noqa: E402
from pakt_env.remote.fuzz import CONFIG, Fuzzer  # noqa: E402

MESSAGES, BUDGET_S, REPLY_S = 400, 240.0, 30.0


def socket_to(address: str):
    sock = zmq.Context.instance().socket(zmq.REQ)
    sock.setsockopt(zmq.LINGER, 0)
    sock.connect(address)
    return sock


def ask(sock, frames: list[bytes], proc=None) -> dict:
    sock.send_multipart(frames)
    deadline = time.monotonic() + REPLY_S
    while not sock.poll(100):
        assert proc is None or proc.poll() is None, f"the server died on {frames[0][:200]!r}"
        assert time.monotonic() < deadline, f"no reply within {REPLY_S} s to {frames[0][:200]!r}"
    reply = protocol.decode(sock.recv_multipart()[0], ("ok", "state", "error", "image"))
    if reply["type"] == "error":
        assert isinstance(reply["error"], str) and "\n" not in reply["error"]  # one line
    return reply


def test_fuzzed_requests_never_stop_the_server_nor_hand_the_robot_to_a_stranger():
    fuzzer = Fuzzer(seed=0)
    with local_server("--lease-s", "1000") as (address, proc):
        owner, fuzz = socket_to(address), socket_to(address)

        def configure() -> str:
            reply = ask(owner, [protocol.encode({"type": "configure", "client": "owner", "config": CONFIG})])
            assert reply["type"] == "ok", reply
            return reply["session"]

        def finite_state():
            reply = ask(owner, [protocol.encode({"type": "state"})])
            assert reply["type"] == "state", reply
            numbers = [x for v in reply["state"].values() if isinstance(v, list) for x in v]
            assert numbers and np.all(np.isfinite(numbers)), reply["state"]

        try:
            session = configure()
            kinds, t0 = {}, time.monotonic()
            for i in range(MESSAGES):
                assert time.monotonic() - t0 < BUDGET_S, f"fuzzing took over {BUDGET_S} s ({i} messages)"
                as_owner = i % 2 == 0
                frames = fuzzer.raw(session if as_owner else None)
                reply = ask(fuzz, frames, proc)
                kinds[reply["type"]] = kinds.get(reply["type"], 0) + 1
                if reply.get("session"):  # the owner's own (fuzzed but valid) reconfiguration
                    session = reply["session"]
                assert proc.poll() is None, f"the server died after {frames[0][:200]!r}"
                finite_state()
                if not as_owner and reply["type"] != "error" and b'"hello"' not in frames[0] \
                        and b'"state"' not in frames[0]:
                    pytest.fail(f"a stranger was served: {frames[0][:200]!r} -> {reply}")
                check = ask(owner, [protocol.encode({"type": "step", "delta": None, "session": session})])
                if check["type"] == "error":  # a fuzzed release or a failed reconfiguration ended the session
                    assert "no session" in check["error"] or "before configure" in check["error"], check
                    session = configure()
                stranger = ask(socket_to(address), [protocol.encode({"type": "configure", "client": "stranger",
                                                                     "config": CONFIG})]) if i % 50 == 0 else None
                if stranger is not None:
                    assert stranger["type"] == "error" and stranger["error"].startswith("busy:"), stranger
            assert kinds.get("error", 0) > MESSAGES / 2 and kinds.get("state", 0) + kinds.get("ok", 0) > 10, kinds
        finally:
            owner.close(0)
            fuzz.close(0)

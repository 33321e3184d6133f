"""Fixtures of the control-server tests: a server in a thread of the test process, bound to
127.0.0.1 and stopped at teardown."""

import threading

import pytest


@pytest.fixture
def serve():
    """Start ControlServer(**kwargs) on a free loopback port in a thread; stopped at teardown."""
    from pakt_env.remote.server import ControlServer

    started = []

    def start(**kwargs):
        server = ControlServer("tcp://127.0.0.1:*", **kwargs)
        stop = threading.Event()
        thread = threading.Thread(target=server.serve, args=(stop,), daemon=True)
        thread.start()
        started.append((server, stop, thread))
        return server

    yield start
    for server, stop, thread in started:
        stop.set()
        thread.join(timeout=5)
        server.close()

"""A ``pakt-control-server`` process on this machine's loopback, for the benchmarks and the
tests that need a real server process (its own interpreter, its own 1 kHz loop)."""

from __future__ import annotations

import socket
import subprocess
import sys
import threading
import time
from contextlib import contextmanager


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
    proc = subprocess.Popen([sys.executable, "-m", "pakt_env.remote.cli", "--address", address, *args],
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

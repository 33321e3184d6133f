"""Hostile requests for a control server, from a seeded generator: every request type of
:mod:`pakt_env.remote.protocol` with each field removed or replaced by values of the wrong type,
size, length or range, unknown and missing keys, wrong versions and sessions, non-object JSON,
several frames, and random bytes. Used by the fuzz test (``tests/remote/test_fuzz.py``) and
``pakt-bench-link --fuzz`` (requests/s a lockstep server answers while being fuzzed).

:class:`Fuzzer` sends them over one REQ socket; with ``session`` it speaks as the robot's owner,
so the requests reach the handlers behind the ownership check (a reconfiguration's new session
is taken up), without it as a stranger.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from pakt_env.remote import protocol

DOWN = [1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0]  # tool pointing down (row-major rotation)
CONFIG = {"task": "peg", "task_params": {}, "controller": "pakt", "controller_params": {}, "robot_params": {},
          "plant_params": {}, "gravity_by_robot": False, "physics_timestep": 5e-4}
TEMPLATES: dict[str, dict[str, Any]] = {
    "hello": {"client": "fuzzer"},
    "configure": {"client": "fuzzer", "config": CONFIG},
    "release": {},
    "reset": {"p": [0.5, 0.0, 0.25], "R": DOWN},
    "step": {"delta": [0.001, 0.0, 0.0, 0.0, 0.0, 0.0]},
    "guide": {"engaged": True},
    "wrench": {"wrench": [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]},
    "state": {},
    "recover": {},
    "image": {"camera": "wrist_1", "size": 32},
}
assert set(TEMPLATES) == set(protocol.REQUESTS)


class Fuzzer:
    """Hostile messages from ``np.random.default_rng(seed)``."""

    def __init__(self, seed: int = 0):
        self.rng = np.random.default_rng(seed)

    def bad_value(self, like: Any) -> Any:
        """A value of the wrong type, size, length or range for a field that holds ``like``."""
        r = self.rng
        choices = [None, True, "x", "", "💥" * 50, -1, 0, 2**63, -(2**70), 1e308, -1e308, 5e-324, 1e-9, [], {},
                   {"nested": {"deeper": [1, "two", None]}}, [None] * 3, "a" * int(r.integers(1, 10_000))]
        if isinstance(like, list):
            n = len(like)
            # well-formed but out of range (unreachable poses, huge motions and wrenches), weighted up
            if all(isinstance(v, (int, float)) and not isinstance(v, bool) and abs(v) < 1e30 for v in like):
                choices += [[float(v) + float(r.normal(0, 10.0 ** int(r.integers(-1, 4)))) for v in like]
                            for _ in range(8)]
            choices += [[float(v) for v in r.normal(0, 10.0 ** r.integers(0, 9), n)],  # finite, possibly enormous
                        [0.0] * max(n - 1, 0), [0.0] * (n + 1), [0.0] * (n - 1) + ["x"], [0.0] * (n - 1) + [True],
                        [[0.0]] * n, [1e308] * n, list(range(n * 100))]
        if isinstance(like, dict):
            keys = list(like)
            choices += [{k: self.bad_value(like[k]) if k == keys[int(r.integers(len(keys)))] else like[k]
                         for k in keys} if keys else {"unknown": 1},
                        {k: v for k, v in like.items() if k != (keys[int(r.integers(len(keys)))] if keys else None)},
                        {**like, "unknown_key": 1}]
        if isinstance(like, (int, float)) and not isinstance(like, bool) and abs(like) < 1e30:
            choices += [float(like) * 10.0 ** int(r.integers(-12, 12)), -like, 0.0, int(like), 1e-4, 1e-3, 3e-4]
        if isinstance(like, str):
            choices += [like.upper(), like + "_nope", "ram", "busbar", "c5", "wrist_2", "../../etc/passwd"]
        return choices[int(r.integers(len(choices)))]

    def structured(self, session: str | None) -> dict:
        """One request of a random type with one or two fields broken (or none: a valid one)."""
        r = self.rng
        kind = protocol.REQUESTS[int(r.integers(len(protocol.REQUESTS)))]
        message = {"type": kind, **json.loads(json.dumps(TEMPLATES[kind]))}
        if session is not None:
            message["session"] = session
        fields = [k for k in message if k not in ("type", "session")] + ["unknown"]
        for _ in range(int(r.integers(0, 3))):
            pick = r.random()  # the type and the session rarely: most breakage should reach the handlers
            key = "type" if pick < 0.08 else "session" if pick < 0.16 else fields[int(r.integers(len(fields)))]
            if r.random() < 0.25 and key in message:
                del message[key]
            else:
                message[key] = self.bad_value(message.get(key, TEMPLATES[kind].get(key, 0)))
        return message

    def raw(self, session: str | None) -> list[bytes]:
        """The frames of one hostile request: mostly a structured message, else a wrong version,
        non-object JSON, random bytes or several frames."""
        r = self.rng
        pick = r.random()
        if pick < 0.7:
            return [encode_anything(self.structured(session))]
        if pick < 0.78:
            return [json.dumps({"v": int(r.integers(-3, 9)), "type": "hello"}).encode()]
        if pick < 0.84:
            return [json.dumps(self.bad_value([0.0])).encode()]
        if pick < 0.95:
            return [r.bytes(int(r.integers(0, 4096)))]
        return [encode_anything(self.structured(session)), r.bytes(int(r.integers(0, 64)))]


def encode_anything(message: dict) -> bytes:
    """Like :func:`protocol.encode`, but lets a fuzzed message carry NaN, infinity and a broken ``v``."""
    return json.dumps({"v": protocol.VERSION, **message}).encode()

"""Who owns the robot: one client at a time holds a session (a random token it sends with every
request), from its ``configure`` until its ``release``, or until another client configures
after the owner has been silent for ``lease_s`` seconds. Read-only requests need no session."""

from __future__ import annotations

import datetime
import secrets
import time

from pakt_env.remote import protocol


class Lease:
    """The session of the robot's owner (``token``, ``owner``: ``{"client", "since"}``)."""

    def __init__(self, lease_s: float):
        self.lease_s = float(lease_s)
        self.token: str | None = None
        self.owner: dict | None = None
        self.seen = 0.0  # perf_counter of the owner's last request

    def refusal(self, message: dict) -> dict | None:
        """The ``error`` reply for a request that needs the owner's session and lacks it (None:
        serve it; an owner's request renews the lease). A lapsed owner's session ends only when
        another client configures."""
        kind, now = message["type"], time.perf_counter()
        if kind in protocol.READ_ONLY:
            return None
        if self.token is not None and message.get("session") == self.token:
            self.seen = now
            return None
        lapsed = self.token is not None and now - self.seen > self.lease_s
        if kind == "configure" and (self.token is None or lapsed):
            return None
        if self.token is None:
            return {"type": "error", "error": f"{kind} before configure: no session (send configure first)"}
        return {"type": "error", "owner": dict(self.owner),
                "error": (f"busy: the robot is owned by client {self.owner['client']!r} since {self.owner['since']}; "
                          f"its session ends with its release, or when another client configures after it has "
                          f"been silent for {self.lease_s:g} s")}

    def begin(self, client: str) -> str:
        """A new session for ``client``; returns its token."""
        self.token = secrets.token_hex(16)
        self.owner = {"client": client,
                      "since": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")}
        self.seen = time.perf_counter()
        return self.token

    def end(self) -> dict | None:
        """No owner any more; returns the one whose session ended (None if there was none)."""
        owner, self.token, self.owner = self.owner, None, None
        return owner

"""CURVE keys of the control-server link (ZeroMQ's CurveZMQ: Curve25519 key exchange,
authenticated encryption of every message; libsodium is inside pyzmq's wheel).

A cell has one server key pair and one key pair per client machine. ``pakt-control-server
keygen DIR --name NAME`` writes ``DIR/NAME.key`` (the public key, to hand out) and
``DIR/NAME.key_secret`` (readable by its owner only). The server gets its secret file and a
folder with the public ``*.key`` files of the clients it admits; a client gets the server's
public file and its own secret file. A client whose key is not in that folder, or that speaks
without CURVE, gets no reply at all.
"""

from __future__ import annotations

import os
import stat
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import urlsplit

from pakt_env.errors import ConfigError, MissingFileError

LOOPBACK_HOSTS = ("127.0.0.1", "localhost", "::1", "[::1]")


def is_local(address: str) -> bool:
    """Whether a ZeroMQ endpoint can only be reached from this machine (loopback TCP, ipc, inproc)."""
    if address.startswith(("ipc://", "inproc://")):
        return True
    host = urlsplit(address).hostname if address.startswith("tcp://") else None
    return host in LOOPBACK_HOSTS or (host is not None and host.startswith("127."))


def write_key_pair(folder: str | os.PathLike, name: str) -> tuple[Path, Path]:
    """``folder/name.key`` (public) and ``folder/name.key_secret`` (mode 0600); refuses to
    overwrite an existing pair."""
    import zmq.auth

    folder = Path(folder)
    public, secret = folder / f"{name}.key", folder / f"{name}.key_secret"
    if public.exists() or secret.exists():
        raise FileExistsError(f"{public} or {secret} exists: keys are never overwritten")
    folder.mkdir(parents=True, exist_ok=True)
    old = os.umask(0o077)  # the secret file is never readable by others, not even for a moment
    try:
        zmq.auth.create_certificates(str(folder), name)
    finally:
        os.umask(old)
    os.chmod(secret, stat.S_IRUSR | stat.S_IWUSR)
    os.chmod(public, stat.S_IRUSR | stat.S_IWUSR | stat.S_IRGRP | stat.S_IROTH)
    return public, secret


def _load(path: str | os.PathLike, secret: bool) -> tuple[bytes, bytes | None]:
    import zmq.auth

    path = Path(path)
    if not path.is_file():
        raise MissingFileError(f"CURVE key file {path} not found (pakt-control-server keygen writes them)")
    public_key, secret_key = zmq.auth.load_certificate(str(path))
    if secret and secret_key is None:
        raise ConfigError(f"{path} holds no secret key (give the .key_secret file)")
    if secret and path.stat().st_mode & (stat.S_IRWXG | stat.S_IRWXO):
        raise PermissionError(f"{path} is readable by others: chmod 600 {path}")
    return public_key, secret_key


@dataclass(frozen=True)
class ServerKeys:
    """The server's ``secret`` key file and the ``clients`` folder of admitted public keys."""

    secret: str
    clients: str

    def __post_init__(self):
        _load(self.secret, secret=True)
        if not Path(self.clients).is_dir() or not any(Path(self.clients).glob("*.key")):
            raise MissingFileError(f"client key folder {self.clients} holds no public *.key file")

    def apply(self, context, socket) -> object:
        """Make ``socket`` a CURVE server admitting only the folder's clients; returns the
        running authenticator (stop it when the socket closes)."""
        from zmq.auth.thread import ThreadAuthenticator

        public_key, secret_key = _load(self.secret, secret=True)
        auth = ThreadAuthenticator(context)
        auth.start()
        auth.configure_curve(domain="*", location=str(self.clients))
        socket.curve_secretkey, socket.curve_publickey, socket.curve_server = secret_key, public_key, True
        return auth


@dataclass(frozen=True)
class ClientKeys:
    """The server's ``server_public`` key file and this client's ``client_secret`` key file."""

    server_public: str
    client_secret: str

    @classmethod
    def from_mapping(cls, keys: Mapping[str, str]) -> ClientKeys:
        unknown = sorted(set(keys) - {"server_public", "client_secret"})
        missing = sorted({"server_public", "client_secret"} - set(keys))
        if unknown or missing:
            raise ConfigError(f"server_keys needs server_public and client_secret (key files); "
                             f"missing {missing}, unknown {unknown}")
        return cls(str(keys["server_public"]), str(keys["client_secret"]))

    def apply(self, socket) -> None:
        server_public, _ = _load(self.server_public, secret=False)
        public_key, secret_key = _load(self.client_secret, secret=True)
        socket.curve_serverkey, socket.curve_publickey, socket.curve_secretkey = server_public, public_key, secret_key

"""The control-server link: the 1 kHz stack beside the robot, the env and the policy elsewhere.

:mod:`~pakt_env.remote.protocol` (versioned JSON messages), :mod:`~pakt_env.remote.server`
(the server: requests and its 1 kHz loop), :mod:`~pakt_env.remote.lease` (who owns the robot),
:mod:`~pakt_env.remote.realtime` (the loop's schedule), :mod:`~pakt_env.remote.robots` (what a
``configure`` request builds: each backend's robot link), :mod:`~pakt_env.remote.cli`
(``pakt-control-server``), :mod:`~pakt_env.remote.keys` (CURVE) and
:mod:`~pakt_env.remote.client` (:class:`RemoteRobot`, the env's robot link over the network).
Uses ZeroMQ (pyzmq): brokerless, one REQ/REP pair per robot, reconnects transparently, and is a
single well-kept wheel on every platform.
"""

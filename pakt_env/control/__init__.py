"""The 1 kHz controller stack as pure math (NumPy, Numba, Pinocchio; never MuJoCo or Gymnasium).

Conventions are stated once in :mod:`pakt_env.control.lie`. The entry point is
:class:`pakt_env.control.stack.ControlStack`.
"""

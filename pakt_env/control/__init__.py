"""The 1 kHz controller stack as pure math (NumPy, Numba, Pinocchio; never MuJoCo or Gymnasium).

Conventions are stated once in :mod:`pakt_env.control.lie`. The entry point is
:class:`pakt_env.control.stack.ControlStack`.

The kernels are compiled by Numba on their first use after an install or upgrade and cached
beside their modules (``__pycache__``); that first compilation takes one to two minutes on a
2-core machine, which :data:`COMPILE_NOTICE` says once per process, so the wait is not taken for
a hang.
"""

import logging

from numba.core import event


class FirstCompileNotice(event.Listener):
    """A Numba ``numba:compile`` listener: the first time in a process that a kernel of this
    package is compiled (not loaded from the cache), log once why the call is slow."""

    def __init__(self) -> None:
        self.said = False

    def on_start(self, ev: event.Event) -> None:
        func = getattr(ev.data.get("dispatcher"), "py_func", None)
        if self.said or func is None or not func.__module__.startswith("pakt_env."):
            return
        self.said = True
        logging.getLogger("pakt_env").warning(
            "compiling the controller kernels with numba (%s first): once after an install or upgrade, "
            "one to two minutes on 2 cores; cached beside the modules for later runs",
            f"{func.__module__}.{func.__name__}")

    def on_end(self, ev: event.Event) -> None:
        pass


COMPILE_NOTICE = FirstCompileNotice()
event.register("numba:compile", COMPILE_NOTICE)

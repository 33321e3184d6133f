"""The first Numba compilation of one of this package's kernels in a process says so, once;
other packages' kernels say nothing."""

import logging

from numba import njit

from pakt_env.control import COMPILE_NOTICE


def _kernel(module: str):
    """A fresh, uncached kernel that claims to live in ``module``: its first call compiles."""
    def twice(x):
        return 2.0 * x

    twice.__module__ = module
    return njit(twice)


def test_the_first_compilation_of_a_package_kernel_is_said_once(monkeypatch, caplog):
    monkeypatch.setattr(COMPILE_NOTICE, "said", False)
    said = lambda: [r.getMessage() for r in caplog.records if r.name == "pakt_env"]  # noqa: E731
    with caplog.at_level(logging.WARNING, logger="pakt_env"):
        assert _kernel("elsewhere.kernels")(1.5) == 3.0
        assert said() == []
        assert _kernel("pakt_env.control.first")(1.5) == 3.0
        assert _kernel("pakt_env.control.second")(2.0) == 4.0
    assert len(said()) == 1 and "pakt_env.control.first.twice" in said()[0]

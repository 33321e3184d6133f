"""The ``bench`` install extra: what the env package's benchmarks need beyond the base install
(a robot's control PC installs the base: no plotting or signal-processing stack). A benchmark's
command line checks for it first, so that a missing piece is named in one line."""

from __future__ import annotations

from importlib.util import find_spec

from pakt_env.errors import ConfigError

BENCH_EXTRA = ("matplotlib", "scipy")


def missing_modules(names) -> list[str]:
    """Those of the module ``names`` that are not installed (what an extra's checks name)."""
    return [name for name in names if find_spec(name) is None]


def require_bench_extra(prog: str) -> None:
    """Raise :class:`~pakt_env.errors.ConfigError` naming the missing modules of the ``bench`` extra."""
    missing = missing_modules(BENCH_EXTRA)
    if missing:
        raise ConfigError(f"{prog} needs the 'bench' extra for its figures ({', '.join(missing)} not installed): "
                          "pip install 'pakt[bench]'")

"""The ``rl`` install extra: what training needs beyond the base install (the env, the stack and
the control server). The training modules check for it when imported, so that a missing piece
is named in one line; the demonstration file format and the LeRobot exporter need none of it."""

from pakt_env.extras import missing_modules

RL_EXTRA = ("torch", "torchrl", "tensordict", "hydra", "safetensors", "tensorboard", "tqdm")


def require_rl_extra() -> None:
    """Raise ``ImportError`` naming the missing modules of the ``rl`` extra, if any."""
    missing = missing_modules(RL_EXTRA)
    if missing:
        raise ImportError(f"pakt_rl training needs the 'rl' extra ({', '.join(missing)} not installed): "
                          "pip install 'pakt[rl]'")

"""Packed storage: each control block keeps its state and its parameters in one flat float
array (its attributes are views into it), so that the compiled 1 kHz tick takes a whole block as
one argument. A block constructed with ``state_storage`` / ``params_storage`` (views into the
control stack's two buffers) lives there; otherwise it owns its arrays."""

from __future__ import annotations

import numpy as np

from pakt_env.errors import ConfigError


def packed(values, into: np.ndarray | None, name: str) -> np.ndarray:
    """``values`` (flattened to 1-D float) copied into ``into`` (checked for size), or into a new array."""
    values = np.asarray(values, dtype=float).ravel()
    if into is None:
        return values.copy()
    if into.shape != values.shape or into.dtype != np.float64:
        raise ConfigError(f"{name}: storage must be float64 of shape {values.shape}, got {into.dtype} {into.shape}")
    into[:] = values
    return into

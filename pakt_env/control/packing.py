"""Packed storage: each control block keeps its state and its parameters in one flat float
array, so that the compiled 1 kHz tick takes a whole block as one argument. A block's layout is
written once, as named ``[start, end)`` spans (:func:`spans`) that both its Python attributes
(views) and its compiled kernel read through :func:`part` / :func:`matrix3` / :func:`scalar`,
so the two cannot drift apart. A block constructed with ``state_storage`` / ``params_storage``
(views into the control stack's two buffers) lives there; otherwise it owns its arrays."""

from __future__ import annotations

import numpy as np
from numba.extending import register_jitable

from pakt_env.errors import ConfigError


def spans(*sizes: int) -> tuple:
    """Consecutive ``[start, end)`` spans of fields of these sizes, then the total size."""
    ends = np.cumsum(sizes).tolist()
    return (*((end - size, end) for size, end in zip(sizes, ends)), ends[-1])


@register_jitable
def part(a, span):
    """The view ``a[start:end]`` of one span (in Python and in compiled code alike)."""
    return a[span[0]:span[1]]


@register_jitable
def matrix3(a, span):
    """The 3x3 row-major matrix view of a 9-long span."""
    return a[span[0]:span[1]].reshape(3, 3)


@register_jitable
def scalar(a, span):
    """The value of a 1-long span."""
    return a[span[0]]


# The motion state of the reference generator, the admittance and the policy target: pose
# (position [m], rotation row-major), twist [m/s, rad/s] and acceleration, base axes at the TCP.
MOTION_P, MOTION_R, MOTION_V, MOTION_A, MOTION_SIZE = spans(3, 9, 6, 6)


@register_jitable
def motion(a):
    """The views ``(p, R, v, acc)`` of a packed motion state (the :data:`MOTION_P` ... layout)."""
    return part(a, MOTION_P), matrix3(a, MOTION_R), part(a, MOTION_V), part(a, MOTION_A)


def packed(values, into: np.ndarray | None, name: str) -> np.ndarray:
    """``values`` (flattened to 1-D float) copied into ``into`` (checked for size), or into a new array."""
    values = np.asarray(values, dtype=float).ravel()
    if into is None:
        return values.copy()
    if into.shape != values.shape or into.dtype != np.float64:
        raise ConfigError(f"{name}: storage must be float64 of shape {values.shape}, got {into.dtype} {into.shape}")
    into[:] = values
    return into


def packed_fields(size: int, fields: dict, into: np.ndarray | None, name: str) -> np.ndarray:
    """:func:`packed` of a layout given field by field (``{span: value}``, every span of the
    layout exactly once, in any order)."""
    values, covered = np.zeros(size), np.zeros(size, dtype=int)
    for (start, end), value in fields.items():
        values[start:end] = np.ravel(np.asarray(value, dtype=float))
        covered[start:end] += 1
    if not np.all(covered == 1):
        raise ValueError(f"{name}: the fields do not cover the layout's {size} values once each")
    return packed(values, into, name)

"""Kinematic limits of the reference generator (paper table "Task-specific reference-generator
limits"): signed ``[min, max]`` velocity and acceleration bounds per axis group (translation,
rotation), symmetric jerk bounds. Axes are base-aligned, twist order ``[v; w]``."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pakt_env.config import load_config
from pakt_env.errors import ConfigError


def _group(lo_hi, name: str) -> tuple[float, float]:
    try:
        lo, hi = (float(x) for x in lo_hi)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be two numbers [min, max], got {lo_hi!r}") from None
    if not (lo < 0.0 < hi):
        raise ConfigError(f"{name} must be [min < 0, max > 0], got {[lo, hi]}")
    return lo, hi


@dataclass(frozen=True)
class MotionLimits:
    """Per-axis bounds, each (6,): ``vel_min <= v <= vel_max``, ``acc_min <= a <= acc_max``,
    ``|jerk| <= jerk_max``. Units m/s^k for translation, rad/s^k for rotation."""

    vel_min: np.ndarray
    vel_max: np.ndarray
    acc_min: np.ndarray
    acc_max: np.ndarray
    jerk_max: np.ndarray

    @classmethod
    def from_groups(
        cls,
        translation_velocity,
        translation_acceleration,
        rotation_velocity,
        rotation_acceleration,
        translation_jerk: float,
        rotation_jerk: float,
    ) -> MotionLimits:
        """Build from the paper's per-group ``[min, max]`` entries."""
        tv = _group(translation_velocity, "translation_velocity")
        ta = _group(translation_acceleration, "translation_acceleration")
        rv = _group(rotation_velocity, "rotation_velocity")
        ra = _group(rotation_acceleration, "rotation_acceleration")
        if not (translation_jerk > 0 and rotation_jerk > 0):
            raise ConfigError("jerk limits must be positive")

        def axes(t, r):
            return np.array([t] * 3 + [r] * 3, dtype=float)

        return cls(
            vel_min=axes(tv[0], rv[0]),
            vel_max=axes(tv[1], rv[1]),
            acc_min=axes(ta[0], ra[0]),
            acc_max=axes(ta[1], ra[1]),
            jerk_max=axes(float(translation_jerk), float(rotation_jerk)),
        )

    @classmethod
    def for_task(cls, task: str) -> MotionLimits:
        """Limits of ``conf/task/<task>.yaml`` (peg, ram, limit_fixture, busbar)."""
        return cls.from_groups(**load_config(f"task/{task}")["reference_limits"])

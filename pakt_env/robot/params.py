"""Robot parameters (``conf/robot/panda.yaml``) as a validated, frozen dataclass."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pakt_env.config import build_with_overrides, load_config
from pakt_env.errors import ConfigError


def as_vector(name: str, value, size: int, *, positive: bool = False) -> np.ndarray:
    """``value`` as a finite float vector of ``size``; raise :class:`~pakt_env.errors.ConfigError` naming ``name``."""
    arr = np.asarray(value, dtype=float)
    if arr.shape != (size,):
        raise ConfigError(f"{name} must have shape ({size},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name} must be finite, got {arr}")
    if positive and np.any(arr <= 0):
        raise ConfigError(f"{name} must be positive, got {arr}")
    return arr


@dataclass(frozen=True)
class RobotParams:
    """Panda constants. Units: m, rad, Nm, s; ``tcp_offset`` is in the TCP frame."""

    urdf: str
    tcp_frame: str
    tcp_offset: np.ndarray
    home_q: np.ndarray
    joint_torque_limit: np.ndarray
    torque_rate_limit: float
    control_rate_hz: int
    policy_rate_hz: int
    nullspace_stiffness: float
    nullspace_damping: float
    observer_gain: float
    hold_damping: float

    def __post_init__(self):
        for name, size, positive in (
            ("tcp_offset", 3, False),
            ("home_q", 7, False),
            ("joint_torque_limit", 7, True),
        ):
            object.__setattr__(self, name, as_vector(name, getattr(self, name), size, positive=positive))
        for name in ("torque_rate_limit", "control_rate_hz", "policy_rate_hz", "observer_gain"):
            if not getattr(self, name) > 0:
                raise ConfigError(f"{name} must be positive, got {getattr(self, name)}")
        if self.control_rate_hz % self.policy_rate_hz:
            raise ConfigError("control_rate_hz must be a multiple of policy_rate_hz")

    @property
    def control_dt(self) -> float:
        """Controller tick [s] (1 ms)."""
        return 1.0 / self.control_rate_hz

    @property
    def policy_dt(self) -> float:
        """Policy period [s] (100 ms)."""
        return 1.0 / self.policy_rate_hz

    @property
    def ticks_per_action(self) -> int:
        """Controller ticks per policy action (exactly 100)."""
        return self.control_rate_hz // self.policy_rate_hz

    @classmethod
    def load(cls, name: str = "panda", **overrides) -> RobotParams:
        """Parameters of ``conf/robot/<name>.yaml`` with keyword overrides (unknown keys and
        wrong types are errors)."""
        return build_with_overrides(cls, load_config(f"robot/{name}"), overrides, "robot")

"""Controller parameters (``conf/controller/*.yaml``) as a validated, frozen dataclass."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pakt_env.config import available, build_with_overrides, load_config
from pakt_env.errors import ConfigError
from pakt_env.robot.params import as_vector

LAWS = ("c1", "c2", "hilserl")


@dataclass(frozen=True)
class AdmittanceParams:
    """Guide-mode admittance ``M_a``, ``D_a``, ``K_a`` (each (6,), ``[v; w]`` order)."""

    mass: np.ndarray
    damping: np.ndarray
    stiffness: np.ndarray

    def __post_init__(self):
        object.__setattr__(self, "mass", as_vector("admittance.mass", self.mass, 6, positive=True))
        for name in ("damping", "stiffness"):
            value = as_vector(f"admittance.{name}", getattr(self, name), 6)
            if np.any(value < 0):
                raise ConfigError(f"admittance.{name} must be non-negative, got {value}")
            object.__setattr__(self, name, value)


# The paper reuses one admittance setting across tasks and controllers; C2-C5 have none in the
# paper, so guide mode on a baseline stack uses the same values as C1.
def _default_admittance() -> AdmittanceParams:
    return AdmittanceParams(**load_config("controller/pakt")["admittance"])


@dataclass(frozen=True)
class ControllerParams:
    """One row of the paper's controller table. ``law``: ``c1`` (PAKT), ``c2`` (designed damping,
    raw target) or ``hilserl`` (C3-C5). Stiffness/damping in ``[N/m | Nm/rad]``,
    ``[N s/m | Nm s/rad]``; ``clip`` (C5) holds ``positive`` and ``negative`` magnitudes [m, rad]."""

    name: str
    law: str
    uses_reference_generator: bool
    stiffness: np.ndarray
    damping_factors: np.ndarray | None = None
    damping: np.ndarray | None = None
    reference_bandwidth: float | None = None
    admittance: AdmittanceParams = field(default_factory=_default_admittance)
    target_filter: float = 1.0
    integral_gain: np.ndarray = field(default_factory=lambda: np.zeros(6))
    integral_clamp: np.ndarray = field(default_factory=lambda: np.full(6, np.inf))
    clip: dict[str, Any] | None = None

    def __post_init__(self):
        if self.law not in LAWS:
            raise ConfigError(f"unknown controller law {self.law!r}; valid: {', '.join(LAWS)}")
        set_ = lambda name, value: object.__setattr__(self, name, value)  # noqa: E731
        set_("stiffness", as_vector("stiffness", self.stiffness, 6, positive=True))
        if self.law in ("c1", "c2"):
            if self.damping_factors is None:
                raise ConfigError(f"controller {self.name}: law {self.law} needs damping_factors")
            set_("damping_factors", as_vector("damping_factors", self.damping_factors, 6, positive=True))
        else:
            if self.damping is None:
                raise ConfigError(f"controller {self.name}: law hilserl needs damping")
            set_("damping", as_vector("damping", self.damping, 6, positive=True))
        if self.uses_reference_generator and not (self.reference_bandwidth or 0) > 0:
            raise ConfigError(f"controller {self.name}: reference_bandwidth must be positive")
        if isinstance(self.admittance, dict):
            set_("admittance", AdmittanceParams(**self.admittance))
        if not 0.0 < self.target_filter <= 1.0:
            raise ConfigError(f"target_filter must be in (0, 1], got {self.target_filter}")
        set_("integral_gain", as_vector("integral_gain", self.integral_gain, 6))
        clamp = np.asarray(self.integral_clamp, dtype=float)
        if clamp.shape != (6,) or np.any(clamp <= 0):
            raise ConfigError(f"integral_clamp must be 6 positive values, got {clamp}")
        set_("integral_clamp", clamp)
        if self.clip is not None:
            clip = {k: as_vector(f"clip.{k}", self.clip.get(k), 6, positive=True) for k in ("positive", "negative")}
            set_("clip", clip)

    @property
    def clip_positive(self) -> np.ndarray:
        """Upper bound of the clipped error (6,); ``inf`` without clipping."""
        return self.clip["positive"] if self.clip else np.full(6, np.inf)

    @property
    def clip_negative(self) -> np.ndarray:
        """Magnitude of the lower bound of the clipped error (6,); ``inf`` without clipping."""
        return self.clip["negative"] if self.clip else np.full(6, np.inf)

    @classmethod
    def load(cls, name: str, overrides: Mapping[str, Any] | None = None) -> ControllerParams:
        """``conf/controller/<name>.yaml`` (pakt = C1, c2, c3, c4, c5) with ``overrides`` merged
        in, e.g. ``{"stiffness": [...]}``; unknown keys and wrong types are errors."""
        if name not in available("controller"):
            raise ConfigError(
                f"unknown controller {name!r}; available: {', '.join(available('controller'))}"
            )
        return build_with_overrides(cls, load_config(f"controller/{name}"), overrides, "controller", name=name)

"""Interaction-mode wrappers: one concern each."""

from pakt_env.wrappers.dead_man import DeadManGuidance
from pakt_env.wrappers.guide_mode import GuideMode
from pakt_env.wrappers.spacemouse import SpaceMouseIntervention

__all__ = ["DeadManGuidance", "GuideMode", "SpaceMouseIntervention"]

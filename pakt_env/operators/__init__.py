"""Input devices, simulated operators and the intervention rule (no Gymnasium import)."""

from pakt_env.operators.devices import InputDevice, KeyboardDevice, PySpaceMouseDevice, ScriptedDevice
from pakt_env.operators.intervention import InterventionMonitor, InterventionRule
from pakt_env.operators.simulated import (
    HandModel,
    InsertionPath,
    KinestheticOperator,
    SpaceMouseModel,
    SpaceMouseOperator,
)

__all__ = [
    "HandModel", "InputDevice", "InsertionPath", "InterventionMonitor", "InterventionRule",
    "KeyboardDevice", "KinestheticOperator", "PySpaceMouseDevice", "ScriptedDevice",
    "SpaceMouseModel", "SpaceMouseOperator",
]

"""Input devices, simulated operators and the intervention rule (no Gymnasium import)."""

from pakt_env.operators.devices import (
    EvdevSwitch,
    InputDevice,
    KeyboardDevice,
    PySpaceMouseDevice,
    ScriptedDevice,
    ScriptedSwitch,
    Switch,
)
from pakt_env.operators.intervention import InterventionMonitor, InterventionRule
from pakt_env.operators.person import PersonSwitches
from pakt_env.operators.simulated import (
    HandModel,
    InsertionPath,
    KinestheticOperator,
    SpaceMouseModel,
    SpaceMouseOperator,
)

__all__ = [
    "EvdevSwitch", "HandModel", "InputDevice", "InsertionPath", "InterventionMonitor", "InterventionRule",
    "KeyboardDevice", "KinestheticOperator", "PersonSwitches", "PySpaceMouseDevice", "ScriptedDevice", "ScriptedSwitch",
    "SpaceMouseModel", "SpaceMouseOperator", "Switch",
]

"""Input devices, simulated operators and the intervention rule (no Gymnasium import)."""

from pakt_env.operators.devices import (
    EvdevKeyboardDevice,
    EvdevSwitch,
    InputDevice,
    KeyboardDevice,
    PySpaceMouseDevice,
    ScriptedDevice,
    ScriptedSwitch,
    Switch,
)
from pakt_env.operators.intervention import InterventionMonitor, InterventionRule
from pakt_env.operators.person import Person, PersonSwitches
from pakt_env.operators.simulated import (
    HandModel,
    InsertionPath,
    KinestheticOperator,
    SpaceMouseModel,
    SpaceMouseOperator,
)

__all__ = [
    "EvdevKeyboardDevice", "EvdevSwitch", "HandModel", "InputDevice", "InsertionPath", "InterventionMonitor",
    "InterventionRule", "KeyboardDevice", "KinestheticOperator", "Person", "PersonSwitches", "PySpaceMouseDevice",
    "ScriptedDevice", "ScriptedSwitch", "SpaceMouseModel", "SpaceMouseOperator", "Switch",
]

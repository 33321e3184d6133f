"""A person at a real robot cell, through two switches (``conf/operator/person.yaml``): the
dead-man switch, held while the person guides the robot by hand, and the success key, held while
the task is done (labels for the success classifier's data). Linux input devices through
:class:`~pakt_env.operators.devices.EvdevSwitch`."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from pakt_env.config import build_with_overrides, load_config
from pakt_env.operators.devices import EvdevSwitch

SWITCHES = ("dead_man", "success")


@dataclass(frozen=True)
class PersonSwitches:
    """Each switch: ``{"device": input device path, "key": key name, e.g. "KEY_B"}``."""

    dead_man: dict
    success: dict

    def __post_init__(self):
        for which in SWITCHES:
            spec = getattr(self, which)
            if not isinstance(spec, Mapping) or set(spec) != {"device", "key"}:
                raise ValueError(f"operator.switches.{which} must have exactly the keys device and key")

    @classmethod
    def load(cls, overrides: Mapping[str, Any] | None = None) -> PersonSwitches:
        """``conf/operator/person.yaml``'s ``switches`` with overrides."""
        return build_with_overrides(cls, load_config("operator/person")["switches"], overrides, "operator.switches")

    def open(self, which: str) -> EvdevSwitch:
        """The ``dead_man`` or ``success`` switch, opened."""
        spec = getattr(self, which)
        if not spec["device"]:
            raise ValueError(f"operator.switches.{which}.device is not set (the input device of the {which} switch; "
                             "python -m evdev.evtest lists them)")
        return EvdevSwitch(spec["device"], spec["key"])

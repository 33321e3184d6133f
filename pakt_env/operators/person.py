"""A person at a real robot cell (``conf/operator/person.yaml``), intervening through one of three
interfaces (:data:`INTERFACES`): ``hand``, kinesthetic guidance while the dead-man switch is held
(the paper's P condition); ``spacemouse``, a 3Dconnexion SpaceMouse (the B and H conditions,
HIL-SERL's interface: a non-zero reading takes over and is the stored action, releasing the cap
hands back); ``keyboard``, keys of a Linux input device as a digital 6-D device where no
SpaceMouse is at hand. The success key, held while the task is done, labels the success
classifier's data. Linux input devices through :class:`~pakt_env.operators.devices.EvdevSwitch`
and :class:`~pakt_env.operators.devices.EvdevKeyboardDevice`."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from pakt_env.config import build_with_overrides, load_config
from pakt_env.errors import ConfigError
from pakt_env.operators.devices import EvdevKeyboardDevice, EvdevSwitch, InputDevice, PySpaceMouseDevice

SWITCHES = ("dead_man", "success")
INTERFACES = ("hand", "spacemouse", "keyboard")


@dataclass(frozen=True)
class PersonSwitches:
    """Each switch: ``{"device": input device path, "key": key name, e.g. "KEY_B"}``."""

    dead_man: dict
    success: dict

    def __post_init__(self):
        for which in SWITCHES:
            spec = getattr(self, which)
            if not isinstance(spec, Mapping) or set(spec) != {"device", "key"}:
                raise ConfigError(f"operator.switches.{which} must have exactly the keys device and key")

    @classmethod
    def load(cls, overrides: Mapping[str, Any] | None = None) -> PersonSwitches:
        """``conf/operator/person.yaml``'s ``switches`` with overrides."""
        return build_with_overrides(cls, load_config("operator/person")["switches"], overrides, "operator.switches")

    def open(self, which: str) -> EvdevSwitch:
        """The ``dead_man`` or ``success`` switch, opened."""
        spec = getattr(self, which)
        if not spec["device"]:
            raise ConfigError(f"operator.switches.{which}.device is not set (the input device of the {which} switch; "
                             "python -m evdev.evtest lists them)")
        return EvdevSwitch(spec["device"], spec["key"])


@dataclass(frozen=True)
class SpaceMouseSettings:
    """The person's SpaceMouse (:class:`~pakt_env.operators.devices.PySpaceMouseDevice`):
    ``deadzone`` (fraction of full deflection), ``axis_signs`` (x, y, z, roll, pitch, yaw onto
    the TCP frame for the way the person faces the robot)."""

    deadzone: float
    axis_signs: list

    def __post_init__(self):
        if not 0.0 <= self.deadzone < 1.0:
            raise ConfigError(f"operator.spacemouse.deadzone must be in [0, 1), got {self.deadzone}")
        if len(self.axis_signs) != 6 or any(s not in (-1, 1) for s in self.axis_signs):
            raise ConfigError(f"operator.spacemouse.axis_signs must be six entries of 1 or -1, got {self.axis_signs}")


@dataclass(frozen=True)
class KeyboardSettings:
    """The person's keyboard (:class:`~pakt_env.operators.devices.EvdevKeyboardDevice`):
    ``device`` (input device path), ``gain`` (deflection per held key, (0, 1])."""

    device: str
    gain: float

    def __post_init__(self):
        if not 0.0 < self.gain <= 1.0:
            raise ConfigError(f"operator.keyboard.gain must be in (0, 1], got {self.gain}")


@dataclass(frozen=True)
class Person:
    """``conf/operator/person.yaml`` without its name: the ``interface`` the person intervenes
    through, the ``switches`` and each device's settings; ``stand_in``: a rehearsal's simulated
    person works them (:class:`~pakt_env.operators.stand_in.StandInPerson`)."""

    interface: str
    switches: PersonSwitches
    spacemouse: SpaceMouseSettings
    keyboard: KeyboardSettings
    stand_in: bool = False

    def __post_init__(self):
        if self.interface not in INTERFACES:
            raise ConfigError(f"unknown operator.interface {self.interface!r}; valid: {', '.join(INTERFACES)}")

    @classmethod
    def load(cls, overrides: Mapping[str, Any] | None = None) -> Person:
        """``conf/operator/person.yaml`` with overrides (its keys but ``name``)."""
        base = {k: v for k, v in load_config("operator/person").items() if k != "name"}
        return build_with_overrides(cls, base, overrides, "operator")

    @property
    def guides_by_hand(self) -> bool:
        return self.interface == "hand"

    def open(self, which: str) -> EvdevSwitch:
        """The ``dead_man`` or ``success`` switch, opened."""
        return self.switches.open(which)

    def open_device(self) -> InputDevice:
        """The 6-D device of a ``spacemouse`` or ``keyboard`` person, opened; a missing package
        or device path is named."""
        if self.interface == "spacemouse":
            return PySpaceMouseDevice(self.spacemouse.deadzone, self.spacemouse.axis_signs)
        if self.interface == "keyboard":
            if not self.keyboard.device:
                raise ConfigError("operator.keyboard.device is not set (the input device of the keyboard; "
                                 "python -m evdev.evtest lists them)")
            return EvdevKeyboardDevice(self.keyboard.device, self.keyboard.gain)
        raise ConfigError("operator.interface=hand guides the robot by hand: it has no 6-D device")

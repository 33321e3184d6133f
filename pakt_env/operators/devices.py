"""6-D input devices for SpaceMouse-style interventions. No Gymnasium, no simulator.

A device's ``read()`` returns a (6,) array in [-1, 1]: translation x, y, z then rotation about
x, y, z, in the TCP (body) frame — the policy's action convention — and exactly zero when the
operator is not touching it (the wrapper treats any non-zero reading as an intervention).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import numpy as np

from pakt_env.errors import ConfigError, RobotError


class DeviceUnavailable(RobotError):
    """A person's input device cannot be opened (its package, its system library, the device)."""


class InputDevice(Protocol):
    def read(self) -> np.ndarray:
        """Current deflection (6,) in [-1, 1]; zeros when released."""


def apply_deadzone(reading: np.ndarray, deadzone: float) -> np.ndarray:
    """Zero components with ``|x| < deadzone`` and rescale the rest to keep the range [-1, 1]."""
    reading = np.clip(np.asarray(reading, dtype=float), -1.0, 1.0)
    out = np.sign(reading) * (np.abs(reading) - deadzone) / (1.0 - deadzone)
    return np.where(np.abs(reading) < deadzone, 0.0, out)


class ScriptedDevice:
    """A device driven by a function (tests, replays, simulated operators)."""

    def __init__(self, fn: Callable[[], np.ndarray]):
        self.fn = fn

    def read(self) -> np.ndarray:
        return np.clip(np.asarray(self.fn(), dtype=float), -1.0, 1.0)


class KeyboardDevice:
    """Keys as a digital 6-D device: each held key deflects one axis by ``gain``. Feed it from
    any key event source (e.g. the MuJoCo viewer's ``key_callback``) with :meth:`press` and
    :meth:`release`. Default layout: w/s x, a/d y, r/f z, i/k rx, j/l ry, u/o rz."""

    LAYOUT = {"w": (0, 1), "s": (0, -1), "a": (1, 1), "d": (1, -1), "r": (2, 1), "f": (2, -1),
              "i": (3, 1), "k": (3, -1), "j": (4, 1), "l": (4, -1), "u": (5, 1), "o": (5, -1)}

    def __init__(self, gain: float = 0.5, layout: dict[str, tuple[int, int]] | None = None):
        if not 0 < gain <= 1:
            raise ConfigError(f"gain must be in (0, 1], got {gain}")
        self.gain = gain
        self.layout = dict(layout or self.LAYOUT)
        self.held: set[str] = set()

    def press(self, key: str) -> None:
        if key in self.layout:
            self.held.add(key)

    def release(self, key: str) -> None:
        self.held.discard(key)

    def read(self) -> np.ndarray:
        out = np.zeros(6)
        for key in self.held:
            axis, sign = self.layout[key]
            out[axis] += sign * self.gain
        return np.clip(out, -1.0, 1.0)


class PySpaceMouseDevice:
    """A real 3Dconnexion SpaceMouse through ``pyspacemouse`` (extra ``spacemouse``, imported on
    first use; it reads the HID device through hidapi: ``apt-get install libhidapi-hidraw0`` and
    read access to ``/dev/hidraw*``). ``axis_signs`` maps the device axes (x, y, z, roll, pitch,
    yaw) onto the TCP frame for the way the operator faces the robot. ``device``: an opened
    pyspacemouse ``DeviceSpec`` (tests feed one a recorded or synthetic HID report stream);
    None opens the first SpaceMouse found."""

    def __init__(self, deadzone: float = 0.05, axis_signs=(1, 1, 1, 1, 1, 1), device=None):
        if device is None:
            try:
                import pyspacemouse
            except ImportError as err:
                raise DeviceUnavailable('a SpaceMouse needs the spacemouse extra: pip install "pakt[spacemouse]"') \
                    from err
            try:
                device = pyspacemouse.open()
            except Exception as err:  # hidapi missing, no permission on /dev/hidraw*
                raise DeviceUnavailable(f"the SpaceMouse could not be opened ({type(err).__name__}: {err}); is hidapi "
                                   "installed (apt-get install libhidapi-hidraw0) and /dev/hidraw* readable?") from err
            if not device:
                raise DeviceUnavailable("no SpaceMouse found (pyspacemouse.open() found no 3Dconnexion device)")
        self.device = device
        self.deadzone = deadzone
        self.axis_signs = np.asarray(axis_signs, dtype=float)

    def read(self) -> np.ndarray:
        """The newest HID report's deflection (6,) after the deadzone; the cap at rest reads zero."""
        s = self.device.read()
        raw = np.array([s.x, s.y, s.z, s.roll, s.pitch, s.yaw]) * self.axis_signs
        return apply_deadzone(raw, self.deadzone)


class EvdevKeyboardDevice(KeyboardDevice):
    """:class:`KeyboardDevice` on the keys held on a Linux input device (``evdev``, extra
    ``teaching``): the default layout's letters (``KEY_W`` ... ``KEY_O``), read at every step."""

    def __init__(self, path: str, gain: float = 0.5):
        super().__init__(gain)
        import evdev

        self.input = evdev.InputDevice(path)
        self.codes = {evdev.ecodes.ecodes[f"KEY_{key.upper()}"]: key for key in self.layout}

    def read(self) -> np.ndarray:
        self.held = {self.codes[c] for c in self.input.active_keys() if c in self.codes}
        return super().read()


class Switch(Protocol):
    """A dead-man button or foot switch: held or not, read once per env step."""

    def pressed(self) -> bool: ...


class ScriptedSwitch:
    """A switch driven by a function (tests, replays)."""

    def __init__(self, fn: Callable[[], bool]):
        self.fn = fn

    def pressed(self) -> bool:
        return bool(self.fn())


class EvdevSwitch:
    """A key of a Linux input device held down: a USB foot pedal (most enumerate as a keyboard)
    or a keyboard key, e.g. ``EvdevSwitch("/dev/input/by-id/usb-...-event-kbd", "KEY_B")``.
    Needs the ``evdev`` package (``pip install -e ".[teaching]"``) and read access to the device
    node. Not exercised here: this machine has no input device."""

    def __init__(self, path: str, key: str | int):
        import evdev

        self.device = evdev.InputDevice(path)
        self.code = key if isinstance(key, int) else evdev.ecodes.ecodes[key]

    def pressed(self) -> bool:
        return self.code in self.device.active_keys()

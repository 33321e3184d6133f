"""Cameras of a real robot cell: named Intel RealSense cameras (the paper's two D405 wrist
cameras) read through ``pyrealsense2`` (install extra ``realsense``, imported when a camera set
is opened).

Each camera streams colour frames (``width`` x ``height`` RGB8 at ``fps``) into a one-frame
queue that always holds the newest frame; :meth:`RealSenseCameras.image` takes it, crops it
(``crop`` = ``[x0, y0, x1, y1]`` pixels of the raw frame; None: the central square) and resizes it
to ``size`` x ``size`` with area interpolation (OpenCV). Settings: ``conf/cameras/realsense.yaml``.
The streams are opened on the devices' sensors directly (not through ``rs.pipeline``), which
works for physical cameras and for ``rs.software_device`` alike (the tests feed one).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from pakt_env.config import build_with_overrides, load_config
from pakt_env.errors import ConfigError


@dataclass(frozen=True)
class RealSenseParams:
    """``conf/cameras/realsense.yaml``: raw stream ``width``/``height`` [px] and ``fps``,
    manual ``exposure_us`` (0: auto), frame ``timeout_s``, and ``devices``: camera name ->
    ``{"serial": str, "crop": [x0, y0, x1, y1] | None}``."""

    name: str
    width: int
    height: int
    fps: int
    exposure_us: float
    timeout_s: float
    devices: dict

    def __post_init__(self):
        if self.width < 1 or self.height < 1 or self.fps < 1 or self.exposure_us < 0 or self.timeout_s <= 0:
            raise ConfigError("cameras: width, height, fps and timeout_s must be positive, exposure_us >= 0")
        serials = [spec.get("serial") for spec in self.devices.values() if isinstance(spec, Mapping)]
        if len(set(serials)) < len(serials):
            raise ConfigError(f"cameras.devices: each camera needs its own serial, got {serials}")
        for camera, spec in self.devices.items():
            if not isinstance(spec, Mapping) or set(spec) != {"serial", "crop"}:
                raise ConfigError(f"cameras.devices.{camera} must have exactly the keys serial and crop")
            if not spec["serial"]:
                raise ConfigError(f"cameras.devices.{camera}.serial is not set (the camera's serial number, "
                                 "as rs-enumerate-devices prints it)")
            crop = spec["crop"]
            if crop is not None:
                x0, y0, x1, y1 = _crop_box(camera, crop)
                if not (0 <= x0 < x1 <= self.width and 0 <= y0 < y1 <= self.height):
                    raise ConfigError(f"cameras.devices.{camera}.crop {list(crop)} is not inside the "
                                     f"{self.width} x {self.height} frame")

    @classmethod
    def load(cls, **overrides) -> RealSenseParams:
        return build_with_overrides(cls, load_config("cameras/realsense"), overrides, "cameras", name="realsense")

    def crop_box(self, camera: str) -> tuple[int, int, int, int]:
        """``(x0, y0, x1, y1)`` of ``camera``'s crop (the central square when unset)."""
        crop = self.devices[camera]["crop"]
        if crop is not None:
            return _crop_box(camera, crop)
        side = min(self.width, self.height)
        x0, y0 = (self.width - side) // 2, (self.height - side) // 2
        return x0, y0, x0 + side, y0 + side


def _crop_box(camera: str, crop: Any) -> tuple[int, int, int, int]:
    if len(crop) != 4 or not all(isinstance(v, int) and not isinstance(v, bool) for v in crop):
        raise ConfigError(f"cameras.devices.{camera}.crop must be four integer pixels [x0, y0, x1, y1], got {crop}")
    return tuple(crop)


# Shared libraries that pyrealsense2's wheel links from the system, and the Debian package of each.
SYSTEM_LIBRARIES = {"libusb-1.0.so.0": "libusb-1.0-0"}


def load_pyrealsense2():
    """The ``pyrealsense2`` module; ``ImportError`` in one line that says what to install: the
    ``realsense`` extra where the module is missing, the Debian package where it is installed
    but a system library it links is not (a fresh machine has no libusb)."""
    try:
        import pyrealsense2
    except ModuleNotFoundError as error:
        raise ImportError("RealSense cameras need pyrealsense2: pip install 'pakt[realsense]'") from error
    except ImportError as error:
        for library, package in SYSTEM_LIBRARIES.items():
            if library in str(error):
                raise ImportError(f"pyrealsense2 is installed but cannot load the system library {library}: "
                                  f"apt-get install {package}") from error
        raise
    return pyrealsense2


class RealSenseCameras:
    """The named cameras of ``params``, streaming from construction until :meth:`close`.
    ``devices``: the RealSense devices to choose from by serial number (default: every device
    connected to this PC)."""

    def __init__(self, params: RealSenseParams, devices: Iterable[Any] | None = None):
        rs = load_pyrealsense2()
        self.params = params
        self._rs = rs
        found = list(rs.context().query_devices()) if devices is None else list(devices)
        by_serial = {d.get_info(rs.camera_info.serial_number): d for d in found}
        self._streams: dict[str, tuple[Any, Any]] = {}
        try:
            for camera, spec in params.devices.items():
                serial = str(spec["serial"])
                if serial not in by_serial:
                    raise ConfigError(f"camera {camera}: no RealSense with serial {serial} is connected "
                                     f"(connected: {', '.join(sorted(by_serial)) or 'none'})")
                self._streams[camera] = self._open(camera, by_serial[serial])
        except BaseException:
            self.close()
            raise

    def _open(self, camera: str, device: Any) -> tuple[Any, Any]:
        rs, p = self._rs, self.params
        for sensor in device.query_sensors():
            for profile in sensor.get_stream_profiles():
                if profile.stream_type() != rs.stream.color or profile.format() != rs.format.rgb8:
                    continue
                video = profile.as_video_stream_profile()
                if (video.width(), video.height(), video.fps()) == (p.width, p.height, p.fps):
                    if p.exposure_us > 0 and sensor.supports(rs.option.exposure):
                        if sensor.supports(rs.option.enable_auto_exposure):
                            sensor.set_option(rs.option.enable_auto_exposure, 0)
                        sensor.set_option(rs.option.exposure, float(p.exposure_us))
                    queue = rs.frame_queue(1, keep_frames=True)  # holds the newest frame only
                    sensor.open(video)
                    sensor.start(queue)
                    return sensor, queue
        raise ConfigError(f"camera {camera}: no RGB8 colour stream of {p.width} x {p.height} at {p.fps} fps")

    def image(self, camera: str, size: int) -> np.ndarray:
        """The newest frame of ``camera``, cropped and resized: (size, size, 3) uint8 RGB."""
        import cv2

        if camera not in self._streams:
            raise ConfigError(f"unknown camera {camera!r}; configured: {', '.join(self._streams)}")
        _, queue = self._streams[camera]
        try:
            frame = queue.wait_for_frame(int(self.params.timeout_s * 1000))
        except RuntimeError:
            raise TimeoutError(f"camera {camera} (serial {self.params.devices[camera]['serial']}) delivered no "
                               f"frame in {self.params.timeout_s} s") from None
        rgb = np.asanyarray(frame.get_data())
        x0, y0, x1, y1 = self.params.crop_box(camera)
        return cv2.resize(rgb[y0:y1, x0:x1], (size, size), interpolation=cv2.INTER_AREA)

    def close(self) -> None:
        for sensor, _ in self._streams.values():
            sensor.stop()
            sensor.close()
        self._streams.clear()

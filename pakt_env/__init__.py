"""PAKT environments: Franka Panda model, 1 kHz controller stack, MuJoCo plant, insertion tasks.

``import pakt_env`` registers ``PAKT-Peg-v0``, ``PAKT-RAM-v0``, ``PAKT-LimitFixture-v0`` and
``PAKT-Busbar-v0`` with Gymnasium when Gymnasium is installed (registration imports neither
MuJoCo nor the env). Headless first: without a display, offscreen rendering uses EGL
(``MUJOCO_GL=egl``) unless ``MUJOCO_GL`` is already set.
"""

import os

if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
    os.environ["MUJOCO_GL"] = "egl"

try:
    import gymnasium  # noqa: F401
except ImportError:  # a control PC without the RL side
    pass
else:
    from pakt_env.registration import register_envs

    register_envs()

__version__ = "0.1.0"

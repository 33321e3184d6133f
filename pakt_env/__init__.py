"""PAKT environments: Franka Panda model, 1 kHz controller stack, MuJoCo plant."""

__version__ = "0.1.0"

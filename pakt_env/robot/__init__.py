"""Franka Panda: parameters, the shared URDF and the Pinocchio model (no simulator import)."""

from pakt_env.robot.assets import panda_urdf
from pakt_env.robot.model import PandaModel, RobotDynamics
from pakt_env.robot.params import RobotParams

__all__ = ["PandaModel", "RobotDynamics", "RobotParams", "panda_urdf"]

"""The simulated robot of a task: the MuJoCo Panda in the task's scene, closed by the control
stack in this process (what ``PaktEnv`` uses by default and what a control server with the
MuJoCo backend serves).

The scene: the task's fixture and grasped part, a table, a light, the two wrist cameras on the
hand (``wrist_1``, ``wrist_2``) and an ``overview`` camera. A reset places the robot at the
joint configuration of the requested TCP pose directly (inverse kinematics, no motion).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

import mujoco
import numpy as np

from pakt_env.backends.link import LinkState, StackLink, task_stack
from pakt_env.backends.mujoco_plant import MujocoPanda, PlantFidelity
from pakt_env.robot import RobotParams
from pakt_env.tasks.base import InsertionTask
from pakt_env.tasks.geometry import look_at_quat

CAMERAS = ("wrist_1", "wrist_2")
HAND_BODY = "panda_hand"


class SimulatedRobot(StackLink):
    """``task`` (an :class:`~pakt_env.tasks.base.InsertionTask`) on the MuJoCo Panda with ``controller``
    (a ``conf/controller`` name, ``controller_params`` overriding its keys); ``robot`` the
    robot parameters, ``plant_params`` the plant's fidelity (``conf/plant``)."""

    ground_truth = True

    def __init__(self, task: InsertionTask, controller: str = "pakt", *, robot: RobotParams,
                 controller_params: Mapping[str, Any] | None = None, plant_params: Mapping[str, Any] | None = None,
                 gravity_by_robot: bool = False, physics_timestep: float = 5e-4):
        self.task, self.robot = task, robot
        plant = dict(plant_params or {})
        self.plant = MujocoPanda(robot, timestep=physics_timestep, gravity_by_robot=gravity_by_robot,
                                 fidelity=PlantFidelity.load(plant.get("name", "perfect"), plant),
                                 scene=self._build_scene)
        stack, model = task_stack(task, controller, robot, controller_params=controller_params,
                                  gravity_by_robot=gravity_by_robot)
        super().__init__(stack, self.plant, model, robot.ticks_per_action)
        self._renderer: mujoco.Renderer | None = None

    def _build_scene(self, spec: mujoco.MjSpec) -> None:
        self.task.build_scene(spec, self.robot.tcp_frame)
        site = np.asarray(self.task.site)
        spec.worldbody.add_geom(name="table", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.6, 0.6, 0.01],
                                pos=[0.4, 0.0, -0.01], rgba=[0.6, 0.6, 0.6, 1], contype=0, conaffinity=0)
        spec.worldbody.add_light(pos=[0.5, 0.0, 1.5], dir=[0, 0, -1])
        spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
        spec.visual.headlight.diffuse = [0.5, 0.5, 0.5]
        hand = spec.body(HAND_BODY)
        target = np.array([0.0, 0.0, 0.17])  # below the fingertips: part tip and insertion site
        for cam, side in zip(CAMERAS, (1.0, -1.0)):
            eye = np.array([side * 0.07, 0.0, 0.04])
            hand.add_camera(name=cam, pos=eye, quat=look_at_quat(eye, target, np.array([0.0, 0.0, -1.0])),
                            fovy=70.0)
        eye = site + np.array([0.45, -0.45, 0.35])
        spec.worldbody.add_camera(name="overview", pos=eye, quat=look_at_quat(eye, site, np.array([0, 0, 1.0])),
                                  fovy=45.0)

    def reset(self, p: np.ndarray, R: np.ndarray) -> LinkState:
        self.plant.reset(self.model.inverse_kinematics(p, R, self.robot.home_q))
        self.stack.reset(self.plant.read_state())
        return self.report()

    def measured_tcp(self, dyn) -> tuple[np.ndarray, np.ndarray]:
        return self.plant.tcp_pose()  # the simulator's own kinematics

    def report(self) -> LinkState:
        state = super().report()
        self.status = status = self.task.evaluate(self.plant.model, self.plant.data)  # TaskStatus: depth, label
        state.contact_wrench = self.plant.contact_wrench()
        state.success, state.status = bool(status.success), status.label
        return state

    def set_hand_wrench(self, wrench) -> None:
        """Physical wrench at the TCP (world axes): a (6,) array or a per-tick callable
        ``f(plant) -> (6,)``. The controller sees it only through its estimate."""
        self.plant.set_tcp_wrench(wrench)

    def render(self, camera: str, size: int) -> np.ndarray:
        """RGB image (size, size, 3) uint8 of ``camera`` (``wrist_1``, ``wrist_2``, ``overview``)."""
        if self._renderer is None or self._renderer.height != size:
            if self._renderer is not None:
                self._renderer.close()
            try:
                self._renderer = mujoco.Renderer(self.plant.model, size, size)
            except mujoco.FatalError as err:
                raise RuntimeError(
                    "no OpenGL context for offscreen rendering; headless machines need "
                    "MUJOCO_GL=egl (or osmesa) set before mujoco is first imported "
                    f"(now MUJOCO_GL={os.environ.get('MUJOCO_GL')!r}); obs_mode='state' needs none"
                ) from err
            # Shadows and reflections triple the cost of a frame on a CPU (Mesa) renderer.
            for flag in (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION):
                self._renderer.scene.flags[flag] = False
        self._renderer.update_scene(self.plant.data, camera)
        return self._renderer.render().copy()

    def close_renderer(self) -> None:
        """Release the offscreen renderer (from the thread that rendered: its GL context is
        bound to it)."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def close(self) -> None:
        self.close_renderer()
        super().close()

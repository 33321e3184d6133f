"""PaktEnv: a PAKT insertion task as a Gymnasium environment on the simulated Panda.

One ``step`` = one 10 Hz policy action = exactly 100 ticks of the 1 kHz control stack
(reference generator + impedance, or a baseline controller) on the MuJoCo plant.

Action ``Box(-1, 1, (6,))``: body-frame (TCP-frame) delta pose, scaled by the task's action
scale (paper table "Task-specific configuration"):

=====  ===========================  ====================
index  component                    unit after scaling
=====  ===========================  ====================
0-2    translation dx, dy, dz        m  (x ``action_scale[0]``)
3-5    rotation vector rx, ry, rz    rad (x ``action_scale[1]``)
=====  ===========================  ====================

Observation ``Dict``:

============  ===============  =============================================================
key           shape, dtype     meaning
============  ===============  =============================================================
tcp_pose      (6,) float32     TCP position x, y, z [m] in the base frame, then ZYX Euler
                               angles yaw, pitch, roll [rad] of ``R_base_tcp R_down^T``: the
                               rotation from the nominal tool-down orientation, base axes
tcp_vel       (6,) float32     TCP twist ``[v (m/s); w (rad/s)]``, base axes at the TCP
wrist_1/2     (S, S, 3) uint8  RGB images of the two hand-mounted cameras (pixel mode only)
============  ===============  =============================================================

Reward: 1 on success (terminates the episode), else 0; the source is the ground-truth
success test unless a ``reward_fn(obs) -> bool`` (e.g. a learned classifier) is given.
``truncated`` at the task's episode length. ``info``: ``success``, ``status`` (near-miss
label), ``intervention``, ``intervene_action``, ``ext_wrench_estimate`` (observer, TCP),
``contact_wrench`` (ground truth, part/robot vs environment, moments about the TCP),
``saturation`` (ticks of this step on the reference velocity / acceleration / jerk limit),
``action_clipped`` (components of the action outside [-1, 1], clipped), ``workspace_clipped``
(policy targets, or guide-mode ticks, of this step clipped to the task's workspace safety box).

Configuration: ``task``, ``controller`` and the robot are the names of ``conf/`` files
(``conf/task/<task>.yaml``, ``conf/controller/<controller>.yaml``, ``conf/robot/panda.yaml``);
``task_params``, ``controller_params`` and ``robot_params`` override any of their keys (unknown
keys and wrong types raise ``ValueError``); ``plant_params`` selects and overrides the plant's
fidelity effects (``conf/plant/<name>.yaml``, default ``perfect``; ``{"name": "franka"}``).
Every keyword is plain data, so ``env.spec`` round-trips through ``gym.make(env.spec)``. The
registered ids state the paper's episode length as ``max_episode_steps``; the env also
truncates itself at ``task.episode_length``, so pass ``max_episode_steps`` to ``gym.make``
when you lengthen episodes with ``task_params``.

Reset (``reset(seed=...)``): the robot is placed directly (no motion, a few ms) at the task's
reset pose above the insertion site, offset uniformly by +-``reset_xy_range`` in x, y and
+-``reset_yaw_range`` in yaw from the env's seeded generator; the part is already grasped.
``options={"offset": (dx, dy, dyaw)}`` chooses the offset instead.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

from pakt_env.backends.mujoco_plant import MujocoPanda, PlantFidelity
from pakt_env.control.lie import body_delta, euler_zyx
from pakt_env.control.params import ControllerParams
from pakt_env.control.stack import ControlStack
from pakt_env.robot import PandaModel, RobotParams
from pakt_env.tasks import get_task
from pakt_env.tasks.base import R_TOOL_DOWN
from pakt_env.tasks.geometry import look_at_quat

OBS_MODES = ("pixels", "state")
RENDER_MODES = (None, "rgb_array", "human")
CAMERAS = ("wrist_1", "wrist_2")
ACTION_DIM = 6  # body-frame delta [dx, dy, dz, rx, ry, rz]
HAND_BODY = "panda_hand"


class PaktEnv(gym.Env):
    """See the module docstring for the action, observation, reward and info contract."""

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 10}

    def __init__(
        self,
        task: str = "peg",
        controller: str = "pakt",
        obs_mode: str = "pixels",
        render_mode: str | None = None,
        image_size: int = 128,
        reward_fn: Callable[[dict], bool] | None = None,
        gravity_by_robot: bool = False,
        physics_timestep: float = 5e-4,
        task_params: Mapping[str, Any] | None = None,
        controller_params: Mapping[str, Any] | None = None,
        robot_params: Mapping[str, Any] | None = None,
        plant_params: Mapping[str, Any] | None = None,
    ):
        if obs_mode not in OBS_MODES:
            raise ValueError(f"unknown obs_mode {obs_mode!r}; valid: {', '.join(OBS_MODES)}")
        if render_mode not in RENDER_MODES:
            raise ValueError(f"unknown render_mode {render_mode!r}; valid: {RENDER_MODES}")
        if not (isinstance(image_size, int) and 16 <= image_size <= 1024):
            raise ValueError(f"image_size must be an int in [16, 1024], got {image_size!r}")
        self.task = get_task(task, task_params)
        self.obs_mode, self.render_mode, self.image_size = obs_mode, render_mode, image_size
        self.reward_fn = reward_fn
        self.robot = RobotParams.load(**(robot_params or {}))
        plant = dict(plant_params or {})
        self.plant = MujocoPanda(self.robot, timestep=physics_timestep, gravity_by_robot=gravity_by_robot,
                                 fidelity=PlantFidelity.load(plant.get("name", "perfect"), plant),
                                 scene=self._build_scene)
        self.model = PandaModel(self.robot, payload=self.task.payload)
        self.stack = ControlStack(ControllerParams.load(controller, controller_params), self.task.motion_limits,
                                  robot=self.robot, model=self.model, gravity_by_robot=gravity_by_robot,
                                  workspace=self.task.workspace_box())
        self.action_scale = self.task.action_scale
        self.action_space = gym.spaces.Box(-1.0, 1.0, (ACTION_DIM,), np.float32)
        spaces = {
            "tcp_pose": gym.spaces.Box(-np.inf, np.inf, (6,), np.float32),
            "tcp_vel": gym.spaces.Box(-np.inf, np.inf, (6,), np.float32),
        }
        if obs_mode == "pixels":
            for cam in CAMERAS:
                spaces[cam] = gym.spaces.Box(0, 255, (image_size, image_size, 3), np.uint8)
        self.observation_space = gym.spaces.Dict(spaces)
        self._renderer: mujoco.Renderer | None = None
        self._viewer = None
        self.guiding = False
        self.steps = 0
        self.status = None

    # -- scene --------------------------------------------------------------------------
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

    # -- gym API --------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if options and "offset" in options:
            dx, dy, dyaw = (float(v) for v in options["offset"])
        else:
            dx, dy = self.np_random.uniform(-self.task.reset_xy_range, self.task.reset_xy_range, 2)
            dyaw = self.np_random.uniform(-self.task.reset_yaw_range, self.task.reset_yaw_range)
        p, R = self.task.reset_tcp_pose(dx, dy, dyaw)
        q = self.model.inverse_kinematics(p, R, self.robot.home_q)
        self.plant.reset(q)
        self.stack.reset(self.plant.read_state())
        self.guiding = False
        self.steps = 0
        self.status = self.task.evaluate(self.plant.model, self.plant.data)
        return self._observation(), self._info(np.zeros(3, dtype=np.int64), 0, None)

    def step(self, action):
        action = np.asarray(action, dtype=np.float64)
        if action.shape != (6,):
            raise ValueError(f"action must have shape (6,), got {action.shape}")
        if not np.all(np.isfinite(action)):
            raise ValueError(f"action must be finite, got {action}")
        clipped = int(np.count_nonzero(np.abs(action) > 1.0))
        action = np.clip(action, -1.0, 1.0)
        p_start, R_start = self.stack.dyn.p.copy(), self.stack.dyn.R.copy()
        if not self.guiding:
            self.stack.command_action(action * self.action_scale)
        saturation = np.zeros(3, dtype=np.int64)
        for _ in range(self.robot.ticks_per_action):
            self.plant.write_torque(self.stack.tick(self.plant.read_state()))
            self.plant.tick()
        saturation += self.stack.take_saturation()
        self.steps += 1
        self.status = self.task.evaluate(self.plant.model, self.plant.data)
        obs = self._observation()
        success = self.status.success
        reward_success = bool(self.reward_fn(obs)) if self.reward_fn is not None else success
        guide_action = self._guide_action(p_start, R_start) if self.guiding else None
        info = self._info(saturation, clipped, guide_action)
        if self.render_mode == "human":
            self.render()
        return obs, float(reward_success), reward_success, self.steps >= self.task.episode_length, info

    def _guide_action(self, p_start, R_start) -> np.ndarray:
        """The guided step as a normalized policy action: the body-frame delta of the TCP over
        the step, ``T_EE,start^-1 T_EE,end``, divided by the action scale and clipped to [-1, 1].

        The motion has already passed the execution limits (admittance -> reference generator ->
        impedance), so the stored action is one the policy can reproduce. The paper's literal
        ``T_EE^-1 T_ad`` stores how far the admittance pose *leads* the TCP instead; replayed as
        policy actions from the same reset, that reproduces a kinesthetic peg demonstration with
        8.6 mm mean TCP error, the realized delta with 0.5 mm (``tests/envs/test_replay.py``)."""
        delta = body_delta(p_start, R_start, self.stack.dyn.p, self.stack.dyn.R)
        return np.clip(delta / self.action_scale, -1.0, 1.0).astype(np.float32)

    def _observation(self) -> dict:
        p, R = self.plant.tcp_pose()
        state = self.plant.read_state()
        twist = self.model.update(state.q, state.dq).twist
        obs = {
            "tcp_pose": np.concatenate([p, euler_zyx(R @ R_TOOL_DOWN.T)]).astype(np.float32),
            "tcp_vel": twist.astype(np.float32),
        }
        if self.obs_mode == "pixels":
            for cam in CAMERAS:
                obs[cam] = self._render_camera(cam, self.image_size)
        return obs

    def _info(self, saturation, clipped, guide_action) -> dict:
        return {
            "success": self.status.success,
            "status": self.status.label,
            "intervention": guide_action is not None,
            "intervene_action": np.zeros(6, np.float32) if guide_action is None else guide_action,
            "ext_wrench_estimate": self.stack.wrench_estimate.copy(),
            "contact_wrench": self.plant.contact_wrench(),
            "saturation": {"velocity": int(saturation[0]), "acceleration": int(saturation[1]),
                           "jerk": int(saturation[2])},
            "action_clipped": clipped,
            "workspace_clipped": self.stack.take_workspace_clips(),
        }

    # -- guidance (used by pakt_env.wrappers.GuideMode) ----------------------------------
    def set_guiding(self, engaged: bool) -> None:
        """Dead-man: enter (True) or leave (False) guide mode, bumplessly."""
        if engaged and not self.guiding:
            self.stack.engage_guide()
        elif not engaged and self.guiding:
            self.stack.release_guide()
        self.guiding = engaged

    def set_hand_wrench(self, wrench) -> None:
        """Physical wrench at the TCP (world axes): a (6,) array or a per-tick callable
        ``f(plant) -> (6,)``. The controller sees it only through its estimate."""
        self.plant.set_tcp_wrench(wrench)

    # -- rendering ------------------------------------------------------------------------
    def _render_camera(self, camera: str, size: int) -> np.ndarray:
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

    def render(self):
        if self.render_mode == "rgb_array":
            return self._render_camera("overview", max(256, self.image_size))
        if self.render_mode == "human":
            if self._viewer is None:
                self.launch_viewer()
            self._viewer.sync()
        return None

    def launch_viewer(self, key_callback: Callable[[int], None] | None = None):
        """Open the interactive MuJoCo viewer (needs a display). Its mouse perturbation acts on
        the simulated robot as a physical force, which the controller sees only through its
        wrench estimate: with guide mode engaged, that is kinesthetic teaching."""
        import mujoco.viewer

        self._viewer = mujoco.viewer.launch_passive(self.plant.model, self.plant.data, key_callback=key_callback)
        return self._viewer

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None

"""PaktEnv: a PAKT insertion task as a Gymnasium environment on the simulated Panda.

One ``step`` = one 10 Hz policy action = exactly 100 ticks of the 1 kHz control stack
(reference generator + impedance, or a baseline controller) on the MuJoCo plant.

Action ``Box(-1, 1, (6,))``: body-frame (TCP-frame) delta pose, scaled by the task's action
scale for this env's controller (``env.action_scale``, from ``task.action_scale`` and
``task.controller_action_scale``; see docs/configuration.md):

=====  ===========================  ====================
index  component                    unit after scaling
=====  ===========================  ====================
0-2    translation dx, dy, dz        m  (x ``action_scale[0:3]``)
3-5    rotation vector rx, ry, rz    rad (x ``action_scale[3:6]``)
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
``truncated`` at the task's episode length. ``info``: ``success`` (the ground-truth test; on a
robot without one, the ``reward_fn``'s decision), ``status`` (near-miss
label), ``intervention``, ``intervene_action``, ``ext_wrench_estimate`` (observer, TCP),
``contact_wrench`` (ground truth, part/robot vs environment, moments about the TCP),
``saturation`` (ticks of this step on the reference velocity / acceleration / jerk limit),
``action_clipped`` (components of the action outside [-1, 1], clipped), ``guide_clipped`` (while
guiding: components of the guided step larger than one action, clipped in ``intervene_action``,
so the policy cannot reproduce that step in full; 0 at scales >= the velocity limit x 0.1 s),
``workspace_clipped``
(policy targets, or guide-mode ticks, of this step clipped to the task's workspace safety box).

Configuration: ``task``, ``controller`` and the robot are the names of ``conf/`` files
(``conf/task/<task>.yaml``, ``conf/controller/<controller>.yaml``, ``conf/robot/panda.yaml``);
``task_params``, ``controller_params`` and ``robot_params`` override any of their keys (unknown
keys and wrong types raise :class:`~pakt_env.errors.ConfigError`); ``plant_params`` selects and overrides the plant's
fidelity effects (``conf/plant/<name>.yaml``, default ``perfect``; ``{"name": "franka"}``).
``server`` (``tcp://HOST:PORT``) drives a ``pakt-control-server`` instead of the embedded
simulation (``server_keys``: ``server_public`` and ``client_secret`` key files for a server
bound beyond loopback, which speaks CURVE only, see :mod:`pakt_env.remote.keys`);
``cameras="realsense"`` reads the wrist images from the cell's RealSense cameras on this PC
(``camera_params`` override ``conf/cameras/realsense.yaml``, e.g. the serials) instead of the
robot link's renderer (``"link"``, the default). Every keyword is plain data, so ``env.spec``
round-trips through ``gym.make(env.spec)``. The registered ids state the paper's episode
length as ``max_episode_steps``; the env also truncates itself at ``task.episode_length``, so
pass ``max_episode_steps`` to ``gym.make`` when you lengthen episodes with ``task_params``.

Reset (``reset(seed=...)``): the robot is placed directly (no motion, a few ms) at the task's
reset pose above the insertion site, offset uniformly by +-``reset_xy_range`` in x, y and
+-``reset_yaw_range`` in yaw from the env's seeded generator; the part is already grasped.
``options={"offset": (dx, dy, dyaw)}`` chooses the offset instead.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import gymnasium as gym
import numpy as np

from pakt_env.backends.link import LinkState, RobotLink
from pakt_env.backends.simulated import CAMERAS, SimulatedRobot
from pakt_env.control.lie import body_delta, euler_zyx
from pakt_env.errors import ConfigError
from pakt_env.robot import RobotParams
from pakt_env.tasks import get_task
from pakt_env.tasks.base import R_TOOL_DOWN

OBS_MODES = ("pixels", "state")
RENDER_MODES = (None, "rgb_array", "human")
ACTION_DIM = 6  # body-frame delta [dx, dy, dz, rx, ry, rz]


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
        server: str | None = None,
        server_timeout: float = 5.0,
        server_keys: Mapping[str, str] | None = None,
        cameras: str = "link",
        camera_params: Mapping[str, Any] | None = None,
    ):
        if obs_mode not in OBS_MODES:
            raise ConfigError(f"unknown obs_mode {obs_mode!r}; valid: {', '.join(OBS_MODES)}")
        if render_mode not in RENDER_MODES:
            raise ConfigError(f"unknown render_mode {render_mode!r}; valid: {RENDER_MODES}")
        if not (isinstance(image_size, int) and 16 <= image_size <= 1024):
            raise ConfigError(f"image_size must be an int in [16, 1024], got {image_size!r}")
        self.task = get_task(task, task_params)
        self.obs_mode, self.render_mode, self.image_size = obs_mode, render_mode, image_size
        self.reward_fn = reward_fn
        self.robot = RobotParams.load(**(robot_params or {}))
        self.controller_name = controller
        self.cameras = None  # None: the link's images
        if cameras == "realsense":
            if obs_mode != "pixels":
                raise ConfigError("cameras='realsense' needs obs_mode='pixels' (state observations use no camera)")
            from pakt_env.backends.cameras import RealSenseCameras, RealSenseParams

            params = RealSenseParams.load(**{k: v for k, v in (camera_params or {}).items() if k != "name"})
            missing = sorted(set(CAMERAS) - set(params.devices))
            if missing:
                raise ConfigError(f"cameras.devices lacks {', '.join(missing)} (the observation's cameras: "
                                 f"{', '.join(CAMERAS)})")
            self.cameras = RealSenseCameras(params)
        elif cameras != "link":
            raise ConfigError(f"unknown cameras {cameras!r}; valid: link, realsense")
        self.link: RobotLink
        if server is None:
            self.link = SimulatedRobot(self.task, controller, robot=self.robot, controller_params=controller_params,
                                       plant_params=plant_params, gravity_by_robot=gravity_by_robot,
                                       physics_timestep=physics_timestep)
        else:
            from pakt_env.remote.client import RemoteRobot
            from pakt_env.remote.keys import ClientKeys

            keys = ClientKeys.from_mapping(server_keys) if server_keys else None
            self.link = RemoteRobot(server, timeout=server_timeout, keys=keys, configuration={
                "task": task, "task_params": dict(task_params or {}), "controller": controller,
                "controller_params": dict(controller_params or {}), "robot_params": dict(robot_params or {}),
                "plant_params": dict(plant_params or {}), "gravity_by_robot": gravity_by_robot,
                "physics_timestep": physics_timestep})
        if reward_fn is None and not self.link.ground_truth:
            raise ConfigError("this robot link reports no ground-truth success: pass reward_fn (a learned classifier)")
        self.action_scale = self.task.action_scale_for(controller)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (ACTION_DIM,), np.float32)
        spaces = {
            "tcp_pose": gym.spaces.Box(-np.inf, np.inf, (6,), np.float32),
            "tcp_vel": gym.spaces.Box(-np.inf, np.inf, (6,), np.float32),
        }
        if obs_mode == "pixels":
            for cam in CAMERAS:
                spaces[cam] = gym.spaces.Box(0, 255, (image_size, image_size, 3), np.uint8)
        self.observation_space = gym.spaces.Dict(spaces)
        self._viewer = None
        self.guiding = False
        self.steps = 0
        self.state: LinkState | None = None  # the robot side's last report

    # -- the simulated robot (embedded link only) ---------------------------------------
    @property
    def plant(self):
        """The MuJoCo plant of the embedded simulation."""
        return self._simulated().plant

    @property
    def stack(self):
        """The control stack of the embedded simulation."""
        return self._simulated().stack

    @property
    def model(self):
        """The controller's Pinocchio model of the embedded simulation."""
        return self._simulated().model

    @property
    def status(self):
        """The task test's last full status (success, label, depth) in the embedded simulation."""
        return self._simulated().status

    def _simulated(self) -> SimulatedRobot:
        if not isinstance(self.link, SimulatedRobot):
            raise AttributeError(f"this env drives a {type(self.link).__name__}, not the embedded simulation")
        return self.link

    # -- gym API --------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if options and "offset" in options:
            dx, dy, dyaw = (float(v) for v in options["offset"])
        else:
            dx, dy = self.np_random.uniform(-self.task.reset_xy_range, self.task.reset_xy_range, 2)
            dyaw = self.np_random.uniform(-self.task.reset_yaw_range, self.task.reset_yaw_range)
        p, R = self.task.reset_tcp_pose(dx, dy, dyaw)
        self.state = self.link.reset(p, R)
        self.guiding = False
        self.steps = 0
        return self._observation(), self._info(0, None)

    def step(self, action):
        action = np.asarray(action, dtype=np.float64)
        if action.shape != (6,):
            raise ConfigError(f"action must have shape (6,), got {action.shape}")
        if not np.all(np.isfinite(action)):
            raise ConfigError(f"action must be finite, got {action}")
        clipped = int(np.count_nonzero(np.abs(action) > 1.0))
        action = np.clip(action, -1.0, 1.0)
        start = self.state
        self.state = self.link.step(None if self.guiding else action * self.action_scale)
        self.steps += 1
        obs = self._observation()
        reward_success = bool(self.reward_fn(obs)) if self.reward_fn is not None else self.state.success
        guide = self._guide_action(start, self.state) if self.guiding else None
        info = self._info(clipped, guide)
        if self.state.success is None:  # a real robot: success is what the classifier says
            info["success"] = reward_success
        if self.render_mode == "human":
            self.render()
        return obs, float(reward_success), reward_success, self.steps >= self.task.episode_length, info

    def _guide_action(self, start: LinkState, end: LinkState) -> tuple[np.ndarray, int]:
        """The guided step as a normalized policy action: the body-frame delta of the TCP over
        the step, ``T_EE,start^-1 T_EE,end``, divided by the action scale and clipped to [-1, 1],
        and how many of its components were clipped (larger than one action).

        The motion has already passed the execution limits (admittance -> reference generator ->
        impedance), so the stored action is one the policy can reproduce, as long as the step is
        within one action (``info["guide_clipped"]``). The paper's literal
        ``T_EE^-1 T_ad`` stores how far the admittance pose *leads* the TCP instead; replayed as
        policy actions from the same reset, that reproduces a kinesthetic peg demonstration with
        8.6 mm mean TCP error, the realized delta with 0.5 mm (``tests/envs/test_replay.py``)."""
        normalized = body_delta(start.ctrl_p, start.ctrl_R, end.ctrl_p, end.ctrl_R) / self.action_scale
        return np.clip(normalized, -1.0, 1.0).astype(np.float32), int(np.count_nonzero(np.abs(normalized) > 1.0))

    def _observation(self) -> dict:
        state = self.state
        obs = {
            "tcp_pose": np.concatenate([state.tcp_p, euler_zyx(state.tcp_R @ R_TOOL_DOWN.T)]).astype(np.float32),
            "tcp_vel": state.tcp_twist.astype(np.float32),
        }
        if self.obs_mode == "pixels":
            for cam in CAMERAS:
                obs[cam] = self.camera_image(cam, self.image_size)
        return obs

    def _info(self, clipped: int, guide: tuple[np.ndarray, int] | None) -> dict:
        state = self.state
        guide_action, guide_clipped = (None, 0) if guide is None else guide
        info = {
            "success": bool(state.success) if state.success is not None else False,
            "status": state.status,
            "intervention": guide_action is not None,
            "intervene_action": np.zeros(6, np.float32) if guide_action is None else guide_action,
            "ext_wrench_estimate": state.wrench_estimate,
            "contact_wrench": state.contact_wrench,
            "saturation": {"velocity": int(state.saturation[0]), "acceleration": int(state.saturation[1]),
                           "jerk": int(state.saturation[2])},
            "action_clipped": clipped,
            "guide_clipped": guide_clipped,
            "workspace_clipped": state.workspace_clipped,
        }
        if state.server:
            info["server"] = state.server
        return info

    # -- guidance (used by pakt_env.wrappers.GuideMode) ----------------------------------
    def set_guiding(self, engaged: bool) -> None:
        """Dead-man: enter (True) or leave (False) guide mode, bumplessly."""
        self.link.set_guiding(engaged)
        self.guiding = engaged

    def set_hand_wrench(self, wrench) -> None:
        """Physical wrench at the TCP (world axes): a (6,) array or, in the embedded simulation,
        a per-tick callable ``f(plant) -> (6,)``. The controller sees it only through its estimate."""
        self.link.set_hand_wrench(wrench)

    # -- rendering ------------------------------------------------------------------------
    def camera_image(self, camera: str, size: int) -> np.ndarray:
        """RGB image (size, size, 3) uint8 of ``camera``: from the cell's own cameras where the
        env has them (``cameras="realsense"``), else from the robot side (the simulator's renderer,
        here or on a control server)."""
        if self.cameras is not None and camera in CAMERAS:
            return self.cameras.image(camera, size)
        return self.link.render(camera, size)

    def render(self):
        if self.render_mode == "rgb_array":
            return self.camera_image("overview", max(256, self.image_size))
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
        self.link.close()
        if self.cameras is not None:
            self.cameras.close()
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None

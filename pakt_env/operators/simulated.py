"""Simulated operators: reproducible stand-ins for the paper's human, deterministic under a seed.

Both follow the same approach-align-insert path (:class:`InsertionPath`) toward the task's goal
and differ only in the interface, as in the paper's hybrid-vs-PAKT comparison:

* :class:`KinestheticOperator` pushes the robot by hand through :class:`~pakt_env.wrappers.GuideMode`:
  a spring-damper hand (its set-point follows the path from a delayed view of the robot), force
  and torque saturation, physiological tremor — a wrench evaluated at 1 kHz on the plant.
* :class:`SpaceMouseOperator` deflects a 6-D device toward the same path at 10 Hz: proportional
  gains, a mechanical deadzone, a reaction delay and hand noise.

Parameters are fixed from first principles before any comparison (``conf/operator/*.yaml``,
:class:`HandModel`, :class:`SpaceMouseModel`) and never tuned toward the paper's numbers.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from pakt_env.config import build_with_overrides, load_config
from pakt_env.control.lie import body_delta, log3
from pakt_env.operators.devices import apply_deadzone
from pakt_env.tasks.base import InsertionTask


def _clip_norm(x: np.ndarray, limit: float) -> np.ndarray:
    n = np.linalg.norm(x)
    return x if n <= limit else x * (limit / n)


class InsertionPath:
    """Approach-align-insert: move above the hole at ``hover`` height with the goal yaw; once
    within the alignment tolerances (a fraction of the clearance), descend to the goal. A
    hysteresis of 2x keeps the insert phase unless alignment is clearly lost."""

    def __init__(self, task: InsertionTask, hover: float = 0.004, tolerance_fraction: float = 0.4):
        self.goal_p, self.goal_R = task.goal_tcp_pose()
        self.hover_p = self.goal_p + [0.0, 0.0, task.slab_thickness + hover]
        self.tol_xy = tolerance_fraction * task.clearance
        self.tol_yaw = tolerance_fraction * task.clearance / task.pin_reach
        self.inserting = False

    def reset(self) -> None:
        self.inserting = False

    def alignment(self, p: np.ndarray, R: np.ndarray) -> tuple[float, float]:
        """Lateral [m] and angular [rad] error to the goal axis."""
        return float(np.linalg.norm(p[:2] - self.goal_p[:2])), float(np.linalg.norm(log3(self.goal_R @ R.T)))

    def target(self, p: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        lateral, angular = self.alignment(p, R)
        scale = 2.0 if self.inserting else 1.0
        self.inserting = lateral < scale * self.tol_xy and angular < scale * self.tol_yaw
        if self.inserting:
            return self.goal_p, self.goal_R
        return self.hover_p, self.goal_R


@dataclass(frozen=True)
class HandModel:
    """A human hand guiding a robot (values and sources: ``conf/operator/kinesthetic.yaml``).
    Translational and rotational spring-damper toward a delayed view of the path target, force
    and torque saturation, tremor as three sines per axis in ``tremor_band``. Units N, Nm, m,
    rad, s, Hz."""

    stiffness: float  # [N/m]
    damping: float  # [N s/m]
    rot_stiffness: float  # [Nm/rad]
    rot_damping: float  # [Nm s/rad]
    max_force: float  # [N]
    max_torque: float  # [Nm]
    reaction_delay: float  # [s]
    tremor_force: float  # [N] amplitude per axis
    tremor_torque: float  # [Nm] amplitude per axis
    tremor_band: tuple[float, float]  # [Hz]

    @classmethod
    def load(cls, overrides: Mapping[str, Any] | None = None) -> HandModel:
        """``conf/operator/kinesthetic.yaml``'s ``hand`` with overrides."""
        return build_with_overrides(cls, load_config("operator/kinesthetic")["hand"], overrides, "operator.hand")


@dataclass(frozen=True)
class SpaceMouseModel:
    """An operator on a 3Dconnexion SpaceMouse (values and sources:
    ``conf/operator/spacemouse.yaml``): proportional ``gain`` per normalized unit of error,
    mechanical ``deadzone``, ``reaction_delay_steps`` policy steps of delay, hand ``noise``,
    visual ``acuity`` ``(m, rad)`` below which errors are not corrected, and a minimum
    ``nudge`` past the deadzone; ``integral_gain`` per step and ``integral_limit`` (fraction of
    full deflection) of the push that builds up while a visible error persists."""

    gain: float
    integral_gain: float
    integral_limit: float
    deadzone: float
    reaction_delay_steps: int
    noise: float
    acuity: tuple[float, float]  # [m, rad]
    nudge: float

    @classmethod
    def load(cls, overrides: Mapping[str, Any] | None = None) -> SpaceMouseModel:
        """``conf/operator/spacemouse.yaml``'s ``device`` with overrides."""
        return build_with_overrides(cls, load_config("operator/spacemouse")["device"], overrides, "operator.device")


class KinestheticOperator:
    """Guides a :class:`~pakt_env.envs.PaktEnv` by hand. Use :meth:`engage` / :meth:`release`
    through a GuideMode wrapper; while engaged the hand wrench is applied every tick. Without an
    env (``task`` and ``control_dt`` [s]) it pushes any plant through :meth:`wrench`: a control
    server's simulated person (``pakt-control-server --simulated-person``)."""

    def __init__(self, env=None, hand: HandModel | None = None, seed: int = 0, *, task: InsertionTask | None = None,
                 control_dt: float | None = None):
        if env is not None:
            task, control_dt = env.unwrapped.task, env.unwrapped.robot.control_dt
        if task is None or control_dt is None:
            raise TypeError("KinestheticOperator needs an env, or a task and control_dt (a plant without an env)")
        self.hand = hand or HandModel.load()
        self.path = InsertionPath(task)
        self.rng = np.random.default_rng(seed)
        dt = control_dt
        self._history: deque = deque(maxlen=max(1, int(round(self.hand.reaction_delay / dt))))
        self._vel = np.zeros(6)
        self._tremor = None

    def reset(self) -> None:
        self.path.reset()
        self._history.clear()
        lo, hi = self.hand.tremor_band
        # Three components per axis: frequency [Hz], phase [rad], relative amplitude.
        self._tremor = (self.rng.uniform(lo, hi, (3, 6)), self.rng.uniform(0, 2 * np.pi, (3, 6)),
                        self.rng.uniform(0.5, 1.0, (3, 6)) / 3.0)

    def wrench(self, plant) -> np.ndarray:
        """Hand wrench [N, Nm] on the TCP, world axes, for the plant's current state."""
        if self._tremor is None:
            self.reset()
        p, R = plant.tcp_pose()
        self._history.append((p, R))
        p_seen, R_seen = self._history[0]
        p_t, R_t = self.path.target(p_seen, R_seen)
        mujoco.mj_objectVelocity(plant.model, plant.data, mujoco.mjtObj.mjOBJ_SITE, plant.tcp_site, self._vel, 0)
        w, v = self._vel[:3], self._vel[3:]
        h = self.hand
        force = _clip_norm(h.stiffness * (p_t - p) - h.damping * v, h.max_force)
        torque = _clip_norm(h.rot_stiffness * log3(R_t @ R.T) - h.rot_damping * w, h.max_torque)
        freq, phase, amp = self._tremor
        tremor = (amp * np.sin(2 * np.pi * freq * plant.data.time + phase)).sum(axis=0)
        return np.concatenate([force + h.tremor_force * tremor[:3], torque + h.tremor_torque * tremor[3:]])

    def engage(self, guide) -> None:
        """Grab the robot: press the dead-man and start pushing."""
        self.reset()
        guide.engage()
        guide.set_wrench_callback(self.wrench)

    def release(self, guide) -> None:
        guide.set_wrench(np.zeros(6))
        guide.release()


class SpaceMouseOperator:
    """A simulated SpaceMouse (an :class:`~pakt_env.operators.devices.InputDevice`): ``read()``
    is called once per env step and returns the device deflection toward the path."""

    def __init__(self, env, model: SpaceMouseModel | None = None, seed: int = 0, active: bool = True):
        self.env = env.unwrapped
        self.model = model or SpaceMouseModel.load()
        self.path = InsertionPath(self.env.task)
        self.rng = np.random.default_rng(seed)
        self.active = active
        self._history: deque = deque(maxlen=self.model.reaction_delay_steps + 1)
        self._integral = np.zeros(6)  # the push built up by a persisting error

    def reset(self) -> None:
        self.path.reset()
        self._history.clear()
        self._integral = np.zeros(6)

    def read(self) -> np.ndarray:
        if not self.active:
            return np.zeros(6)
        state = self.env.state
        self._history.append((state.tcp_p, state.tcp_R))
        p_seen, R_seen = self._history[0]
        phase = self.path.inserting
        p_t, R_t = self.path.target(p_seen, R_seen)
        m = self.model
        delta = body_delta(p_seen, R_seen, p_t, R_t)
        visible = np.abs(delta) > np.repeat(m.acuity, 3)
        error = delta / self.env.action_scale
        if self.path.inserting != phase:  # a new goal: the built-up push starts over
            self._integral[:] = 0.0
        self._integral = np.clip(self._integral + np.where(visible, m.integral_gain * error, 0.0),
                                 -m.integral_limit, m.integral_limit)
        raw = m.gain * error + self._integral
        raw = np.where(visible, np.sign(raw) * np.maximum(np.abs(raw), m.deadzone + m.nudge), 0.0)
        raw = np.where(visible, raw + m.noise * self.rng.standard_normal(6), 0.0)
        return apply_deadzone(raw, m.deadzone)

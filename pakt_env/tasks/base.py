"""Insertion tasks as data: a grasped part (boxes in the TCP frame), a fixture (a slab with
rectangular holes), which part box (pin) goes into which hole, and the success test.

All four paper tasks are instances of :class:`InsertionTask`; the paper's per-task parameters
(episode length, action scale, reset ranges, reference limits) come from ``conf/task/*.yaml``.

Success (ground truth): every pin's four leading corners lie inside its designated hole and are
at least ``success_depth`` below the slab's top face. Named near-miss states, used as hard
negatives for the success classifier:

* ``wrong_slot``: a pin has entered a hole that is not its own (RAM's neighbour slots);
* ``asymmetric``: some leading corners are seated, others are not (tilted / one end up);
* ``incomplete``: all pins in their holes, but not deep enough;
* ``misaligned``: the part is at the slab's surface near the goal but has not entered;
* ``free``: anything else.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from pakt_env.config import available, build_with_overrides, load_config
from pakt_env.control.lie import exp3
from pakt_env.control.limits import MotionLimits
from pakt_env.control.workspace import WorkspaceBox
from pakt_env.errors import ConfigError
from pakt_env.tasks.geometry import Box, Hole, add_fixture, add_part

if TYPE_CHECKING:
    import mujoco

#: TCP orientation at the nominal pose: tool z pointing down, tool x along base x.
R_TOOL_DOWN = np.diag([1.0, -1.0, -1.0])
NEAR_MISS_LABELS = ("success", "wrong_slot", "asymmetric", "incomplete", "misaligned", "free")
ENTER_DEPTH = 1e-3  # [m] a corner this far below the slab top counts as inside a hole
NEAR_DISTANCE = 5e-3  # [m] lateral distance from the goal that counts as "near"


@dataclass(frozen=True)
class TaskStatus:
    """Ground-truth state of the insertion: ``label`` is one of :data:`NEAR_MISS_LABELS`;
    ``depth`` the shallowest leading-corner depth over all pins [m] (negative: above the
    slab); ``lateral_error`` the largest pin-centre distance from its hole centre [m]."""

    label: str
    depth: float
    lateral_error: float

    @property
    def success(self) -> bool:
        return self.label == "success"


def _scale_pair(where: str, value: Any) -> tuple[float, float]:
    """``value`` as ``(m, rad)``: two finite positive numbers."""
    try:
        scale = np.asarray(value, dtype=float) if not isinstance(value, (str, Mapping)) else np.empty(0)
    except (TypeError, ValueError):
        scale = np.empty(0)
    if scale.shape != (2,) or not np.all(np.isfinite(scale)) or np.any(scale <= 0):
        raise ConfigError(f"{where} must be two positive numbers [m, rad], got {value!r}")
    return float(scale[0]), float(scale[1])


ACTION_SCALE_CHOICES = ("per_controller", "paper")  # task.action_scale's named values


@dataclass(frozen=True)
class TaskParams:
    """The paper's per-task parameters (``conf/task/<name>.yaml``, tables "Task-specific
    configuration" and "Task-specific reference-generator limits"): ``episode_length`` [10 Hz
    steps], ``paper_action_scale`` ``(m, rad)`` per unit action (translation, rotation) as the
    paper's table gives it, ``controller_action_scale`` such a pair per ``conf/controller`` name
    (the shipped defaults), ``action_scale`` the scale in use: ``"per_controller"`` (the env's
    controller's entry of ``controller_action_scale``, the paper's for a controller it does not
    name), ``"paper"``, or a pair for every controller (see :meth:`action_scale_for`),
    ``reset_xy_range`` [m] and ``reset_yaw_range``
    [rad] (uniform +-), ``reference_limits`` (see :meth:`MotionLimits.from_groups`),
    ``workspace`` (``low``, ``high``: the safety box about the goal TCP pose, see
    :mod:`pakt_env.control.workspace`)."""

    name: str
    episode_length: int
    paper_action_scale: tuple[float, float]
    controller_action_scale: Mapping[str, tuple[float, float]]
    action_scale: tuple[float, float] | str
    reset_xy_range: float
    reset_yaw_range: float
    reference_limits: dict[str, Any]
    workspace: dict[str, Any]

    def __post_init__(self):
        if self.episode_length < 1:
            raise ConfigError(f"task.episode_length must be >= 1, got {self.episode_length}")
        object.__setattr__(self, "paper_action_scale", _scale_pair("task.paper_action_scale", self.paper_action_scale))
        per_controller = self.controller_action_scale
        if not isinstance(per_controller, Mapping):
            raise ConfigError(f"task.controller_action_scale must map controller names to [m, rad], "
                             f"got {per_controller!r}")
        controllers = available("controller")
        unknown = sorted(set(per_controller) - set(controllers))
        if unknown:
            raise ConfigError(f"task.controller_action_scale names unknown controller {unknown[0]!r}; "
                             f"controllers: {', '.join(controllers)}")
        object.__setattr__(self, "controller_action_scale", {
            name: _scale_pair(f"task.controller_action_scale.{name}", pair) for name, pair in per_controller.items()})
        if isinstance(self.action_scale, str):
            if self.action_scale not in ACTION_SCALE_CHOICES:
                raise ConfigError(f"task.action_scale must be [m, rad] or one of {', '.join(ACTION_SCALE_CHOICES)}, "
                                 f"got {self.action_scale!r}")
        elif isinstance(self.action_scale, Mapping):
            raise ConfigError("task.action_scale takes [m, rad] for every controller; per controller set "
                             f"task.controller_action_scale.<controller> (got {self.action_scale!r})")
        else:
            object.__setattr__(self, "action_scale", _scale_pair("task.action_scale", self.action_scale))
        for key in ("reset_xy_range", "reset_yaw_range"):
            if not 0.0 <= getattr(self, key) < np.inf:
                raise ConfigError(f"task.{key} must be finite and >= 0, got {getattr(self, key)}")
        _ = self.motion_limits  # validates the limit groups
        if set(self.workspace) != {"low", "high"}:
            raise ConfigError(f"task.workspace needs exactly the keys low and high, got {sorted(self.workspace)}")
        WorkspaceBox(np.zeros(3), np.eye(3), self.workspace["low"], self.workspace["high"])  # validates

    def action_scale_for(self, controller: str) -> tuple[float, float]:
        """``(m, rad)`` per unit action for the controller called ``controller`` (a
        ``conf/controller`` name) under ``action_scale``."""
        if self.action_scale == "per_controller":
            return self.controller_action_scale.get(controller, self.paper_action_scale)
        return self.paper_action_scale if self.action_scale == "paper" else self.action_scale

    @property
    def motion_limits(self) -> MotionLimits:
        """The reference generator's limits for this task."""
        try:
            return MotionLimits.from_groups(**self.reference_limits)
        except TypeError as err:
            raise ConfigError(f"task.reference_limits: {err}") from None

    @classmethod
    def load(cls, name: str, overrides: Mapping[str, Any] | None = None) -> TaskParams:
        """``conf/task/<name>.yaml`` with ``overrides`` merged in (unknown keys are errors)."""
        return build_with_overrides(cls, load_config(f"task/{name}"), overrides, "task", name=name)


@dataclass(frozen=True)
class InsertionTask:
    """One insertion task. Lengths in m, site in world coordinates (top centre of the slab)."""

    name: str
    part: tuple[Box, ...]
    pins: tuple[int, ...]
    pin_holes: tuple[int, ...]
    holes: tuple[Hole, ...]
    slab_half: tuple[float, float]
    slab_thickness: float
    site: tuple[float, float, float]
    part_mass: float
    success_depth: float
    approach_height: float
    play: float = 0.0
    params: TaskParams | None = None  # None: conf/task/<name>.yaml

    def __post_init__(self):
        if len(self.pins) != len(self.pin_holes):
            raise ConfigError(f"{self.name}: pins and pin_holes differ in length")
        if self.params is None:
            object.__setattr__(self, "params", TaskParams.load(self.name))
        if self.success_depth > self.slab_thickness:
            raise ConfigError(f"{self.name}: success_depth exceeds the hole depth")

    def configured(self, overrides: Mapping[str, Any] | None) -> InsertionTask:
        """This task with ``overrides`` of its ``conf/task`` parameters (e.g. ``{"episode_length": 50}``)."""
        return replace(self, params=TaskParams.load(self.name, overrides)) if overrides else self

    # -- paper parameters ---------------------------------------------------------------
    @property
    def episode_length(self) -> int:
        return self.params.episode_length

    def action_scale_for(self, controller: str) -> np.ndarray:
        """Per-component scale (6,) of a unit action through ``controller`` (a
        ``conf/controller`` name): ``[m] * 3 + [rad] * 3``."""
        t, r = self.params.action_scale_for(controller)
        return np.array([t] * 3 + [r] * 3, dtype=float)

    @property
    def reset_xy_range(self) -> float:
        return self.params.reset_xy_range

    @property
    def reset_yaw_range(self) -> float:
        return self.params.reset_yaw_range

    @property
    def motion_limits(self) -> MotionLimits:
        return self.params.motion_limits

    def workspace_box(self) -> WorkspaceBox:
        """The safety box about the goal TCP pose (``conf/task/<name>.yaml``, ``workspace``)."""
        p, R = self.goal_tcp_pose()
        return WorkspaceBox(p, R, self.params.workspace["low"], self.params.workspace["high"])

    # -- geometry -------------------------------------------------------------------------
    def build_scene(self, spec: mujoco.MjSpec, tcp_body: str) -> None:
        """Add the fixture and the grasped part to the robot's spec."""
        site = np.asarray(self.site)
        add_fixture(spec, site, *self.slab_half, self.slab_thickness, self.holes,
                    base_height=site[2] - self.slab_thickness)
        add_part(spec, tcp_body, self.part, self.part_mass, play=self.play)

    @property
    def payload(self) -> tuple[float, np.ndarray]:
        """Part mass [kg] and centre of mass in the TCP frame [m] (for the controller model)."""
        volumes = np.array([np.prod(b.half) for b in self.part])
        com = np.sum([v * np.asarray(b.pos) for v, b in zip(volumes, self.part)], axis=0) / volumes.sum()
        return self.part_mass, com

    @property
    def clearance(self) -> float:
        """Smallest per-side gap between a pin and its hole [m]."""
        return min(
            min(hole.half_x - self.part[i].half[0], hole.half_y - self.part[i].half[1])
            for i, hole in ((i, self.holes[h]) for i, h in zip(self.pins, self.pin_holes))
        )

    @property
    def pin_reach(self) -> float:
        """Largest horizontal distance of a pin corner from the TCP axis [m] (yaw lever)."""
        return max(float(np.hypot(*c[:2])) for i in self.pins for c in self.part[i].bottom_corners())

    def goal_tcp_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """TCP pose at full insertion (every pin's leading face at the hole bottom)."""
        pin = self.part[self.pins[0]]
        hole = self.holes[self.pin_holes[0]]
        leading = np.asarray(pin.pos) + [0.0, 0.0, pin.half[2]]  # TCP frame
        target = np.asarray(self.site) + [hole.x, hole.y, -self.slab_thickness]
        return target - R_TOOL_DOWN @ leading, R_TOOL_DOWN.copy()

    def reset_tcp_pose(self, dx: float = 0.0, dy: float = 0.0, dyaw: float = 0.0):
        """TCP pose with the pins ``approach_height`` above the slab, offset by ``(dx, dy)``
        [m] and rotated by ``dyaw`` [rad] about the vertical."""
        p, R = self.goal_tcp_pose()
        p = p + [dx, dy, self.slab_thickness + self.approach_height]
        return p, exp3(np.array([0.0, 0.0, dyaw])) @ R

    # -- state samples (classifier data, tests) ----------------------------------------------
    def tilted_pose(self, depth: float, tilt: float):
        """TCP pose with the pins' leading faces centred ``depth`` [m] below the slab top, the
        part rotated by ``tilt`` [rad] about the tool y axis through that centre."""
        p, R = self.goal_tcp_pose()
        lead = np.mean([np.asarray(self.part[i].pos) + [0, 0, self.part[i].half[2]] for i in self.pins], axis=0)
        centre = p + R @ lead + [0.0, 0.0, self.slab_thickness - depth]
        R_t = R @ exp3(np.array([0.0, tilt, 0.0]))
        return centre - R_t @ lead, R_t

    def sample_pose(self, kind: str, rng: np.random.Generator):
        """A random TCP pose of the given kind: ``success`` (seated, small lateral and yaw
        offsets inside the clearance), ``incomplete``, ``asymmetric``, ``misaligned`` (on the
        slab beside the hole), ``wrong_slot`` (a neighbour hole, if any) or ``free`` (above the
        site within the reset ranges). The true label comes from :meth:`evaluate`."""
        p, R = self.goal_tcp_pose()
        c = self.clearance
        jitter = np.r_[rng.uniform(-c / 3, c / 3, 2), 0.0]
        yaw = exp3(np.array([0.0, 0.0, rng.uniform(-0.2, 0.2) * c / self.pin_reach]))
        if kind == "success":
            depth = rng.uniform(self.success_depth + 2e-4, self.slab_thickness)
            return p + jitter + [0, 0, self.slab_thickness - depth], yaw @ R
        if kind == "incomplete":
            depth = rng.uniform(1.5e-3, self.success_depth - 5e-4)
            return p + jitter + [0, 0, self.slab_thickness - depth], yaw @ R
        if kind == "asymmetric":
            tilt = rng.choice([-1, 1]) * np.arcsin(rng.uniform(1.5e-3, 3e-3) / self.pin_reach)
            return self.tilted_pose(self.success_depth - 5e-4, tilt)
        if kind == "misaligned":
            offset = rng.uniform(c + 1e-3, c + NEAR_DISTANCE - 1e-3) * rng.choice([-1, 1])
            return p + [offset, 0.0, self.slab_thickness + rng.uniform(0, 1e-3)], yaw @ R
        if kind == "wrong_slot":
            own = self.holes[self.pin_holes[0]]
            others = [h for j, h in enumerate(self.holes) if j not in self.pin_holes]
            if not others:
                raise ConfigError(f"task {self.name} has no other hole for a wrong_slot sample")
            h = others[rng.integers(len(others))]
            depth = rng.uniform(2e-3, self.slab_thickness)
            return p + [h.x - own.x, h.y - own.y, self.slab_thickness - depth] + jitter, yaw @ R
        if kind == "free":
            return self.reset_tcp_pose(*rng.uniform(-self.reset_xy_range, self.reset_xy_range, 2),
                                       rng.uniform(-self.reset_yaw_range, self.reset_yaw_range))
        raise ConfigError(f"unknown pose kind {kind!r}; valid: {', '.join(NEAR_MISS_LABELS)}")

    # -- success test ---------------------------------------------------------------------
    def evaluate(self, model: mujoco.MjModel, data: mujoco.MjData) -> TaskStatus:
        """Classify the current simulator state (see the module docstring)."""
        site = np.asarray(self.site)
        depths, laterals, seated, in_own, in_other, near = [], [], [], [], [], []
        for pin_index, hole_index in zip(self.pins, self.pin_holes):
            geom = model.geom(f"part_{pin_index}").id
            R = data.geom_xmat[geom].reshape(3, 3)
            box = self.part[pin_index]
            local = box.bottom_corners() - np.asarray(box.pos)  # corners about the box centre
            corners = data.geom_xpos[geom] + local @ R.T - site  # site frame, (4, 3)
            corner_depth = -corners[:, 2]
            hole = self.holes[hole_index]
            centre = corners.mean(axis=0)
            depths.append(corner_depth.min())
            laterals.append(np.hypot(centre[0] - hole.x, centre[1] - hole.y))
            entered = corner_depth > ENTER_DEPTH
            seated.append(corner_depth >= self.success_depth)
            in_own.append(bool(np.all(hole.contains(corners[:, :2], tol=2e-4))) and entered.all())
            in_other.append(any(
                other.contains(centre[:2]) and corner_depth.max() > ENTER_DEPTH
                for j, other in enumerate(self.holes) if j != hole_index
            ))
            near.append(laterals[-1] < NEAR_DISTANCE and corner_depth.max() > -2e-3)
        seated_all = np.concatenate(seated)
        if all(in_own) and seated_all.all():
            label = "success"
        elif any(in_other):
            label = "wrong_slot"
        elif seated_all.any():
            label = "asymmetric"
        elif all(in_own):
            label = "incomplete"
        elif all(near):
            label = "misaligned"
        else:
            label = "free"
        return TaskStatus(label, float(min(depths)), float(max(laterals)))

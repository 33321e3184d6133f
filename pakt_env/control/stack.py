"""The PAKT control stack (paper Fig. 1): one command per 10 Hz step, one torque per 1 ms tick.

Policy mode (``sigma = 0``): an action is a body-frame delta ``T_a``; the target is
``T_pi = T_EE T_a`` with the TCP pose measured when the action arrives. The desired twist
``xdot_pi = Log(T_pi T^-1) / dt_policy`` (the twist that covers the remaining delta in one
policy period; desired acceleration zero, as in the paper) is re-evaluated every tick, with
``T`` the reference generator's own pose (C1) where the paper writes the measured ``T_EE``. In
free space the two agree (the TCP tracks the reference). In contact they do not: from the
measured pose the twist stays ``e / dt`` for a blocked TCP and the third-order filter settles
``3 xdot / w = e`` past the target (``w = 30``, ``dt = 0.1``), which doubles the static
stiffness about ``T_pi``; from the reference pose the twist vanishes at the target, so the
steady wrench against a blocked target is ``K e``
(``tests/control/test_stack.py::test_static_stiffness_about_the_target_is_k``). Formed once
per action instead, the constant twist would carry the filter ``3 xdot_pi / w`` past the target
(one action followed by zero actions then moves the TCP about a third too far); per tick it
vanishes at the target and the delta is reproduced
(``tests/control/test_stack.py::test_one_action_moves_by_its_delta``). C2-C5 ignore the twist.
Guide mode (``sigma = 1``): the observer's wrench estimate drives the admittance, whose pose,
twist and acceleration replace the policy's. Entering or leaving guide mode resets reference and
admittance to the measured pose with zero derivatives (bumpless transfer).
C1 tracks the reference generator's output; C2-C5 track the raw desired pose. Every policy
target and, in guide mode, the admittance pose are clipped to the workspace box when one is
given (:mod:`pakt_env.control.workspace`). Every torque passes the safety layer. Gravity is
added here unless the robot adds it itself.

The blocks are objects with their own ``reset``/``step`` methods (and tests); each keeps its
state and parameters in packed arrays, so that one compiled function (:func:`_stack_tick`)
runs a whole 1 kHz tick on them in a single call from Python.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from pakt_env.control.admittance import PARAMS_SIZE as ADMITTANCE_PARAMS_SIZE
from pakt_env.control.admittance import STATE_SIZE as ADMITTANCE_STATE_SIZE
from pakt_env.control.admittance import Admittance, admittance_step
from pakt_env.control.controllers import LAW_CLASSES, controller_torque, make_controller
from pakt_env.control.lie import compose_body_delta, pose_error
from pakt_env.control.limits import MotionLimits
from pakt_env.control.observer import STATE_SIZE as OBSERVER_STATE_SIZE
from pakt_env.control.observer import WRENCH as OBSERVER_WRENCH
from pakt_env.control.observer import MomentumObserver, observer_step
from pakt_env.control.packing import MOTION_P, MOTION_R, MOTION_V, matrix3, motion, packed_fields, part, scalar, spans
from pakt_env.control.params import ControllerParams
from pakt_env.control.reference import PARAMS_SIZE as REFERENCE_PARAMS_SIZE
from pakt_env.control.reference import STATE_SIZE as REFERENCE_STATE_SIZE
from pakt_env.control.reference import ReferenceGenerator, reference_step
from pakt_env.control.safety import PARAMS_SIZE as SAFETY_PARAMS_SIZE
from pakt_env.control.safety import TorqueSafetyLayer, safety_filter
from pakt_env.control.workspace import PARAMS_SIZE as WORKSPACE_PARAMS_SIZE
from pakt_env.control.workspace import WorkspaceBox, clip_to_box
from pakt_env.errors import ConfigError
from pakt_env.robot.backend import RobotBackend, RobotState
from pakt_env.robot.chain import chain_dynamics, unpack
from pakt_env.robot.model import PandaModel, RobotDynamics
from pakt_env.robot.params import RobotParams

POLICY, GUIDE = 0, 1  # sigma
# The int64 flags of a stack (inputs, then counters and outputs of the compiled tick), the last
# three the reference generator's saturation counters.
MODE, LAW, HAS_REFERENCE, HAS_WORKSPACE, GRAVITY_BY_ROBOT, GUIDE_CLIPS, REFUSED, SATURATION, N_FLAGS = (
    0, 1, 2, 3, 4, 5, 6, 7, 10)


# The stack's state buffer: the span of each block's packed state (the policy target's pose and
# twist: the first three fields of packing.MOTION_*; the controller: room for the largest law;
# the law's torque command, 7) ...
TARGET, OBSERVER, REFERENCE, ADMITTANCE, CONTROLLER, SAFETY, COMMAND, N_STATE = spans(
    MOTION_V[1], OBSERVER_STATE_SIZE, REFERENCE_STATE_SIZE, ADMITTANCE_STATE_SIZE,
    max(law.state_size for law in LAW_CLASSES.values()), 7, 7)
# ... and its parameter buffer (TICK: the observer gain, the tick [s], 1 / policy period [1/s]).
OBSERVER_GAIN, TICK_DT, POLICY_RATE, TICK_SIZE = spans(1, 1, 1)
TICK, REFERENCE_PARAMS, ADMITTANCE_PARAMS, WORKSPACE_PARAMS, CONTROLLER_PARAMS, SAFETY_PARAMS, N_PARAMS = spans(
    TICK_SIZE, REFERENCE_PARAMS_SIZE, ADMITTANCE_PARAMS_SIZE, WORKSPACE_PARAMS_SIZE,
    max(law.params_size for law in LAW_CLASSES.values()), SAFETY_PARAMS_SIZE)


@njit(cache=True)
def _stack_tick(chain, dyn, q, dq, tau_m, flags, state, params):
    """One 1 kHz tick of the whole stack in compiled code (the order of the module docstring):
    model update into ``dyn``, observer, admittance (guide mode) or desired twist (policy mode),
    reference generator, control law (state slot COMMAND, without gravity), safety layer (the
    torque to send: state slot SAFETY). ``state`` / ``params`` hold every block's packed state and
    parameters (:data:`TARGET` ...); ``flags`` as :data:`MODE` ... :data:`SATURATION`."""
    chain_dynamics(chain, q, dq, dyn)
    p, R, J, Jdot, M, M_inv, C, g, Lam, JM_inv, twist = unpack(dyn)
    tick = part(params, TICK)
    observer = part(state, OBSERVER)
    reference = part(state, REFERENCE)
    observer_step(observer, scalar(tick, OBSERVER_GAIN), scalar(tick, TICK_DT), M, C, g, dq, tau_m, Lam, JM_inv)
    zero6 = np.zeros(6)
    if flags[MODE] == GUIDE:
        admittance = part(state, ADMITTANCE)
        admittance_step(admittance, part(params, ADMITTANCE_PARAMS), part(observer, OBSERVER_WRENCH), p, R)
        p_d, R_d, v_d, a_d = motion(admittance)
        if flags[HAS_WORKSPACE]:
            wall = np.zeros(6, dtype=np.bool_)
            if clip_to_box(p_d, R_d, part(params, WORKSPACE_PARAMS), wall):
                for i in range(6):
                    if wall[i]:  # the virtual pose stops at the wall: no twist or acceleration into it
                        v_d[i] = 0.0
                        a_d[i] = 0.0
                flags[GUIDE_CLIPS] += 1
    else:
        target = part(state, TARGET)
        p_d, R_d, v_d, a_d = part(target, MOTION_P), matrix3(target, MOTION_R), part(target, MOTION_V), zero6
        if flags[HAS_REFERENCE]:  # C2-C5 track the raw target and ignore the twist
            v_d[:] = pose_error(p_d, R_d, part(reference, MOTION_P), matrix3(reference, MOTION_R)) * scalar(
                tick, POLICY_RATE)
    if flags[HAS_REFERENCE]:
        reference_step(reference, part(params, REFERENCE_PARAMS), p_d, R_d, v_d, a_d,
                       flags[SATURATION:SATURATION + 3])
        p_d, R_d, v_d, a_d = motion(reference)
    command = part(state, COMMAND)
    command[:] = controller_torque(flags[LAW], part(state, CONTROLLER), part(params, CONTROLLER_PARAMS), q, dq, p, R,
                                   J, Jdot, C, Lam, JM_inv, twist, p_d, R_d, v_d, a_d)
    gravity = np.zeros(7) if flags[GRAVITY_BY_ROBOT] else g
    flags[REFUSED] = safety_filter(part(params, SAFETY_PARAMS), part(state, SAFETY), command, dq, gravity)


def _finite_vector(name: str, value, size: int) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (size,):
        raise ConfigError(f"{name} must have shape ({size},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name} must be finite, got {arr}")
    return arr


class ControlStack:
    """Reference generator, admittance, impedance controller, observer and safety layer."""

    def __init__(
        self,
        controller: ControllerParams | str = "pakt",
        limits: MotionLimits | str = "peg",
        *,
        robot: RobotParams | None = None,
        model: PandaModel | None = None,
        gravity_by_robot: bool = False,
        workspace: WorkspaceBox | None = None,
    ):
        self.robot = robot or (model.params if model is not None else RobotParams.load())
        self.model = model or PandaModel(self.robot)
        self.params = ControllerParams.load(controller) if isinstance(controller, str) else controller
        self.limits = MotionLimits.for_task(limits) if isinstance(limits, str) else limits
        self.gravity_by_robot = gravity_by_robot
        self.workspace = workspace
        self.workspace_clips = 0  # clipped policy commands since take_workspace_clips (guide ticks: flags)
        dt = self.robot.control_dt
        # Every block lives in the stack's two buffers (views), so that a tick is one compiled call.
        self._state, self._params = np.zeros(N_STATE), np.zeros(N_PARAMS)
        self._flags = np.zeros(N_FLAGS, dtype=np.int64)
        law = LAW_CLASSES[self.params.law]
        c0, p0 = CONTROLLER[0], CONTROLLER_PARAMS[0]
        self.controller = make_controller(self.params, self.robot,
                                          state_storage=self._state[c0:c0 + law.state_size],
                                          params_storage=self._params[p0:p0 + law.params_size])
        self.reference = (
            ReferenceGenerator(self.params.reference_bandwidth, self.limits, dt,
                               state_storage=self._slot(REFERENCE), params_storage=self._slot(REFERENCE_PARAMS, True),
                               saturation_storage=self._flags[SATURATION:SATURATION + 3])
            if self.params.uses_reference_generator
            else None
        )
        adm = self.params.admittance
        self.admittance = Admittance(adm.mass, adm.damping, adm.stiffness, self.limits, dt,
                                     state_storage=self._slot(ADMITTANCE),
                                     params_storage=self._slot(ADMITTANCE_PARAMS, True))
        self.observer = MomentumObserver(self.robot.observer_gain, dt, state_storage=self._slot(OBSERVER))
        self.safety = TorqueSafetyLayer(self.robot, state_storage=self._slot(SAFETY),
                                        params_storage=self._slot(SAFETY_PARAMS, True))
        if workspace is not None:  # its values are copied: the box is fixed for the stack's life
            self._slot(WORKSPACE_PARAMS, True)[:] = workspace.params
        self._slot(TICK, True)[:] = packed_fields(TICK_SIZE, {
            OBSERVER_GAIN: self.observer.gain, TICK_DT: dt, POLICY_RATE: 1.0 / self.robot.policy_dt}, None, "tick")
        self.dyn = RobotDynamics()
        target = self._slot(TARGET)  # policy target: pose (p, R) and twist
        self.p_target, self.R_target = part(target, MOTION_P), matrix3(target, MOTION_R)
        self.v_target = part(target, MOTION_V)
        self.R_target[:, :] = np.eye(3)
        self.command = self._slot(COMMAND)  # the control law's torque of the last tick, without gravity
        self._flags[LAW] = self.controller.law_id
        self._flags[HAS_REFERENCE] = self.reference is not None
        self._flags[HAS_WORKSPACE] = workspace is not None
        self._flags[GRAVITY_BY_ROBOT] = gravity_by_robot
        self.wrench_estimate = self.observer.wrench
        self.last_torque = np.zeros(7)

    def _slot(self, span: tuple[int, int], params: bool = False) -> np.ndarray:
        """The view of a block's span in the state (or parameter) buffer."""
        return part(self._params if params else self._state, span)

    # -- lifecycle ----------------------------------------------------------------------
    def reset(self, state: RobotState) -> None:
        """Hold the measured pose in policy mode; reset every block's state."""
        dyn = self.model.update(state.q, state.dq, self.dyn)
        self.mode = POLICY
        self._flags[GUIDE_CLIPS] = 0
        self.controller.reset(dyn)
        self.observer.reset(dyn)
        self._hold_measured()
        self.safety.reset(np.zeros(7) if self.gravity_by_robot else dyn.g)
        self.workspace_clips = 0

    @property
    def mode(self) -> int:
        """``POLICY`` or ``GUIDE`` (sigma)."""
        return int(self._flags[MODE])

    @mode.setter
    def mode(self, value: int) -> None:
        self._flags[MODE] = value

    def _hold_measured(self) -> None:
        dyn = self.dyn
        self.p_target[:] = dyn.p
        self.R_target[:, :] = dyn.R
        self.v_target[:] = 0.0
        if self.reference is not None:
            self.reference.reset(dyn.p, dyn.R)
        self.admittance.reset(dyn.p, dyn.R)

    # -- 10 Hz commands -------------------------------------------------------------------
    def command_action(self, delta_body) -> None:
        """Policy action: body-frame delta ``[dp (m); dtheta (rad, rotation vector)]`` of the
        TCP, composed with the measured TCP pose."""
        delta = _finite_vector("action delta", delta_body, 6)
        p_pi, R_pi = compose_body_delta(self.dyn.p, self.dyn.R, delta)
        self.command_pose(p_pi, R_pi)

    def command_pose(self, p, R) -> None:
        """Policy target pose ``T_pi`` (base frame)."""
        p = _finite_vector("target position", p, 3)
        R = np.asarray(R, dtype=float)
        if R.shape != (3, 3) or not np.all(np.isfinite(R)):
            raise ConfigError(f"target rotation must be a finite (3, 3) matrix, got {R}")
        if np.abs(R @ R.T - np.eye(3)).max() > 1e-6 or np.linalg.det(R) < 0:
            raise ConfigError("target rotation is not a rotation matrix")
        self.p_target[:] = p
        self.R_target[:, :] = R
        if self.workspace is not None and self.workspace.clip(self.p_target, self.R_target):
            self.workspace_clips += 1
        self.controller.new_target()

    def engage_guide(self) -> None:
        """Dead-man pressed: guide mode, reference and admittance restart at the measured pose."""
        self.mode = GUIDE
        self._hold_measured()

    def release_guide(self) -> None:
        """Dead-man released: policy mode, holding the measured pose."""
        self.mode = POLICY
        self._hold_measured()

    def hold(self) -> None:
        """Stop where the robot is (a control server's lost heartbeat): policy mode, the target
        and reference at the measured pose with zero derivatives, the controller's integral
        state cleared."""
        self.release_guide()
        self.controller.new_target()

    # -- 1 kHz tick -----------------------------------------------------------------------
    def tick(self, state: RobotState) -> np.ndarray:
        """Joint torque (7,) [Nm] for this tick (gravity included unless the robot adds it)."""
        dyn = self.dyn
        _stack_tick(self.model.chain, dyn.buffer, state.q, state.dq, state.tau_motor, self._flags, self._state,
                    self._params)
        dyn.q, dyn.dq = state.q, state.dq
        if self._flags[REFUSED]:
            self.safety.record_refusal(self.command)
        self.last_torque = self.safety.last.copy()
        return self.last_torque

    def take_workspace_clips(self) -> int:
        """Clipped policy targets and guide-mode ticks since the last call."""
        n = self.workspace_clips + int(self._flags[GUIDE_CLIPS])
        self.workspace_clips = self._flags[GUIDE_CLIPS] = 0
        return n

    def take_saturation(self) -> np.ndarray:
        """Ticks since the last call that hit the velocity, acceleration, jerk limit (3,)."""
        if self.reference is None:
            return np.zeros(3, dtype=np.int64)
        return self.reference.take_saturation()


def run_ticks(stack: ControlStack, backend: RobotBackend, n_ticks: int) -> None:
    """Close the loop for ``n_ticks`` controller ticks: read, compute, write, advance."""
    for _ in range(n_ticks):
        backend.write_torque(stack.tick(backend.read_state()))
        backend.tick()

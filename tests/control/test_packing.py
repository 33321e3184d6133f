"""Packed layouts are named once: each block's spans tile its array exactly, a block's Python
views are the memory its compiled kernel writes, and a layout given field by field must name
every field once."""

import numpy as np
import pytest

from pakt_env.control import admittance, controllers, observer, reference, safety, stack, workspace
from pakt_env.control.packing import MOTION_A, MOTION_P, MOTION_R, MOTION_SIZE, MOTION_V, packed_fields, part, spans
from pakt_env.control.params import ControllerParams
from pakt_env.robot.params import RobotParams

LAYOUTS = {  # every packed layout: its spans in order, and the size it declares
    "motion": ((MOTION_P, MOTION_R, MOTION_V, MOTION_A), MOTION_SIZE),
    "observer state": ((observer.P0, observer.INTEGRAL, observer.TAU_EXT, observer.WRENCH), observer.STATE_SIZE),
    "reference params": ((reference.BANDWIDTH, reference.DT, reference.VEL_MIN, reference.VEL_MAX, reference.ACC_MIN,
                          reference.ACC_MAX, reference.JERK_MAX), reference.PARAMS_SIZE),
    "admittance params": ((admittance.INVERSE_MASS, admittance.DAMPING, admittance.STIFFNESS, admittance.DT,
                           admittance.VEL_MIN, admittance.VEL_MAX), admittance.PARAMS_SIZE),
    "safety params": ((safety.TORQUE_LIMIT, safety.HOLD_DAMPING, safety.MAX_STEP), safety.PARAMS_SIZE),
    "workspace params": ((workspace.CENTER_P, workspace.CENTER_R, workspace.LOW, workspace.HIGH),
                         workspace.PARAMS_SIZE),
    "C1/C2 state": ((controllers.Q_NULL, controllers.MODAL_BASIS), controllers.DD_STATE_SIZE),
    "C1/C2 params": ((controllers.DD_STIFFNESS, controllers.DD_DAMPING_FACTORS, controllers.DD_K_NULL,
                      controllers.DD_D_NULL), controllers.DD_PARAMS_SIZE),
    "C3-C5 state": ((controllers.HS_Q_NULL, controllers.P_FILTERED, controllers.R_FILTERED,
                     controllers.ERROR_INTEGRAL, controllers.SPRING_WRENCH), controllers.HS_STATE_SIZE),
    "C3-C5 params": ((controllers.HS_STIFFNESS, controllers.HS_DAMPING, controllers.HS_CLIP_NEGATIVE,
                      controllers.HS_CLIP_POSITIVE, controllers.HS_INTEGRAL_GAIN, controllers.HS_INTEGRAL_CLAMP,
                      controllers.HS_TARGET_FILTER, controllers.HS_K_NULL, controllers.HS_D_NULL),
                     controllers.HS_PARAMS_SIZE),
    "stack state": ((stack.TARGET, stack.OBSERVER, stack.REFERENCE, stack.ADMITTANCE, stack.CONTROLLER, stack.SAFETY,
                     stack.COMMAND), stack.N_STATE),
    "stack params": ((stack.TICK, stack.REFERENCE_PARAMS, stack.ADMITTANCE_PARAMS, stack.WORKSPACE_PARAMS,
                      stack.CONTROLLER_PARAMS, stack.SAFETY_PARAMS), stack.N_PARAMS),
}


@pytest.mark.parametrize("name", sorted(LAYOUTS))
def test_each_layout_tiles_its_array_without_gaps_or_overlaps(name):
    fields, size = LAYOUTS[name]
    assert fields[0][0] == 0 and fields[-1][1] == size
    assert all(a[1] == b[0] and a[0] < a[1] for a, b in zip(fields, fields[1:]))


def test_a_layout_given_field_by_field_needs_every_field_once():
    a, b, size = spans(2, 3)
    assert packed_fields(size, {b: [3, 4, 5], a: [1, 2]}, None, "x").tolist() == [1, 2, 3, 4, 5]
    with pytest.raises(ValueError, match="do not cover"):
        packed_fields(size, {a: [1, 2]}, None, "x")


def test_the_stacks_blocks_live_in_its_buffers_where_its_kernel_reads_them():
    """Each block's Python attributes are views of the stack's two buffers at the block's span
    (writing through the attribute is what the compiled tick reads), and the packed gains hold
    the configured values at their named spans."""
    robot = RobotParams.load()
    params = ControllerParams.load("pakt")
    s = stack.ControlStack(controller=params, limits="peg", robot=robot)
    assert np.shares_memory(s.observer.wrench, part(s._state, stack.OBSERVER))
    assert np.shares_memory(s.reference.v, part(s._state, stack.REFERENCE))
    assert np.shares_memory(s.admittance.a, part(s._state, stack.ADMITTANCE))
    assert np.shares_memory(s.controller.q_null, part(s._state, stack.CONTROLLER))
    assert np.shares_memory(s.v_target, part(s._state, stack.TARGET))
    s.observer.wrench[:] = np.arange(6.0)
    assert part(part(s._state, stack.OBSERVER), observer.WRENCH).tolist() == list(range(6))
    gains = part(s._params, stack.CONTROLLER_PARAMS)
    assert part(gains, controllers.DD_STIFFNESS).tolist() == list(params.stiffness)
    assert part(gains, controllers.DD_K_NULL)[0] == robot.nullspace_stiffness
    ref = part(s._params, stack.REFERENCE_PARAMS)
    assert part(ref, reference.VEL_MAX).tolist() == list(s.limits.vel_max)
    assert part(part(s._params, stack.SAFETY_PARAMS), safety.TORQUE_LIMIT).tolist() == list(robot.joint_torque_limit)

"""RealRobot's reset move (what a real robot does instead of a teleport), on the simulated
plant: it goes through the conservative reset limits, ends at rest near the pose, reports the
remaining error, and faults when the robot cannot get there."""

import numpy as np
import pytest

from pakt_env.backends.link import RealRobot
from pakt_env.backends.simulated import SimulatedRobot
from pakt_env.config import load_config
from pakt_env.control.limits import MotionLimits
from pakt_env.control.params import ControllerParams
from pakt_env.robot import RobotParams
from pakt_env.tasks import get_task

HARDWARE = load_config("hardware/fr3")


def real_robot_on_the_plant(controller: str = "pakt") -> tuple[SimulatedRobot, RealRobot]:
    task, robot = get_task("peg"), RobotParams.load()
    sim = SimulatedRobot(task, controller, robot=robot)
    real = RealRobot(sim.stack, sim.plant, sim.model, robot.ticks_per_action,
                     reset_limits=MotionLimits.from_groups(**HARDWARE["reset_limits"]),
                     reset_bandwidth=ControllerParams.load("pakt").reference_bandwidth,
                     tolerance=tuple(HARDWARE["reset_tolerance"]), timeout_s=HARDWARE["reset_timeout_s"])
    return sim, real


@pytest.mark.parametrize("controller", ["pakt", "c5"])
def test_a_reset_move_respects_the_reset_limits_and_ends_at_rest(controller):
    sim, real = real_robot_on_the_plant(controller)
    task = sim.task
    sim.reset(*task.reset_tcp_pose(0.0, 0.0, 0.0))  # the robot stands at the nominal reset pose
    goal_p, goal_R = task.reset_tcp_pose(0.02, -0.02, 0.05)  # a randomized reset pose: 28 mm, 0.05 rad away
    goal_p = goal_p + [0.0, 0.0, 0.03]
    real.begin_reset(goal_p, goal_R)
    speeds, ticks = [], 0
    while real.moving:
        real.tick()
        speeds.append(np.abs(real.stack.dyn.twist[:3]).max())  # the limits are per base axis
        ticks += 1
    v_max = HARDWARE["reset_limits"]["translation_velocity"][1]
    assert max(speeds) < 1.2 * v_max  # tracking a reference at 5 cm/s per axis, for C1 and C5 alike
    assert ticks > 0.03 / v_max / real.backend.dt  # the time the limit needs for the largest axis (3 cm)
    state = real.report()
    error_m, error_rad = state.server["reset_error"]
    assert error_m < 2e-3 and error_rad < 0.02
    assert np.linalg.norm(state.tcp_twist[:3]) < 1e-3  # at rest
    assert real.stack.mode == 0 and not real.moving  # policy mode, holding


def test_a_reset_move_that_cannot_arrive_faults():
    sim, real = real_robot_on_the_plant()
    sim.reset(*sim.task.reset_tcp_pose(0.0, 0.0, 0.0))
    p, R = sim.task.goal_tcp_pose()
    blocked = p + [0.03, 0.0, -0.02]  # into the fixture's slab, off the hole: the part lands on it
    with pytest.raises(TimeoutError, match="reset move ended .* from the pose"):
        real.reset(blocked, R)
    assert not real.moving

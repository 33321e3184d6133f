"""Task geometry, success test and near-miss states; contact stability at the physics step."""

import numpy as np
import pytest

from pakt_env.envs import PaktEnv
from pakt_env.tasks import TASKS
from pakt_env.tasks.geometry import Hole, slab_boxes


def test_slab_decomposition_covers_the_slab_minus_the_holes():
    holes = (Hole(0.0, 0.0, 0.011, 0.011), Hole(0.03, -0.02, 0.004, 0.01))
    boxes = slab_boxes(0.06, 0.05, 0.01, holes)
    area = sum(4 * b.half[0] * b.half[1] for b in boxes)
    expected = 4 * 0.06 * 0.05 - sum(4 * h.half_x * h.half_y for h in holes)
    assert area == pytest.approx(expected, rel=1e-12)
    rng = np.random.default_rng(0)
    for xy in rng.uniform([-0.06, -0.05], [0.06, 0.05], (500, 2)):
        inside_box = any(abs(xy[0] - b.pos[0]) <= b.half[0] and abs(xy[1] - b.pos[1]) <= b.half[1] for b in boxes)
        assert inside_box != any(h.contains(xy) for h in holes)


def _place(env, p, R):
    q = env.model.inverse_kinematics(p, R, env.robot.home_q)
    env.plant.reset(q)
    return env.task.evaluate(env.plant.model, env.plant.data)


@pytest.mark.parametrize("name", list(TASKS))
def test_goal_is_success_and_reset_is_free(name):
    env = PaktEnv(name, obs_mode="state")
    assert _place(env, *env.task.goal_tcp_pose()).label == "success"
    assert _place(env, *env.task.reset_tcp_pose(0.01, -0.01, 0.03)).label == "free"
    p, R = env.task.goal_tcp_pose()
    status = _place(env, p + [0, 0, env.task.slab_thickness - 0.6 * env.task.success_depth], R)
    assert status.label == "incomplete" and 0 < status.depth < env.task.success_depth


@pytest.mark.parametrize("name", list(TASKS))
def test_tilted_part_is_asymmetric_and_offset_part_is_misaligned(name):
    env = PaktEnv(name, obs_mode="state")
    task = env.task
    tilt = np.arcsin(2e-3 / task.pin_reach)  # leading corners +-2 mm about the centre
    status = _place(env, *task.tilted_pose(task.success_depth - 0.5e-3, tilt))
    assert status.label == "asymmetric"
    p, R = task.goal_tcp_pose()
    beside = p + [0.6 * task.clearance + 0.002, 0, task.slab_thickness + 0.0005]
    assert _place(env, beside, R).label == "misaligned"


def test_ram_neighbour_slot_is_wrong_slot():
    env = PaktEnv("ram", obs_mode="state")
    p, R = env.task.goal_tcp_pose()
    for dy in (-0.010, 0.010):
        status = _place(env, p + [0, dy, 0.002], R)
        assert status.label == "wrong_slot"


def _solid_offset(task) -> float:
    """Smallest world-y offset [m] of the goal pose that puts every pin over solid slab."""
    for dy in np.arange(0.002, 0.05, 0.0005):
        clear = True
        for i, h in zip(task.pins, task.pin_holes):
            pin = task.part[i]
            x, y = task.holes[h].x, task.holes[h].y + dy  # pin footprint centre (site frame)
            clear &= not any(abs(x - o.x) < o.half_x + pin.half[0] and abs(y - o.y) < o.half_y + pin.half[1]
                             for o in task.holes)
        if clear:
            return float(dy)
    raise AssertionError("no solid offset found")


@pytest.mark.parametrize("name", list(TASKS))
def test_contact_at_rest_is_stable_and_pressing_does_not_tunnel(name):
    """Seated part, robot holding: no jitter. Then a 15 N push down beside the hole from 1 mm
    above: the part comes down onto the slab surface, which carries the push, and stays on it
    (penetration below 0.2 mm, no tunnelling)."""
    env = PaktEnv(name, obs_mode="state")
    env.reset(seed=0)
    p, R = env.task.goal_tcp_pose()
    _place(env, p, R)
    env.stack.reset(env.plant.read_state())
    speeds = []
    for _ in range(10):
        obs, *_ = env.step(np.zeros(6))
        speeds.append(np.linalg.norm(obs["tcp_vel"][:3]))
    assert max(speeds[3:]) < 1e-3 and env.status.label == "success"  # < 1 mm/s

    beside = p + [0, _solid_offset(env.task), env.task.slab_thickness + 0.001]
    _place(env, beside, R)
    env.stack.reset(env.plant.read_state())
    env.set_guiding(True)
    push = 15.0  # [N], down
    env.set_hand_wrench(np.array([0, 0, -push, 0, 0, 0]))
    support = []  # the slab's upward force on the robot and its part [N]
    for _ in range(10):
        env.step(np.zeros(6))
        support.append(env.plant.contact_wrench()[2])
    assert env.status.depth > -2e-4  # it moved the 1 mm down onto the surface ...
    assert env.status.depth < 2e-4  # ... and does not sink into it
    assert 0.5 * push < np.mean(support[5:]) < 1.5 * push  # ... and the surface carries the push
    assert env.status.label in ("misaligned", "free")


@pytest.mark.parametrize("name", list(TASKS))
def test_sampled_poses_have_their_intended_labels(name):
    env = PaktEnv(name, obs_mode="state")
    rng = np.random.default_rng(0)
    kinds = ["success", "incomplete", "asymmetric", "misaligned", "free"] + (["wrong_slot"] if name == "ram" else [])
    for kind in kinds:
        labels = [_place(env, *env.task.sample_pose(kind, rng)).label for _ in range(6)]
        assert labels.count(kind) >= 5, (kind, labels)

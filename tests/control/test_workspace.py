"""The per-task workspace safety box: policy targets and guide mode, every controller."""

import numpy as np
import pytest

from pakt_env.control.lie import exp3, log3
from pakt_env.control.workspace import WorkspaceBox
from pakt_env.envs import PaktEnv
from pakt_env.wrappers import GuideMode

LOW = np.array([-0.01, -0.02, -0.003, -0.1, -0.1, -0.2])
HIGH = np.array([0.03, 0.02, 0.05, 0.1, 0.1, 0.2])


def test_clip_is_a_projection_onto_the_box():
    box = WorkspaceBox(np.array([0.5, 0.0, 0.1]), np.diag([1.0, -1.0, -1.0]), LOW, HIGH)
    rng = np.random.default_rng(0)
    for _ in range(200):
        p = box.center_p + rng.uniform(-0.1, 0.1, 3)
        R = exp3(rng.uniform(-0.4, 0.4, 3)) @ box.center_R
        inside = np.all((np.r_[p - box.center_p, log3(R @ box.center_R.T)] >= LOW)
                        & (np.r_[p - box.center_p, log3(R @ box.center_R.T)] <= HIGH))
        p1, R1 = p.copy(), R.copy()
        clipped = box.clip(p1, R1)
        off = np.r_[p1 - box.center_p, log3(R1 @ box.center_R.T)]
        assert np.all(off >= LOW - 1e-12) and np.all(off <= HIGH + 1e-12)
        # The nearest point of the box, axis by axis: each offset clipped to its own bounds (a
        # clip that moved an outside pose anywhere else inside the box would fail here).
        before = np.r_[p - box.center_p, log3(R @ box.center_R.T)]
        np.testing.assert_allclose(off, np.clip(before, LOW, HIGH), atol=1e-9)
        assert clipped == (not inside)
        if inside:
            assert np.array_equal(p1, p) and np.array_equal(R1, R)
        p2, R2 = p1.copy(), R1.copy()
        assert not box.clip(p2, R2)  # idempotent
    with pytest.raises(ValueError, match="contain its centre"):
        WorkspaceBox(np.zeros(3), np.eye(3), np.full(6, 0.01), np.full(6, 0.02))


@pytest.mark.parametrize("controller", ["pakt", "c2", "c5"])
def test_policy_targets_are_clipped_for_every_controller(controller):
    env = PaktEnv("peg", controller=controller, obs_mode="state")
    env.reset(seed=0)
    box = env.stack.workspace
    clips = 0
    for _ in range(25):  # full +x actions: 25 cm requested, the box allows 4 cm from the goal
        _, _, _, _, info = env.step(np.r_[1.0, np.zeros(5)])
        clips += info["workspace_clipped"]
        assert env.stack.p_target[0] - box.center_p[0] <= box.high[0] + 1e-9
        assert env.plant.tcp_pose()[0][0] - box.center_p[0] < box.high[0] + 2e-3
    assert clips > 10


def test_guide_mode_stops_at_the_wall():
    env = GuideMode(PaktEnv("peg", obs_mode="state"))
    env.reset(seed=0)
    u = env.unwrapped
    box = u.stack.workspace
    env.engage()
    env.set_wrench(np.array([0.0, 8.0, 0.0, 0.0, 0.0, 0.0]))  # 8 N along +y: 0.08 m/s free
    clipped = 0
    for _ in range(30):
        _, _, _, _, info = env.step(np.zeros(6))
        clipped += info["workspace_clipped"]
        assert u.stack.admittance.p[1] - box.center_p[1] <= box.high[1] + 1e-12
    y = u.plant.tcp_pose()[0][1] - box.center_p[1]
    assert clipped > 0 and box.high[1] - 0.003 < y < box.high[1] + 0.003

"""The simulated supervisor: each trigger, hand-back, and decisions that are those of the task
state under every controller (it never reads a controller's force estimate)."""

import numpy as np
import pytest

from pakt_env.envs import PaktEnv
from pakt_env.operators import InterventionMonitor, InterventionRule
from pakt_env.operators.session import OperatorSession
from pakt_env.tasks import get_task

RULE = InterventionRule.load()
TASK = get_task("peg")


def monitor(**overrides):
    m = InterventionMonitor(TASK, InterventionRule.load(overrides=overrides) if overrides else RULE)
    p0, R0 = TASK.reset_tcp_pose(0.02, 0.0, 0.0)
    m.reset(p0)
    return m, p0, R0


def along_path(m, p0, s):
    return p0 + s * (m.path.hover_p - p0)


def test_following_the_path_never_triggers():
    m, p0, R0 = monitor()
    goal_p, goal_R = TASK.goal_tcp_pose()
    for s in np.linspace(0.0, 1.0, 15):
        assert not m.update(along_path(m, p0, s), R0, 0.0)
    for z in np.linspace(m.path.hover_p[2], goal_p[2], 10):
        assert not m.update(np.r_[goal_p[:2], z], goal_R, 20.0)  # normal insertion contact
    assert m.takeovers == 0


def test_corridor_takes_over_and_hands_back_once_back_near_the_path():
    m, p0, R0 = monitor()
    assert not m.update(p0, R0, 0.0)
    off = p0 + [0.0, RULE.corridor + 0.002, 0.0]
    assert m.update(off, R0, 0.0) and m.reason == "corridor" and m.takeovers == 1
    # Back inside the corridor but not yet within handback_fraction of it: keep control.
    assert m.update(p0 + [0.0, 0.6 * RULE.corridor, -0.001], R0, 0.0)
    assert m.update(p0 + [0.0, 0.5 * RULE.corridor, -0.002], R0, 0.0)
    # Near the path with progress made, after min_takeover_steps: hand back.
    assert not m.update(along_path(m, p0, 0.3), R0, 0.0)
    assert m.takeovers == 1


def test_stall_takes_over_after_stall_steps_and_clears_with_progress():
    m, p0, R0 = monitor()
    decisions = [m.update(p0, R0, 0.0) for _ in range(RULE.stall_steps + 1)]
    assert decisions.index(True) == RULE.stall_steps and m.reason == "stall"
    for _ in range(RULE.min_takeover_steps + 2):  # the operator does not move: still stalled
        assert m.update(p0, R0, 0.0)
    assert not m.update(along_path(m, p0, 0.4), R0, 0.0)  # progress made: cleared


def test_time_budget_is_a_multiple_of_the_operators_demonstration_time():
    m, p0, R0 = monitor(stall_steps=1000)
    m.set_demo_time(10.0)  # 1 s demonstrations -> budget 3 s
    assert m.time_budget_steps == round(RULE.time_budget_factor * 10)
    s = np.linspace(0, 1.0, 200)  # slow but steady: no stall, no corridor
    decisions = [m.update(along_path(m, p0, s[k]), R0, 0.0) for k in range(m.time_budget_steps + 5)]
    first = decisions.index(True)
    assert first == m.time_budget_steps and m.reason == "time" and all(decisions[first:])


def test_excessive_ground_truth_contact_force_is_unsafe():
    m, p0, R0 = monitor()
    force = RULE.max_contact_force + 5.0
    decisions = [m.update(along_path(m, p0, 0.01 * k), R0, force) for k in range(RULE.unsafe_steps)]
    assert decisions[-1] and not any(decisions[:-1]) and m.reason == "unsafe"
    steps = [m.update(along_path(m, p0, 0.1 + 0.01 * k), R0, 10.0) for k in range(RULE.min_takeover_steps + 1)]
    assert steps[-1] is False  # force back to normal, on the path, progress: handed back


@pytest.mark.parametrize("kind", ["kinesthetic", "spacemouse"])
@pytest.mark.parametrize("controller", ["pakt", "c5"])
def test_the_sessions_decisions_are_those_of_the_task_state_under_every_controller(kind, controller):
    """Run a supervised episode under each controller; record the plant's task state before
    every step (TCP pose and ground-truth contact force, read from the simulator, not from the
    session) and the session's decision. A fresh monitor fed only those task states decides
    exactly as the session did, so no controller's output (its force estimate, which differs from
    the ground truth here) enters the decisions."""
    env = PaktEnv("peg", controller=controller, obs_mode="state")
    session = OperatorSession(env, kind, 0, rule=RULE)
    session.reset(seed=3)
    start = env.plant.tcp_pose()[0]
    rng = np.random.default_rng(0)
    truth, gap, decisions = [], [], []
    for _ in range(100):
        p, R = env.plant.tcp_pose()
        truth.append((p, R, float(np.linalg.norm(env.plant.contact_wrench()[:3]))))
        gap.append(abs(truth[-1][2] - float(np.linalg.norm(env.stack.wrench_estimate[:3]))))
        session.step(np.r_[rng.uniform(-0.3, 0.3, 2), -1.0, rng.uniform(-0.3, 0.3, 3)])
        decisions.append(session.active)
    assert any(decisions) and not all(decisions)
    if max(f for *_, f in truth) > 1.0:  # in contact, estimate and ground truth differ [N]: distinguishable inputs
        assert max(gap) > 1.0
    m = InterventionMonitor(TASK, RULE)
    m.reset(start)
    assert [m.update(*state) for state in truth] == decisions


def test_the_session_reads_ground_truth_contact_never_the_estimate(monkeypatch):
    """The robot state the session decides from (the link's last report) carries a huge force
    estimate; the supervisor still sees the ground-truth contact, zero in free space."""
    env = PaktEnv("peg", obs_mode="state")
    session = OperatorSession(env, "kinesthetic", 0, rule=RULE)
    session.reset(seed=0)
    seen = []
    update = session.monitor.update
    monkeypatch.setattr(session.monitor, "update", lambda p, R, f: seen.append(f) or update(p, R, f))
    for _ in range(3):
        env.state.wrench_estimate[:] = 500.0  # in the very report the next decision reads
        session.step(np.zeros(6))
    assert np.all(env.state.contact_wrench == 0.0)
    assert seen == [0.0, 0.0, 0.0]  # free space: zero ground-truth contact


def test_spacemouse_takeover_with_a_zero_reading_holds_and_counts():
    env = PaktEnv("peg", obs_mode="state")
    session = OperatorSession(env, "spacemouse", 0)
    session.reset(seed=0, options={"offset": (0.0, 0.0, 0.0)})
    session.take_over()
    session.operator.read = lambda: np.zeros(6)  # the operator holds the device still
    p0 = env.plant.tcp_pose()[0].copy()
    _, _, _, _, info = session.step(np.r_[1.0, np.zeros(5)])  # the policy's push is ignored
    assert info["intervention"] and np.all(info["executed_action"] == 0)
    assert np.linalg.norm(env.plant.tcp_pose()[0] - p0) < 5e-4

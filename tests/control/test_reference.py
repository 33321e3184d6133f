"""Reference generator: limit compliance at every tick, step response, time-optimality bound."""

import numpy as np
import pytest

from pakt_env.control.lie import exp3, log3
from pakt_env.control.limits import MotionLimits
from pakt_env.control.reference import SAT_ACCELERATION, SAT_VELOCITY, ReferenceGenerator

DT = 1e-3
TOL = 1e-9


def _run(gen, target_fn, n):
    """Run ``n`` ticks; return per-tick v, a and the finite-difference jerk and velocity."""
    vs, accs, ps = [], [], []
    for k in range(n):
        gen.step(*target_fn(k))
        vs.append(gen.v.copy())
        accs.append(gen.a.copy())
        ps.append(gen.p.copy())
    return np.array(vs), np.array(accs), np.array(ps)


def _assert_within(lim, v, a):
    assert np.all(v >= lim.vel_min - TOL) and np.all(v <= lim.vel_max + TOL)
    assert np.all(a >= lim.acc_min - TOL) and np.all(a <= lim.acc_max + TOL)
    jerk = np.diff(a, axis=0) / DT
    assert np.all(np.abs(jerk) <= lim.jerk_max + 1e-6)
    dv = np.diff(v, axis=0) / DT  # realized acceleration also within the bounds
    assert np.all(dv >= lim.acc_min - 1e-6) and np.all(dv <= lim.acc_max + 1e-6)


@pytest.mark.parametrize("task", ["peg", "ram"])
def test_random_steps_and_ramps_stay_within_limits(task, rng):
    lim = MotionLimits.for_task(task)
    gen = ReferenceGenerator(30.0, lim, DT)
    gen.reset(np.zeros(3), np.eye(3))
    zero = np.zeros(6)
    for trial in range(6):
        p_d = rng.uniform(-0.1, 0.1, 3)
        R_d = exp3(rng.uniform(-0.4, 0.4, 3))
        if trial % 2 == 0:  # step
            fn = lambda k, p_d=p_d, R_d=R_d: (p_d, R_d, zero, zero)  # noqa: E731
        else:  # ramp with a desired twist beyond the limits
            v_d = np.r_[rng.uniform(-0.3, 0.3, 3), rng.uniform(-0.5, 0.5, 3)]
            fn = lambda k, p_d=p_d, R_d=R_d, v_d=v_d: (  # noqa: E731
                p_d + v_d[:3] * k * DT, exp3(v_d[3:] * k * DT) @ R_d, v_d, zero)
        v, a, p = _run(gen, fn, 800)
        _assert_within(lim, v, a)
        np.testing.assert_allclose(np.diff(p, axis=0) / DT, v[1:, :3], atol=1e-9)


def test_tight_jerk_limit_is_respected(rng):
    lim = MotionLimits.from_groups([-0.09, 0.1], [-0.9, 1.0], [-0.18, 0.2], [-1.8, 2.0], 5.0, 10.0)
    gen = ReferenceGenerator(30.0, lim, DT)
    gen.reset(np.zeros(3), np.eye(3))
    zero = np.zeros(6)
    v, a, _ = _run(gen, lambda k: (np.array([0.2, -0.1, 0.05]), exp3(np.array([0.3, 0, 0])), zero, zero), 4000)
    _assert_within(lim, v, a)
    jerk = np.abs(np.diff(a, axis=0) / DT).max(axis=0)
    assert jerk[:3].max() == pytest.approx(5.0, rel=1e-6)  # both bounds bind
    assert jerk[3:].max() == pytest.approx(10.0, rel=1e-6)


@pytest.mark.parametrize("axis, distance", [(0, 0.05), (0, -0.05), (2, 0.002), (4, 0.3), (5, -0.3)])
def test_step_converges_without_overshoot(axis, distance):
    lim = MotionLimits.for_task("peg")
    gen = ReferenceGenerator(30.0, lim, DT)
    gen.reset(np.zeros(3), np.eye(3))
    step = np.zeros(6)
    step[axis] = distance
    p_d, R_d = step[:3], exp3(step[3:])
    zero = np.zeros(6)
    trajectory = []
    for _ in range(3000):
        gen.step(p_d, R_d, zero, zero)
        trajectory.append(np.r_[gen.p, log3(gen.R)][axis])
    trajectory = np.array(trajectory)
    overshoot = np.max(np.sign(distance) * (trajectory - distance))
    assert overshoot < 1e-3 * abs(distance)  # well below 0.1 % of the step
    assert abs(trajectory[-1] - distance) < 1e-6 * max(1.0, abs(distance))
    np.testing.assert_allclose(gen.v, 0.0, atol=1e-9)


def test_large_step_saturates_velocity_and_is_not_faster_than_time_optimal():
    """Ruckig's time-optimal jerk-limited profile is a lower bound on the settling time."""
    ruckig = pytest.importorskip("ruckig")
    lim = MotionLimits.for_task("peg")
    distance = 0.1
    gen = ReferenceGenerator(30.0, lim, DT)
    gen.reset(np.zeros(3), np.eye(3))
    zero = np.zeros(6)
    p_d = np.array([distance, 0.0, 0.0])
    settle = None
    for k in range(5000):
        gen.step(p_d, np.eye(3), zero, zero)
        if settle is None and abs(gen.p[0] - distance) < 1e-4:
            settle = (k + 1) * DT
    counts = gen.take_saturation()
    assert counts[SAT_VELOCITY] > 100 and counts[SAT_ACCELERATION] > 10

    inp = ruckig.InputParameter(1)
    inp.current_position, inp.target_position = [0.0], [distance]
    inp.max_velocity, inp.max_acceleration = [lim.vel_max[0]], [min(lim.acc_max[0], -lim.acc_min[0])]
    inp.max_jerk = [lim.jerk_max[0]]
    traj = ruckig.Trajectory(1)
    ruckig.Ruckig(1).calculate(inp, traj)
    assert settle is not None
    assert traj.duration <= settle < traj.duration + 0.4


def test_reset_clears_state_and_counters():
    lim = MotionLimits.for_task("peg")
    gen = ReferenceGenerator(30.0, lim, DT)
    gen.reset(np.zeros(3), np.eye(3))
    for _ in range(50):
        gen.step(np.ones(3), np.eye(3), np.zeros(6), np.zeros(6))
    gen.reset(np.array([1.0, 2.0, 3.0]), exp3(np.array([0, 0, 1.0])))
    assert np.all(gen.v == 0) and np.all(gen.a == 0) and np.all(gen.saturation == 0)
    np.testing.assert_array_equal(gen.p, [1.0, 2.0, 3.0])


def test_limits_validation():
    with pytest.raises(ValueError, match="translation_velocity"):
        MotionLimits.from_groups([0.1, 0.2], [-1, 1], [-1, 1], [-1, 1], 1, 1)
    for malformed in ([0.1], [-0.1, 0.1, 0.2], 0.1, ["slow", 0.1]):  # wrong length, a scalar, not a number
        with pytest.raises(ValueError, match=r"rotation_velocity must be two numbers \[min, max\]"):
            MotionLimits.from_groups([-0.1, 0.1], [-1, 1], malformed, [-1, 1], 1, 1)
    with pytest.raises(ValueError, match="unknown task config 'nope'.*peg"):
        MotionLimits.for_task("nope")

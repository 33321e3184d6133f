import numpy as np
import pytest

from pakt_env.control.admittance import Admittance
from pakt_env.control.limits import MotionLimits
from pakt_env.control.params import ControllerParams

DT = 1e-3


@pytest.fixture
def admittance():
    prm = ControllerParams.load("pakt").admittance
    return Admittance(prm.mass, prm.damping, prm.stiffness, MotionLimits.for_task("peg"), DT)


def _steady_twist(adm, wrench, ticks=3000):
    adm.reset(np.zeros(3), np.eye(3))
    for _ in range(ticks):
        # K_a = 0: the measured pose does not matter; let it follow the virtual pose.
        adm.step(wrench, adm.p.copy(), adm.R.copy())
    return adm.v.copy()


def test_constant_wrench_gives_velocity_d_inverse_f_below_limits(admittance):
    wrench = np.array([5.0, -4.0, 3.0, 1.0, -2.0, 0.5])
    v = _steady_twist(admittance, wrench)
    np.testing.assert_allclose(v, wrench / admittance.damping, rtol=1e-6)


def test_large_wrench_is_bounded_by_the_velocity_limits(admittance):
    lim = admittance.limits
    v = _steady_twist(admittance, np.array([50.0, -50.0, 50.0, 20.0, -20.0, 20.0]))
    np.testing.assert_allclose(v, [lim.vel_max[0], lim.vel_min[1], lim.vel_max[2],
                                   lim.vel_max[3], lim.vel_min[4], lim.vel_max[5]])


def test_step_response_has_time_constant_mass_over_damping(admittance):
    """Explicit Euler at 1 kHz: v_k = f/D (1 - (1 - dt D/M)^k), close to 1 - exp(-t D/M)."""
    admittance.reset(np.zeros(3), np.eye(3))
    f = np.array([5.0, 0, 0, 0, 0, 0])
    m, d = admittance.mass[0], admittance.damping[0]
    for k in range(1, 31):
        admittance.step(f, np.zeros(3), np.eye(3))
        assert admittance.v[0] == pytest.approx(f[0] / d * (1 - (1 - DT * d / m) ** k), rel=1e-9)
        assert admittance.v[0] == pytest.approx(f[0] / d * (1 - np.exp(-k * DT * d / m)), rel=0.06)


def test_bad_parameters_raise():
    lim = MotionLimits.for_task("peg")
    with pytest.raises(ValueError, match="admittance mass"):
        Admittance(np.zeros(6), np.ones(6), np.zeros(6), lim, DT)
    with pytest.raises(ValueError, match="shape"):
        Admittance(np.ones(5), np.ones(6), np.zeros(6), lim, DT)

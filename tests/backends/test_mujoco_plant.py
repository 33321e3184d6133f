import mujoco
import numpy as np
import pytest

from pakt_env.backends.mujoco_plant import ENV_CONAFFINITY, ENV_CONTYPE, MujocoPanda, PlantFidelity
from pakt_env.control.stack import ControlStack, run_ticks


def test_substeps_are_counted_exactly(robot_params):
    assert MujocoPanda(robot_params, timestep=5e-4).substeps == 2
    assert MujocoPanda(robot_params, timestep=1e-3).substeps == 1
    with pytest.raises(ValueError, match="must divide the controller tick"):
        MujocoPanda(robot_params, timestep=3e-4)


def test_tick_advances_one_millisecond_with_any_substeps(robot_params):
    for timestep in (1e-3, 2.5e-4):
        plant = MujocoPanda(robot_params, timestep=timestep)
        for _ in range(10):
            plant.tick()
        assert plant.read_state().time == pytest.approx(0.01, abs=1e-12)


def test_write_torque_rejects_bad_commands(robot_params):
    plant = MujocoPanda(robot_params)
    for bad in (np.zeros(6), np.full(7, np.nan)):
        with pytest.raises(ValueError, match="7 finite values"):
            plant.write_torque(bad)


def test_gravity_by_robot_holds_the_arm_with_zero_command(robot_params):
    plant = MujocoPanda(robot_params, gravity_by_robot=True)
    q0 = plant.read_state().q
    for _ in range(500):
        plant.write_torque(np.zeros(7))
        plant.tick()
    state = plant.read_state()
    assert np.abs(state.q - q0).max() < 1e-6
    # The motors carry the gravity torque, as the Franka's joint torque sensors would show.
    assert np.abs(state.tau_motor[1]) > 1.0


def test_applied_tcp_wrench_accelerates_the_tcp_by_inverse_cartesian_inertia(robot_params, model):
    """From rest, a wrench F at the TCP gives the TCP acceleration Lam^-1 F = J M^-1 J^T F."""
    plant = MujocoPanda(robot_params, gravity_by_robot=True)
    wrench = np.array([3.0, -2.0, 5.0, 0.2, 0.1, -0.3])
    plant.set_tcp_wrench(wrench)
    plant.tick()
    state = plant.read_state()
    dyn = model.update(state.q, state.dq)
    expected = dyn.JM_inv @ dyn.J.T @ wrench
    np.testing.assert_allclose(dyn.twist / plant.dt, expected, rtol=0.02, atol=1e-3 * np.abs(expected).max())


def _plate(z_top):
    def scene(spec):
        spec.worldbody.add_geom(
            name="plate", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.2, 0.2, 0.01],
            pos=[0.3, 0.0, z_top - 0.01], contype=ENV_CONTYPE, conaffinity=ENV_CONAFFINITY,
        )
    return scene


def test_contact_wrench_points_from_the_plate_into_the_robot(robot_params):
    """Pressing down on a plate: the ground-truth contact force on the robot points up (+z) and
    the observer's estimate agrees in sign and size."""
    plant = MujocoPanda(robot_params, scene=_plate(0.47))
    stack = ControlStack("pakt", "peg", robot=robot_params)
    stack.reset(plant.read_state())
    p, R = plant.tcp_pose()
    stack.command_pose(p - np.array([0.0, 0.0, 0.03]), R)
    run_ticks(stack, plant, 2000)
    contact = plant.contact_wrench()
    assert contact[2] > 10.0
    assert np.abs(contact[:2]).max() < 0.1 * contact[2]
    assert stack.wrench_estimate[2] == pytest.approx(contact[2], rel=0.05)


def test_mass_scale_changes_the_plant_only(robot_params, model):
    q = robot_params.home_q
    nominal, heavy = MujocoPanda(robot_params), MujocoPanda(robot_params, mass_scale=1.2)
    M0, M1 = np.zeros((7, 7)), np.zeros((7, 7))
    mujoco.mj_fullM(nominal.model, nominal.data, M0)
    mujoco.mj_fullM(heavy.model, heavy.data, M1)
    np.testing.assert_allclose(M1, 1.2 * M0, rtol=1e-9)
    np.testing.assert_allclose(heavy.data.qfrc_bias, 1.2 * model.update(q, np.zeros(7)).g, rtol=1e-9, atol=1e-12)


def test_model_mismatch_is_seen_by_the_observer_and_rejected_by_the_impedance(robot_params):
    """A 10 % heavier plant: the observer reads the unmodelled gravity as an external wrench
    (as a real robot with a wrong payload would) and the stack holds a fixed target with the
    static deflection f / K of the paper's stiffness. (Zero *actions* would instead creep: each
    one re-targets the measured, sagged pose.)"""
    plant = MujocoPanda(robot_params, mass_scale=1.1)
    stack = ControlStack("pakt", "peg", robot=robot_params)
    stack.reset(plant.read_state())
    p0, R0 = plant.tcp_pose()
    stack.command_pose(p0, R0)
    run_ticks(stack, plant, 3000)
    f_est = stack.wrench_estimate[:3]
    assert f_est[2] < -1.0  # extra weight pulls down
    np.testing.assert_allclose(plant.tcp_pose()[0] - p0, f_est / 3000.0, atol=2e-5)


def test_joint_friction_resists_motion(robot_params):
    free = MujocoPanda(robot_params, gravity_by_robot=True)
    sticky = MujocoPanda(robot_params, gravity_by_robot=True,
                         fidelity=PlantFidelity.load(overrides={"joint_friction": [2.0] * 7}))
    for plant in (free, sticky):
        for _ in range(50):
            plant.write_torque(np.r_[1.0, np.zeros(6)])
            plant.tick()
    assert abs(sticky.read_state().dq[0]) < 0.5 * abs(free.read_state().dq[0])


def _fidelity(**overrides):
    return PlantFidelity.load(overrides=overrides)


def test_armature_adds_reflected_inertia(robot_params):
    """The same wrist torque accelerates the last joint less with rotor inertia on the joint."""
    accel = []
    for armature in (0.0, 0.1):
        plant = MujocoPanda(robot_params, gravity_by_robot=True, fidelity=_fidelity(armature=armature))
        plant.write_torque(np.r_[np.zeros(6), 0.5])
        plant.tick()
        accel.append(plant.read_state().dq[6] / plant.dt)
    assert accel[1] < 0.2 * accel[0]  # the wrist's own inertia is of order 0.01 kg m^2, armature 0.1


def test_torque_delay_applies_each_command_one_tick_late(robot_params):
    plant = MujocoPanda(robot_params, gravity_by_robot=True, fidelity=_fidelity(torque_delay_ticks=1))
    tau = np.r_[1.0, np.zeros(6)]
    plant.write_torque(tau)
    plant.tick()
    assert plant.data.ctrl[plant.actuators][0] == 0.0  # still the torque before
    plant.write_torque(2 * tau)
    plant.tick()
    assert plant.data.ctrl[plant.actuators][0] == 1.0  # the first command, one tick late


def test_measurement_noise_is_seeded_and_of_the_set_size(robot_params):
    def samples():
        plant = MujocoPanda(robot_params, gravity_by_robot=True, fidelity=_fidelity(q_noise=1e-4, dq_noise=1e-2))
        return np.array([plant.read_state().q - plant.data.qpos[plant.joint_qpos] for _ in range(400)])

    a, b = samples(), samples()
    np.testing.assert_array_equal(a, b)  # from the fidelity's seed
    assert a.std() == pytest.approx(1e-4, rel=0.1) and abs(a.mean()) < 2e-5


def test_payload_error_is_unmodelled_weight_the_observer_sees(robot_params):
    plant = MujocoPanda(robot_params, fidelity=_fidelity(payload_error=0.1))
    stack = ControlStack("pakt", "peg", robot=robot_params)
    stack.reset(plant.read_state())
    p0, R0 = plant.tcp_pose()
    stack.command_pose(p0, R0)
    run_ticks(stack, plant, 3000)
    assert stack.wrench_estimate[2] == pytest.approx(-0.1 * 9.81, rel=0.1)  # 100 g pulls down


@pytest.mark.parametrize("armature, stable", [(0.0, False), (0.1, True)])
def test_a_one_tick_delay_destabilizes_c3_unless_rotor_inertia_is_modelled(robot_params, armature, stable):
    """C3's 7 Nm s/rad rotational damping against the bare wrist inertia diverges with a 1 ms
    torque delay; the reflected rotor inertia of a real joint (armature) is the physical remedy."""
    plant = MujocoPanda(robot_params, fidelity=_fidelity(torque_delay_ticks=1, armature=armature))
    stack = ControlStack("c3", "peg", robot=robot_params)
    stack.reset(plant.read_state())
    p0, R0 = plant.tcp_pose()
    stack.command_pose(p0 + [0.0, 0.0, 0.005], R0)
    run_ticks(stack, plant, 800)
    drift = np.linalg.norm(plant.tcp_pose()[0] - p0 - [0.0, 0.0, 0.005])
    assert (drift < 2e-3) == stable, drift

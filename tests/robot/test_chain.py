"""The compiled chain dynamics against Pinocchio's own algorithms on the same model."""

import numpy as np
import pinocchio as pin
import pytest

from pakt_env.robot import PandaModel, RobotDynamics, RobotParams
from pakt_env.robot.chain import chain_dynamics, pack_chain
from tests.conftest import random_configuration

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def pinocchio_reference(m: pin.Model, d: pin.Data, tcp: int, q, dq) -> dict[str, np.ndarray]:
    pin.computeJointJacobiansTimeVariation(m, d, q, dq)
    pin.updateFramePlacement(m, d, tcp)
    M = pin.crba(m, d, q).copy()
    M = np.triu(M) + np.triu(M, 1).T
    placement = d.oMf[tcp]
    return {
        "p": placement.translation.copy(), "R": placement.rotation.copy(),
        "J": pin.getFrameJacobian(m, d, tcp, LWA),
        "Jdot": pin.getFrameJacobianTimeVariation(m, d, tcp, LWA),
        "M": M, "C": pin.computeCoriolisMatrix(m, d, q, dq).copy(),
        "g": pin.computeGeneralizedGravity(m, d, q).copy(),
    }


@pytest.mark.parametrize("robot, payload", [
    ("panda", None), ("fr3", None), ("panda", (0.8, np.array([0.01, -0.02, 0.03]))),
])
def test_compiled_dynamics_match_pinocchio(robot, payload, rng):
    model = PandaModel(RobotParams.load(robot, tcp_offset=[0.0, 0.01, 0.05]), payload=payload)
    worst = dict.fromkeys(("p", "R", "J", "Jdot", "M", "C", "g"), 0.0)
    for _ in range(50):
        q, dq = random_configuration(model, rng), rng.normal(0.0, 1.5, 7)
        dyn = model.update(q, dq)
        ref = pinocchio_reference(model.model, model.data, model.tcp_id, q, dq)
        for name in worst:
            scale = max(1.0, np.abs(ref[name]).max())
            worst[name] = max(worst[name], np.abs(getattr(dyn, name) - ref[name]).max() / scale)
        np.testing.assert_allclose(dyn.M_inv @ dyn.M, np.eye(7), atol=1e-10)
        np.testing.assert_allclose(dyn.Lam, np.linalg.inv(dyn.J @ np.linalg.inv(dyn.M) @ dyn.J.T), rtol=1e-9)
        np.testing.assert_allclose(dyn.JM_inv, dyn.J @ dyn.M_inv, atol=1e-12)
        np.testing.assert_allclose(dyn.twist, dyn.J @ dq, atol=1e-12)
    assert max(worst.values()) < 1e-10, worst


def test_the_payload_changes_the_dynamics_not_the_kinematics(rng):
    bare, loaded = PandaModel(), PandaModel(payload=(1.0, np.zeros(3)))
    q, dq = random_configuration(bare, rng), rng.normal(0.0, 1.0, 7)
    a, b = bare.update(q, dq), loaded.update(q, dq)
    np.testing.assert_array_equal(a.J, b.J)
    # 1 kg at the TCP: the gravity torque grows by J_v^T [0, 0, 9.81] N.
    np.testing.assert_allclose(b.g - a.g, a.J[:3].T @ [0.0, 0.0, 9.81], atol=1e-10)


def test_updates_fill_the_same_buffer_in_place(rng):
    model = PandaModel()
    q, dq = random_configuration(model, rng), rng.normal(size=7)
    dyn = model.update(q, dq)
    M_view = dyn.M
    fresh = model.update(2 * q / 3, dq)
    model.update(2 * q / 3, dq, dyn)
    assert dyn.M is M_view and np.shares_memory(dyn.M, dyn.buffer)
    np.testing.assert_array_equal(dyn.buffer, fresh.buffer)


def test_only_serial_revolute_chains_are_packed():
    model = pin.buildSampleModelHumanoidRandom()
    with pytest.raises(ValueError, match="serial chain of 7 joints"):
        pack_chain(model, 0)
    arm = PandaModel().model
    with pytest.raises(ValueError, match="must hang on the last joint"):
        pack_chain(arm, arm.getFrameId("panda_link3"))


def test_random_chains_with_any_revolute_axes_match_pinocchio(rng):
    """Unaligned axes, X/Y/Z joints, random placements and inertias: the packed chain is not
    tied to the Panda's numbers."""
    for _ in range(3):
        m = pin.Model()
        parent = 0
        for i in range(7):
            kind = i % 4
            joint = (pin.JointModelRX(), pin.JointModelRY(), pin.JointModelRZ(),
                     pin.JointModelRevoluteUnaligned(*(v := rng.normal(size=3)) / np.linalg.norm(v)))[kind]
            placement = pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(0.0, 0.2, 3))
            parent = m.addJoint(parent, joint, placement, f"j{i}")
            A = rng.normal(size=(3, 3))
            body = pin.Inertia(rng.uniform(0.5, 3.0), rng.normal(0.0, 0.1, 3), A @ A.T + 0.01 * np.eye(3))
            m.appendBodyToJoint(parent, body, pin.SE3.Identity())
        tcp_placement = pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(0.0, 0.1, 3))
        tcp = m.addFrame(pin.Frame("tcp", parent, 0, tcp_placement, pin.FrameType.OP_FRAME))
        chain, data, dyn = pack_chain(m, tcp), m.createData(), RobotDynamics()
        for _ in range(10):
            q, dq = rng.uniform(-np.pi, np.pi, 7), rng.normal(0.0, 1.5, 7)
            chain_dynamics(chain, q, dq, dyn.buffer)
            ref = pinocchio_reference(m, data, tcp, q, dq)
            for name, value in ref.items():
                np.testing.assert_allclose(getattr(dyn, name), value, atol=1e-10 * max(1.0, np.abs(value).max()),
                                           err_msg=name)

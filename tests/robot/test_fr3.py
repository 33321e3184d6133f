"""The FR3 controller model (conf/robot/fr3.yaml): franky-sim's FR3 arm URDF with the Franka Hand
of example-robot-data mounted on its flange, checked against the simulator's own forward
kinematics (franky-sim's MuJoCo FR3 MJCF, a different source: MuJoCo Menagerie) and compared
with the Panda model."""

from importlib import resources

import numpy as np
import pinocchio as pin
import pytest

pytest.importorskip("franky_sim")
mujoco = pytest.importorskip("mujoco")

from pakt_env.robot import PandaModel, RobotParams  # noqa: E402


def menagerie_fr3():
    assets = resources.files("franky_sim").joinpath("assets")
    xml = assets.joinpath("fr3.xml").read_text().replace('meshdir="assets"', f'meshdir="{assets / "meshes"}"')
    model = mujoco.MjModel.from_xml_string(xml)
    return model, mujoco.MjData(model)


def test_the_fr3_model_matches_the_simulators_forward_kinematics():
    fr3 = PandaModel(RobotParams.load("fr3"))
    hand = fr3.model.getFrameId("fr3_hand")
    model, data = menagerie_fr3()
    qadr = [model.jnt_qposadr[model.joint(f"fr3_joint{i}").id] for i in range(1, 8)]
    hand_body = model.body("hand").id
    rng = np.random.default_rng(0)
    worst = 0.0
    for _ in range(50):
        q = rng.uniform(fr3.q_lower, fr3.q_upper)  # (none at the stretched-arm singularity)
        data.qpos[qadr] = q
        mujoco.mj_kinematics(model, data)
        pin.framesForwardKinematics(fr3.model, fr3.data, q)
        placement = fr3.data.oMf[hand]
        worst = max(worst, np.linalg.norm(placement.translation - data.xpos[hand_body]))
        np.testing.assert_allclose(placement.rotation, data.xmat[hand_body].reshape(3, 3), atol=2e-6)
    assert worst < 2e-6  # m; the MJCF's quaternions are given to 7 digits
    # The TCP sits 0.1034 m along the hand's z axis (the Franka Hand's TCP).
    tcp = fr3.update(q, np.zeros(7)).p
    np.testing.assert_allclose(tcp, placement.translation + placement.rotation @ [0, 0, 0.1034], atol=1e-12)


def test_fr3_and_panda_share_kinematics_not_dynamics():
    fr3, panda = PandaModel(RobotParams.load("fr3")), PandaModel(RobotParams.load("panda"))
    lo, hi = np.maximum(fr3.q_lower, panda.q_lower), np.minimum(fr3.q_upper, panda.q_upper)
    rng = np.random.default_rng(1)
    gravity_gap = 0.0
    for _ in range(50):
        q = rng.uniform(lo, hi)
        a = fr3.update(q, np.zeros(7))
        pa, Ra, ga = a.p.copy(), a.R.copy(), a.g.copy()
        b = panda.update(q, np.zeros(7))
        np.testing.assert_allclose(pa, b.p, atol=1e-12)
        np.testing.assert_allclose(Ra, b.R, atol=1e-12)
        gravity_gap = max(gravity_gap, np.abs(ga - b.g).max())
    assert gravity_gap > 0.5  # Nm: other link inertials (measured 1.5 Nm at most)
    assert not np.allclose(fr3.q_upper, panda.q_upper)  # other joint limits (FR3 joint 4, 6, ...)
    mass = lambda m: sum(i.mass for i in m.model.inertias)  # noqa: E731
    assert mass(fr3) - mass(panda) > 0.5  # kg


def test_the_simulated_plant_refuses_the_fr3_description():
    from pakt_env.backends.mujoco_plant import MujocoPanda

    with pytest.raises(ValueError, match="the simulated plant is the Panda"):
        MujocoPanda(RobotParams.load("fr3"))

"""Every registered PAKT env against the Gymnasium contract and the issue's interface."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import pakt_env  # noqa: F401  (registers the ids)
from pakt_env.envs import ENV_IDS, PaktEnv
from pakt_env.tasks import get_task

IDS = list(ENV_IDS)


@pytest.mark.parametrize("env_id", IDS)
def test_check_env_state_mode(env_id):
    env = gym.make(env_id, obs_mode="state")
    check_env(env.unwrapped, skip_render_check=True)
    assert env.unwrapped.link._renderer is None  # a state-only env never creates a GL context


@pytest.mark.parametrize("env_id", IDS)
def test_check_env_pixel_mode(env_id):
    env = gym.make(env_id, image_size=64, render_mode="rgb_array")
    # The render check would also open render_mode="human" (a window); rgb_array is checked below.
    check_env(env.unwrapped, skip_render_check=True)
    obs, _ = env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (256, 256, 3) and frame.dtype == np.uint8 and frame.std() > 5.0
    for cam in ("wrist_1", "wrist_2"):
        img = obs[cam]
        assert img.shape == (64, 64, 3) and img.dtype == np.uint8
        assert img.std() > 5.0  # the cameras see structure, not a blank frame
    assert not np.array_equal(obs["wrist_1"], obs["wrist_2"])


def test_same_seed_and_actions_give_the_same_observations():
    def rollout(seed):
        env = gym.make("PAKT-Peg-v0", obs_mode="state")
        obs, _ = env.reset(seed=seed)
        rng = np.random.default_rng(123)
        out = [obs["tcp_pose"]]
        for _ in range(10):
            obs, *_ = env.step(rng.uniform(-1, 1, 6))
            out.append(obs["tcp_pose"])
        return np.array(out)

    np.testing.assert_array_equal(rollout(7), rollout(7))
    assert not np.array_equal(rollout(7)[0], rollout(8)[0])


@pytest.mark.parametrize("task", ["peg", "ram"])
def test_reset_is_randomized_within_the_task_ranges(task):
    env = PaktEnv(task, obs_mode="state")
    spec = get_task(task)
    p_nom, _ = spec.reset_tcp_pose()
    offsets = []
    for seed in range(25):
        obs, _ = env.reset(seed=seed)
        offsets.append(np.r_[obs["tcp_pose"][:2] - p_nom[:2], obs["tcp_pose"][3]])
    offsets = np.array(offsets)
    assert np.all(np.abs(offsets[:, :2]) <= spec.reset_xy_range + 1e-5)
    assert np.all(np.abs(offsets[:, 2]) <= spec.reset_yaw_range + 1e-5)
    assert offsets[:, :2].std() > 0.005 and offsets[:, 2].std() > 0.01  # really spread


def test_one_step_is_exactly_100_ticks_of_one_millisecond():
    env = PaktEnv("peg", obs_mode="state")
    env.reset(seed=0)
    t0 = env.plant.read_state().time
    ticks = []
    tick = env.plant.tick
    env.plant.tick = lambda: (ticks.append(1), tick())
    env.step(np.zeros(6))
    assert len(ticks) == 100
    assert env.plant.read_state().time - t0 == pytest.approx(0.1, abs=1e-9)


@pytest.mark.parametrize("bad, match", [(np.zeros(5), "shape"), (np.full(6, np.nan), "finite"),
                                        (np.r_[0, 0, np.inf, 0, 0, 0], "finite")])
def test_bad_actions_raise(bad, match):
    env = PaktEnv("peg", obs_mode="state")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=match):
        env.step(bad)


def test_out_of_range_actions_are_clipped_and_counted():
    a, b = PaktEnv("peg", obs_mode="state"), PaktEnv("peg", obs_mode="state")
    a.reset(seed=0)
    b.reset(seed=0)
    obs_a, *_, info_a = a.step(np.array([3.0, -2.0, 0.5, 0, 0, 0]))
    obs_b, *_, info_b = b.step(np.array([1.0, -1.0, 0.5, 0, 0, 0]))
    assert info_a["action_clipped"] == 2 and info_b["action_clipped"] == 0
    np.testing.assert_array_equal(obs_a["tcp_pose"], obs_b["tcp_pose"])


def test_constructor_errors_list_the_choices():
    with pytest.raises(ValueError, match="unknown task 'nope'.*peg, ram, limit_fixture, busbar"):
        PaktEnv("nope")
    with pytest.raises(ValueError, match="obs_mode"):
        PaktEnv("peg", obs_mode="depth")
    with pytest.raises(ValueError, match="unknown controller 'c7'"):
        PaktEnv("peg", controller="c7", obs_mode="state")


def test_info_contract_and_episode_limit():
    env = PaktEnv("peg", obs_mode="state")
    env.reset(seed=0)
    for k in range(env.task.episode_length):
        obs, reward, terminated, truncated, info = env.step(np.zeros(6))
        assert reward == 0.0 and not terminated
        assert truncated == (k + 1 == env.task.episode_length)
    assert set(info) >= {"success", "intervention", "intervene_action", "ext_wrench_estimate",
                         "contact_wrench", "saturation", "action_clipped", "guide_clipped", "status"}
    assert info["intervene_action"].shape == (6,) and info["ext_wrench_estimate"].shape == (6,)
    assert set(info["saturation"]) == {"velocity", "acceleration", "jerk"}


@pytest.mark.parametrize("axis", range(6))
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_full_scale_actions_hit_and_report_the_reference_limits(axis, sign):
    """Full-scale actions along each body axis, both signs: on every 1 ms tick the reference
    twist and acceleration stay inside the task's signed limits (base axes), the motion reaches
    its velocity limit, and the step's ``saturation`` counts report the limits it hit. At the
    paper's scale, where one action asks for the velocity limit times the policy period (the
    shipped PAKT scale on peg, 6 mm, asks for less)."""
    env = PaktEnv("peg", obs_mode="state", task_params={"action_scale": "paper"})
    env.reset(seed=0)
    reference, limits = env.stack.reference, env.stack.reference.limits
    ticks = []  # (v, a) of the reference after every tick; the hand's wrench stays zero
    env.set_hand_wrench(lambda plant: (ticks.append((reference.v.copy(), reference.a.copy())), np.zeros(6))[1])
    action = np.zeros(6)
    action[axis] = sign
    counts = [env.step(action)[-1]["saturation"] for _ in range(6)]
    v, a = (np.array(x) for x in zip(*ticks))
    assert len(ticks) == 600
    tol = 1e-9
    assert np.all(v >= limits.vel_min - tol) and np.all(v <= limits.vel_max + tol)
    assert np.all(a >= limits.acc_min - tol) and np.all(a <= limits.acc_max + tol)
    reached = np.max(np.maximum(v / limits.vel_max, v / limits.vel_min))  # fraction of the bound on its side
    assert reached > 0.99, f"a full-scale action reached only {reached:.2f} of the velocity limit"
    assert sum(c["velocity"] for c in counts) > 0 and sum(c["acceleration"] for c in counts) > 0


def test_reward_source_is_switchable():
    env = PaktEnv("peg", obs_mode="state", reward_fn=lambda obs: obs["tcp_pose"][2] < 10.0)
    env.reset(seed=0)
    _, reward, terminated, _, info = env.step(np.zeros(6))
    assert reward == 1.0 and terminated and not info["success"]


def test_gymnasium_module_syntax_registers_the_ids_without_importing_pakt_env():
    import subprocess
    import sys

    code = ("import gymnasium as gym; e = gym.make('pakt_env:PAKT-Busbar-v0', obs_mode='state'); "
            "print(e.unwrapped.task.name)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-1500:]
    assert out.stdout.strip().endswith("busbar")


@pytest.mark.parametrize("env_id", IDS)
def test_spec_states_the_episode_length_and_round_trips_every_kwarg(env_id):
    task = ENV_IDS[env_id]
    assert gym.spec(env_id).max_episode_steps == get_task(task).episode_length
    kwargs = dict(controller="c5", obs_mode="state", image_size=64, gravity_by_robot=True, physics_timestep=1e-3,
                  task_params={"episode_length": 7}, controller_params={"stiffness": [2000.0] * 3 + [200.0] * 3},
                  robot_params={"nullspace_stiffness": 5.0})
    env = gym.make(env_id, **kwargs)
    again = gym.make(gym.envs.registration.EnvSpec.from_json(env.spec.to_json()))  # plain data only
    for e in (env, again):
        u = e.unwrapped
        assert u.task.episode_length == 7 and u.stack.params.name == "c5"
        assert u.stack.params.stiffness[0] == 2000.0 and u.robot.nullspace_stiffness == 5.0
        assert u.plant.model.opt.timestep == 1e-3 and u.stack.gravity_by_robot
    a, b = env.reset(seed=3)[0], again.reset(seed=3)[0]
    np.testing.assert_array_equal(a["tcp_pose"], b["tcp_pose"])


def test_make_vec_async_is_seeded_and_deterministic():
    def rollout():
        envs = gym.make_vec("PAKT-Peg-v0", num_envs=2, vectorization_mode="async", obs_mode="state")
        try:
            obs, _ = envs.reset(seed=5)
            poses = [obs["tcp_pose"]]
            rng = np.random.default_rng(0)
            for _ in range(3):
                obs, reward, terminated, truncated, _ = envs.step(rng.uniform(-1, 1, (2, 6)).astype(np.float32))
                poses.append(obs["tcp_pose"])
            return np.array(poses)
        finally:
            envs.close()

    first, second = rollout(), rollout()
    assert first.shape == (4, 2, 6)
    np.testing.assert_array_equal(first, second)
    assert not np.allclose(first[0, 0], first[0, 1])  # seeds 5 and 6: different resets


def test_torchrl_gym_env_passes_check_env_specs():
    from torchrl.envs import GymEnv
    from torchrl.envs.utils import check_env_specs

    env = GymEnv("PAKT-Peg-v0", obs_mode="state")
    check_env_specs(env, seed=0)
    td = env.rollout(3)
    assert td["next", "tcp_pose"].shape == (3, 6)


def test_without_ground_truth_success_is_the_reward_functions_decision(monkeypatch):
    """On a robot (no ground truth) the classifier decides success: reward, termination and
    ``info["success"]`` alike, so evaluation and demonstrations count what it says."""
    from pakt_env.backends.simulated import SimulatedRobot

    report = SimulatedRobot.report

    def robot_report(self):  # what a real robot reports: no task test, no contact ground truth
        state = report(self)
        state.success = state.status = state.contact_wrench = None
        return state

    monkeypatch.setattr(SimulatedRobot, "report", robot_report)
    monkeypatch.setattr(SimulatedRobot, "ground_truth", False)
    with pytest.raises(ValueError, match="no ground-truth success: pass reward_fn"):
        PaktEnv(task="peg", obs_mode="state")
    calls = iter([False, False, True])
    env = PaktEnv(task="peg", obs_mode="state", reward_fn=lambda obs: next(calls))
    env.reset(seed=0)
    results = [env.step(np.zeros(6)) for _ in range(3)]
    assert [r[4]["success"] for r in results] == [False, False, True]
    assert [r[1] for r in results] == [0.0, 0.0, 1.0] and results[2][2] is True
    from pakt_env.operators.intervention import InterventionRule
    from pakt_env.operators.session import OperatorSession

    with pytest.raises(ValueError, match="the simulated supervisor decides from the simulator's ground truth"):
        OperatorSession(env, "spacemouse", seed=0, rule=InterventionRule.load())

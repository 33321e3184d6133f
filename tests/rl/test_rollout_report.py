"""The rollout report says where rollouts end and how often the workspace box clipped them."""

import numpy as np
import pytest
import torch

from pakt_env.envs import PaktEnv
from pakt_rl.analysis.rollout_report import rollout_endings


def test_a_policy_that_pushes_into_a_wall_ends_there_clipped():
    env = PaktEnv(task="peg", obs_mode="state")
    box = env.task.params.workspace
    push_x = lambda obs, deterministic: np.array([1.0, 0, 0, 0, 0, 0])  # noqa: E731 (body x, tool down)
    hold = lambda obs, deterministic: np.zeros(6)  # noqa: E731
    wall, still = rollout_endings(push_x, env, 1, seed=0)[0], rollout_endings(hold, env, 1, seed=0)[0]
    assert not wall["success"] and wall["steps"] == env.task.episode_length
    assert wall["xy_from_goal_mm"] >= 1e3 * min(box["high"][0], -box["low"][0]) - 1.0  # at (or past) an x wall
    assert wall["clipped_steps"] > 0.8 * wall["steps"]
    assert still["clipped_steps"] == 0 and still["xy_from_goal_mm"] < 1e3 * box["high"][0]
    start_height = env.task.reset_tcp_pose()[0][2] - env.task.goal_tcp_pose()[0][2]
    assert still["above_goal_mm"] == pytest.approx(1e3 * start_height, abs=2.0)  # held at the start


def _random_policy(tmp_path):
    from pakt_env.tasks import get_task
    from pakt_rl.agent.policy import Policy
    from pakt_rl.agent.transitions import ObservationFields
    from pakt_rl.training.setup import make_agent
    from tests.rl.helpers import TINY, train_config

    cfg = train_config(tmp_path, **TINY)
    torch.manual_seed(0)
    return Policy(make_agent(cfg), ObservationFields(get_task(cfg.task_name, cfg.task), pixels=False))


def test_value_is_the_ensemble_mean_at_the_actors_deterministic_action(tmp_path):
    policy = _random_policy(tmp_path)
    obs, _ = PaktEnv(task="peg", obs_mode="state").reset(seed=0)
    agent = policy.agent
    net_obs = agent.observation(policy.observe(obs).unsqueeze(0))
    with torch.no_grad():
        mu = torch.tanh(agent.actor.mean(agent.actor.body(agent.actor.features(net_obs))))
        expected = float(agent.critic(net_obs, mu).mean())
    assert policy.value(obs) == pytest.approx(expected, rel=1e-6)
    rng = torch.get_rng_state()
    policy.value(obs)
    assert torch.equal(torch.get_rng_state(), rng)  # no action was sampled
    with torch.no_grad():  # constant critics 0.2 and 0.6: the mean, not the minimum
        for head, bias in zip((q[-1] for q in agent.critic.critics), (0.2, 0.6), strict=True):
            head.weight.zero_()
            head.bias.fill_(bias)
    assert policy.value(obs) == pytest.approx(0.4, abs=1e-7)


def test_the_critics_value_each_rollouts_first_and_last_observation(tmp_path):
    env = PaktEnv(task="peg", obs_mode="state")
    critic = _random_policy(tmp_path)
    push_x = lambda obs, deterministic: np.array([1.0, 0, 0, 0, 0, 0])  # noqa: E731
    row = rollout_endings(push_x, env, 1, seed=3, critics={"random": critic})[0]
    obs, _ = env.reset(seed=3)
    assert row["value_start"]["random"] == pytest.approx(critic.value(obs), rel=1e-6)
    for _ in range(row["steps"]):
        obs, *_ = env.step(push_x(obs, True))
    assert row["value_end"]["random"] == pytest.approx(critic.value(obs), rel=1e-6)
    assert abs(row["value_end"]["random"] - row["value_start"]["random"]) > 1e-4  # two different states


def test_decoding_with_the_encoders_metadata_gives_back_the_state():
    from pakt_rl.agent.transitions import StateEncoder
    from pakt_rl.data.demo_file import decode_state

    env = PaktEnv(task="ram", obs_mode="state")
    obs, _ = env.reset(seed=4)
    obs, *_ = env.step(np.array([0.5, -0.3, 0.2, 0, 0, 0]))
    encoder = StateEncoder(env.task)
    decoded = encoder.decode(encoder(obs))
    np.testing.assert_array_equal(decoded, decode_state(encoder(obs), encoder.metadata()))
    np.testing.assert_allclose(decoded[:3], env.state.tcp_p, atol=1e-6)
    np.testing.assert_allclose(decoded, np.concatenate([obs["tcp_pose"], obs["tcp_vel"]]), atol=1e-6)


def test_buffer_visits_count_the_saved_states_near_each_point(tmp_path):
    from tensordict import TensorDict

    from pakt_rl.agent.buffers import RLPDBuffers
    from pakt_rl.agent.transitions import StateEncoder
    from pakt_rl.analysis.rollout_report import buffer_visits

    task = PaktEnv(task="peg", obs_mode="state").task
    encoder = StateEncoder(task)
    center = task.reset_tcp_pose()[0]
    positions = center + np.array([[0, 0, 0], [0.003, 0, 0], [0.0, 0.004, 0], [0.02, 0, 0]])
    observation = np.zeros((4, 12), np.float32)
    observation[:, :3] = (positions - encoder.center[:3]) / encoder.scale[:3]
    buffers = RLPDBuffers(10, 2, torch.Generator(), 0.5)  # saved as a run's checkpoint saves them
    buffers.online.extend(TensorDict({"observation": torch.from_numpy(observation),
                                      "intervention": torch.tensor([[True], [False], [True], [True]])},
                                     batch_size=[4]))
    buffers.save(tmp_path / "buffers")
    near_center, far_away = buffer_visits(tmp_path, task, np.stack([center, center + [0, 0, 0.1]]))
    assert near_center == {"states": 3, "intervened": pytest.approx(2 / 3)}  # 0, 3 and 4 mm; not 20 mm
    assert far_away == {"states": 0, "intervened": None}


def test_the_report_with_critics_writes_values_and_buffer_visits(tiny_run, tmp_path, capsys):
    import json

    from pakt_rl.analysis.rollout_report import buffer_visits, main

    checkpoint = str(tiny_run / "checkpoint")
    main(["--checkpoint", checkpoint, "--rollouts", "2", "--out", str(tmp_path / "r.json"),
          "--critics", f"A={checkpoint}", f"B={checkpoint}"])
    report = json.loads((tmp_path / "r.json").read_text())
    assert report["critics"] == {"A": checkpoint, "B": checkpoint} and len(report["rollouts"]) == 2
    task = PaktEnv(task="peg", obs_mode="state").task
    for row in report["rollouts"]:
        assert row["value_start"]["A"] == row["value_start"]["B"]  # the same critic twice
        assert row["buffer_near_end"]["A"] == row["buffer_near_end"]["B"]
        assert row["buffer_near_end"]["A"] == buffer_visits(checkpoint, task, np.array(row["end_tcp_p"]))[0]
    assert "V_A" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main(["--checkpoint", checkpoint, "--out", str(tmp_path / "x.json"), "--critics", "no-name-given"])

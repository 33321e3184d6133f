"""RLPD loss pieces, batch mixing, intervention storage, buffer save/resume, and a learning test."""

import io

import numpy as np
import pytest
import torch
from tensordict import TensorDict

from pakt_rl.agent.buffers import RLPDBuffers
from pakt_rl.agent.rlpd import RLPDAgent, RLPDConfig, td_target


def transitions(n, obs_dim=3, act_dim=2, intervention=None, seed=0):
    """``n`` consecutive steps of one episode (each next observation the following observation)."""
    g = torch.Generator().manual_seed(seed)
    states = torch.randn(n + 1, obs_dim, generator=g)
    return TensorDict({
        "observation": states[:-1],
        "action": torch.rand(n, act_dim, generator=g) * 2 - 1,
        "reward": torch.randint(0, 2, (n,), generator=g).float(),
        "terminated": torch.zeros(n, dtype=torch.bool),
        "truncated": torch.zeros(n, dtype=torch.bool),
        "intervention": torch.zeros(n, dtype=torch.bool) if intervention is None else intervention,
        ("next", "observation"): states[1:],
    }, batch_size=[n])


def test_td_target_uses_the_min_of_the_critics_and_stops_at_terminations():
    reward = torch.tensor([0.0, 1.0, 0.0])
    terminated = torch.tensor([False, True, False])
    next_q = torch.tensor([[1.0, 5.0, 2.0], [3.0, 4.0, -1.0]])
    log_prob = torch.tensor([0.5, 0.5, -2.0])
    y = td_target(reward, terminated, next_q, log_prob, alpha=0.1, gamma=0.9, entropy_backup=False)
    torch.testing.assert_close(y, torch.tensor([0.9 * 1.0, 1.0, 0.9 * -1.0]))
    y = td_target(reward, terminated, next_q, log_prob, alpha=0.1, gamma=0.9, entropy_backup=True)
    torch.testing.assert_close(y, torch.tensor([0.9 * (1.0 - 0.05), 1.0, 0.9 * (-1.0 + 0.2)]))


def test_actor_loss_reduces_critics_by_mean_or_min():
    torch.manual_seed(0)
    batch = transitions(8)
    for reduction in ("mean", "min"):
        agent = RLPDAgent(3, 2, RLPDConfig.load(hidden=(16,), actor_critic_reduction=reduction))
        torch.manual_seed(1)
        loss, log_prob, _ = agent.actor_loss(batch)
        torch.manual_seed(1)
        action, lp = agent.actor.sample(batch["observation"])
        q = agent.critic(batch["observation"], action)
        q = q.mean(0) if reduction == "mean" else q.min(0).values
        torch.testing.assert_close(loss, (agent.alpha * lp - q).mean())


def test_temperature_rises_when_entropy_is_below_target_and_falls_above():
    agent = RLPDAgent(3, 2, RLPDConfig.load(hidden=(16,)))
    assert agent.alpha.item() == pytest.approx(1e-2) and agent.target_entropy == -1.0
    for log_prob, direction in ((torch.full((8,), 5.0), 1), (torch.full((8,), -5.0), -1)):
        before = agent.log_alpha.item()
        agent.alpha_opt.zero_grad()
        agent.temperature_loss(log_prob).backward()
        agent.alpha_opt.step()
        assert np.sign(agent.log_alpha.item() - before) == direction


def test_update_keeps_critic_out_of_the_actor_step_and_polyak_averages_targets():
    torch.manual_seed(0)
    agent = RLPDAgent(3, 2, RLPDConfig.load(hidden=(16,)))
    batch = transitions(32)
    critic_before = [p.clone() for p in agent.critic.parameters()]
    target_before = [p.clone() for p in agent.target_critic.parameters()]
    calls, at_actor_step = [], {}
    actor_loss, actor_step = agent.actor_loss, agent.actor_opt.step

    def snapshot_then_actor_loss(*args, **kwargs):  # the critic as the critic updates left it
        at_actor_step["params"] = [p.detach().clone() for p in agent.critic.parameters()]
        at_actor_step["grads"] = [p.grad.clone() for p in agent.critic.parameters()]
        return actor_loss(*args, **kwargs)

    def check_then_actor_step(*args, **kwargs):  # after the actor's backward pass
        at_actor_step["grads_after_backward"] = [p.grad.clone() for p in agent.critic.parameters()]
        at_actor_step["actor_grads"] = [p.grad is not None for p in agent.actor.parameters()]
        return actor_step(*args, **kwargs)

    agent.actor_loss, agent.actor_opt.step = snapshot_then_actor_loss, check_then_actor_step
    agent.update(lambda: (calls.append(1), batch)[1])
    assert len(calls) == 2  # critic-to-actor ratio 2
    assert all(at_actor_step["actor_grads"])
    for g0, g1 in zip(at_actor_step["grads"], at_actor_step["grads_after_backward"]):
        assert torch.equal(g0, g1)  # the actor's loss put no gradient into the critic
    for p0, p in zip(at_actor_step["params"], agent.critic.parameters()):
        assert torch.equal(p0, p)  # nor did the actor or temperature step move it
    assert all(p.requires_grad for p in agent.critic.parameters())  # unfrozen again for the next update
    for t0, p, t in zip(target_before, agent.critic.parameters(), agent.target_critic.parameters()):
        torch.testing.assert_close(t, t0 + 0.005 * (p.detach() - t0))  # tau = 0.005
    assert any(not torch.equal(p0, p) for p0, p in zip(critic_before, agent.critic.parameters()))


def test_batches_are_exactly_half_demo_half_online_and_interventions_go_to_both():
    buffers = RLPDBuffers(1000, 256, torch.Generator().manual_seed(0), 0.5)
    demos = transitions(50, seed=1)
    buffers.add_demo(demos)
    flags = torch.zeros(40, dtype=torch.bool)
    flags[:10] = True
    online = transitions(40, intervention=flags, seed=2)
    buffers.add(online)
    assert len(buffers.online) == 40 and len(buffers.demo) == 60
    batch = buffers.sample()
    assert batch.batch_size == torch.Size([256]) and batch["from_demo"].sum() == 128

    def rows_of(part, source):  # the index in ``source`` of each observation of ``part``
        match = (part["observation"][:, None] == source["observation"][None]).all(-1)
        assert match.any(1).all(), "a sampled transition is in neither buffer"
        return match.float().argmax(1)

    # The online half draws from every online step, the demo half from the demonstrations and
    # the 10 intervened steps only (never an uncorrected policy step).
    online_rows = rows_of(batch[~batch["from_demo"]], online)
    demo_source = torch.cat([demos["observation"], online["observation"][:10]])
    demo_rows = rows_of(batch[batch["from_demo"]], {"observation": demo_source})
    assert len(set(online_rows.tolist())) > 30 and online_rows.max() >= 10
    assert (demo_rows >= 50).any() and (demo_rows < 50).any()  # both kinds of demo transition drawn
    sampled_demo = batch[batch["from_demo"]]
    assert torch.equal(sampled_demo["action"], torch.cat([demos["action"], online["action"][:10]])[demo_rows])


@pytest.mark.parametrize("frame_once", [False, True])
@pytest.mark.parametrize("scratch", [False, True])
def test_buffer_save_and_resume_are_equal(tmp_path, scratch, frame_once):
    g = torch.Generator().manual_seed(0)
    scratch_dir = str(tmp_path / "replay") if scratch else None
    buffers = RLPDBuffers(25, 8, g, 0.5, scratch_dir=scratch_dir, frame_once=frame_once)  # online wraps around
    buffers.add_demo(transitions(20, seed=1))
    buffers.add(transitions(30, intervention=torch.rand(30, generator=g) > 0.5, seed=2))
    buffers.save(tmp_path / "buffers")
    # Only the filled part is written, not the capacity.
    assert sum(f.stat().st_size for f in (tmp_path / "buffers").rglob("*") if f.is_file()) < 20_000
    g2 = torch.Generator().manual_seed(0)
    restored = RLPDBuffers(25, 8, g2, 0.5, scratch_dir=str(tmp_path / "replay2") if scratch else None,
                           frame_once=frame_once)
    restored.load(tmp_path / "buffers")
    more = transitions(3, seed=3)  # continues writing at the same slots
    buffers.add(more)
    restored.add(more)
    for a, b in ((buffers.demo, restored.demo), (buffers.online, restored.online)):
        assert len(a) == len(b) > 0
        assert (a[:] == b[:]).all()
    g.manual_seed(7), g2.manual_seed(7)  # the same generator state draws the same batch
    assert (buffers.sample() == restored.sample()).all()


def test_agent_checkpoint_round_trip_keeps_temperature_and_optimizers():
    agent = RLPDAgent(3, 2, RLPDConfig.load(hidden=(16,)))
    batch = transitions(16)
    for _ in range(3):
        agent.update(lambda: batch)
    buf = io.BytesIO()
    torch.save(agent.state_dict_full(), buf)  # as a checkpoint file would
    buf.seek(0)
    other = RLPDAgent(3, 2, RLPDConfig.load(hidden=(16,)))
    other.load_state_dict_full(torch.load(buf))
    assert other.gradient_steps == 3 and other.alpha.item() == agent.alpha.item()
    torch.manual_seed(5)
    a = agent.update(lambda: batch)
    torch.manual_seed(5)
    b = other.update(lambda: batch)
    assert a == b  # identical continuation: nothing was lost


def test_agent_learns_a_contextual_bandit():
    """Reward 1 - (a - 0.5 x)^2 per one-step episode: the policy must learn a = 0.5 x."""
    torch.manual_seed(0)
    agent = RLPDAgent(1, 1, RLPDConfig.load(hidden=(64, 64), lr=1e-3))
    g = torch.Generator().manual_seed(0)

    def batch(n=128):
        x = torch.rand(n, 1, generator=g) * 2 - 1
        a = torch.rand(n, 1, generator=g) * 2 - 1
        return TensorDict({
            "observation": x, "action": a, "reward": 1 - (a[:, 0] - 0.5 * x[:, 0]) ** 2,
            "terminated": torch.ones(n, dtype=torch.bool), ("next", "observation"): x,
        }, batch_size=[n])

    for _ in range(600):
        agent.update(batch)
    x = torch.linspace(-1, 1, 21)[:, None]
    greedy = agent.actor.act(x, deterministic=True)
    assert (greedy - 0.5 * x).abs().mean() < 0.1


def test_state_encoder_maps_the_reset_spread_to_order_one():
    from pakt_env.envs import PaktEnv
    from pakt_rl.agent.transitions import StateEncoder

    env = PaktEnv("peg", obs_mode="state")
    encode = StateEncoder(env.task)
    xs = []
    for seed in range(20):
        obs, _ = env.reset(seed=seed)
        xs.append(encode(obs))
    xs = np.array(xs)
    assert xs.shape == (20, 12) and xs.dtype == np.float32
    assert np.abs(xs[:, [0, 1, 3]]).max() <= 1.0 + 1e-4  # x, y, yaw within the reset ranges
    assert xs[:, [0, 1, 3]].std(axis=0).min() > 0.3  # and spread over them
    np.testing.assert_allclose(xs[:, 6:], 0.0, atol=1e-6)  # at rest


def test_the_default_critic_target_has_the_papers_entropy_term(monkeypatch):
    """Paper L_Q: y = r + gamma (1 - done) (min_i Qbar_i(o', a') - alpha log pi(a'|o'))."""
    agent = RLPDAgent(3, 2, RLPDConfig.load(hidden=(16,), gamma=0.9))
    assert agent.config.entropy_backup  # the default follows the paper, not HIL-SERL
    batch = transitions(4)
    log_prob = torch.tensor([-1.0, 0.5, 2.0, -3.0])
    monkeypatch.setattr(agent.actor, "sample", lambda obs: (torch.zeros(4, 2), log_prob))
    next_q = agent.target_critic(agent.observation(batch, next_=True), torch.zeros(4, 2)).detach()
    soft_v = next_q.min(0).values - agent.alpha.detach() * log_prob
    y = batch["reward"] + agent.config.reward_bias + agent.config.gamma * (1 - batch["terminated"].float()) * soft_v
    q = agent.critic(agent.observation(batch), batch["action"])
    expected = ((q - y) ** 2).mean(dim=1).sum()
    loss, _ = agent.critic_loss(batch)
    torch.testing.assert_close(loss, expected)


def test_the_lean_update_matches_its_straightforward_form():
    """The agent's update (explicit tanh-Gaussian sample, fused Adam, one-call Polyak averaging)
    gives the losses and parameters of the straightforward one (TorchRL's TanhNormal, Adam's
    per-parameter loop, per-parameter averaging) from the same weights, batches and noise."""
    from pakt_rl.bench import ReferenceAgent

    torch.manual_seed(0)
    lean = RLPDAgent(12, 6, RLPDConfig.load())
    reference = ReferenceAgent(12, 6, RLPDConfig.load())
    reference.load_state_dict(lean.state_dict())
    batches = [transitions(64, obs_dim=12, act_dim=6, seed=s) for s in range(8)]
    for agent in (lean, reference):
        agent.feed = iter(batches)
    for step in range(4):
        infos = []
        for agent in (lean, reference):
            torch.manual_seed(100 + step)  # the same noise draws for both
            infos.append(agent.update(lambda agent=agent: next(agent.feed)))
        for key in ("critic_loss", "actor_loss", "temperature", "entropy", "q_mean"):
            assert infos[0][key] == pytest.approx(infos[1][key], rel=1e-5, abs=1e-6), (step, key)
    # Adam divides by sqrt(v): a gradient near zero turns a rounding difference into part of an
    # lr-sized step (lr 3e-4) in single elements, so elements agree to lr / 6, parameters on average
    # to float rounding.
    for (name, a), b in zip(lean.state_dict().items(), reference.state_dict().values()):
        torch.testing.assert_close(a, b, rtol=0, atol=5e-5, msg=name)
        assert (a - b).abs().float().mean() < 1e-7, name

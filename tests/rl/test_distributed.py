"""Several acting processes, one learner (``mode=distributed``): two simulated actors on a local
Ray instance bound to 127.0.0.1 (TorchRL RayCollector), a small bounded budget."""

import pytest
import torch

pytest.importorskip("ray")

from pakt_rl.data.demos import load_demos  # noqa: E402
from pakt_rl.training.trainer import Trainer  # noqa: E402
from tests.rl.helpers import make_deterministic, train_config  # noqa: E402


def distributed_config(tmp_path, **kw):
    cfg = dict(obs="state", mode="distributed", actors=2, num_demos=1, max_env_steps=120, training_starts=20,
               eval_period=10**9, checkpoint_period=10**6, batch_size=16, buffer_capacity=500, publish_interval=10,
               progress=False)
    return train_config(tmp_path, **{**cfg, **kw})


def test_two_actors_feed_one_learner_and_take_its_weights(tmp_path):
    trainer = Trainer(distributed_config(tmp_path, interventions=False))  # every step is the policy's
    steps = trainer._acting().events()
    try:
        delivered = set()
        for _ in range(400):  # one actor may start faster than the other
            delivered.add(next(steps).actor)
            if delivered == {0, 1}:
                break
        assert delivered == {0, 1}  # both acting processes deliver
        target = make_deterministic(trainer.agent.actor)
        trainer.publish()
        after = {0: [], 1: []}  # each actor's actions after the push
        for _ in range(600):
            step = next(steps)
            after[step.actor].append(step.transition["action"][0])
            if min(len(a) for a in after.values()) >= 15:
                break
    finally:
        steps.close()
        trainer.close()
    # Steps in flight may use the old weights; after them every actor acts with the new policy.
    for actions in after.values():
        assert len(actions) >= 15 and all(torch.allclose(a, target, atol=1e-3) for a in actions[-5:])


def test_distributed_training_stores_every_actors_interventions_in_both_buffers(tmp_path):
    trainer = Trainer(distributed_config(tmp_path))
    seen = []  # (actor, intervened) of every step the learner took
    record = trainer._record

    def recorded(step, *args):
        seen.append((step.actor, bool(step.transition["intervention"][0])))
        return record(step, *args)

    trainer._record = recorded
    summary = trainer.run()
    trainer.close()
    online = trainer.buffers.online[:]
    corrective = online["intervention"]
    assert {actor for actor, intervened in seen[:120] if intervened} == {0, 1}  # both actors' operators took over
    assert summary["env_steps"] == 120 and len(online) == 120 and summary["gradient_steps"] > 0
    assert corrective.any() and trainer.counters["cumulative_interventions"] == int(corrective.sum())
    demos = len(load_demos(tmp_path / "demos.safetensors")["transitions"])
    assert len(trainer.buffers.demo) == demos + int(corrective.sum())
    with pytest.raises(ValueError, match="actors=2 needs mode=distributed"):
        distributed_config(tmp_path / "b", mode="async")

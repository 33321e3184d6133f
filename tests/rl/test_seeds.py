"""One seed tree per run: each purpose draws from its own branch, deterministically under the
run's seed, and a run's demonstrations, training episodes and evaluations start from different
resets."""

import pytest

from pakt_rl.seeds import PURPOSES, run_seed
from pakt_rl.training.trainer import Trainer
from tests.rl.helpers import TINY, train_config


def test_the_tree_is_deterministic_and_its_branches_do_not_collide():
    seeds = {(p, k): run_seed(0, p, k) for p in PURPOSES for k in range(200)}
    assert seeds == {(p, k): run_seed(0, p, k) for p in PURPOSES for k in range(200)}
    assert len(set(seeds.values())) == len(seeds)  # 1,400 draws, no two alike
    assert all(0 <= s < 2**31 for s in seeds.values())
    assert run_seed(0, "training", 0, 5) != run_seed(0, "training", 1, 5)  # acting processes differ
    assert run_seed(0, "final_evaluation") != run_seed(1, "final_evaluation")
    with pytest.raises(ValueError, match="unknown seed purpose 'trainng'"):
        run_seed(0, "trainng")


def test_demonstration_attempt_k_and_training_episode_k_start_from_different_resets(tmp_path):
    """With seed 0 they used to share their resets (both seeded by k alone)."""
    trainer = Trainer(train_config(tmp_path, **TINY))
    actor = trainer._local()
    starts = []
    for k in range(3):
        actor.episode = k
        train_obs, _ = actor.env.reset(seed=actor._episode_seed())
        demo_obs, _ = actor.env.reset(seed=run_seed(trainer.cfg.seed, "demonstrations", k))
        starts.append((train_obs["tcp_pose"].tolist(), demo_obs["tcp_pose"].tolist()))
    trainer.close()
    assert all(a != b for a, b in starts)

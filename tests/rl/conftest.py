import pytest


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory):
    """A finished tiny peg run (state observations, 160 env steps, with interventions): its folder."""
    from pakt_rl.training.trainer import Trainer
    from tests.rl.helpers import TINY, train_config

    out = tmp_path_factory.mktemp("tiny_run")
    Trainer(train_config(out, **TINY)).run()
    return out

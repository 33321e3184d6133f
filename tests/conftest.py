import numpy as np
import pytest

from pakt_env.robot import PandaModel, RobotParams


@pytest.fixture(scope="session")
def robot_params() -> RobotParams:
    return RobotParams.load()


@pytest.fixture(scope="session")
def model(robot_params) -> PandaModel:
    return PandaModel(robot_params)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(0)


def random_configuration(model: PandaModel, rng: np.random.Generator) -> np.ndarray:
    """A configuration inside the joint limits, away from them by 10%."""
    lo, hi = model.q_lower, model.q_upper
    margin = 0.1 * (hi - lo)
    return rng.uniform(lo + margin, hi - margin)


def pytest_sessionstart(session):
    """``.ci/run`` sets PAKT_TEST_INSTALLED=1: then the packages must come from the installed
    wheel, never from a source tree on ``sys.path`` (an editable install hides missing files)."""
    import os

    if os.environ.get("PAKT_TEST_INSTALLED"):
        import pakt_env
        import pakt_rl

        for module in (pakt_env, pakt_rl):
            if "site-packages" not in module.__file__:
                raise pytest.UsageError(f"{module.__name__} imported from {module.__file__}, not the installed wheel")

"""The errors contract: a PaktError is the user's input, the robot or a lost link and ends a
command line with one line (exit 2, or 75 for a lost link); anything else is a bug and keeps its
traceback."""

import numpy as np
import pytest

from pakt_env.errors import (
    EXIT_BAD_INPUT,
    EXIT_LINK_LOST,
    ConfigError,
    LinkError,
    MissingFileError,
    PaktError,
    RobotError,
    command_line,
)


def test_each_error_is_also_the_builtin_its_callers_expect():
    assert issubclass(ConfigError, ValueError) and issubclass(MissingFileError, FileNotFoundError)
    assert issubclass(LinkError, ConnectionError) and issubclass(RobotError, RuntimeError)
    assert all(issubclass(e, PaktError) for e in (ConfigError, MissingFileError, LinkError, RobotError))


@pytest.mark.parametrize(("error", "status"), [(ConfigError("bad value x"), EXIT_BAD_INPUT),
                                               (MissingFileError("no file y"), EXIT_BAD_INPUT),
                                               (RobotError("robot z faulted"), EXIT_BAD_INPUT),
                                               (LinkError("server gone"), EXIT_LINK_LOST)])
def test_a_pakt_error_ends_a_command_line_with_one_line(capsys, error, status):
    def main():
        raise error

    with pytest.raises(SystemExit) as stopped:
        command_line("pakt-x")(main)()
    assert stopped.value.code == status
    assert capsys.readouterr().err == f"pakt-x: error: {error}\n"


def test_any_other_exception_keeps_its_traceback():
    """numpy's ValueError is a bug here, not bad input: it propagates (a traceback), as does
    every other exception, through both the argparse and the Hydra wrappers."""
    def numpy_bug():
        np.zeros(3).reshape(2)

    with pytest.raises(ValueError, match="cannot reshape"):
        command_line("pakt-x")(numpy_bug)()
    pytest.importorskip("torchrl")
    from pakt_rl.cli import command

    with pytest.raises(ZeroDivisionError):
        command("pakt-x")(lambda cfg: 1 / 0)(None)
    with pytest.raises(ValueError, match="cannot reshape"):
        command("pakt-x")(lambda cfg: numpy_bug())(None)


def test_a_classifier_file_is_loaded_without_unpickling_code(tmp_path):
    """``classifier.pt`` loads with ``weights_only=True``: a file holding a pickled object (which
    a full unpickle would run) is refused by name, as is a missing one."""
    torch = pytest.importorskip("torch")
    from pakt_rl.agent.classifier import load_classifier

    with pytest.raises(MissingFileError, match="no classifier at"):
        load_classifier(tmp_path / "nope.pt")
    torch.save({"meta": {"image_size": 64, "threshold": 0.5}, "state": {}, "payload": np.random.default_rng(0)},
               tmp_path / "c.pt")
    with pytest.raises(ConfigError, match="is not a PAKT classifier"):
        load_classifier(tmp_path / "c.pt")

"""The errors PAKT raises on purpose, one root for all of them.

The command lines turn a :class:`PaktError` into one line on stderr (exit status 2, or 75 for a
:class:`LinkError`, after which the same command resumes) and leave every other exception, numpy's,
torch's and MuJoCo's included, as a traceback: those are bugs, not the user's input. Each class
also derives from the builtin a caller would expect (``ValueError`` for a bad value,
``FileNotFoundError`` for a missing file, ``ConnectionError`` for a lost link), so
``except ValueError`` keeps working.
"""

from __future__ import annotations

import functools
import sys
from collections.abc import Callable
from typing import NoReturn

EXIT_BAD_INPUT = 2  # what argparse and Hydra exit with for a bad command line
EXIT_LINK_LOST = 75  # EX_TEMPFAIL: the robot's control server or the other process went away; rerun to resume


class PaktError(Exception):
    """Root of every error PAKT raises on purpose."""


class ConfigError(PaktError, ValueError):
    """Bad input: a configuration value, an argument or a combination of them that cannot run."""


class MissingFileError(ConfigError, FileNotFoundError):
    """A file or folder the user named (checkpoint, demonstrations, keys, weights) is not there."""


class LinkError(PaktError, ConnectionError):
    """The robot's control server or the other training process went away; nothing streamed is
    lost and rerunning the same command resumes."""


class RobotError(PaktError, RuntimeError):
    """The robot, its control server or an input device refused or failed (a fault, a busy lease,
    a device that cannot be opened); the message says what to do."""


def exit_with(prog: str, err: PaktError) -> NoReturn:
    """End a command line on ``err``: ``<prog>: error: <message>`` on stderr, exit status 75 for a
    lost link, 2 otherwise."""
    print(f"{prog}: error: {err}", file=sys.stderr)
    sys.exit(EXIT_LINK_LOST if isinstance(err, LinkError) else EXIT_BAD_INPUT)


def command_line(prog: str) -> Callable[[Callable], Callable]:
    """Wrap an argparse ``main(argv)`` so that a :class:`PaktError` ends it with one line
    (:func:`exit_with`) and every other exception keeps its traceback."""
    def wrap(main: Callable) -> Callable:
        @functools.wraps(main)
        def run(*args, **kwargs):
            try:
                return main(*args, **kwargs)
            except PaktError as err:
                exit_with(prog, err)
        return run
    return wrap

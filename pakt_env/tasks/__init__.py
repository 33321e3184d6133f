"""The four PAKT insertion tasks and their registry."""

from collections.abc import Mapping
from typing import Any

from pakt_env.errors import ConfigError
from pakt_env.tasks.base import NEAR_MISS_LABELS, InsertionTask, TaskParams, TaskStatus
from pakt_env.tasks.busbar import BUSBAR
from pakt_env.tasks.limit_fixture import LIMIT_FIXTURE
from pakt_env.tasks.peg import PEG
from pakt_env.tasks.ram import RAM

TASKS: dict[str, InsertionTask] = {t.name: t for t in (PEG, RAM, LIMIT_FIXTURE, BUSBAR)}


def get_task(name: str, overrides: Mapping[str, Any] | None = None) -> InsertionTask:
    """The task called ``name`` with optional overrides of its ``conf/task`` parameters; an
    unknown name lists the valid ones."""
    try:
        task = TASKS[name]
    except KeyError:
        raise ConfigError(f"unknown task {name!r}; available: {', '.join(TASKS)}") from None
    return task.configured(overrides)


__all__ = ["NEAR_MISS_LABELS", "TASKS", "InsertionTask", "TaskParams", "TaskStatus", "get_task"]

"""The four PAKT insertion tasks and their registry."""

from pakt_env.tasks.base import NEAR_MISS_LABELS, InsertionTask, TaskStatus
from pakt_env.tasks.busbar import BUSBAR
from pakt_env.tasks.limit_fixture import LIMIT_FIXTURE
from pakt_env.tasks.peg import PEG
from pakt_env.tasks.ram import RAM

TASKS: dict[str, InsertionTask] = {t.name: t for t in (PEG, RAM, LIMIT_FIXTURE, BUSBAR)}


def get_task(name: str) -> InsertionTask:
    """The task called ``name``; an unknown name lists the valid ones."""
    try:
        return TASKS[name]
    except KeyError:
        raise ValueError(f"unknown task {name!r}; available: {', '.join(TASKS)}") from None


__all__ = ["NEAR_MISS_LABELS", "TASKS", "InsertionTask", "TaskStatus", "get_task"]

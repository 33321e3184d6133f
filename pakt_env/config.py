"""Load the YAML parameter files in ``conf/`` without Hydra.

``conf/`` is the single source of every parameter taken from the paper's tables; the Hydra CLIs
compose the same files. ``load_config("controller/pakt")`` returns the parsed mapping.
"""

from __future__ import annotations

from importlib import resources
from typing import Any

import yaml


def _group_dir(group: str):
    return resources.files("pakt_env.conf").joinpath(group)


def available(group: str) -> list[str]:
    """Names of the configs in a ``conf/`` group, e.g. ``available("task")``."""
    return sorted(
        p.name[: -len(".yaml")]
        for p in _group_dir(group).iterdir()
        if p.name.endswith(".yaml") and not p.name.startswith("_")
    )


def load_config(path: str) -> dict[str, Any]:
    """Parse ``conf/<group>/<name>.yaml``; an unknown name lists the valid ones."""
    group, _, name = path.rpartition("/")
    if not group:
        raise ValueError(f"config path must be '<group>/<name>', got {path!r}")
    resource = _group_dir(group).joinpath(f"{name}.yaml")
    if not resource.is_file():
        try:
            choices = ", ".join(available(group))
        except FileNotFoundError:
            raise ValueError(f"unknown config group {group!r}") from None
        raise ValueError(f"unknown {group} config {name!r}; available: {choices}")
    return yaml.safe_load(resource.read_text())

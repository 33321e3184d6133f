"""The configuration reference, generated from `conf/` at every docs build.

Each YAML file is one Hydra group option (`conf/<group>/<option>.yaml`) or a run configuration
(`conf/<name>.yaml`). A key's meaning is its comment: the one on its line, the comment lines
that continue it (indented past the key), or the comment block directly above it. A file's
description is the comment block at its top. Values come from `yaml.safe_load`, so the table
shows what Hydra composes, not what the comment says.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import yaml

# Keys every Hydra file may have, documented once here.
STANDARD_MEANINGS = {
    "defaults": "Hydra defaults list: the group options this file composes (override with group=option)",
}
# Groups that are reference data documented as a whole by their file's description.
DATA_GROUPS = ("paper",)

KEY_LINE = re.compile(r"^(?P<indent>\s*)(?P<key>[A-Za-z_][\w.]*|'[^']*'|\"[^\"]*\")\s*:(?P<rest>.*)$")


@dataclass
class ConfigFile:
    """One YAML file of `conf/`: its description and, per dotted key, the key's meaning."""

    path: Path
    description: str = ""
    meanings: dict[str, str] = field(default_factory=dict)
    values: dict = field(default_factory=dict)

    def leaves(self) -> list[tuple[str, object]]:
        """(dotted key, value) for every leaf; lists of scalars and empty maps are leaves."""
        out: list[tuple[str, object]] = []

        def walk(prefix: str, node: object) -> None:
            if isinstance(node, dict) and node:
                for key, value in node.items():
                    walk(f"{prefix}.{key}" if prefix else str(key), value)
            else:
                out.append((prefix, node))

        walk("", self.values)
        return out

    def meaning(self, dotted: str) -> str:
        """The key's own comment, else the nearest enclosing key's comment (a documented block)."""
        parts = dotted.split(".")
        for depth in range(len(parts), 0, -1):
            text = self.meanings.get(".".join(parts[:depth]))
            if text:
                return text
        return ""


def _comment(line: str) -> str:
    """The comment of a line (after an unquoted '#'), stripped; '' if none."""
    quote = None
    for i, char in enumerate(line):
        if char in "'\"":
            quote = None if quote == char else (quote or char)
        elif char == "#" and quote is None and (i == 0 or line[i - 1].isspace()):
            return line[i + 1 :].strip()
    return ""


def parse(path: Path) -> ConfigFile:
    """Read one YAML file's values and the comment that documents each key."""
    text = path.read_text()
    config = ConfigFile(path=path, values=yaml.safe_load(text) or {})
    header: list[str] = []
    pending: list[str] = []  # comment block above the next key
    stack: list[tuple[int, str]] = []  # (indent, key) of the enclosing keys
    last_key: tuple[int, str] | None = None  # (indent, dotted) of the key whose comment may continue
    seen_key = False
    for raw in text.splitlines():
        stripped = raw.strip()
        if not stripped:
            if not seen_key and pending:
                header.extend(pending)
                pending = []
            last_key = None
            pending = [] if seen_key else pending
            continue
        if stripped.startswith("#"):
            comment = stripped.lstrip("#").strip()
            column = len(raw) - len(raw.lstrip())
            if last_key is not None and column > last_key[0]:
                joined = config.meanings.get(last_key[1], "")
                config.meanings[last_key[1]] = f"{joined} {comment}".strip()
            elif comment.startswith("@package"):
                continue
            else:
                pending.append(comment)
                last_key = None
            continue
        match = KEY_LINE.match(raw.split("- ", 1)[-1] if stripped.startswith("- ") else raw)
        if stripped.startswith("- ") or match is None:
            last_key = None
            continue
        if not seen_key:
            header.extend(pending)
            pending = []
            seen_key = True
        indent = len(match["indent"])
        key = match["key"].strip("'\"")
        while stack and stack[-1][0] >= indent:
            stack.pop()
        dotted = ".".join([k for _, k in stack] + [key])
        stack.append((indent, key))
        own = _comment(match["rest"])
        text_parts = [*pending, own] if pending else [own]
        config.meanings[dotted] = " ".join(t for t in text_parts if t)
        pending = []
        last_key = (indent, dotted)
    config.description = " ".join(header)
    return config


def _cell(value: object) -> str:
    text = yaml.safe_dump(value, default_flow_style=True, width=10_000).strip()
    text = text.removesuffix("...").strip()
    return "`" + text.replace("|", "\\|") + "`"


def _text(markdown: str) -> str:
    """A comment as table or paragraph text: angle brackets shown, not taken for HTML."""
    return markdown.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def render(conf_dir: Path) -> tuple[str, list[str]]:
    """The reference page's Markdown and the keys that have no meaning (each a build warning)."""
    lines = [
        "# Configuration reference",
        "",
        "Generated from `conf/` when the site is built (`docs/hooks/config_reference.py`): every",
        "group and key with the default Hydra composes and the comment that documents it in the",
        "YAML file, the only place the default is written. Override any key on the command line",
        "(`group.key=value`, or `+task=<task>` for the required task); see",
        "[Configuration](../configuration.md) for how a value reaches the object that uses it.",
        "",
    ]
    missing: list[str] = []
    files = sorted(p for p in conf_dir.rglob("*.yaml"))
    runs = [p for p in files if p.parent == conf_dir]
    groups: dict[str, list[Path]] = {}
    for p in files:
        if p.parent != conf_dir:
            groups.setdefault(p.parent.relative_to(conf_dir).as_posix(), []).append(p)
    sections = [("Run configurations", [(p.stem, [p]) for p in runs])]
    sections.append(("Groups", sorted(groups.items())))
    for title, entries in sections:
        lines += [f"## {title}", ""]
        for name, paths in entries:
            if title == "Groups":
                options = ", ".join(f"`{p.stem}`" for p in paths)
                lines += [f"### `{name}`", "", f"Options: {options}.", ""]
            for path in paths:
                config = parse(path)
                heading = "####" if title == "Groups" else "###"
                label = f"{name}={path.stem}" if title == "Groups" else f"{path.name}"
                lines += [f"{heading} `{label}`", "", f"`conf/{path.relative_to(conf_dir).as_posix()}`"]
                if config.description:
                    lines += ["", _text(config.description)]
                lines += ["", "| key | default | meaning |", "|---|---|---|"]
                is_data = path.relative_to(conf_dir).parts[0] in DATA_GROUPS
                for dotted, value in config.leaves():
                    meaning = config.meaning(dotted) or STANDARD_MEANINGS.get(dotted, "")
                    if is_data and not meaning:
                        meaning = "see the description above"
                    if not meaning:
                        missing.append(f"conf/{path.relative_to(conf_dir).as_posix()}: {dotted}")
                    meaning = _text(meaning).replace("|", r"\|")
                    lines.append(f"| `{dotted}` | {_cell(value)} | {meaning} |")
                lines.append("")
    return "\n".join(lines) + "\n", missing

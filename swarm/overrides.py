"""``--set KEY=VALUE`` overrides by dotted TOML path."""

from __future__ import annotations

import tomllib
from typing import Any


class OverrideError(ValueError):
    """An override is malformed or names a path that cannot exist."""


def parse_value(text: str) -> Any:
    """A TOML value (``1.5``, ``[1, 2]``, ``true``, ``"paper"``); anything else is a bare string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def apply_override(doc: dict[str, Any], assignment: str) -> None:
    """Set ``a.b.c=VALUE`` in ``doc`` in place.

    Path parts that are integers index into arrays (0-based, e.g. ``agents.1.x0``); missing
    tables are created.
    """
    if "=" not in assignment:
        raise OverrideError(f"--set {assignment!r}: expected KEY=VALUE")
    path, text = assignment.split("=", 1)
    parts = [p for p in path.strip().split(".")]
    if not path.strip() or any(not p for p in parts):
        raise OverrideError(f"--set {assignment!r}: empty key")
    node: Any = doc
    for depth, part in enumerate(parts):
        last = depth == len(parts) - 1
        where = ".".join(parts[: depth + 1])
        if isinstance(node, list):
            if not part.isdigit() or int(part) >= len(node):
                raise OverrideError(f"--set {path}: {where!r} is not an index of an array of {len(node)}")
            if last:
                node[int(part)] = parse_value(text)
            else:
                node = node[int(part)]
        elif isinstance(node, dict):
            if last:
                node[part] = parse_value(text)
            else:
                node = node.setdefault(part, {})
        else:
            raise OverrideError(f"--set {path}: {'.'.join(parts[:depth])!r} is a value, not a table")

"""Where in a spec a problem is: a field's path (``task.obstacles[2].ball``) and problems
listed by line, each on one printable line. Free of YAML (:mod:`.yaml_reader` reads the
files), so the spec's models, messages and canonical form import it without PyYAML, which is
imported only when a YAML text is read or written."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class _Key:
    """A mapping key that is not a string (``1: x``), kept apart from list indices in paths."""

    value: Any

    def __str__(self) -> str:
        return str(self.value)


def path_part(key: Any) -> Any:
    return key if isinstance(key, str) else _Key(key)


def path_str(loc: tuple[Any, ...]) -> str:
    """``("task", "obstacles", 2, "ball")`` -> ``task.obstacles[2].ball``."""
    out = ""
    for part in loc:
        if isinstance(part, int) and not isinstance(part, bool):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


def _printable(text: str) -> str:
    """Escape control characters (a key named '\\x1e' must not break the output's lines)."""
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else ascii(c)[1:-1] for c in text)


def by_line(
    problems: list[tuple[str, int | None, str, str]],
) -> list[tuple[str, int | None, str, str]]:
    """Problems in the order of their lines (stable), each on one printable line."""
    tidy = [(f, line, _printable(field), _printable(msg)) for f, line, field, msg in problems]
    return sorted(tidy, key=lambda p: p[1] or 0)

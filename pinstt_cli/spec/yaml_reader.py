"""Reading a spec file's YAML safely, with the line of every field.

Plain data only (PyYAML's safe loader), one document, bounded size, no duplicate keys, no alias
bombs or recursive aliases; every problem is a :class:`~pinstt_cli.errors.SpecError` naming
the file and the line. Used by :func:`pinstt_cli.spec.load_spec`.

Two loaders, one answer. PyYAML's pure-Python scanner and composer took most of a warm batch
worker's ``load_spec`` (2-7 ms a spec); libyaml's (``yaml.cyaml.CParser``, C, shipped with
PyYAML's wheels) composes the same nodes, their marks holding the same lines, about five times
faster, and the same resolvers (pinstt's YAML 1.2 float rule too) and safe constructor build
the data from them. The two scanners differ on some texts (libyaml accepts tabs after an
indicator, a complex key ``?`` in a flow sequence, ``|8#``, nesting to depth 1000; it reads
an empty ``!`` tag as '' where PyYAML reads null), so the C path is taken only for texts of
printable ASCII and line feeds without ``?``, ``!`` or a ``#`` glued to what precedes it,
nested at most 64 deep; what it refuses in any way (a syntax error, a duplicate key, an alias
bomb, not a mapping) is read again by the pure-Python loader, which gives the message,
exactly as before. tests/test_yaml_reader.py checks that both give the same data and lines or
the same refusal over every YAML file of the repository, the benchmark's generated specs and
texts hypothesis makes.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

from ..errors import SpecError
from .field_paths import by_line, path_part, path_str

MAX_SPEC_BYTES = 1_000_000  # a spec is a few kB; refuse anything larger before parsing
MAX_YAML_NODES = 100_000  # after alias expansion: defeats "billion laughs" bombs

Lines = dict[tuple[Any, ...], int]
Problem = tuple[str, int | None, str, str]


class _Loader(yaml.SafeLoader):
    """PyYAML's safe loader (no Python objects); pinstt adds its own node checks.

    One YAML 1.2 rule is added: ``1e-3`` (an exponent without a dot) is a number, not the
    string PyYAML's YAML 1.1 rules would make of it.
    """

    def construct_object(self, node: yaml.Node, deep: bool = False) -> Any:
        """A value its explicit tag cannot make (``!!float xyz``, ``!!timestamp 2001-99-99``)
        is a refusal at its line, not a ValueError out of PyYAML's constructor."""
        try:
            return super().construct_object(node, deep=deep)
        except (ValueError, OverflowError) as exc:
            tag = str(node.tag).replace("tag:yaml.org,2002:", "!!")
            raise yaml.constructor.ConstructorError(
                None, None, f"{tag} cannot be made of {node.value!r} ({exc})", node.start_mark
            ) from None


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)


# where libyaml's C scanner and PyYAML's differ (found by tests/test_yaml_reader.py's
# comparison): anything but printable ASCII and line feeds (tabs, carriage returns, a BOM,
# NEL ...), '?' (libyaml takes a complex key in places PyYAML refuses) and a '#' right after
# something ('|8#' opens a block scalar for libyaml only)
_NOT_PLAIN = re.compile(r"[^\n\x20-\x7e]|[?!]|[^ \n]#")
_C_MAX_DEPTH = 64  # far below where the pure-Python composer's recursion gives up (~490)


def _c_loader(text: str) -> yaml.SafeLoader | None:
    """libyaml's parser and composer (C) with the resolvers and constructor of
    :class:`_Loader`, or None where the C path is not taken (no libyaml, or a text whose
    characters are not all printable ASCII and line feeds: tabs, carriage returns, a BOM,
    NEL and other characters are where libyaml and PyYAML's scanner differ, so such texts
    are read by PyYAML's as before)."""
    if _CLoader is None or _NOT_PLAIN.search(text) is not None:
        return None
    return _CLoader(text)


if getattr(yaml, "__with_libyaml__", False):

    class _CLoader(yaml.cyaml.CParser, yaml.constructor.SafeConstructor, yaml.resolver.Resolver):
        """:class:`_Loader` with libyaml's scanner, parser and composer: the same implicit
        resolvers (the YAML 1.2 float rule included) and the same safe constructor, the
        nodes' marks holding the same lines."""

        yaml_implicit_resolvers = _Loader.yaml_implicit_resolvers
        yaml_path_resolvers = _Loader.yaml_path_resolvers
        yaml_constructors = _Loader.yaml_constructors
        yaml_multi_constructors = _Loader.yaml_multi_constructors

        def __init__(self, stream: str) -> None:
            yaml.cyaml.CParser.__init__(self, stream)
            yaml.constructor.SafeConstructor.__init__(self)
            yaml.resolver.Resolver.__init__(self)

else:  # pragma: no cover - PyYAML built without libyaml
    _CLoader = None


def _depth(node: yaml.Node) -> int:
    """How deeply ``node``'s collections nest (aliases followed once each)."""
    deepest, seen = 0, set()
    stack = [(node, 1)]
    while stack:
        cur, d = stack.pop()
        if id(cur) in seen or d > _C_MAX_DEPTH + 1:
            deepest = max(deepest, d)
            continue
        seen.add(id(cur))
        deepest = max(deepest, d)
        if isinstance(cur, yaml.MappingNode):
            stack.extend((n, d + 1) for kv in cur.value for n in kv)
        elif isinstance(cur, yaml.SequenceNode):
            stack.extend((n, d + 1) for n in cur.value)
    return deepest


def _problem(source: str, node: yaml.Node | None, field: str, message: str) -> SpecError:
    line = node.start_mark.line + 1 if node is not None else None
    return SpecError([(source, line, field, message)])


def _check_size(node: yaml.Node, source: str) -> None:
    """Reject alias bombs ("billion laughs") and recursive aliases before constructing.

    Counts the size of the document with every alias expanded (memoized per node, so the
    count itself is cheap) and refuses more than MAX_YAML_NODES; a node that contains itself
    (``a: &x [*x]``) would expand forever and is refused too.
    """
    sizes: dict[int, int] = {}
    active: set[int] = set()  # nodes on the current depth-first path
    stack: list[tuple[yaml.Node, bool]] = [(node, False)]
    while stack:  # iterative post-order
        cur, done = stack.pop()
        if id(cur) in sizes:
            continue
        children: list[yaml.Node] = []
        if isinstance(cur, yaml.MappingNode):
            children = [n for kv in cur.value for n in kv]
        elif isinstance(cur, yaml.SequenceNode):
            children = list(cur.value)
        if not done:
            if id(cur) in active:
                raise _problem(source, cur, "", "YAML alias refers to itself (a recursive anchor)")
            active.add(id(cur))
            stack.append((cur, True))
            for c in children:
                if id(c) in active:
                    raise _problem(
                        source, c, "", "YAML alias refers to itself (a recursive anchor)"
                    )
                if id(c) not in sizes:
                    stack.append((c, False))
            continue
        active.discard(id(cur))
        size = 1 + sum(sizes.get(id(c), 1) for c in children)
        if size > MAX_YAML_NODES:
            raise _problem(
                source,
                cur,
                "",
                f"YAML expands to too many nodes (> {MAX_YAML_NODES}); anchors and aliases "
                "are nested too deeply (an alias bomb?)",
            )
        sizes[id(cur)] = size


def _key_value(loader: yaml.SafeLoader, key: yaml.Node) -> Any:
    """The Python value of a scalar mapping key, as the constructor will build it."""
    try:
        value = loader.construct_object(key, deep=True)
        hash(value)
    except Exception:  # noqa: BLE001 - fall back to the raw text; construction reports it
        return key.value
    return value


def _line_map(node: yaml.Node, source: str, loader: yaml.SafeLoader) -> dict[tuple[Any, ...], int]:
    """Map each field path (keys and list indices) to the 1-based line where it is written.

    Raises SpecError listing every duplicate key (YAML forbids them; PyYAML would silently
    keep the last one).
    """
    lines: dict[tuple[Any, ...], int] = {(): node.start_mark.line + 1}
    duplicates: list[tuple[str, int | None, str, str]] = []
    stack: list[tuple[yaml.Node, tuple[Any, ...], int]] = [(node, (), 0)]
    while stack:
        cur, path, depth = stack.pop()
        if depth > 64:
            continue
        if isinstance(cur, yaml.MappingNode):
            for key, value in cur.value:
                if isinstance(key, yaml.ScalarNode):
                    p = (*path, path_part(_key_value(loader, key)))
                    if p in lines:
                        duplicates.append(
                            (
                                source,
                                key.start_mark.line + 1,
                                path_str(p),
                                f"duplicate key (first defined on line {lines[p]})",
                            )
                        )
                        continue
                    lines[p] = key.start_mark.line + 1
                    stack.append((value, p, depth + 1))
        elif isinstance(cur, yaml.SequenceNode):
            for i, item in enumerate(cur.value):
                p = (*path, i)
                lines[p] = item.start_mark.line + 1
                stack.append((item, p, depth + 1))
    if duplicates:
        raise SpecError(by_line(duplicates))
    return lines


def read_spec_text(path: Path) -> str:
    """The text of a spec file: refuses missing files, folders, huge, binary and non-UTF-8 files."""
    src = str(path)
    if not path.exists():
        raise SpecError([(src, None, "", "no such file")])
    if path.is_dir():
        raise SpecError([(src, None, "", "is a directory, not a spec file")])
    try:
        size = path.stat().st_size
        if size > MAX_SPEC_BYTES:
            raise SpecError(
                [(src, None, "", f"file is too large for a spec ({size} bytes > {MAX_SPEC_BYTES})")]
            )
        with path.open("rb") as fh:  # read at most the limit, even if the file grows meanwhile
            raw = fh.read(MAX_SPEC_BYTES + 1)
    except OSError as exc:
        raise SpecError([(src, None, "", f"cannot read: {exc.strerror or exc}")]) from None
    if len(raw) > MAX_SPEC_BYTES:
        raise SpecError(
            [(src, None, "", f"file is too large for a spec (> {MAX_SPEC_BYTES} bytes)")]
        )
    if b"\x00" in raw:
        line = raw[: raw.index(b"\x00")].count(b"\n") + 1
        raise SpecError([(src, line, "", "is a binary file (a NUL byte), not a YAML spec")])
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise SpecError([(src, line, "", "is not UTF-8 text")]) from None


def _yaml_problem(exc: yaml.MarkedYAMLError, text: str) -> tuple[int | None, str]:
    """The line and a readable message of a YAML syntax error."""
    mark = exc.problem_mark or exc.context_mark
    line = mark.line + 1 if mark is not None else None
    problem = str(exc.problem or exc.context or "invalid YAML")
    if problem.startswith("but found another document"):
        return line, "a spec is a single YAML document, but a second one ('---') starts here"
    if problem.startswith("could not determine a constructor for the tag"):
        tag = problem.rsplit(" ", 1)[-1].strip("'").replace("tag:yaml.org,2002:", "!!")
        return line, f"YAML tag {tag} is not allowed: a spec holds plain data only"
    rows = text.splitlines()
    row = rows[mark.line] if mark is not None and mark.line < len(rows) else ""
    if "'\\t'" in problem or "\t" in row[: len(row) - len(row.lstrip())]:
        problem += " (tabs cannot indent YAML; use spaces)"
    ctx = exc.context_mark
    if exc.context and ctx is not None and mark is not None and ctx.line != mark.line:
        problem += f" ({exc.context} that starts on line {ctx.line + 1})"
    return line, f"invalid YAML: {problem}"


def parse_yaml(text: str, source: str) -> tuple[Any, dict[tuple[Any, ...], int]]:
    """Parse one YAML document safely; return (data, line map).

    libyaml's C parser composes the document when it can (:func:`_c_loader`), about five times
    faster than PyYAML's pure-Python loader; whatever it refuses or cannot read (any error,
    a duplicate key, an alias bomb, collections nested deeper than :data:`_C_MAX_DEPTH`) is
    read again by the pure-Python loader, so every message is exactly what it was; on the
    texts the C path takes, tests/test_yaml_reader.py finds both loaders accepting the same
    texts with the same data and lines."""
    loader = _c_loader(text)
    if loader is not None:
        try:
            node = loader.get_single_node()
            if node is not None and _depth(node) <= _C_MAX_DEPTH:
                _check_size(node, source)
                lines = _line_map(node, source, loader)
                data = loader.construct_document(node)
                if isinstance(data, dict):
                    return data, lines
        except Exception:  # noqa: BLE001, S110 - read again below, where it is reported
            pass
        finally:
            loader.dispose()
    return parse_yaml_python(text, source)


def parse_yaml_python(text: str, source: str) -> tuple[Any, dict[tuple[Any, ...], int]]:
    """:func:`parse_yaml` with PyYAML's pure-Python loader alone (every message's source)."""
    try:
        loader = _Loader(text)
        try:
            node = loader.get_single_node()
            if node is None:
                raise SpecError(
                    [(source, None, "", "is empty (a spec needs at least 'task' and 'system')")]
                )
            _check_size(node, source)
            lines = _line_map(node, source, loader)
            data = loader.construct_document(node)
        finally:
            loader.dispose()
    except yaml.MarkedYAMLError as exc:
        line, message = _yaml_problem(exc, text)
        raise SpecError([(source, line, "", message)]) from None
    except yaml.reader.ReaderError as exc:  # a character YAML does not allow, e.g. U+0001
        line = text[: exc.position].count("\n") + 1
        char = exc.character if isinstance(exc.character, str) else chr(exc.character)
        message = f"invalid YAML: the character U+{ord(char):04X} is not allowed in YAML text"
        raise SpecError([(source, line, "", message)]) from None
    except yaml.YAMLError as exc:
        message = " ".join(str(exc).split())
        raise SpecError([(source, None, "", f"invalid YAML: {message}")]) from None
    except RecursionError:
        raise SpecError([(source, None, "", "invalid YAML: nested too deeply")]) from None
    if not isinstance(data, dict):
        kind = type(data).__name__ if data is not None else "nothing"
        raise SpecError([(source, 1, "", f"a spec must be a YAML mapping (got {kind})")])
    return data, lines

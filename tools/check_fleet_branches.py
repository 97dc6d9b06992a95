"""Count the package's branches on "is this a fleet" (``make lint``): at most MAX_BRANCHES.

A robot is a fleet of one: every stage runs one code path over A >= 1 agents, and the choice
between a one-robot form and a fleet form is made only at the few boundaries where what a user
sees differs (docs/architecture.md, "One path for A >= 1 agents"). This check keeps it so.

The rule, on the abstract syntax tree of every module under ``pinstt_cli/`` (docstrings,
comments, imports and annotations are not code that branches, and are not counted):

A *branch* is a choice construct: an ``if`` / ``elif`` statement, a conditional expression
(``a if test else b``), a ``while``, an ``if`` of a comprehension, or a ``match`` statement
(its subject and its guards). A branch is *on "is this a fleet"* when its test (or the match's
subject or a guard) contains any of:

- the name or attribute ``is_fleet``;
- ``isinstance(x, C)`` or ``type(x) is C`` naming one of the classes that come in a one-robot
  and a fleet kind (``Tube``, ``Certificate``, ``Rollouts``, ``RolloutLog`` and any class whose
  name starts with ``Fleet``);
- an expression named ``agents``, ``agent_names`` or ``agent_tubes`` (a name, an attribute, or
  the key ``"agents"`` of a mapping: ``d["agents"]``, ``d.get("agents")``, ``"agents" in d``)
  compared with ``None`` or tested for truth (alone, under ``not``, or in ``and`` / ``or``);
- a count of agents compared with the constants 1 or 2: ``n_agents``, ``agent_count``,
  ``n_agent``, ``A``, or ``len(x)`` of an expression that reads one named ``agents``,
  ``agent_names``, ``agent_tubes``, ``agent_specs``, ``tubes``, ``per_agent``,
  ``agent_rollouts``, ``certs``, ``trainers``, ``specs`` or ``subs`` (the collections with one
  entry per agent).

Not counted: an optional field's form (None-propagation), a conditional expression whose test
is ``x is None`` or ``x is not None``, one of whose arms is a constant (``None``, ``""``, ``0``,
``()``) and whose other arm reads ``x`` (``None if x is None else list(x)``,
``"" if names is None else f", {len(names)} agents"``): it writes a value where there is one and
chooses no path.

Not counted either: a refusal, an ``if`` with no ``else`` whose body only raises (an input
that is refused, e.g. a fleet's checkpoint whose spec has no agents): it picks no path. The
refusals are listed apart, so that they stay in view.

Each branch is counted once (one line), however many of these its test holds. A module may name
a branch a boundary with the comment ``# fleet boundary: <why>`` on its line; the comment does
not exempt it from the count, it documents it in the listing.

Usage: python tools/check_fleet_branches.py [--max N] [--list] [PATH ...]
(default: pinstt_cli/, --max MAX_BRANCHES: the count when the last branch went; issue 23
asks for 5). Prints the count; every branch found with its line (and
the refusals) with --list or when there are more than N, and exits 1 then.
"""

from __future__ import annotations

import ast
import functools
import sys
from pathlib import Path

MAX_BRANCHES = 5  # issue 23 asks for 5; 35 when this check was written
TWO_KINDS = {"Tube", "Certificate", "Rollouts", "RolloutLog"}
AGENT_NAMES = {"agents", "agent_names", "agent_tubes"}
COUNTS = {"n_agents", "agent_count", "n_agent", "A"}
COUNTED = AGENT_NAMES | {"agent_specs", "tubes", "per_agent", "agent_rollouts", "certs",
                         "trainers", "specs", "subs"}  # fmt: skip


def _ident(node: ast.AST) -> str | None:
    """The final name of an expression: ``x`` of ``a.b.x``, of ``d["x"]``, of ``d.get("x")``."""
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        return node.attr
    if isinstance(node, ast.Subscript) and isinstance(node.slice, ast.Constant):
        return str(node.slice.value)
    f = getattr(node, "func", None)
    if isinstance(f, ast.Attribute) and f.attr == "get" and node.args:  # d.get("key")
        return str(node.args[0].value) if isinstance(node.args[0], ast.Constant) else None
    return None


def _two_kind_class(node: ast.AST) -> bool:
    names = node.elts if isinstance(node, ast.Tuple) else [node]
    for n in names:
        name = _ident(n)
        if name and (name in TWO_KINDS or name.startswith("Fleet")):
            return True
    return False


def _is_none(node: ast.AST) -> bool:
    return isinstance(node, ast.Constant) and node.value is None


def _is_one_or_two(node: ast.AST) -> bool:
    return isinstance(node, ast.Constant) and type(node.value) is int and node.value in (1, 2)


def _counts_agents(node: ast.AST) -> bool:
    if _ident(node) in COUNTS:
        return True
    return (
        isinstance(node, ast.Call)
        and isinstance(node.func, ast.Name)
        and node.func.id == "len"
        and len(node.args) == 1
        and any(_ident(x) in COUNTED for x in ast.walk(node.args[0]))
    )


def _truth_tested(test: ast.AST) -> list[ast.AST]:
    """The operands a test takes the truth of: itself, under ``not``, in ``and`` / ``or``."""
    if isinstance(test, ast.BoolOp):
        return [x for v in test.values for x in _truth_tested(v)]
    if isinstance(test, ast.UnaryOp) and isinstance(test.op, ast.Not):
        return _truth_tested(test.operand)
    return [test]


def _compares_fleet(a: ast.AST, op: ast.cmpop, b: ast.AST) -> bool:
    """Whether one comparison ``a op b`` asks "is this a fleet"."""
    if isinstance(op, ast.Is | ast.IsNot | ast.Eq | ast.NotEq) and (
        (_is_none(b) and _ident(a) in AGENT_NAMES) or (_is_none(a) and _ident(b) in AGENT_NAMES)
    ):
        return True
    if isinstance(op, ast.Is | ast.IsNot) and _two_kind_class(b):  # type(x) is FleetTube
        return isinstance(a, ast.Call) and getattr(a.func, "id", None) == "type"
    if isinstance(op, ast.In | ast.NotIn) and isinstance(a, ast.Constant):  # "agents" in d
        return a.value in AGENT_NAMES
    return (_counts_agents(a) and _is_one_or_two(b)) or (_counts_agents(b) and _is_one_or_two(a))


def asks_fleet(test: ast.AST) -> bool:
    """Whether a branch's test asks "is this a fleet" (the rule of the module docstring)."""
    if any(_ident(x) in AGENT_NAMES for x in _truth_tested(test)):
        return True
    for sub in ast.walk(test):
        if _ident(sub) == "is_fleet":
            return True
        if (
            isinstance(sub, ast.Call)
            and getattr(sub.func, "id", None) == "isinstance"
            and len(sub.args) == 2
            and _two_kind_class(sub.args[1])
        ):
            return True
        if isinstance(sub, ast.Compare):
            sides = [sub.left, *sub.comparators]
            if any(
                _compares_fleet(a, op, b)
                for op, a, b in zip(sub.ops, sides, sides[1:], strict=False)
            ):
                return True
    return False


def _none_propagation(node: ast.AST) -> bool:
    """``None if x is None else f(x)`` and the like (see the module docstring)."""
    if not isinstance(node, ast.IfExp) or not isinstance(node.test, ast.Compare):
        return False
    cmp = node.test
    if len(cmp.ops) != 1 or not isinstance(cmp.ops[0], ast.Is | ast.IsNot):
        return False
    if not _is_none(cmp.comparators[0]):
        return False
    name = _ident(cmp.left)
    arms = (node.body, node.orelse)
    const = [isinstance(a, ast.Constant) and a.value in (None, "", 0) or (
        isinstance(a, ast.Tuple) and not a.elts) for a in arms]  # fmt: skip
    if sum(const) != 1:
        return False
    other = arms[const.index(False)]
    return name is not None and any(_ident(n) == name for n in ast.walk(other))


def _refusal(node: ast.AST) -> bool:
    """An ``if`` with no ``else`` whose body only raises (see the module docstring)."""
    return (
        isinstance(node, ast.If)
        and not node.orelse
        and all(isinstance(b, ast.Raise) for b in node.body)
    )


def _tests(node: ast.AST) -> list[ast.AST]:
    """The tests of a choice construct (none for other nodes)."""
    if isinstance(node, ast.If | ast.IfExp | ast.While):
        return [node.test]
    if isinstance(node, ast.comprehension):
        return list(node.ifs)
    if isinstance(node, ast.Match):
        return [node.subject] + [c.guard for c in node.cases if c.guard is not None]
    return []


def fleet_branches(
    source: str, filename: str = "<module>", refusals: bool = False
) -> list[tuple[int, str]]:
    """(line, text) of every branch on "is this a fleet" in ``source`` (``refusals``: the
    refusals on it instead, which are not counted)."""
    return list(_fleet_branches(source, filename, refusals))


_CHOICES = (ast.If, ast.IfExp, ast.While, ast.comprehension, ast.Match)  # what _tests reads


@functools.lru_cache(maxsize=1024)
def _fleet_branches(source: str, filename: str, refusals: bool) -> tuple[tuple[int, str], ...]:
    """:func:`fleet_branches`, kept per source text (tests run the check on the package more
    than once in a process; a module parsed once)."""
    tree = ast.parse(source, filename)
    lines = source.splitlines()
    out = []
    for node in ast.walk(tree):
        if not isinstance(node, _CHOICES):  # no tests: neither a branch nor a refusal
            continue
        if _none_propagation(node) or _refusal(node) != refusals:
            continue
        if any(asks_fleet(t) for t in _tests(node)):
            line = getattr(node, "lineno", None) or node.target.lineno  # comprehension: target
            out.append((line, lines[line - 1].strip()))
    return tuple(sorted(set(out)))


def main(argv: list[str]) -> int:
    limit = MAX_BRANCHES
    if "--max" in argv:
        k = argv.index("--max")
        limit = int(argv[k + 1])
        argv = argv[:k] + argv[k + 2 :]
    listing = "--list" in argv
    argv = [a for a in argv if a != "--list"]
    roots = [Path(p) for p in argv] or [Path("pinstt_cli")]
    files = sorted(f for r in roots for f in ([r] if r.is_file() else r.rglob("*.py")))
    found = [(f, line, text) for f in files for line, text in fleet_branches(f.read_text(), str(f))]
    if listing or len(found) > limit:
        for f, line, text in found:
            print(f"{f}:{line}: {text}")
    if listing:
        for f in files:
            for line, text in fleet_branches(f.read_text(), str(f), refusals=True):
                print(f"{f}:{line}: (a refusal, not counted) {text}")
    verdict = "ok" if len(found) <= limit else "too many"
    print(f'{len(found)} branches on "is this a fleet" (at most {limit}): {verdict}')
    return 0 if len(found) <= limit else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

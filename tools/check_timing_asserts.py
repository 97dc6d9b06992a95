"""Refuse tests that assert a wall-clock time (``make lint``).

A test that asserts how long something took fails on a loaded machine (one did: a sealed door
took 3.02 s against a 3 s limit while CI ran beside it). Budgets in tests are counted in work
(cells, pieces, epochs); time targets live in ``benchmarks/``. This check walks every
``tests/*.py`` and reports each ``assert`` (or ``pytest.fail``-free comparison inside one) that
orders a measured duration against a bound: a comparison with ``<``, ``<=``, ``>`` or ``>=``
one side of which reads a clock (``time.perf_counter()``, ``time.monotonic()``, ``time.time()``,
``time.process_time()``) or a name or attribute that holds a duration (``elapsed``, ``wall``,
``duration``, ``took``, ``waited``, ``*_time_s``, ``elapsed_s`` ...), unless the other side is
the constant 0 (``elapsed_s >= 0`` checks a record, not a speed).

Usage: python tools/check_timing_asserts.py [PATH ...]   (default: tests/); exit 1 when any.
"""

from __future__ import annotations

import ast
import re
import sys
from pathlib import Path

CLOCKS = {"perf_counter", "monotonic", "time", "process_time", "perf_counter_ns", "monotonic_ns"}
DURATION = re.compile(r"(^|_)(elapsed|wall|duration|took|waited|seconds)(_|$)|_time_s$|^time_s$")
ORDER = (ast.Lt, ast.LtE, ast.Gt, ast.GtE)


def _reads_time(node: ast.AST) -> bool:
    """Whether an expression reads a clock or a duration-named value."""
    for sub in ast.walk(node):
        if isinstance(sub, ast.Call):
            f = sub.func
            name = f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", "")
            base = getattr(getattr(f, "value", None), "id", None)
            if name in CLOCKS and (base == "time" or isinstance(f, ast.Name)):
                return True
        ident = sub.attr if isinstance(sub, ast.Attribute) else getattr(sub, "id", None)
        if isinstance(sub, ast.Attribute | ast.Name) and ident and DURATION.search(ident):
            return True
    return False


def _is_zero(node: ast.AST) -> bool:
    return isinstance(node, ast.Constant) and node.value in (0, 0.0)


def timing_asserts(source: str, filename: str = "<test>") -> list[tuple[int, str]]:
    """(line, text) of every assertion in ``source`` that orders a duration against a bound."""
    tree = ast.parse(source, filename)
    out = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.Assert):
            continue
        for cmp in (n for n in ast.walk(node.test) if isinstance(n, ast.Compare)):
            sides = [cmp.left, *cmp.comparators]
            for op, a, b in zip(cmp.ops, sides, sides[1:], strict=False):
                if not isinstance(op, ORDER):
                    continue
                if (_reads_time(a) and not _is_zero(b)) or (_reads_time(b) and not _is_zero(a)):
                    out.append((node.lineno, ast.get_source_segment(source, node) or ""))
                    break
            else:
                continue
            break
    return out


def main(argv: list[str]) -> int:
    paths = [Path(p) for p in argv] or [Path("tests")]
    files = [f for p in paths for f in (sorted(p.glob("*.py")) if p.is_dir() else [p])]
    found = 0
    for f in files:
        for line, text in timing_asserts(f.read_text(encoding="utf-8"), str(f)):
            first = text.splitlines()[0] if text else ""
            print(f"{f}:{line}: a test asserts a wall-clock time: {first}")
            found += 1
    if found:
        print(f"{found} timing assertion(s): count work (cells, pieces, epochs) in tests; "
              "time targets belong in benchmarks/")  # fmt: skip
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

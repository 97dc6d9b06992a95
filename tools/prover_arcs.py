"""Which lines of the infeasibility prover a sweep of tests/test_infeasibility.py runs.

    .venv/bin/python tools/prover_arcs.py --count2 24 --count3 12

runs the random feasible sweep (test_random_feasible_tasks_never_fire's tasks and budget) seed
by seed under a line tracer limited to pinstt_cli/proof/infeasibility/, and prints, for each
prefix of the seeds, how many line-to-line steps (arcs, as a branch-coverage tool counts them)
the prefix ran out of those the whole sweep ran: the smallest prefix that runs them all tests
every branch the larger sweep tested (issue 23). Minutes; not part of make test.

    .venv/bin/python tools/prover_arcs.py --families 0.5 0.25 0.15

traces tests/test_infeasibility_families.py's feasible tasks at each prover budget instead
and prints the arcs each budget runs and how many of the largest budget's it misses.

    .venv/bin/python tools/prover_arcs.py --scale 1 0.5 --tests test_gap_between_two_balls

runs tests of tests/test_infeasibility.py (every parametrized case) with each explicit prover
budget of theirs times each factor, and prints the arcs each factor runs and how many of the
largest factor's it misses (the test's own assertions still run: a false "infeasible" fails);
``--keep TEST...`` adds the arcs of other tests of the file at their own budgets to every
factor's (what the rest of the file runs anyway), and the missing arcs are listed.
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = str(ROOT / "pinstt_cli" / "proof" / "infeasibility")


def traced_arcs(fn: Any, *args: Any, **kw: Any) -> set[tuple[str, int, int]]:
    """(file, previous line, line) of every step fn takes inside PACKAGE (entry: -first line)."""
    arcs: set[tuple[str, int, int]] = set()
    last: dict[int, int] = {}

    def local(frame: Any, event: str, _arg: Any) -> Any:
        name = frame.f_code.co_filename
        if event == "line":
            arcs.add((name, last.get(id(frame), 0), frame.f_lineno))
            last[id(frame)] = frame.f_lineno
        elif event == "return":
            arcs.add((name, last.pop(id(frame), 0), -frame.f_code.co_firstlineno))
        return local

    def calls(frame: Any, event: str, _arg: Any) -> Any:
        if frame.f_code.co_filename.startswith(PACKAGE):
            last[id(frame)] = -frame.f_code.co_firstlineno
            return local
        return None

    sys.settrace(calls)
    try:
        fn(*args, **kw)
    finally:
        sys.settrace(None)
    return arcs


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--count2", type=int, default=24, help="2-D seeds")
    ap.add_argument("--count3", type=int, default=12, help="3-D seeds")
    ap.add_argument(
        "--families", type=float, nargs="+", metavar="BUDGET",
        help="trace the generated families' feasible tasks at these budgets instead",
    )  # fmt: skip
    ap.add_argument(
        "--scale", type=float, nargs="+", metavar="FACTOR",
        help="trace --tests of tests/test_infeasibility.py with their budgets times FACTOR",
    )  # fmt: skip
    ap.add_argument("--tests", nargs="+", default=[], help="test function names (with --scale)")
    ap.add_argument("--keep", nargs="+", default=[], help="tests run at their own budgets")
    args = ap.parse_args()
    sys.path.insert(0, str(ROOT / "tests"))
    if args.families:
        families(args.families)
        return
    if args.scale:
        scaled(args.scale, args.tests, args.keep)
        return
    import test_infeasibility as sweep  # the test's own task generator and check

    for n, count in ((2, args.count2), (3, args.count3)):
        per_seed, kinds = [], []
        for seed in range(count):
            seen: set[str] = set()
            task = sweep.random_feasible(1000 * n + seed, n, kinds=seen)
            per_seed.append(
                traced_arcs(sweep.check_feasible, *task, time_budget_s=0.1, max_depth=6)
            )
            kinds.append(seen)
        every = set().union(*per_seed)
        print(f"n = {n}: {count} seeds ran {len(every)} arcs")
        print("  seeds  arcs  missing  fewest of a kind")
        ran: set[tuple[str, int, int]] = set()
        for k in range(count):
            ran |= per_seed[k]
            held = Counter(x for s in kinds[: k + 1] for x in s)
            fewest = min(held[x] for x in sweep.KINDS)
            print(f"  {k + 1:5d}  {len(ran):4d}  {len(every - ran):7d}  {fewest:16d}")


def families(budgets: list[float]) -> None:
    """The arcs of test_no_feasible_generated_task_is_called_infeasible's tasks per budget."""
    import test_infeasibility_families as fam  # the test's own tasks and prover call

    ran: dict[float, set[tuple[str, int, int]]] = {}
    for budget in budgets:
        ran[budget] = set()
        for family, seed in fam.FEASIBLE:
            task = fam.hard.generate(family, seed)
            ran[budget] |= traced_arcs(fam._prove, task, time_budget_s=budget)
    top = ran[max(budgets)]
    print(f"{len(fam.FEASIBLE)} feasible tasks\n  budget  arcs  missing")
    for budget in budgets:
        print(f"  {budget:6.3f}  {len(ran[budget]):4d}  {len(top - ran[budget]):7d}")


def _cases(fn: Any) -> list[tuple[Any, ...]]:
    """Every argument tuple of a test function's parametrize marks (their product)."""
    import itertools

    marks = [m for m in getattr(fn, "pytestmark", []) if m.name == "parametrize"]
    axes = []
    for m in marks:
        names, values = m.args[0], m.args[1]
        one = isinstance(names, str) and "," not in names
        axes.append([(v,) if one else tuple(v) for v in values])
    return [sum(combo, ()) for combo in itertools.product(*axes)]


def scaled(factors: list[float], tests: list[str], keep: list[str] = ()) -> None:
    """The arcs of tests of test_infeasibility.py with their explicit budgets times a factor
    (with those of the ``keep`` tests at their own budgets)."""
    import test_infeasibility as mod

    prove = mod.prove_infeasible
    ran: dict[float, set[tuple[str, int, int]]] = {}
    kept: set[tuple[str, int, int]] = set()
    for factor in (None, *factors):
        if factor is None and not keep:
            continue
        arcs: set[tuple[str, int, int]] = kept if factor is None else set()

        def traced(*a: Any, _f: float | None = factor, _arcs: Any = arcs, **kw: Any) -> Any:
            if "time_budget_s" in kw and _f is not None:
                kw["time_budget_s"] *= _f
            out: list[Any] = []
            _arcs |= traced_arcs(lambda: out.append(prove(*a, **kw)))
            return out[0]

        mod.prove_infeasible = traced
        try:
            for name in keep if factor is None else tests:
                fn = getattr(mod, name)
                for case in _cases(fn) or [()]:
                    fn(*case)
        finally:
            mod.prove_infeasible = prove
        if factor is not None:
            ran[factor] = arcs | kept
    top = ran[max(factors)]
    print(f"{', '.join(tests)} (kept at their budgets: {', '.join(keep) or 'none'})")
    print("  factor  arcs  missing")
    for factor in factors:
        print(f"  {factor:6.3f}  {len(ran[factor]):4d}  {len(top - ran[factor]):7d}")
        for file, a, b in sorted(top - ran[factor]):
            print(f"          {Path(file).name}: {a} -> {b}")


if __name__ == "__main__":
    main()

"""A pytest plugin that changes and traces the infeasibility prover under the prover tests.

    PROVER_FACTOR=0.5 PROVER_ARCS=/tmp/half.pkl PYTHONPATH=tools .venv/bin/python -m pytest \
        -p prover_trace -q tests/test_infeasibility.py tests/test_infeasibility_families.py

runs the tests with every explicit prover budget below 2.5 s (the feasible tasks', which run
until their budget) times PROVER_FACTOR, and writes the line-to-line steps (arcs) of
proof/infeasibility that each prove_infeasible call ran (tools/prover_arcs.traced_arcs) with
its status, by (test id, call index). PROVER_R_SCALE and PROVER_L_SCALE multiply the r_d and
L_c the prover is given: a prover that inflates r_d or shrinks L_c (an unsound one) must still
fail the feasible tests that the budgets before made it fail (`-rf` lists them). Then

    .venv/bin/python tools/prover_trace.py /tmp/full.pkl /tmp/half.pkl

prints, per test function, the arcs of the first run and how many of them the second misses,
and how many of the first's arcs all tests of the second miss together (issue 23's sixth
pass, docs/architecture.md). Minutes under tracing; not part of make test.
"""

from __future__ import annotations

import os
import pickle
import sys
from collections import defaultdict
from pathlib import Path
from typing import Any

_STATE: dict[str, Any] = {"test": None, "call": 0, "arcs": {}}


def pytest_configure(config: Any) -> None:
    import pinstt_cli.proof.infeasibility as pkg
    import pinstt_cli.proof.infeasibility.prover as prover

    sys.path.insert(0, str(Path(__file__).parent))
    from prover_arcs import traced_arcs

    factor = float(os.environ.get("PROVER_FACTOR", "1"))
    r_scale = float(os.environ.get("PROVER_R_SCALE", "1"))
    l_scale = float(os.environ.get("PROVER_L_SCALE", "1"))
    trace = bool(os.environ.get("PROVER_ARCS"))
    prove = prover.prove_infeasible

    def changed(obstacles: Any, workspace: Any, cs: Any, ct: Any, horizon: float,
                r_min: float, speed: float, **kw: Any) -> Any:  # fmt: skip
        budget = kw.get("time_budget_s")
        if budget is not None and budget < 2.5:
            kw["time_budget_s"] = budget * factor
        args = (obstacles, workspace, cs, ct, horizon, r_min * r_scale, speed * l_scale)
        if not trace:
            return prove(*args, **kw)
        out: list[Any] = []
        arcs = traced_arcs(lambda: out.append(prove(*args, **kw)))
        _STATE["arcs"][(_STATE["test"], _STATE["call"])] = (arcs, out[0].status)
        _STATE["call"] += 1
        return out[0]

    prover.prove_infeasible = changed
    pkg.prove_infeasible = changed  # the tests import it from the package


def pytest_runtest_setup(item: Any) -> None:
    _STATE["test"], _STATE["call"] = item.nodeid, 0


def pytest_sessionfinish(session: Any) -> None:
    path = os.environ.get("PROVER_ARCS")
    if path:
        Path(path).write_bytes(pickle.dumps(_STATE["arcs"]))


def _by_function(calls: dict) -> dict[str, set]:
    out: dict[str, set] = defaultdict(set)
    for (test, _), (arcs, _status) in calls.items():
        out[test.split("::")[-1].split("[")[0]] |= arcs
    return out


def main() -> None:
    first, second = (pickle.loads(Path(p).read_bytes()) for p in sys.argv[1:3])
    a, b = _by_function(first), _by_function(second)
    every = set().union(*a.values())
    changed = [k for k in second if k in first and second[k][1] != first[k][1]]
    print(f"{len(first)} and {len(second)} calls; answers changed: {len(changed)}")
    for name in sorted(a):
        got = b.get(name, a[name])  # a test the second run left out: the first's arcs
        print(f"  {name:55s} {len(a[name]):5d} arcs, {len(a[name] - got):4d} missed")
    union = set().union(*[b.get(name, a[name]) for name in a])
    print(f"all {len(every)} arcs of the first run, {len(every - union)} missed by the second")


if __name__ == "__main__":
    main()

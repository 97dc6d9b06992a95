"""The infeasibility prover on the generated task families (benchmarks/hard_tasks.py).

* Every sealed task (narrow openings: maze, tunnel, window3d, ring; a short deadline: detour;
  doors that open too late, close too early or open too briefly: door) is proved infeasible
  within the prover's default budget, counted in work (the 3-D windows once leaked through
  walls straddled by coarse leaves; a brief door through uniform time slabs). The time it
  takes is benchmarks/hard.py's (sealed wall worst), never asserted here.
* Every feasible task carries a witness tube checked by the generator: the prover must never
  call it infeasible (soundness), whatever the family.
"""

from __future__ import annotations

import pytest
from bench_helpers import generated_task, load_benchmark

from pinstt_cli.geometry import Obstacles
from pinstt_cli.proof.infeasibility import prove_infeasible
from pinstt_cli.spec import spec_from_dict

hard = load_benchmark("hard_tasks")


def _seeds(variants: dict[str, tuple[str, ...]]) -> list[tuple[str, int]]:
    """(family, seed) pairs: a family's variant is chosen by seed mod its number of variants,
    so seeds 0 .. max(2, variants) - 1 give every variant of every family and at least two
    layouts of each (test_the_seeds_give_every_variant)."""
    return [(f, s) for f in sorted(variants) for s in range(max(2, len(variants[f])))]


FEASIBLE = _seeds(hard.FEASIBLE_VARIANTS)
SEALED = _seeds(hard.SEALED_VARIANTS)


def _prove(task, **kw):
    spec = spec_from_dict(task.spec)
    t = spec.task
    return prove_infeasible(
        Obstacles.from_task(t), t.workspace, t.start.center, t.target.center,
        t.horizon, t.min_radius, spec.tube.lipschitz.center, **kw,
    )  # fmt: skip


@pytest.mark.parametrize(("family", "seed"), SEALED)
def test_every_sealed_generated_task_is_proved(family: str, seed: int) -> None:
    task = generated_task(family, seed, feasible=False)
    assert not task.feasible and task.reason
    res = _prove(task)
    assert res.status == "infeasible", (task.name, task.reason, res.reason)
    assert res.reason


@pytest.mark.parametrize(("family", "seed"), FEASIBLE)
def test_no_feasible_generated_task_is_called_infeasible(family: str, seed: int) -> None:
    task = generated_task(family, seed)
    assert task.feasible and task.witness is not None
    # 0.075 s of work: the 19 tasks ran every line-to-line step (arc) of proof/infeasibility
    # at 0.15 s that they ran at 0.5 and 0.25 s (`tools/prover_arcs.py --families 0.25
    # 0.15`: 853 of 853); at 0.075 s they run 852 of them, the one left is run by
    # tests/test_infeasibility.py (its QUARTER says what else shows the smaller budget tests
    # what the larger one did); a false "infeasible" is an answer one of those steps gives
    res = _prove(task, time_budget_s=0.075)
    assert res.status == "undecided", (task.name, res.reason)  # it has a witness


def test_the_seeds_give_every_variant() -> None:
    assert sorted(hard.FEASIBLE_VARIANTS) == sorted(hard.FAMILIES)
    for cases, variants, feasible in ((FEASIBLE, hard.FEASIBLE_VARIANTS, True),
                                      (SEALED, hard.SEALED_VARIANTS, False)):  # fmt: skip
        for family in variants:
            seeds = [s for f, s in cases if f == family]
            got = {generated_task(family, s, feasible).variant for s in seeds}
            assert got == set(variants[family]) and len(seeds) >= 2, family

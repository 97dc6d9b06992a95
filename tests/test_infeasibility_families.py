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
from bench_helpers import load_benchmark

from pinstt_cli.geometry import Obstacles
from pinstt_cli.proof.infeasibility import prove_infeasible
from pinstt_cli.spec import spec_from_dict

# A family's variant is chosen by seed mod its number of variants, three at most (door): seeds
# 0-2 give every variant of every family, feasible and sealed (test_the_seeds_give_every_variant).
SEEDS = range(3)

hard = load_benchmark("hard_tasks")


def _prove(task, **kw):
    spec = spec_from_dict(task.spec)
    t = spec.task
    return prove_infeasible(
        Obstacles.from_task(t), t.workspace, t.start.center, t.target.center,
        t.horizon, t.min_radius, spec.tube.lipschitz.center, **kw,
    )  # fmt: skip


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("family", sorted(hard.SEALED_VARIANTS))
def test_every_sealed_generated_task_is_proved(family: str, seed: int) -> None:
    task = hard.generate(family, seed, feasible=False)
    assert not task.feasible and task.reason
    res = _prove(task)
    assert res.status == "infeasible", (task.name, task.reason, res.reason)
    assert res.reason


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("family", sorted(hard.FAMILIES))
def test_no_feasible_generated_task_is_called_infeasible(family: str, seed: int) -> None:
    task = hard.generate(family, seed)
    assert task.feasible and task.witness is not None
    res = _prove(task, time_budget_s=0.5)
    assert res.status == "undecided", (task.name, res.reason)  # it has a witness


def test_the_seeds_give_every_variant() -> None:
    for family, variants in hard.FEASIBLE_VARIANTS.items():
        assert {hard.generate(family, s).variant for s in SEEDS} == set(variants), family
    for family, variants in hard.SEALED_VARIANTS.items():
        sealed = {hard.generate(family, s, feasible=False).variant for s in SEEDS}
        assert sealed == set(variants), family

"""Planning before gradient descent on generated hard tasks (benchmarks/hard_tasks.py):
a route makes them certifiable, the same seed gives the same route and tube, sealed tasks and
impossible deadlines are proved infeasible, and the easy case never searches."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from bench_helpers import load_benchmark
from train_helpers import train_and_prove

from pinstt_cli import load_spec
from pinstt_cli.errors import TaskInfeasible
from pinstt_cli.learn.planning import deadline_check, plan
from pinstt_cli.learn.training import train
from pinstt_cli.spec import spec_from_dict

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def hard():
    return load_benchmark("hard_tasks")


def _fast(data: dict) -> dict:
    data = {**data, "tube": {**data.get("tube", {}), "epochs": 1200}}
    return data


_HARD: dict[str, tuple] = {}  # family -> (spec, train result, certificate) of its seed-0 task


def _hard(hard, family: str) -> tuple:
    """The seed-0 task of ``family`` trained once per process (train_and_prove): the
    determinism test trains the maze again and compares."""
    if family not in _HARD:
        spec = spec_from_dict(_fast(hard.generate(family, 0).spec))
        _HARD[family] = (spec, *train_and_prove(spec))
    return _HARD[family]


@pytest.mark.parametrize("family", ["maze", "tunnel", "door"])
def test_a_hard_task_trains_from_a_route_and_is_certified(hard, family):
    spec, res, cert = _hard(hard, family)  # cert: the loop's verify of the tube returned
    assert res.converged and res.verified == "certified", res.route
    assert res.tube.base is not None  # trained around a route, not the straight line
    assert res.route["feasibility"] == "route found" and res.route["candidates"] >= 1
    c, r = res.tube.evaluate(np.array([0.0, spec.task.horizon]))
    assert np.array_equal(c[0], spec.task.start.center) and r[0] == spec.task.start.radius
    assert np.array_equal(c[1], spec.task.target.center) and r[1] == spec.task.target.radius
    # the certificate comes from verify alone: verify's own certificate of the final tube
    # (train_helpers.train_and_prove checks that its last proof read what verify reads)
    assert cert.status == "certified"


def test_same_seed_same_route_and_tube(hard):
    # a training of the maze against another of this process (the one the test above checks,
    # made here when this test runs first): two calls of train, the same spec and seed
    spec, a, _ = _hard(hard, "maze")
    b = train(spec_from_dict(_fast(hard.generate("maze", 0).spec)))
    assert b.tube.base is not None  # a route, so the route's digest is compared too
    for x, y in zip(a.tube.base.digest_parts(), b.tube.base.digest_parts(), strict=True):
        assert x == y
    for x, y in zip(a.tube.weights, b.tube.weights, strict=True):
        assert x.tobytes() == y.tobytes()


@pytest.mark.parametrize("family", ["maze", "tunnel", "ring"])
def test_a_sealed_task_is_proved_infeasible(hard, family):
    task = hard.generate(family, 0, feasible=False)
    spec = spec_from_dict(_fast(task.spec))
    with pytest.raises(TaskInfeasible) as err:
        train(spec)
    assert err.value.record.get("feasibility") == "infeasible"
    assert "infeasible (proved)" in str(err.value)


def test_an_impossible_deadline_is_proved_at_once():
    spec = load_spec(ROOT / "specs/omnibot-dynamic.yaml")
    data = spec.model_dump(mode="json")
    data["task"]["horizon"] = 0.1
    with pytest.raises(TaskInfeasible, match="needs a speed of at least"):
        deadline_check(spec_from_dict(data))


def test_the_paper_specs_never_search(trained):
    for name in ("omnibot-dynamic", "quadrotor-static"):
        res = trained(name).result  # train(spec), once per session (conftest.py)
        assert res.converged and res.tube.base is None
        assert res.route["method"] == "straight line"
        assert res.epochs <= 50


def test_a_plan_for_a_walled_task_has_distinct_routes_that_clear_the_obstacles(hard):
    task = hard.generate("maze", 2)
    spec = spec_from_dict(task.spec)
    p = plan(spec)
    assert p.bases and p.bases[0] is not None
    from pinstt_cli.geometry import Obstacles

    obs = Obstacles.from_task(spec.task)
    base = p.bases[0]
    s = np.linspace(0.0, 1.0, 4001)
    val, _ = base.evaluate(s)
    sd = obs.signed_distance(val[:, :-1], s * spec.task.horizon).min(axis=1)
    assert sd.min() >= spec.task.min_radius  # the base curve's centre keeps r_d from walls
    # training's plan defers each candidate's spline until it is tried: built, the same curves
    from pinstt_cli.learn.base_curve import DeferredBase, resolve_base

    lazy = plan(spec, lazy=True)
    assert lazy.record.keys() == p.record.keys() and len(lazy.bases) == len(p.bases)
    for eager, deferred in zip(p.bases, lazy.bases, strict=True):
        assert (eager is None) == (deferred is None)
        if eager is not None:
            assert isinstance(deferred, DeferredBase)
            built = resolve_base(deferred)
            assert built is resolve_base(deferred)  # built once
            for name in ("knots", "values", "slopes"):
                assert np.array_equal(getattr(built, name), getattr(eager, name))


# The prover on the generated feasible families (what this file once checked on seeds 0 and 1 at
# time_budget_s=0.2): tests/test_infeasibility_families.py, every family on seeds 0-2 at 0.5
# (every variant), and tests/test_infeasibility.py's random sweeps at 0.1 (coarse trees).

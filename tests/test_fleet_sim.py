"""Fleets in simulate (issue 17): the robots' pairwise separation against brute force on
hand-made trajectories, per-agent seeds, batching, and rollouts that come too close."""

from __future__ import annotations

import numpy as np
import pytest
from sim_helpers import sim_spec, straight_tube
from test_fleet import _fleet_yaml, _straight_fleet

import pinstt_cli
from pinstt_cli.sim.rollout_metrics import FleetRollouts, Rollouts
from pinstt_cli.sim.separation import SeparationAccumulator, finish_separation, pair_indices
from pinstt_cli.sim.simulation import agent_seed, simulate
from pinstt_cli.spec import load_spec_text


def _brute(ys: np.ndarray, stops: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """ys (A, S, K, n), stops (A, K): min distance and its step per (rollout, pair)."""
    a, s, k, _ = ys.shape
    pairs = pair_indices(a)
    best = np.full((k, len(pairs)), np.inf)
    step = np.zeros((k, len(pairs)), dtype=int)
    for r in range(k):
        for p, (i, j) in enumerate(pairs):
            for t in range(s):
                if t <= stops[i, r] and t <= stops[j, r]:
                    d = float(np.linalg.norm(ys[i, t, r] - ys[j, t, r]))
                    if d < best[r, p]:
                        best[r, p], step[r, p] = d, t
    return best, step


@pytest.mark.parametrize("chunk", [1, 3, 7, 50])
def test_separation_metric_matches_brute_force(chunk: int) -> None:
    rng = np.random.default_rng(3)
    a, s, k, n = 4, 23, 5, 2
    ys = rng.normal(size=(a, s, k, n)) * 3.0
    ys[1, 11, 2] = ys[3, 11, 2] + [0.01, 0.0]  # agents 1 and 3 almost meet in rollout 2
    stops = rng.integers(5, s, size=(a, k))
    stops[:, 2] = s - 1
    acc = SeparationAccumulator(a, k, separation=0.05)
    for start in range(0, s, chunk):
        acc.fold(start, [ys[i, start : start + chunk] for i in range(a)], list(stops))
    best, step = _brute(ys, stops)
    np.testing.assert_allclose(acc.min_distance, best)
    np.testing.assert_array_equal(acc.min_step, step)
    times = np.arange(s) * 0.1
    out = finish_separation(acc, times)
    p13 = [tuple(p) for p in out["pairs"]].index((1, 3))
    assert out["pair_min_distance"][2, p13] == pytest.approx(0.01)
    assert out["pair_first_close"][2, p13] == pytest.approx(1.1)  # closer than 0.05 m
    assert np.isinf(np.delete(out["pair_first_close"][2], p13)).all()


def _swap(sep: float = 0.0):
    # two robots that pass 2 m apart and a third crossing them
    return load_spec_text(
        _fleet_yaml([([-5, 1], [5, 1], 0.3), ([5, -1], [-5, -1], 0.3), ([0, -6], [0, 6], 0.3)], sep)
    )


def test_a_fleet_simulates_every_agent_with_its_own_seed() -> None:
    fleet = _straight_fleet(_swap())
    ro = simulate(fleet, rollouts=3, dt=0.02, record_every=5, seed=4)  # the one path
    assert isinstance(ro, FleetRollouts)
    assert pinstt_cli.simulate is simulate and pinstt_cli.simulate_fleet is simulate
    assert ro.agents == ("a0", "a1", "a2") and ro.count == 3
    assert ro.agent_seeds == tuple(agent_seed(4, a) for a in range(3))
    assert len(set(ro.agent_seeds)) == 3
    for a, r in enumerate(ro.agent_rollouts):  # each agent exactly as one robot, its own seed
        one = simulate(
            fleet.tubes[a],
            fleet.tubes[a].spec,
            rollouts=3,
            dt=0.02,
            record_every=5,
            seed=ro.agent_seeds[a],
        )
        np.testing.assert_array_equal(one.x, r.x)
    # the separation metric against brute force on the recorded samples (every step: <=)
    series = ro.distance_series()
    assert (ro.min_distance <= series.min(axis=1) + 1e-12).all()
    # the straight lines cross (a2 crosses a0 and a1): the real robots come close
    s = ro.summary()
    assert s["min_distance"] == pytest.approx(float(ro.min_distance.min()))
    assert s["agents"] == ["a0", "a1", "a2"] and len(s["per_agent"]) == 3
    m = ro.metrics(0)
    assert m["closest_agents"] in (["a0", "a2"], ["a1", "a2"])
    assert m["satisfied"] == (m["separated"] and all(m["agents_satisfied"]))


def test_robots_that_come_within_the_separation_fail_the_fleet_task() -> None:
    # a0 and a1 meet head on at the centre: their straight tubes overlap (not proved apart);
    # points 0.2 m apart are distinct robots, but closer than the separation of 0.5 m
    spec = load_spec_text(
        _fleet_yaml([([-5, 0], [5, 0], 0.3), ([5, 0.2], [-5, 0.2], 0.3)], sep=0.5)
    )
    ro = simulate(_straight_fleet(spec), rollouts=2, dt=0.02, record_every=0)
    assert ro.min_distance.max() < 0.25
    assert all(r.satisfied.all() for r in ro.agent_rollouts)  # each follows its own tube
    assert not ro.satisfied.any() and not ro.all_satisfied
    assert "a0 and a1 came within 0.5 m" in ro.reason(0)
    assert ro.summary()["failures"][0]["rollout"] == 0
    same = simulate(
        _straight_fleet(
            load_spec_text(_fleet_yaml([([-5, 0], [5, 0], 0.3), ([5, 0.2], [-5, 0.2], 0.3)]))
        ),
        rollouts=2,
        dt=0.02,
        record_every=0,
    )
    assert same.all_satisfied  # separation 0: points that never coincide stay apart


def test_fleet_batches_and_workers_give_the_same_results() -> None:
    fleet = _straight_fleet(_swap())
    one = simulate(fleet, rollouts=4, dt=0.05, record_every=3)
    two = simulate(fleet, rollouts=4, dt=0.05, record_every=3, workers=2)
    np.testing.assert_array_equal(one.pair_min_distance, two.pair_min_distance)
    for a, b in zip(one.agent_rollouts, two.agent_rollouts, strict=True):
        np.testing.assert_array_equal(a.x, b.x)


def test_one_robot_is_a_fleet_of_one_with_zero_pairs() -> None:
    acc = SeparationAccumulator(1, 3, separation=0.5)  # one agent: no pair, nothing to fold
    acc.fold(0, [np.zeros((4, 3, 2))], [np.full(3, 3)])
    out = finish_separation(acc, np.arange(4) * 0.1)
    assert out["pairs"].shape == (0, 2) and out["pair_min_distance"].shape == (3, 0)
    tube = straight_tube(sim_spec())
    ro = simulate(tube, rollouts=3, seed=5, dt=0.05)  # the same path as a fleet's
    assert isinstance(ro, Rollouts) and ro.seed == 5  # one robot's seed is the seed itself
    assert ro.agent_rollouts == (ro,) and tube.agent_tubes == (tube,)

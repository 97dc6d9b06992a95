"""Scale machinery: chunked and pruned evaluations against the dense ones, small sizes.

* losses: the obstacle term in chunks of points is bitwise the unchunked one (values and
  gradients: each entry is computed by the same element-wise operations on its own point);
  the active set holds exactly the pairs near a violation, and pairs left out stay at zero
  violation while the tube drifts less than half the buffer;
* verify: bounds in blocks of pieces / points are bitwise the unblocked ones; pruning (route 1
  pairs, route 2 bounding test) never changes a certificate's status;
* simulate: more workers give the same metrics (extends tests/test_simulation.py with an
  uneven split, obstacles and three workers);
* benchmarks/scale.py: the generated tasks are valid specs, feasible by their witness tube,
  and deterministic; the log-log slope is exact on power laws.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pytest
import torch
from bench_helpers import load_benchmark

from pinstt_cli.geometry import Obstacles
from pinstt_cli.learn import losses, training
from pinstt_cli.proof import verification
from pinstt_cli.sim.simulation import simulate
from pinstt_cli.spec import spec_from_dict
from pinstt_cli.tube import Tube, layer_shapes

ROOT = Path(__file__).resolve().parents[1]
F64 = torch.float64


def _load_scale():
    return load_benchmark("scale")


scale = _load_scale()


def _scene_spec(k: int, n: int = 2, horizon: float = 10.0, seed: int = 0, **tube):
    return _scene_spec_once(k, n, horizon, seed, tuple(sorted(tube.items())))


@functools.cache
def _scene_spec_once(k: int, n: int, horizon: float, seed: int, tube: tuple):
    """One generated scene per arguments and process (50-70 ms each; _tubes asks for three
    seeds ten times): the generator is deterministic, and the tests only read the spec and
    the witness's side vector."""
    data, side = scale.scene_with_witness(k, horizon, n, seed, moving=0.6)
    data["tube"] = {"hidden": [8], **dict(tube)}
    side.setflags(write=False)
    return spec_from_dict(data), side


def _witness_tube(spec, side: np.ndarray, radius_bump: float = 0.0, wiggle: float = 0.0, rng=None):
    """The scene's witness as a network: zero last layer, last bias [4 side, bump] (exact
    ansatz: c = line + 4 s (1 - s) side, r = r_S + s (1 - s) bump); ``wiggle`` adds a random
    last layer of that size (a tube that is no longer the witness)."""
    ws, bs = [], []
    rng = rng or np.random.default_rng(0)
    shapes = layer_shapes(spec)
    for i, (out, inp) in enumerate(shapes):
        last = i == len(shapes) - 1
        ws.append(rng.normal(0, wiggle, (out, inp)) if last else rng.normal(0, 1.5, (out, inp)))
        bs.append(np.append(4.0 * side, radius_bump) if last else rng.normal(0, 1.0, out))
    return Tube(spec, tuple(ws), tuple(bs), "tanh", {})


def _assert_close(got: torch.Tensor, want: torch.Tensor, rtol: float) -> None:
    """|got - want| <= rtol |want| entry by entry, with the same shape and dtype (what
    torch.testing.assert_close checks with atol = 0; its first call imports
    torch.distributed.tensor, a second of CPU in every process that runs this file)."""
    assert got.shape == want.shape and got.dtype == want.dtype, (got.shape, want.shape)
    assert torch.allclose(got, want, rtol=rtol, atol=0.0), (got - want).abs().max()


def _random_point_tube(p: losses.LossProblem, rng: np.random.Generator):
    m, _, n = p.obs_pos.shape
    c = torch.tensor(rng.uniform(0.0, 10.0, (m, n)), dtype=F64, requires_grad=True)
    r = torch.tensor(rng.uniform(0.1, 0.6, m), dtype=F64, requires_grad=True)
    return c, r


# ----------------------------------------------------------------------------------------
# losses
@pytest.mark.parametrize("n", [2, 3])
def test_chunked_obstacle_term_is_bitwise_the_unchunked_one(n):
    """Bitwise (not just to the last ulp): every (point, obstacle) entry is the same sequence
    of element-wise operations on its own point, the norm and max reduce over the last axis per
    entry, and torch.cat only stacks rows; gradients scatter back row by row."""
    spec, _ = _scene_spec(23, n=n)
    t = np.linspace(0.0, spec.task.horizon, 57)
    p = losses.build_problem(spec, t, margin=np.linspace(0.0, 0.1, t.size))
    rng = np.random.default_rng(n)
    c, r = _random_point_tube(p, rng)
    dense = torch.relu(p.margin[:, None] + r[:, None] - losses.obstacle_distance(c, p))
    g_dense = torch.autograd.grad((dense * torch.arange(dense.numel()).view_as(dense)).sum(),
                                  (c, r))  # fmt: skip
    assert (dense > 0).any() and (dense == 0).any()
    k = p.obs_pos.shape[1]
    for chunk in (1, k * n, 5 * k * n, 10**9):  # 1 point per chunk ... one chunk
        got = losses.obstacle_violations(c, r, p, chunk_elements=chunk)
        assert torch.equal(got, dense), chunk
        g = torch.autograd.grad((got * torch.arange(got.numel()).view_as(got)).sum(), (c, r))
        assert torch.equal(g[0], g_dense[0]) and torch.equal(g[1], g_dense[1]), chunk


def test_active_set_is_exactly_the_pairs_near_a_violation():
    spec, _ = _scene_spec(40)
    t = np.linspace(0.0, spec.task.horizon, 100)
    p = losses.build_problem(spec, t)
    rng = np.random.default_rng(1)
    c, r = _random_point_tube(p, rng)
    with torch.no_grad():
        arg = p.margin[:, None] + r[:, None] - losses.obstacle_distance(c, p)
    for buffer in (0.0, 0.05, 0.5, 3.0):
        act = losses.active_set(c, r, p, buffer, group=7)  # 100 points: a padded last group
        got = set(zip(act.point.tolist(), act.obstacle.tolist(), strict=True))
        want = {(int(i), int(j)) for i, j in torch.nonzero(arg > -buffer).tolist()}
        assert got == want, buffer  # the bounding test drops no pair it should keep
    # per pair: the same value as the dense entry; summed per point: equal to a few ulps
    act = losses.active_set(c, r, p, 0.5)
    dense = losses.obstacle_violations(c, r, p)
    per_point = losses.pair_violations(c, r, act)[:, 0]
    assert torch.equal(per_point > 0, dense.sum(dim=1) > 0)
    _assert_close(per_point, dense.sum(dim=1), rtol=1e-14)


def test_pairs_left_out_stay_clear_while_the_tube_drifts_less_than_half_the_buffer():
    spec, _ = _scene_spec(40)
    t = np.linspace(0.0, spec.task.horizon, 120)
    p = losses.build_problem(spec, t)
    rng = np.random.default_rng(2)
    c, r = _random_point_tube(p, rng)
    buffer = 0.4
    act = losses.active_set(c, r, p, buffer)
    out = torch.ones(p.obs_pos.shape[:2], dtype=torch.bool)
    out[act.point, act.obstacle] = False
    for _ in range(50):
        dc = torch.tensor(rng.normal(size=c.shape), dtype=F64)
        dc *= rng.uniform(0, 0.6) * buffer / dc.norm(dim=1, keepdim=True)
        dr = torch.tensor(rng.uniform(-1, 1, r.shape), dtype=F64) * (0.49 * buffer - dc.norm(dim=1))
        c2, r2 = c.detach() + dc, r.detach() + dr.clamp(min=-(0.49 * buffer))
        if not act.valid(c2, r2):
            continue
        v = losses.obstacle_violations(c2, r2, p)
        assert not (v[out] > 0).any()
        _assert_close(losses.pair_violations(c2, r2, act)[:, 0], v.sum(dim=1), rtol=1e-14)
    assert not act.valid(c.detach() + 0.5 * buffer, r)


def test_training_with_the_active_set_meets_every_pair(monkeypatch):
    data = scale.scene(12, 10.0, 2, 0, moving=0.6)
    data["tube"] = {"epochs": 300}
    spec = spec_from_dict(data)
    monkeypatch.setattr(training, "ACTIVE_MIN_PAIRS", 1)  # the active set even on this task
    tr = training.Trainer(spec, 0, torch.device("cpu"), F64, active_min_pairs=1)
    assert tr.pairs.current(*tr.forward()[:2]) is not None  # the path under test
    res = training.train(spec, verifier=None, route=False)  # the optimizer, not the route
    assert res.converged and res.epochs > 5
    t = np.asarray(res.collocation_times)
    p = losses.build_problem(spec, t)
    c, r = (torch.as_tensor(a, dtype=F64) for a in res.tube.evaluate(t))
    assert not (losses.obstacle_violations(c, r, p) > 1e-9).any()
    monkeypatch.setattr(training, "ACTIVE_MIN_PAIRS", 10**12)  # dense: converges as well
    assert training.train(spec, verifier=None, route=False).converged


# ----------------------------------------------------------------------------------------
# verify
def _tubes(count: int, k: int = 30, n: int = 2):
    """Witness tubes with random radius bumps and wiggles: certified, violated, in between."""
    rng = np.random.default_rng(k + n)
    out = []
    for i in range(count):
        spec, side = _scene_spec(k, n=n, seed=i % 3, collocation_points=150)
        out.append(_witness_tube(spec, side, rng.uniform(0.0, 1.4), rng.uniform(0, 0.3), rng))
    return out


def test_blocked_verifier_bounds_are_bitwise_the_unblocked_ones(monkeypatch):
    """Blocks only split the (piece, obstacle) arrays along pieces (or points); every entry
    is the same element-wise computation, so the arrays are equal bit for bit."""
    tube = _tubes(1, k=25)[0]
    prob = verification._Problem.from_tube(tube)
    k = 1 << 7
    lo, hi = np.arange(k) / k, np.arange(1, k + 1) / k
    tb = verification.tube_bounds(prob.params, lo, hi, verification._anchors(lo, hi))
    rng = np.random.default_rng(0)
    mask = rng.random((k, prob.obstacles.count)) < 0.3
    times = np.sort(rng.uniform(0, prob.horizon, 300))
    ref = {
        "all": verification._margin_lower(prob, tb, None),
        "rows": verification._margin_lower(prob, tb, mask.any(axis=1)),
        "pairs": verification._margin_lower(prob, tb, mask),
    }
    monkeypatch.setattr(verification, "PRUNE_MIN_PAIRS", 10**12)
    dense = verification._collocation_minima(prob, times)
    assert np.array_equal(verification._point_bounds(prob, times)[0].min(axis=0), dense[0])
    full = verification.verify(tube, time_budget=None).to_dict()  # no clock in it (schema 6)
    for blk, pieces in ((1, 1), (3 * 25 * 2, 5), (10**9, 64)):
        monkeypatch.setattr(verification, "BLOCK_ELEMENTS", blk)
        monkeypatch.setattr(verification, "BLOCK_PIECES", pieces)
        monkeypatch.setattr(verification, "PRUNE_MIN_PAIRS", 0)  # the pruned route 2
        for key, m in (("all", None), ("rows", mask.any(axis=1))):
            got = verification._margin_lower(prob, tb, m)
            assert np.array_equal(got, ref[key]), (blk, key)
        # pairs: those asked for are computed (the same numbers), others are skipped (-inf)
        # or computed with their block's columns (still the same numbers)
        obstacles = slice(prob.n_ws + 1, prob.count)  # the speed columns follow them
        got = verification._margin_lower(prob, tb, mask)[:, obstacles]
        want = ref["all"][:, obstacles]
        assert np.array_equal(got[mask], want[mask]), blk
        assert np.all((got == want) | (got == -np.inf)), blk
        if pieces == 1:
            assert np.all(got[~mask] == -np.inf)
        got = verification._collocation_minima(prob, times)
        assert np.array_equal(got[0], dense[0]) and np.array_equal(got[1], dense[1]), blk
        cert = verification.verify(tube, time_budget=None).to_dict()
        assert cert == full, blk
    # rows with no pair asked for are not computed (the caller keeps its inherited bounds)
    ocols = ref["pairs"][:, prob.n_ws + 1 :]
    assert np.all(ocols[~mask.any(axis=1)] == -np.inf)


@pytest.mark.parametrize("n", [2, 3])
def test_pruning_never_changes_a_certificate(monkeypatch, n):
    monkeypatch.setattr(verification, "PRUNE_MIN_PAIRS", 0)  # route 2 pruned at these sizes
    statuses = set()
    for tube in _tubes(10, k=30, n=n):
        a = verification.verify(tube, max_depth=14, time_budget=None, prune=True)
        b = verification.verify(tube, max_depth=14, time_budget=None, prune=False)
        statuses.add(a.status)
        assert a.status == b.status
        assert a.counterexample == b.counterexample
        assert a.unproved_pieces == b.unproved_pieces
        assert a.lipschitz.to_dict() == b.lipschitz.to_dict()  # route 2: the same minima
        for ra, rb in zip(a.constraints, b.constraints, strict=True):
            assert ra.status == rb.status
            assert ra.min_margin <= rb.min_margin  # pruned bounds may be looser, never tighter
    assert {"certified", "violated"} <= statuses  # both kinds were exercised


def test_certified_witness_has_no_violation_at_dense_samples():
    """The pruned verifier's "certified" agrees with brute force on the generated scenes."""
    for tube in _tubes(4, k=40):
        cert = verification.verify(tube, time_budget=None)
        t = np.linspace(0.0, tube.horizon, 50_001)
        m = verification._point_margins(verification._Problem.from_tube(tube), t)
        if cert.status == "certified":
            assert m.min() >= 0.0
        if m.min() < 0.0:
            assert cert.status != "certified"


# ----------------------------------------------------------------------------------------
# simulate
def test_three_workers_give_the_metrics_of_one():
    """Extends tests/test_simulation.py (two workers, no obstacles) and tests/test_fleet_sim.py
    (two workers, a fleet): obstacles, three workers and an uneven split (7 rollouts).
    Three workers alone: each spawned worker costs a process start (about 1 s of CPU)."""
    spec, side = _scene_spec(15)
    data = scale.scene(15, 10.0, 2, 0, moving=0.6)
    data["tube"] = {"hidden": [8]}
    data["system"] = {"plant": "double_integrator", "disturbance": {"kind": "uniform"}}
    spec = spec_from_dict(data)
    tube = _witness_tube(spec, side)
    runs = [simulate(tube, rollouts=7, seed=3, dt=0.01, record_every=0, workers=w) for w in (1, 3)]
    ref = runs[0].to_dict()
    ref.pop("controller_time")
    ref.pop("metadata")
    for ro in runs[1:]:
        d = ro.to_dict()
        d.pop("controller_time")
        assert d.pop("metadata")["workers"] > 1
        assert d == ref
    assert runs[0].satisfied.sum() >= 1  # the witness is followed


# ----------------------------------------------------------------------------------------
# benchmarks/scale.py
@pytest.mark.parametrize(("k", "n", "horizon"), [(1, 2, 10.0), (60, 2, 10.0), (30, 3, 100.0)])
def test_generated_tasks_are_feasible_and_deterministic(k, n, horizon):
    data, side = scale.scene_with_witness(k, horizon, n, seed=4)
    assert data == scale.scene(k, horizon, n, seed=4)
    assert data != scale.scene(k, horizon, n, seed=5)
    spec = spec_from_dict(data)  # a valid spec (start and target clear, dimensions)
    assert len(spec.task.obstacles) == k
    obs = Obstacles.from_task(spec.task)
    t = np.linspace(0.0, horizon, 20_001)  # 5x denser than the generator's check
    c_s, c_t = np.asarray(spec.task.start.center), np.asarray(spec.task.target.center)
    path = scale.witness(t / horizon, c_s, c_t, side)
    clear = obs.signed_distance(path, t) - scale.START_RADIUS
    assert clear.min() >= scale.CLEARANCE - 0.02  # moving obstacles: between check times
    # the witness is the network with a zero last layer and last bias [4 side, 0]
    tube = _witness_tube(spec, side)
    c, r = tube.evaluate(t)
    np.testing.assert_allclose(c, path, atol=1e-12)
    np.testing.assert_allclose(r, scale.START_RADIUS, atol=1e-12)
    if k >= 60:  # the straight tube is blocked: training has to find the detour
        line = c_s + (t / horizon)[:, None] * (c_t - c_s)
        assert (obs.signed_distance(line, t) - scale.START_RADIUS).min() < 0


def test_loglog_slope_is_exact_on_power_laws():
    x = [1.0, 10.0, 50.0, 200.0, 500.0]
    for a in (0.0, 0.5, 1.0, 2.0):
        assert scale.slope(x, [3.0 * v**a for v in x]) == pytest.approx(a, abs=1e-12)
    assert scale.slope([10.0], [1.0]) is None
    assert scale.slope([10.0, 10.0], [1.0, 2.0]) is None

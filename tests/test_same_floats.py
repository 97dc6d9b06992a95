"""Cheaper forms of training's and the route search's arithmetic give the same floats, bit for
bit, as the forms they replaced (written out here as the reference): the trainer's weights
taken from theta by one split and the ansatz on the (T, n+1) block (their gradients, the
weights after Adam steps), the obstacle term without the per-point fields
sliced (one chunk), and the route search's corner lower bound with the 2^n corners at once."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest
import torch

from pinstt_cli.learn import losses
from pinstt_cli.learn.route.grid import _corner_lower_bound, _make_grid
from pinstt_cli.learn.team import Team
from pinstt_cli.spec import agent_specs
from pinstt_cli.spec.load import load_spec

SPECS = Path(__file__).resolve().parent.parent / "specs"


def _bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64).view(np.int64)


def _sliced(tr) -> tuple[list, list]:
    """Trainer.effective as it was: one slice of theta per tensor."""
    views, at = [], 0
    for shape in tr.shapes:
        size = math.prod(shape)
        views.append(tr.theta[at : at + size].view(shape))
        at += size
    ws, bs = views[0::2], views[1::2]
    ws[-1] = ws[-1] * tr.out_scale[:, None]
    bs[-1] = bs[-1] * tr.out_scale
    return ws, bs


def _forward_by_columns(tr, at=None):
    """Trainer.forward as it was: the centre and radius columns each on its own."""
    from pinstt_cli.tube import network

    ws, bs = tr.effective()
    a = tr.ansatz if at is None else at
    out, dout = network(ws, bs, tr.activation, a["s"], True)
    nc, nr, dnc, dnr = out[:, :-1], out[:, -1], dout[:, :-1], dout[:, -1]
    c = a["base_c"] + a["g_col"] * nc
    r = a["base_r"] + a["g"] * nr
    dc = a["slope_c"] + a["dg_col"] * nc + a["g_col"] * dnc
    dr = a["slope_r"] + a["dg"] * nr + a["g"] * dnr
    return c, r, dc / tr.bc.horizon, dr / tr.bc.horizon


def _obstacle_sliced(c, r, p):
    """The obstacle argument as it was: the per-point fields sliced to rows 0..M-1."""
    m = p.obs_pos.shape[0]
    d = losses.obstacle_distance(c[0:m], losses._rows(p, 0, m))
    return p.margin[0:m, None] + r[0:m, None] - d


def _team(name: str = "warehouse-boxes") -> Team:
    spec = load_spec(SPECS / f"{name}.yaml")  # boxes (and the footprint's workspace)
    return Team(spec, agent_specs(spec), (None,), 3, torch.device("cpu"), torch.float64)


@pytest.mark.parametrize("name", ["warehouse-boxes", "omnibot-dynamic"])
def test_split_weights_give_the_sliced_gradient_and_steps(name):
    team_a, team_b = _team(name), _team(name)
    tr_b = team_b.trainers[0]
    tr_b.effective = lambda: _sliced(tr_b)  # the reference forms on the second team
    tr_b.forward = lambda at=None: _forward_by_columns(tr_b, at)
    for _ in range(12):  # Adam steps from the straight line: the same weights at every step
        for team in (team_a, team_b):
            ev = team.evaluate()
            team.step(ev.total)
        a, b = (t.trainers[0].theta.detach().numpy() for t in (team_a, team_b))
        assert np.array_equal(_bits(a), _bits(b))


@pytest.mark.parametrize("name", ["warehouse-boxes", "omnibot-dynamic"])
def test_obstacle_term_without_sliced_fields_is_the_same(name):
    tr = _team(name).trainers[0]
    c, r, _, _ = tr.forward()
    p = tr.problem
    got = losses._obstacle_argument(c, r, p, 0, p.obs_pos.shape[0])
    ref = _obstacle_sliced(c, r, p)
    assert torch.equal(got, ref)
    (ga,) = torch.autograd.grad(torch.relu(got).sum(), tr.theta)
    c, r, _, _ = tr.forward()
    (gb,) = torch.autograd.grad(torch.relu(_obstacle_sliced(c, r, p)).sum(), tr.theta)
    assert np.array_equal(_bits(ga.numpy()), _bits(gb.numpy()))


def _corner_loop(grid, clr, x):
    """_corner_lower_bound as it was: one corner at a time."""
    shp = np.array(grid.shape)
    i0 = np.clip(np.floor((x - grid.origin) / grid.h).astype(int), 0, shp - 2)
    best = np.full(len(x), -np.inf)
    for corner in itertools.product((0, 1), repeat=grid.n):
        idx = i0 + np.array(corner)
        val = clr[tuple(idx.T)] - np.linalg.norm(x - grid.coords(idx), axis=-1)
        best = np.maximum(best, val)
    return best


@pytest.mark.parametrize("n", [2, 3])
def test_corner_lower_bound_all_corners_at_once(n):
    rng = np.random.default_rng(n)
    for trial in range(150):
        lo = rng.uniform(-5, 0, n)
        hi = lo + rng.uniform(0.5, 8, n)
        grid = _make_grid(lo, hi, rng.uniform(0.1, 0.7))
        clr = rng.normal(size=grid.shape) * rng.uniform(0.01, 3)
        if trial % 10 == 0:  # NaN propagates as before
            clr[tuple(int(rng.integers(0, s)) for s in grid.shape)] = np.nan
        x = rng.uniform(lo - 0.5, hi + 0.5, (int(rng.integers(0, 30)), n))  # outside too
        got, ref = _corner_lower_bound(grid, clr, x), _corner_loop(grid, clr, x)
        assert got.shape == ref.shape and np.array_equal(_bits(got), _bits(ref))

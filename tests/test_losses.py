"""Physics losses against brute-force numpy evaluations, box distances, gradients."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from train_helpers import tiny_dict, tiny_spec

from pinstt_cli.learn import losses
from pinstt_cli.spec import Spec
from pinstt_cli.tube import Boundary, forward

F64 = torch.float64


# ----------------------------------------------------------------------------------------
# Brute-force references, written independently of pinstt_cli.geometry
def offset_ref(ob: dict, t: float, n: int) -> np.ndarray:
    off = np.zeros(n)
    m = ob.get("motion")
    if m and "linear" in m:
        off = np.asarray(m["linear"]["velocity"], float) * t
    if m and "oscillate" in m:
        o = m["oscillate"]
        off[o["axis"]] = o["amplitude"] * math.sin(2 * math.pi * t / o["period"] + o["phase"])
    return off


def signed_distance_ref(x: np.ndarray, ob: dict, t: float) -> float:
    """Euclidean distance to the set outside; minus the distance to its boundary inside."""
    n = len(x)
    off = offset_ref(ob, t, n)
    if "ball" in ob:
        return float(np.linalg.norm(x - np.asarray(ob["ball"]["center"]) - off)) - float(
            ob["ball"]["radius"]
        )
    lo = np.asarray(ob["box"]["lower"], float) + off
    hi = np.asarray(ob["box"]["upper"], float) + off
    proj = np.clip(x, lo, hi)
    if np.any(proj != x):
        return float(np.linalg.norm(x - proj))
    return -float(np.min(np.minimum(x - lo, hi - x)))


def violations_ref(data: dict, t, c, r, dc, dr) -> dict[str, np.ndarray]:
    task, tube = data["task"], data["tube"]
    margin = tube.get("margin", 0.02)
    lip = tube.get("lipschitz", {})
    lc, lr = lip.get("center", 5.0), lip.get("radius", 2.0)
    ws = task["workspace"]
    M, n = c.shape
    if "box" in ws:
        lo, hi = np.asarray(ws["box"]["lower"]), np.asarray(ws["box"]["upper"])
        w = np.array(
            [
                [max(0.0, margin - (c[k, i] - r[k] - lo[i])) for i in range(n)]
                + [max(0.0, margin - (hi[i] - c[k, i] - r[k])) for i in range(n)]
                for k in range(M)
            ]
        )
    else:
        cy, ry = np.asarray(ws["ball"]["center"]), ws["ball"]["radius"]
        w = np.array(
            [[max(0.0, margin - (ry - np.linalg.norm(c[k] - cy) - r[k]))] for k in range(M)]
        )
    obs = task.get("obstacles", [])
    o = np.array(
        [
            [max(0.0, margin + r[k] - signed_distance_ref(c[k], ob, t[k])) for ob in obs]
            for k in range(M)
        ]
    ).reshape(M, len(obs))
    return {
        "workspace": w,
        "radius": np.maximum(0.0, task["min_radius"] + margin - r)[:, None],
        "obstacle": o,
        "lipschitz_center": np.maximum(0.0, np.linalg.norm(dc, axis=1) - lc)[:, None],
        "lipschitz_radius": np.maximum(0.0, np.abs(dr) - lr)[:, None],
    }


# ----------------------------------------------------------------------------------------
# Random tasks (pydantic validation only: the geometry need not be a feasible task)
coord = st.floats(-3.0, 3.0, allow_nan=False)


@st.composite
def tasks(draw):
    n = draw(st.integers(1, 3))
    vec = st.lists(coord, min_size=n, max_size=n)
    if draw(st.booleans()):
        lo = draw(vec)
        width = draw(st.lists(st.floats(0.5, 6.0), min_size=n, max_size=n))
        ws = {"box": {"lower": lo, "upper": [a + b for a, b in zip(lo, width, strict=True)]}}
    else:
        ws = {"ball": {"center": draw(vec), "radius": draw(st.floats(0.5, 5.0))}}
    obstacles = []
    for j in range(draw(st.integers(0, 4))):
        if draw(st.booleans()):
            ob = {"name": f"o{j}", "ball": {"center": draw(vec), "radius": draw(st.floats(0.1, 2))}}
        else:
            lo = draw(vec)
            width = draw(st.lists(st.floats(0.05, 2.0), min_size=n, max_size=n))
            hi = [a + b for a, b in zip(lo, width, strict=True)]
            ob = {"name": f"o{j}", "box": {"lower": lo, "upper": hi}}
        kind = draw(st.sampled_from(["static", "linear", "oscillate"]))
        if kind == "linear":
            ob["motion"] = {"linear": {"velocity": draw(vec)}}
        elif kind == "oscillate":
            ob["motion"] = {
                "oscillate": {
                    "axis": draw(st.integers(0, n - 1)),
                    "amplitude": draw(st.floats(-2, 2)),
                    "period": draw(st.floats(0.5, 5)),
                    "phase": draw(st.floats(-3, 3)),
                }
            }
        obstacles.append(ob)
    center = [0.0] * n
    data = {
        "task": {
            "horizon": 4.0,
            "workspace": ws,
            "start": {"center": center, "radius": 0.5},
            "target": {"center": center, "radius": 0.5},
            "min_radius": draw(st.floats(0.01, 0.5)),
            "obstacles": obstacles,
        },
        "tube": {
            "margin": draw(st.floats(0.0, 0.3)),
            "lipschitz": {"center": draw(st.floats(0.1, 3)), "radius": draw(st.floats(0.1, 3))},
        },
        "system": {"plant": "single_integrator"},
    }
    return data


@settings(max_examples=60, deadline=None)
@given(data=tasks(), seed=st.integers(0, 2**32 - 1))
def test_violations_match_brute_force(data, seed):
    spec = Spec.model_validate(data)
    rng = np.random.default_rng(seed)
    M, n = 12, spec.dim
    t = np.sort(rng.uniform(0, spec.task.horizon, M))
    c = rng.uniform(-4, 4, (M, n))
    r = rng.uniform(0.0, 1.0, M)
    dc = rng.normal(0, 2, (M, n))
    dr = rng.normal(0, 2, M)
    p = losses.build_problem(spec, t)
    T = lambda a: torch.tensor(a, dtype=F64)  # noqa: E731
    got = losses.violations(T(c), T(r), T(dc), T(dr), p)
    ref = violations_ref(data, t, c, r, dc, dr)
    terms = losses.loss_terms(T(c), T(r), T(dc), T(dr), p)
    for k in losses.TERMS:
        np.testing.assert_allclose(got[k].numpy(), ref[k], rtol=1e-10, atol=1e-12, err_msg=k)
        # zero exactly when the constraint holds (with the margin) at every point
        holds = bool(np.all(ref[k] <= 1e-12))
        clear = bool(np.all(ref[k] == 0.0))
        if clear:
            assert float(terms[k]) == 0.0, k
        if not holds:
            assert float(terms[k]) > 0.0, k
    counts = losses.violated_points(got)
    for k in losses.TERMS:
        assert counts[k] == int(np.sum(np.any(ref[k] > 1e-12, axis=1))) or counts[k] == int(
            np.sum(np.any(ref[k] > 0, axis=1))
        )


def test_terms_zero_exactly_at_the_margin():
    """A tube that meets every constraint with exactly the margin has loss exactly 0;
    one slightly inside the margin has a positive loss."""
    data = tiny_dict(margin=0.25)
    data["task"]["obstacles"] = [{"name": "b", "ball": {"center": [3.0, 1.0], "radius": 0.5}}]
    spec = Spec.model_validate(data)
    t = np.array([0.0, 1.0])
    p = losses.build_problem(spec, t)
    mg, rd = 0.25, 0.1
    r = torch.tensor([rd + mg, rd + mg], dtype=F64)
    # left face exactly at the margin: c_x - r - 0 = margin
    c = torch.tensor([[float(r[0]) + mg, 1.0], [float(r[0]) + mg, 1.0]], dtype=F64)
    dc = torch.tensor([[5.0, 0.0], [3.0, 4.0]], dtype=F64)  # ||dc|| == L_c = 5 exactly
    dr = torch.tensor([2.0, -2.0], dtype=F64)  # |dr| == L_r = 2 exactly
    terms = losses.loss_terms(c, r, dc, dr, p)
    assert {k: float(v) for k, v in terms.items()} == dict.fromkeys(losses.TERMS, 0.0)
    nudge = 1e-9
    assert float(losses.loss_terms(c, r - nudge, dc, dr, p)["radius"]) > 0
    assert float(losses.loss_terms(c - nudge, r, dc, dr, p)["workspace"]) > 0
    assert float(losses.loss_terms(c, r, dc * (1 + nudge), dr, p)["lipschitz_center"]) > 0
    assert float(losses.loss_terms(c, r, dc, dr * (1 + nudge), p)["lipschitz_radius"]) > 0
    # obstacle: put the ball exactly margin + r away from the center (along x)
    data["task"]["obstacles"][0]["ball"]["center"] = [float(c[0, 0]) + 0.5 + mg + float(r[0]), 1.0]
    p2 = losses.build_problem(Spec.model_validate(data), t)
    assert float(losses.loss_terms(c, r, dc, dr, p2)["obstacle"]) == 0.0
    assert float(losses.loss_terms(c + nudge, r, dc, dr, p2)["obstacle"]) > 0


# ----------------------------------------------------------------------------------------
# Box distance
# 100 boxes of 50 points each (some 33 per dimension): every one of the 3^n regions around a
# box (inside, beside a face, an edge, a corner) gets points in each n, counted for 50 boxes
# (3-D: all 27 regions, the rarest with 2 points); 200 gave more points of the same regions
@settings(max_examples=100, deadline=None)
@given(
    n=st.integers(1, 3),
    seed=st.integers(0, 2**32 - 1),
)
def test_box_signed_distance_matches_projection(n, seed):
    rng = np.random.default_rng(seed)
    lo = rng.uniform(-2, 2, n)
    hi = lo + rng.uniform(0.01, 3, n)
    x = rng.uniform(-4, 4, (50, n))
    ob = {"box": {"lower": lo.tolist(), "upper": hi.tolist()}}
    ref = np.array([signed_distance_ref(xi, ob, 0.0) for xi in x])
    center, half = (lo + hi) / 2, (hi - lo) / 2
    pos = torch.tensor(np.broadcast_to(center, (50, 1, n)).copy(), dtype=F64)
    got = losses.signed_distance(
        torch.tensor(x, dtype=F64),
        pos,
        torch.tensor(half[None], dtype=F64),
        torch.zeros(1, dtype=F64),
    )[:, 0].numpy()
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12)


def test_box_distance_matches_dense_surface_sampling():
    """A second, independent route: |sd| is the distance to the box's boundary surface,
    here found by dense sampling of that surface (grid step h: error <= h)."""
    rng = np.random.default_rng(7)
    lo, hi = np.array([0.3, -0.5]), np.array([1.4, 0.9])
    h = 2e-3
    xs = np.arange(lo[0], hi[0] + h / 2, h)
    ys = np.arange(lo[1], hi[1] + h / 2, h)
    surface = np.concatenate(
        [
            np.stack([xs, np.full_like(xs, lo[1])], 1),
            np.stack([xs, np.full_like(xs, hi[1])], 1),
            np.stack([np.full_like(ys, lo[0]), ys], 1),
            np.stack([np.full_like(ys, hi[0]), ys], 1),
        ]
    )
    x = rng.uniform(-1, 2.5, (300, 2))
    center, half = (lo + hi) / 2, (hi - lo) / 2
    sd = losses.signed_distance(
        torch.tensor(x),
        torch.tensor(np.broadcast_to(center, (300, 1, 2)).copy()),
        torch.tensor(half[None]),
        torch.zeros(1, dtype=F64),
    )[:, 0].numpy()
    dense = np.min(np.linalg.norm(x[:, None, :] - surface[None], axis=-1), axis=1)
    inside = np.all((x >= lo) & (x <= hi), axis=1)
    assert inside.any() and (~inside).any()
    np.testing.assert_array_less(np.abs(np.abs(sd) - dense), h)
    assert np.all((sd < 0) == inside)


# ----------------------------------------------------------------------------------------
# Gradients
def _random_problem(seed: int = 0):
    data = tiny_dict(margin=0.2)
    data["task"]["obstacles"].append(
        {"name": "swing", "ball": {"center": [2.5, 1.0], "radius": 0.6},
         "motion": {"oscillate": {"axis": 1, "amplitude": 0.8, "period": 1.5}}}
    )  # fmt: skip
    spec = Spec.model_validate(data)
    rng = np.random.default_rng(seed)
    M = 16
    t = np.linspace(0, spec.task.horizon, M)
    p = losses.build_problem(spec, t)
    c = torch.tensor(rng.uniform(0, 4, (M, 2)), dtype=F64, requires_grad=True)
    r = torch.tensor(rng.uniform(0.05, 0.8, M), dtype=F64, requires_grad=True)
    dc = torch.tensor(rng.normal(0, 4, (M, 2)), dtype=F64, requires_grad=True)
    dr = torch.tensor(rng.normal(0, 2, M), dtype=F64, requires_grad=True)
    return spec, p, (c, r, dc, dr)


def test_gradcheck_loss_terms():
    _, p, args = _random_problem()

    def f(c, r, dc, dr):
        terms = losses.loss_terms(c, r, dc, dr, p)
        return torch.stack([terms[k] for k in losses.TERMS])

    terms = f(*args)
    assert torch.all(terms > 0), "every term should be active for a meaningful check"
    assert torch.autograd.gradcheck(f, args, eps=1e-7, atol=1e-6, rtol=1e-5)


def test_gradcheck_through_the_network():
    spec, p, _ = _random_problem()
    bc = Boundary.from_spec(spec)
    rng = np.random.default_rng(3)
    shapes = [(8, 1), (8,), (3, 8), (3,)]
    params = tuple(torch.tensor(rng.normal(0, 2, s), dtype=F64, requires_grad=True) for s in shapes)

    def total(w1, b1, w2, b2):
        c, r, dc, dr = forward([w1, w2], [b1, b2], "tanh", bc, p.times, True)
        return losses.weighted_total(losses.loss_terms(c, r, dc, dr, p), p.weights)

    assert float(total(*params).detach()) > 0
    assert torch.autograd.gradcheck(total, params, eps=1e-7, atol=1e-6, rtol=1e-5)


def test_gradients_finite_at_degenerate_points():
    spec = tiny_spec()
    p = losses.build_problem(spec, np.array([0.0, 1.0]))
    # point 0 exactly at the rock's center; point 1 inside the crate (box), nearest face +y
    crate_pos = p.obs_pos[1, 1].numpy()
    c = torch.tensor([[2.0, 2.0], [crate_pos[0], crate_pos[1] + 0.15]], dtype=F64)
    c.requires_grad_(True)
    r = torch.full((2,), 0.2, dtype=F64, requires_grad=True)
    dc = torch.zeros((2, 2), dtype=F64, requires_grad=True)  # ||0|| has a zero subgradient
    dr = torch.zeros(2, dtype=F64, requires_grad=True)
    terms = losses.loss_terms(c, r, dc, dr, p)
    loss = losses.weighted_total(terms, p.weights)
    loss.backward()
    for g in (c.grad, r.grad, dc.grad, dr.grad):
        assert torch.all(torch.isfinite(g))
    # inside the box the descent direction -grad pushes the center out through +y
    assert float(-c.grad[1, 1]) > 0
    assert float(c.grad[1, 0]) == 0.0


def test_boundary_loss_zero_iff_boundary_met():
    cs, ct = torch.tensor([0.5, 0.5], dtype=F64), torch.tensor([3.5, 3.5], dtype=F64)
    zero = losses.boundary_loss(cs, torch.tensor(0.3, dtype=F64), ct, torch.tensor(0.3), cs, 0.3,
                                ct, 0.3)  # fmt: skip
    assert float(zero) == 0.0
    off = losses.boundary_loss(cs + 0.1, torch.tensor(0.3, dtype=F64), ct, torch.tensor(0.2),
                               cs, 0.3, ct, 0.3)  # fmt: skip
    assert float(off) == pytest.approx(2 * 0.01 + 0.01)


def test_problem_precomputes_obstacle_positions():
    spec = tiny_spec()
    t = np.linspace(0, 2, 5)
    p = losses.build_problem(spec, t)
    assert p.obs_pos.shape == (5, 2, 2)
    crate0 = np.array([1.2, 2.8])
    np.testing.assert_allclose(p.obs_pos[:, 1].numpy(), crate0 + np.outer(t, [0.1, 0.0]))
    assert p.margin.shape == (5,) and float(p.margin[0]) == spec.tube.margin

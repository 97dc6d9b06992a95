"""The network contract: exact boundary ansatz, forward-mode derivatives, numpy == torch."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from train_helpers import random_tube, tiny_dict, tiny_spec

from pinstt_cli.spec import Spec
from pinstt_cli.tube import (
    ACTIVATIONS,
    Boundary,
    Tube,
    architecture,
    forward,
    layer_shapes,
    network,
)


@settings(max_examples=80, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    hidden=st.lists(st.integers(1, 24), min_size=1, max_size=3),
    activation=st.sampled_from(ACTIVATIONS),
    scale=st.floats(0.1, 20.0),
    horizon=st.floats(0.1, 1000.0),
)
def test_ansatz_meets_boundary_conditions_exactly(seed, hidden, activation, scale, horizon):
    data = tiny_dict(hidden=hidden, activation=activation)
    data["task"]["horizon"] = horizon
    data["task"]["obstacles"] = []
    spec = Spec.model_validate(data)
    tube = random_tube(spec, seed, scale)
    c, r = tube.evaluate(np.array([0.0, horizon]))
    # Γ(0) = S and Γ(t_c) = T to float64 rounding: in fact exactly, since s(1-s) = 0 there
    assert c[0].tolist() == list(spec.task.start.center)
    assert c[1].tolist() == list(spec.task.target.center)
    assert r.tolist() == [spec.task.start.radius, spec.task.target.radius]
    # the torch route (training) agrees
    bc = Boundary.from_spec(spec)
    ws = [torch.tensor(w) for w in tube.weights]
    bs = [torch.tensor(b) for b in tube.biases]
    ct, rt, _, _ = forward(
        ws, bs, activation, bc, torch.tensor([0.0, horizon], dtype=torch.float64), True
    )
    assert ct.numpy().tolist() == c.tolist() and rt.numpy().tolist() == r.tolist()


@pytest.mark.parametrize("activation", ACTIVATIONS)
@pytest.mark.parametrize("boundary", ["exact", "penalty"])
def test_derivative_matches_autograd_and_finite_differences(activation, boundary):
    spec = tiny_spec(hidden=[6, 5], activation=activation, boundary=boundary)
    tube = random_tube(spec, 4, 1.5)
    t = np.linspace(0.0, spec.task.horizon, 41)
    dc, dr = tube.derivative(t)
    # autograd of the torch route w.r.t. time
    tt = torch.tensor(t, requires_grad=True)
    ws = [torch.tensor(w) for w in tube.weights]
    bs = [torch.tensor(b) for b in tube.biases]
    c, r, _, _ = forward(ws, bs, activation, tube.boundary, tt, True)
    grads = [torch.autograd.grad(c[:, i].sum(), tt, retain_graph=True)[0] for i in range(2)]
    np.testing.assert_allclose(np.stack([g.numpy() for g in grads], 1), dc, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(torch.autograd.grad(r.sum(), tt)[0].numpy(), dr, rtol=1e-10,
                               atol=1e-12)  # fmt: skip
    # central differences on the numpy route
    h = 1e-6
    cp, rp = tube.evaluate(t + h)
    cm, rm = tube.evaluate(t - h)
    np.testing.assert_allclose((cp - cm) / (2 * h), dc, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose((rp - rm) / (2 * h), dr, rtol=1e-5, atol=1e-6)


def test_zero_last_layer_gives_the_straight_tube():
    spec = tiny_spec()
    tube = random_tube(spec, 1)
    ws = (*tube.weights[:-1], np.zeros_like(tube.weights[-1]))
    bs = (*tube.biases[:-1], np.zeros_like(tube.biases[-1]))
    line = Tube(spec, ws, bs, "tanh")
    t = np.linspace(0, 2, 9)
    s = t / 2
    c, r = line.evaluate(t)
    np.testing.assert_allclose(c, (1 - s)[:, None] * [0.5, 0.5] + s[:, None] * [3.5, 3.5])
    np.testing.assert_allclose(r, np.full(9, 0.3))
    dc, dr = line.derivative(t)
    np.testing.assert_allclose(dc, np.full((9, 2), 1.5))
    np.testing.assert_allclose(dr, 0.0, atol=1e-15)


def test_penalty_mode_is_the_raw_network():
    spec = tiny_spec(boundary="penalty")
    tube = random_tube(spec, 2)
    t = np.linspace(0, 2, 7)
    out, _ = network(list(tube.weights), list(tube.biases), "tanh", t / 2)
    c, r = tube.evaluate(t)
    np.testing.assert_array_equal(c, out[:, :2])
    np.testing.assert_array_equal(r, out[:, 2])


def test_architecture_and_shapes_follow_the_spec():
    spec = tiny_spec(hidden=[7, 5])
    assert layer_shapes(spec) == [(7, 1), (5, 7), (3, 5)]
    assert architecture(spec) == {
        "input": 1,
        "hidden": [7, 5],
        "output": 3,
        "activation": "tanh",
        "boundary": "exact",
    }
    tube = random_tube(spec)
    assert [w.shape for w in tube.weights] == layer_shapes(spec)
    c, r = tube.evaluate(np.array([0.5, 1.0, 1.5]))
    assert c.shape == (3, 2) and r.shape == (3,)

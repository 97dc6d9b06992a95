"""A fleet's pair margin where the exact ansatz pins both tubes of a pair (review F5): two valid
starts 0.001 m beyond the separation; training asks that pair only what its pinned end allows
(learn/pairs.Pairs._end_caps), the proof still asks every pair at every instant."""

from __future__ import annotations

import numpy as np

from pinstt_cli.learn.pairs import Pairs
from pinstt_cli.learn.trainer import END_CAP_RATE, Trainer
from pinstt_cli.learn.training import train
from pinstt_cli.proof.verification import verify
from pinstt_cli.spec import agent_spec, load_spec_text

GAP = 0.001  # the starts' distance beyond r_a + r_b + separation


def _spec(dy: float):
    return load_spec_text(
        "task:\n  horizon: 8.0\n  workspace: {box: {lower: [0, 0], upper: [8, 6]}}\n"
        "  min_radius: 0.1\n  separation: 0.1\n  agents:\n"
        f"    - {{name: a, start: {{center: [1, 3], radius: 0.2}}, "
        "target: {center: [7, 3], radius: 0.2}}\n"
        f"    - {{name: b, start: {{center: [1, {3 + dy}], radius: 0.2}}, "
        "target: {center: [7, 5], radius: 0.2}}\n"
        "system: {plant: single_integrator}\n"
    )


def _pairs(spec) -> Pairs:
    import torch

    subs = [agent_spec(spec, k) for k in range(len(spec.task.agents))]
    return Pairs(spec, [Trainer(s, k, "cpu", torch.float64) for k, s in enumerate(subs)])


def test_the_pair_margin_grows_from_the_pinned_starts_own_gap() -> None:
    spec = _spec(0.5 + GAP)
    t = np.array([0.0, 0.01, 0.1, 1.0, 4.0, 8.0])
    cap = _pairs(spec)._end_caps(t)[:, 0]
    # the closed form: hold at t = 0, the 0.001 m gap + END_CAP_RATE * t after, capped
    # nowhere by the targets (2 m apart: far beyond tube.margin)
    want = np.where(t == 0.0, 0.0, GAP + END_CAP_RATE * t)
    np.testing.assert_allclose(cap, want, rtol=0, atol=1e-12)
    margin = float(spec.tube.margin)
    assert cap[1] < margin and cap[-1] > margin  # asked less only near the start


def test_pairs_with_the_margin_at_both_ends_are_asked_it_everywhere() -> None:
    assert _pairs(_spec(1.0))._end_caps(np.linspace(0.0, 8.0, 5)) is None


def test_near_touching_starts_train_and_certify() -> None:
    # before the cap this stalled (no progress in 1000 epochs, exit 1) on a tube verify
    # certifies; 300 epochs of budget is the work allowed here
    fleet = train(_spec(0.5 + GAP), epochs=300).tube
    tr = fleet.metadata["training"]
    assert tr["converged"] and tr["verified"] == "certified" and tr["epochs"] <= 300
    cert = verify(fleet)
    assert cert.certified and cert.weakest_pair.min_margin >= 0
